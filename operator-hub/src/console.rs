//! The operator's side: send one utterance, print every reply until the mission ends.
//! Used by `operator-hub say` and by the demo's prompt.

use std::io::Write;
use std::time::Duration;

use fleet_net::wire::{self, Counters};
use schemas::keys::Keys;
use schemas::mission::{MissionStatus, RobotState};
use schemas::operator::{OperatorEvent, SayReply, Utterance};
use serde_json::json;
use uuid::Uuid;
use zenoh::Session;
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::Subscriber;
use zenoh::sample::{Sample, SampleKind};

use hub_service::json::status_word;

/// How an exchange ended; decides `say`'s exit code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    Succeeded,
    /// The mission failed or was refused, or no final answer came in time.
    Failed,
    /// The mission was cancelled: replaced ("instead") or stopped. `say` exits 1 as for a
    /// failure; a script that replaced it meant to.
    Canceled,
    NotUnderstood,
    /// The robot asked a question; answer it with another utterance.
    Asked,
    /// The hub went away while the mission ran and did not come back in time: what became
    /// of the mission is not known here.
    HubLost,
}

/// How long `say` waits for a hub that went away mid-mission to come back (a restarted hub
/// is back in seconds) before giving up with [`Outcome::HubLost`].
pub const HUB_GRACE: Duration = Duration::from_secs(30);

impl Outcome {
    pub fn exit_code(self) -> i32 {
        match self {
            Outcome::Succeeded => 0,
            Outcome::Failed | Outcome::Canceled => 1,
            Outcome::NotUnderstood => 2,
            Outcome::Asked => 3,
            Outcome::HubLost => 4,
        }
    }
}

#[derive(Debug, Clone)]
pub struct SayOptions {
    pub operator: String,
    pub robot: Option<String>,
    pub json: bool,
    /// How long to wait for the hub's first answer.
    pub answer_timeout: Duration,
    /// How long a mission may run before `say` gives up waiting.
    pub mission_timeout: Duration,
    /// How long to wait for a hub that went away mid-mission ([`HUB_GRACE`]).
    pub hub_grace: Duration,
}

fn line(out: &mut (dyn Write + Send), text: String) {
    // A closed stdout (a pipe whose reader left) must not abort the exchange.
    let _ = writeln!(out, "{text}");
    let _ = out.flush();
}

/// What `say` prints of the hub's coming and going: the words, or with `--json` an object
/// `{"type": "hub", "status": "gone" | "back" | "lost", "text": …}`.
fn hub_line(json_output: bool, status: &str, text: String) -> String {
    if json_output {
        json!({"type": "hub", "status": status, "text": text}).to_string()
    } else {
        text
    }
}

fn outcome_of(status: MissionStatus) -> Outcome {
    match status {
        MissionStatus::Succeeded => Outcome::Succeeded,
        MissionStatus::Canceled => Outcome::Canceled,
        _ => Outcome::Failed,
    }
}

/// Sends `text` and prints replies to `out` until the exchange ends.
pub async fn say(
    session: &Session,
    keys: &Keys,
    options: &SayOptions,
    text: &str,
    out: &mut (dyn Write + Send),
) -> anyhow::Result<Outcome> {
    let counters = Counters::default();
    let events = session
        .declare_subscriber(keys.operator_events(&options.operator))
        .await
        .map_err(|e| anyhow::anyhow!("subscribing to replies: {e}"))?;
    let states = session
        .declare_subscriber(keys.robot_state_all())
        .await
        .map_err(|e| anyhow::anyhow!("subscribing to robot states: {e}"))?;
    let hub_key = keys.alive("hub", "hub");
    let hub_alive = session
        .liveliness()
        .declare_subscriber(&hub_key)
        .await
        .map_err(|e| anyhow::anyhow!("watching the hub's liveliness: {e}"))?;
    let utterance = Utterance {
        utterance_id: Uuid::new_v4(),
        operator: options.operator.clone(),
        robot: options.robot.clone(),
        text: text.to_string(),
    };
    utterance.check()?;
    let reply: SayReply = wire::get(
        session,
        &keys.hub_say(&options.operator),
        &utterance,
        options.answer_timeout,
    )
    .await?;
    if options.json {
        line(out, hub_service::json::say_reply(&reply).to_string());
    }
    let (command_id, robot) = match first_words(options, &reply, out) {
        FirstWords::Mission { command_id, robot } => (command_id, robot),
        FirstWords::Over(outcome) => return Ok(outcome),
    };
    let watch = Watch {
        events,
        states,
        hub_alive,
    };
    follow(&watch, options, command_id, &robot, out, &counters).await
}

/// What the hub's answer leaves to do: follow a mission, or nothing (the exchange is over).
enum FirstWords {
    Mission { command_id: Uuid, robot: String },
    Over(Outcome),
}

