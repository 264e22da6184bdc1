//! What operators say: each utterance is addressed (`crate::addressing`), grounded, and
//! answered by one method per grounding outcome; a plain Stop goes straight to the robot.

use fleet_net::WireError;
use fleet_net::wire;
use schemas::common::Pose2;
use schemas::grounding::{
    DeclaredFact, DialogueContext, FactSubject, GroundReply, GroundRequest, Grounding,
    RobotContext, Sequencing,
};
use schemas::mission::{
    AckOutcome, Action, CommandAck, CommandBody, Mission, MissionStatus, RobotCommand,
};
use schemas::operator::{OperatorEvent, SayReply, Utterance};
use schemas::world::{EditReply, Evidence, Observation, Source, WorldEdit};
use uuid::Uuid;
use zenoh::query::Query;

use super::Hub;
use super::state::{InFlight, MAX_IN_FLIGHT_PER_OPERATOR, context_of, lock};
use crate::addressing::{self, Addressed, Fleet};
use crate::relay::relay;
use crate::{json, text_api};

/// Why a `hub/say` query is not taken as its payload's operator's.
#[derive(Debug, thiserror::Error)]
enum SpeakerError {
    #[error("the key {0:?} names no operator")]
    NoOperator(String),
    #[error(
        "this utterance says it is {claimed:?}'s but came on {key_operator:?}'s key; nothing was sent"
    )]
    NotTheKeys {
        claimed: String,
        key_operator: String,
    },
}

/// Why a command did not reach its robot; the message is what the operator is told.
#[derive(Debug, thiserror::Error)]
enum DeliveryError {
    #[error("{robot}: {reason}.")]
    Rejected { robot: String, reason: String },
    #[error("{robot} did not acknowledge the command: {last_error}")]
    NotAcknowledged { robot: String, last_error: String },
}

/// One utterance on its way: who said what to which robot, where the robot stood, and the
/// dialogue as it stands once this is answered.
struct Exchange {
    operator: String,
    robot: String,
    text: String,
    robot_at: Option<Pose2>,
    next: DialogueContext,
}

impl Hub {
    /// `hub/say/<operator>`: an utterance, postcard. Refused at once when it is malformed or
    /// not its key's operator's; otherwise answered in a task of its own, so one slow robot
    /// does not hold up other operators.
    pub(super) async fn on_say(&self, query: Query) {
        let Some(utterance) = wire::decode_query::<Utterance>(&query, &self.counters).await else {
            return;
        };
        let refusal = match utterance.check() {
            Err(e) => Some(("refused_utterances", e.to_string())),
            Ok(()) => speaks_for_its_key(self, query.key_expr().as_str(), &utterance)
                .err()
                .map(|e| ("forged_utterances", e.to_string())),
        };
        if let Some((counter, text)) = refusal {
            self.counters.add(counter, 1);
            tracing::warn!("utterance refused: {text}");
            if let Err(e) = wire::reply(&query, &SayReply::Refused { text }).await {
                tracing::warn!("say reply: {e}");
            }
            return;
        }
        let hub = self.clone();
        self.spawn(async move {
            let reply = hub.answer(utterance).await;
            if let Err(e) = wire::reply(&query, &reply).await {
                tracing::warn!("say reply: {e}");
            }
        });
    }

    /// `operator/<op>/say/text`: an utterance as plain text or JSON, answered in JSON.
    pub(super) async fn on_text_say(&self, query: Query) {
        match text_api::utterance(self.keys(), &query) {
            Ok(utterance) => {
                let hub = self.clone();
                self.spawn(async move {
                    let reply = hub.answer(utterance).await;
                    text_api::reply(&query, &json::say_reply(&reply)).await;
                });
            }
            Err(e) => {
                self.counters.add("malformed_text", 1);
                tracing::warn!("text utterance refused: {e}");
                text_api::reply_err(&query, &e).await;
            }
        }
    }

    /// Answers an utterance, and tells everyone watching the fleet what was said and
    /// answered (`operator/<id>/said`), so operators see each other's commands.
    async fn answer(&self, u: Utterance) -> SayReply {
        let (operator, robot, text) = (u.operator.clone(), u.robot.clone(), u.text.clone());
        let robots: Vec<String> = lock(&self.state).alive.keys().cloned().collect();
        // A Stop takes no place among the operator's utterances: it waits on nothing.
        let place = if addressing::stops_at_once(&text, &robots) {
            None
        } else {
            match InFlight::take(&self.state, &operator) {
                Some(place) => Some(place),
                None => {
                    return SayReply::Refused {
                        text: format!(
                            "You have {MAX_IN_FLIGHT_PER_OPERATOR} commands still being answered; wait for an answer before sending more."
                        ),
                    };
                }
            }
        };
        let reply = self.handle_utterance(u).await;
        drop(place);
        text_api::publish(
            &self.session,
            &self.keys().operator_said(&operator),
            &json::said(&operator, robot.as_deref(), &text, &reply),
        )
        .await;
        reply
    }

    /// Addresses, grounds and answers one utterance.
    async fn handle_utterance(&self, u: Utterance) -> SayReply {
        let (alive, departed, dialogue) = {
            let s = lock(&self.state);
            (
                s.alive.keys().cloned().collect::<Vec<_>>(),
                s.departed.keys().cloned().collect::<Vec<_>>(),
                s.dialogues.get(&u.operator).cloned().unwrap_or_default(),
            )
        };
        let fleet = Fleet {
            alive: &alive,
            departed: &departed,
            asked_about: dialogue
                .robot
                .as_deref()
                .filter(|_| dialogue.context.pending.is_some()),
        };
        let Addressed {
            robot,
            text,
            out_of_contact,
        } = match addressing::address(u.robot.as_deref(), &u.text, fleet) {
            Ok(addressed) => addressed,
            Err(e) => {
                return SayReply::Refused {
                    text: e.to_string(),
                };
            }
        };
        let (viewpoint, gone_for) = self.viewpoint(&robot, out_of_contact);
        if addressing::is_plain_stop(&text) && gone_for.is_none() {
            return self.stop_now(&u.operator, &robot, &text).await;
        }
        let mut context = dialogue.context;
        if dialogue.robot.as_deref() != Some(robot.as_str()) {
            context.pending = None;
        }
        let request = GroundRequest {
            speaker: u.operator,
            utterance: text,
            robot: viewpoint,
            context,
        };
        let reply = match wire::get::<GroundRequest, GroundReply>(
            &self.session,
            &self.keys().grounding(),
            &request,
            self.config.grounding_timeout,
        )
        .await
        {
            Ok(reply) => reply,
            Err(e) => {
                return SayReply::Refused {
                    text: format!("Grounding is unavailable: {e}"),
                };
            }
        };
        let robot_at = request.robot.as_ref().map(|r| r.pose);
        let next = grounding_service::dialogue::advance(
            &request.context,
            &request.utterance,
            &reply,
            robot_at.map(|p| p.position()),
        );
        let exchange = Exchange {
            operator: request.speaker,
            robot,
            text: request.utterance,
            robot_at,
            next,
        };
        self.on_grounding(exchange, reply.grounding, gone_for).await
    }

    /// Where `robot` stands as its last state said, and, if it left the fleet, how many
    /// seconds ago.
    fn viewpoint(&self, robot: &str, out_of_contact: bool) -> (Option<RobotContext>, Option<u64>) {
        let s = lock(&self.state);
        if out_of_contact {
            let heard = s.left_at.get(robot).map_or(0, |t| t.elapsed().as_secs());
            let context = s.departed.get(robot).map(|st| context_of(robot, st));
            return (context, Some(heard));
        }
        let context = s
            .alive
            .get(robot)
            .and_then(|info| info.state.as_ref().map(|st| context_of(robot, st)));
        (context, None)
    }

    /// The answer to each grounding outcome. Every outcome but a delivered command and
    /// declared facts moves the dialogue on at once; a command moves it once delivered.
    async fn on_grounding(
        &self,
        ex: Exchange,
        grounding: Grounding,
        gone_for: Option<u64>,
    ) -> SayReply {
        let robot = ex.robot.clone();
        match grounding {
            Grounding::Actions { .. } if gone_for.is_some() => SayReply::Refused {
                text: format!(
                    "{robot} is out of contact (it left the fleet {} s ago); nothing was sent. Try again when it is back.",
                    gone_for.unwrap_or_default()
                ),
            },
            Grounding::Actions {
                actions,
                sequencing,
                summary,
            } => self.dispatch(ex, actions, sequencing, summary).await,
            Grounding::Ambiguous {
                question,
                candidates,
            } => {
                self.remember(ex);
                SayReply::Question {
                    robot,
                    text: question,
                    candidates,
                }
            }
            Grounding::Confirm { question, .. } => {
                self.remember(ex);
                SayReply::Question {
                    robot,
                    text: question,
                    candidates: vec![],
                }
            }
            Grounding::Negated { text, .. } | Grounding::Dismissed { text } => {
                self.remember(ex);
                SayReply::Acknowledged { text }
            }
            Grounding::Answer { text } => {
                self.remember(ex);
                SayReply::Answered { text }
            }
            Grounding::NoReferent { text } => {
                self.remember(ex);
                SayReply::Refused { text }
            }
            Grounding::Facts { facts, summary } => self.note_facts(&ex, &facts, &summary).await,
            Grounding::NotUnderstood {
                unknown_words,
                text,
            } => {
                self.remember(ex);
                SayReply::NotUnderstood {
                    unknown_words,
                    text,
                }
            }
        }
    }