/// Prints the hub's answer (unless `--json`, printed already) and says what follows.
fn first_words(options: &SayOptions, reply: &SayReply, out: &mut (dyn Write + Send)) -> FirstWords {
    let mut say = |words: String| {
        if !options.json {
            line(out, words);
        }
    };
    match reply {
        SayReply::Dispatched {
            command_id,
            robot,
            summary,
            ..
        } => {
            say(format!("{robot} (understood): {summary}"));
            FirstWords::Mission {
                command_id: *command_id,
                robot: robot.clone(),
            }
        }
        SayReply::Question { robot, text, .. } => {
            say(format!("{robot} asks: {text}"));
            FirstWords::Over(Outcome::Asked)
        }
        SayReply::NotUnderstood { text, .. } => {
            say(format!("hub: {text}"));
            FirstWords::Over(Outcome::NotUnderstood)
        }
        SayReply::Noted { text } => {
            say(format!("hub: {text}"));
            FirstWords::Over(Outcome::Succeeded)
        }
        SayReply::Answered { text } | SayReply::Acknowledged { text } => {
            let who = options.robot.as_deref().unwrap_or("hub");
            say(format!("{who}: {text}"));
            FirstWords::Over(Outcome::Succeeded)
        }
        SayReply::Refused { text } => {
            say(format!("hub: {text}"));
            FirstWords::Over(Outcome::Failed)
        }
    }
}

/// One robot's word on the command, as text or a JSON line.
fn print_event(out: &mut (dyn Write + Send), json: bool, command_id: Uuid, event: &OperatorEvent) {
    let (robot, status, text) = (&event.robot, event.status, &event.text);
    if json {
        let event = OperatorEvent {
            command_id,
            robot: robot.to_string(),
            status,
            text: text.to_string(),
        };
        line(out, hub_service::json::event(&event).to_string());
    } else if status.is_final() {
        line(out, format!("{robot}: {text} [{}]", status_word(status)));
    } else {
        line(out, format!("{robot}: {text}"));
    }
}

/// What `say` listens to while the mission runs.
struct Watch {
    events: Subscriber<FifoChannelHandler<Sample>>,
    states: Subscriber<FifoChannelHandler<Sample>>,
    hub_alive: Subscriber<FifoChannelHandler<Sample>>,
}

/// Prints the robot's words on `command_id` until its final one (or its state's final
/// status), the mission timeout, or the hub gone for longer than its grace.
async fn follow(
    watch: &Watch,
    options: &SayOptions,
    command_id: Uuid,
    robot: &str,
    out: &mut (dyn Write + Send),
    counters: &Counters,
) -> anyhow::Result<Outcome> {
    let Watch {
        events,
        states,
        hub_alive,
    } = watch;
    let deadline = tokio::time::Instant::now() + options.mission_timeout;
    // When the hub's token goes, say so at once; wait a while for it to come back (the robot
    // carries on meanwhile, and its state can still end the wait), then give up.
    let mut hub_gone_since: Option<tokio::time::Instant> = None;
    let far = deadline + options.mission_timeout;
    loop {
        let hub_deadline = hub_gone_since.map_or(far, |t| t + options.hub_grace);
        tokio::select! {
            _ = tokio::time::sleep_until(deadline) => {
                line(out, format!("hub: no final word from {robot} within {:?}", options.mission_timeout));
                return Ok(Outcome::Failed);
            }
            _ = tokio::time::sleep_until(hub_deadline) => {
                let text = format!("the hub has been gone for {:?}; what became of the command to {robot} is not known here", options.hub_grace);
                line(out, hub_line(options.json, "lost", text));
                return Ok(Outcome::HubLost);
            }
            sample = hub_alive.recv_async() => {
                let Ok(sample) = sample else { continue };
                match sample.kind() {
                    SampleKind::Delete if hub_gone_since.is_none() => {
                        let text = format!("the hub is gone (stopped, or the link to it cut); {robot} carries on, and I wait {:?} for the hub to come back", options.hub_grace);
                        line(out, hub_line(options.json, "gone", text));
                        hub_gone_since = Some(tokio::time::Instant::now());
                    }
                    SampleKind::Put if hub_gone_since.is_some() => {
                        line(out, hub_line(options.json, "back", "the hub is back".into()));
                        hub_gone_since = None;
                    }
                    _ => {}
                }
            }
            sample = events.recv_async() => {
                let Ok(sample) = sample else { return Ok(Outcome::Failed) };
                let Some(event) = wire::decode_sample::<OperatorEvent>(&sample, counters) else { continue };
                if event.command_id != command_id {
                    continue;
                }
                print_event(out, options.json, command_id, &event);
                if event.status.is_final() {
                    return Ok(outcome_of(event.status));
                }
            }
            sample = states.recv_async() => {
                // The robot's state names its mission's outcome too: if the final event was
                // lost on the way, the state still ends the wait.
                let Ok(sample) = sample else { return Ok(Outcome::Failed) };
                let Some(state) = wire::decode_sample::<RobotState>(&sample, counters) else { continue };
                if let Some((id, status)) = state.mission
                    && id == command_id && status.is_final() {
                        // Give the final event a moment to arrive so its words are printed
                        // (a correction may come before it).
                        let grace = tokio::time::Instant::now() + Duration::from_millis(1500);
                        while let Ok(Ok(sample)) = tokio::time::timeout_at(grace, events.recv_async()).await {
                            let Some(event) = wire::decode_sample::<OperatorEvent>(&sample, counters) else { continue };
                            if event.command_id != command_id {
                                continue;
                            }
                            print_event(out, options.json, command_id, &event);
                            if event.status.is_final() {
                                break;
                            }
                        }
                        if options.json {
                            line(out, json!({"type": "status", "robot": state.robot, "command_id": command_id.to_string(), "status": status_word(status)}).to_string());
                        }
                        return Ok(outcome_of(status));
                    }
            }
        }
    }
}