    /// The operator's dialogue moves on: the next context, about this robot.
    fn remember(&self, ex: Exchange) {
        let mut s = lock(&self.state);
        let d = s.dialogues.entry(ex.operator).or_default();
        d.context = ex.next;
        d.robot = Some(ex.robot);
    }

    /// Grounded actions become a command for the robot, delivered; whoever else's command it
    /// replaces is told.
    async fn dispatch(
        &self,
        ex: Exchange,
        actions: Vec<Action>,
        sequencing: Sequencing,
        summary: String,
    ) -> SayReply {
        let mission = Mission {
            actions: actions.clone(),
        };
        let body = match (actions.as_slice(), sequencing) {
            ([Action::Stop], _) => CommandBody::Stop,
            (_, Sequencing::Append) => CommandBody::Append(mission),
            (_, Sequencing::New | Sequencing::Replace) => CommandBody::Execute(mission),
        };
        let command = RobotCommand {
            command_id: Uuid::new_v4(),
            operator: ex.operator.clone(),
            utterance: ex.text.clone(),
            body,
        };
        let pushed: Vec<Uuid> = actions
            .iter()
            .filter_map(|a| match a {
                Action::Push { goal } => Some(goal.object),
                _ => None,
            })
            .collect();
        let replaced = {
            let mut s = lock(&self.state);
            s.start(command.command_id, &ex.operator, &ex.robot, pushed);
            if matches!(command.body, CommandBody::Append(_)) {
                Vec::new()
            } else {
                s.others_on(&ex.robot, &ex.operator, command.command_id)
            }
        };
        if let Err(e) = self.deliver(&ex.robot, &command).await {
            lock(&self.state).finish(command.command_id);
            return SayReply::Refused {
                text: e.to_string(),
            };
        }
        let said = format!(
            "{} gave {} a new command (\"{}\"); yours ends here.",
            ex.operator, ex.robot, ex.text
        );
        let robot = ex.robot.clone();
        self.remember(ex);
        self.tell_replaced(&robot, replaced, &said).await;
        SayReply::Dispatched {
            command_id: command.command_id,
            robot,
            actions,
            summary,
        }
    }

    /// Declared facts: a robot's location names a place, an object's property is evidence
    /// for the world model, the rest is logged.
    async fn note_facts(&self, ex: &Exchange, facts: &[DeclaredFact], summary: &str) -> SayReply {
        let mut said = vec![format!("Noted: {summary}.")];
        for fact in facts {
            let recorded = match (&fact.subject, fact.property.as_str()) {
                (FactSubject::Robot, "location") => {
                    let Some(at) = ex.robot_at else {
                        return SayReply::Refused {
                            text: format!("I don't know where {} is yet.", ex.robot),
                        };
                    };
                    crate::places::name_place(
                        &self.session,
                        self.keys(),
                        self.config.grounding_timeout,
                        &ex.operator,
                        &ex.robot,
                        at,
                        &fact.value,
                    )
                    .await
                    .map(|words| said.push(words))
                }
                _ => self.record_fact(&ex.operator, fact).await,
            };
            if let Err(e) = recorded {
                return SayReply::Refused {
                    text: format!("I could not record that: {e}"),
                };
            }
        }
        SayReply::Noted {
            text: said.join(" "),
        }
    }

    /// "stop", straight to the robot: no grounding, no queue, nothing to wait on but the
    /// robot's acknowledgement. A question the operator was asked is dropped with it.
    async fn stop_now(&self, operator: &str, robot: &str, text: &str) -> SayReply {
        let command = RobotCommand {
            command_id: Uuid::new_v4(),
            operator: operator.to_string(),
            utterance: text.to_string(),
            body: CommandBody::Stop,
        };
        let replaced = {
            let mut s = lock(&self.state);
            s.start(command.command_id, operator, robot, Vec::new());
            if let Some(d) = s.dialogues.get_mut(operator) {
                d.context.pending = None;
            }
            s.others_on(robot, operator, command.command_id)
        };
        if let Err(e) = self.deliver(robot, &command).await {
            lock(&self.state).finish(command.command_id);
            return SayReply::Refused {
                text: e.to_string(),
            };
        }
        let said = format!("{operator} stopped {robot}; your command ends here.");
        self.tell_replaced(robot, replaced, &said).await;
        SayReply::Dispatched {
            command_id: command.command_id,
            robot: robot.to_string(),
            actions: vec![Action::Stop],
            summary: "stop".into(),
        }
    }

    /// Tells each operator whose command another operator's replaced who did it, at once
    /// (the robot's own final word on their command follows).
    async fn tell_replaced(&self, robot: &str, replaced: Vec<(Uuid, String)>, said: &str) {
        for (command_id, operator) in replaced {
            let event = OperatorEvent {
                command_id,
                robot: robot.to_string(),
                status: MissionStatus::Running,
                text: said.to_string(),
            };
            relay(&self.session, self.keys(), &operator, &event).await;
        }
    }

    /// Takes a declared fact into the world model: a boolean property of an object is
    /// evidence for its belief (the world model weighs it by its trust in operators); other
    /// facts about the robot or the speaker are logged for the planners that use them.
    async fn record_fact(&self, operator: &str, fact: &DeclaredFact) -> Result<(), WireError> {
        let FactSubject::Object(id) = fact.subject else {
            tracing::info!(%operator, ?fact, "declared");
            return Ok(());
        };
        let value = match fact.value.as_str() {
            "true" => true,
            "false" => false,
            // A named value ("your location is alpha") is not a boolean property.
            _ => {
                tracing::info!(%operator, ?fact, "declared");
                return Ok(());
            }
        };
        let _: EditReply = wire::get(
            &self.session,
            &self.keys().world_edit(),
            &WorldEdit::Evidence(Evidence {
                object: id,
                property: fact.property.clone(),
                source: Source::Operator(operator.to_string()),
                observation: Observation::Declared(value),
                unix_ms: fleet_net::unix_ms(),
            }),
            self.config.grounding_timeout,
        )
        .await?;
        Ok(())
    }

    /// Sends a command, retrying with the same id until the robot acknowledges it.
    async fn deliver(&self, robot: &str, command: &RobotCommand) -> Result<(), DeliveryError> {
        let key = self.keys().robot_cmd(robot);
        let mut last_error = String::new();
        for attempt in 1..=self.config.command_attempts.max(1) {
            // Each attempt waits twice as long as the last, up to four times the first: a
            // slow, lossy field link gets time, a dead one is given up in seconds.
            let wait = self.config.command_timeout * (1u32 << (attempt - 1).min(2));
            match wire::get::<RobotCommand, CommandAck>(&self.session, &key, command, wait).await {
                Ok(ack) => {
                    return match ack.outcome {
                        AckOutcome::Accepted | AckOutcome::Duplicate => Ok(()),
                        AckOutcome::Rejected { reason } => Err(DeliveryError::Rejected {
                            robot: robot.to_string(),
                            reason,
                        }),
                    };
                }
                Err(e) => {
                    tracing::warn!(%robot, attempt, "command not acknowledged: {e}");
                    last_error = e.to_string();
                }
            }
        }
        Err(DeliveryError::NotAcknowledged {
            robot: robot.to_string(),
            last_error,
        })
    }
}

/// Who speaks is who the key says (the router's ACL ties `hub/say/<operator>` to that
/// operator's login), and the payload must agree; a wildcard names nobody.
fn speaks_for_its_key(hub: &Hub, key: &str, utterance: &Utterance) -> Result<(), SpeakerError> {
    let key_operator = hub
        .keys()
        .operator_from_say_key(key)
        .ok_or_else(|| SpeakerError::NoOperator(key.chars().take(120).collect()))?;
    if key_operator != utterance.operator {
        return Err(SpeakerError::NotTheKeys {
            claimed: utterance
                .operator
                .chars()
                .take(schemas::keys::MAX_NAME_BYTES)
                .collect(),
            key_operator: key_operator.to_string(),
        });
    }
    Ok(())
}
