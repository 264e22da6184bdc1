//! The manipulation behavior server (paper §3.3.4–3.3.5, Table 3) over the robot's arm
//! driver: push an object and estimate its hidden properties from the wrist force/torque;
//! grasp, lift, and place what is held at a drop-off or set it down ahead.
//!
//! A push's evidence for each property goes to the world model, which updates the Beta
//! belief and notes a contradiction of what an operator declared. A placed object's new
//! place goes to the world model too, so everyone's map shows where it now is. What the
//! gripper holds is shared with the navigation server, which plans around everything but it.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use fleet_net::wire::{self, Counters};
use fleet_net::{Shutdown, WireError};
use schemas::behavior::{ActionOutcome, BehaviorGoal, Server};
use schemas::common::{Pose2, Vec2};
use schemas::keys::Keys;
use schemas::mission::Goal;
use schemas::sim::{ArmCommand, ArmOutcome, ArmReply, Odometry};
use schemas::world::{EditReply, Evidence, Observation, Source, WorldEdit};
use uuid::Uuid;
use zenoh::Session;

use super::server::{Incoming, ServerIo};
use crate::estimation::PushEstimator;
use crate::planning::dropoff::extent;
use fleet_net::mirror::WorldMirror;
use fleet_net::world_feed::SharedWorld;

/// The world-model id of the object in the gripper, shared with navigation.
pub type SharedPayload = Arc<Mutex<Option<Uuid>>>;

const ARM_TIMEOUT: Duration = Duration::from_secs(3);
/// How high a lift raises the load, m.
const LIFT_HEIGHT: f64 = 0.3;

#[derive(Debug, Clone)]
pub struct ManipConfig {
    pub keys: Keys,
    pub robot: String,
    /// The base's footprint radius, m.
    pub radius: f64,
    pub estimator: PushEstimator,
}

/// What the server knows when it acts.
struct Known<'a> {
    world: &'a WorldMirror,
    pose: Option<Pose2>,
}

pub async fn run(
    session: Session,
    config: ManipConfig,
    payload: SharedPayload,
    world: SharedWorld,
    counters: Arc<Counters>,
    shutdown: Shutdown,
) -> Result<(), WireError> {
    let (keys, robot) = (&config.keys, config.robot.as_str());
    let io = ServerIo::declare(
        &session,
        keys,
        robot,
        Server::Manipulation,
        counters.clone(),
    )
    .await?;
    let pose_key = keys.robot_pose(robot);
    let poses = wire::subscribe(&session, &pose_key).await?;
    let mut pose = None;
    loop {
        tokio::select! {
            _ = shutdown.wait() => break,
            incoming = io.next() => {
                let Some((incoming, query)) = incoming else { break };
                match incoming {
                    Incoming::Goal(g) => {
                        if !matches!(g.goal.server(), Server::Manipulation) {
                            io.ack(&query, g.goal_id, Some(format!("{:?} is not a manipulation goal", g.goal))).await;
                            continue;
                        }
                        io.ack(&query, g.goal_id, None).await;
                        let world = world.current();
                        let known = Known { world: &world, pose };
                        let (outcome, text) = act(&session, &config, &payload, &known, &g.goal).await;
                        io.result(g.goal_id, outcome, text).await;
                    }
                    // An arm motion takes one request; nothing runs to cancel.
                    Incoming::Cancel(id) => io.ack(&query, id, None).await,
                }
            }
            sample = poses.recv_async() => {
                let Ok(sample) = sample else { break };
                if let Some(odom) = wire::decode_sample::<Odometry>(&sample, &counters) {
                    pose = Some(odom.pose);
                }
            }
        }
    }
    Ok(())
}

fn set_payload(payload: &SharedPayload, held: Option<Uuid>) {
    // The payload is a plain id; a panic elsewhere cannot leave it half-written.
    *payload.lock().unwrap_or_else(|p| p.into_inner()) = held;
}

fn held(payload: &SharedPayload) -> Option<Uuid> {
    *payload.lock().unwrap_or_else(|p| p.into_inner())
}

async fn act(
    session: &Session,
    config: &ManipConfig,
    payload: &SharedPayload,
    known: &Known<'_>,
    goal: &BehaviorGoal,
) -> (ActionOutcome, String) {
    let Some(pose) = known.pose else {
        return (ActionOutcome::Aborted, "I do not know where I am.".into());
    };
    let at = |g: &Goal| {
        known
            .world
            .get(g.object)
            .map_or(g.position, |o| o.pose.position())
    };
    let arm = |command: ArmCommand| arm(session, config, command);
    match goal {
        BehaviorGoal::Manipulate {
            verb,
            goal: Some(g),
        } if verb == "push" => {
            match arm(ArmCommand::Push {
                target: pose.to_local(at(g)),
            })
            .await
            {
                Ok(reply) => {
                    measure(session, config, g, &reply).await;
                    (ActionOutcome::Succeeded, String::new())
                }
                Err(why) => failed("push", g, why),
            }
        }
        BehaviorGoal::Manipulate {
            verb,
            goal: Some(g),
        } if verb == "grasp" => {
            match arm(ArmCommand::Grasp {
                target: pose.to_local(at(g)),
            })
            .await
            {
                Ok(_) => {
                    set_payload(payload, Some(g.object));
                    (ActionOutcome::Succeeded, String::new())
                }
                Err(why) => failed("grasp", g, why),
            }
        }
        BehaviorGoal::Manipulate {
            verb,
            goal: Some(g),
        } if verb == "lift" => {
            match arm(ArmCommand::Lift {
                height: LIFT_HEIGHT,
            })
            .await
            {
                Ok(reply) => {
                    let load = reply.force_torque.last().map_or(0.0, |s| f64::from(s[0]));
                    tracing::info!(robot = %config.robot, object = %g.phrase, load_n = load, "lifted");
                    (ActionOutcome::Succeeded, String::new())
                }
                Err(why) => {
                    if matches!(
                        why,
                        ArmError::Refused {
                            outcome: ArmOutcome::TooHeavy,
                            ..
                        }
                    ) {
                        // The arm let go rather than strain.
                        set_payload(payload, None);
                    }
                    failed("lift", g, why)
                }
            }
        }
        BehaviorGoal::Manipulate { verb, .. } if verb == "set_down" || verb == "place_at" => {
            let Some(id) = held(payload) else {
                return (
                    ActionOutcome::Aborted,
                    "I have nothing in my gripper to set down.".into(),
                );
            };
            let size = known.world.get(id).map_or(0.25, extent);
            let ahead = Vec2::new(config.radius + size + 0.15, 0.0);
            let g = Goal {
                object: id,
                phrase: "what I hold".into(),
                object_type: String::new(),
                position: pose.to_world(ahead),
            };
            place(
                session,
                config,
                payload,
                known,
                pose,
                &g,
                pose.to_world(ahead),
            )
            .await
        }
        BehaviorGoal::Place { goal: g, at } => {
            place(session, config, payload, known, pose, g, *at).await
        }
        other => (
            ActionOutcome::Aborted,
            format!("I can't do that with my arm: {other:?}."),
        ),
    }
}

/// Sets what is held down at `at` and tells the world model where it now is.
async fn place(
    session: &Session,
    config: &ManipConfig,
    payload: &SharedPayload,
    known: &Known<'_>,
    pose: Pose2,
    g: &Goal,
    at: Vec2,
) -> (ActionOutcome, String) {
    // The base stops within a few decimetres of where it was sent: never set the object
    // down on the base itself, keep a hand's width between them.
    let size = known.world.get(g.object).map_or(0.25, extent);
    let at = clear_of_base(pose, at, config.radius + size + 0.15);
    // Where it was to go may have been taken by something the world model did not hold when
    // the place was chosen: then beside it, as far from the base, a little further round.
    let mut placed = None;
    for (i, spot) in set_down_spots(pose.position(), at).into_iter().enumerate() {
        let reply = arm_reply(
            session,
            config,
            ArmCommand::Place {
                target: pose.to_local(spot),
            },
        )
        .await;
        match reply {
            Ok(r) if r.outcome == ArmOutcome::Blocked => continue,
            Ok(r) if r.outcome == ArmOutcome::Done => {
                if i > 0 {
                    tracing::info!(robot = %config.robot, object = %g.phrase, ?spot, "set down beside the chosen place, which was taken");
                }
                placed = Some(spot);
                break;
            }
            Ok(r) => return failed("set down", g, in_words(r.outcome, "set down")),
            Err(why) => return failed("set down", g, why),
        }
    }
    let Some(at) = placed else {
        return failed("set down", g, in_words(ArmOutcome::Blocked, "set down"));
    };
    set_payload(payload, None);
    let Some(mut object) = known.world.get(g.object).cloned() else {
        return (ActionOutcome::Succeeded, String::new());
    };
    object.pose = Pose2::new(at.x, at.y, object.pose.yaw);
    object.updated_unix_ms = fleet_net::unix_ms();
    object.source = Source::Robot(config.robot.clone());
    let edit = WorldEdit::Modify(object);
    if let Err(e) = wire::get::<_, EditReply>(
        session,
        &config.keys.world_edit_by(&config.robot),
        &edit,
        ARM_TIMEOUT,
    )
    .await
    {
        tracing::warn!("the new place of {} not recorded: {e}", g.phrase);
    }
    (ActionOutcome::Succeeded, String::new())
}

/// `at`, moved out along the line from the base until it is `min` from the base's centre.
fn clear_of_base(pose: Pose2, at: Vec2, min: f64) -> Vec2 {
    let from = pose.position();
    let d = at.distance(from);
    if d >= min {
        return at;
    }
    let (ux, uy) = if d > 1e-6 {
        ((at.x - from.x) / d, (at.y - from.y) / d)
    } else {
        (pose.yaw.cos(), pose.yaw.sin())
    };
    Vec2::new(from.x + ux * min, from.y + uy * min)
}

/// Where to try to set something down that should go to `at`: there first, then turned
/// about the base by 20°, 40° and 60° to either side, as far from it.
fn set_down_spots(base: Vec2, at: Vec2) -> Vec<Vec2> {
    let (dx, dy) = (at.x - base.x, at.y - base.y);
    [0.0f64, 20.0, -20.0, 40.0, -40.0, 60.0, -60.0]
        .into_iter()
        .map(|deg| {
            let (s, c) = deg.to_radians().sin_cos();
            Vec2::new(base.x + c * dx - s * dy, base.y + s * dx + c * dy)
        })
        .collect()
}

/// Why the arm did not do what it was asked; the text is the reason the operator hears.
#[derive(Debug, thiserror::Error)]
enum ArmError {
    #[error("my arm does not answer ({0})")]
    NoAnswer(#[source] WireError),
    /// The driver answered with something other than done; `verb` tells a full gripper from
    /// an empty one ([`in_words`]).
    #[error("{}", in_words(*outcome, verb))]
    Refused {
        outcome: ArmOutcome,
        verb: &'static str,
    },
}

/// Sends `command` to the arm driver; what it answered, or why it did not.
async fn arm_reply(
    session: &Session,
    config: &ManipConfig,
    command: ArmCommand,
) -> Result<ArmReply, ArmError> {
    wire::get(
        session,
        &config.keys.sim_arm(&config.robot),
        &command,
        ARM_TIMEOUT,
    )
    .await
    .map_err(ArmError::NoAnswer)
}

/// Sends `command` to the arm driver; anything but done is an error.
async fn arm(
    session: &Session,
    config: &ManipConfig,
    command: ArmCommand,
) -> Result<ArmReply, ArmError> {
    let verb = match command {
        ArmCommand::Push { .. } | ArmCommand::Grasp { .. } => "grasp",
        ArmCommand::Lift { .. } | ArmCommand::Place { .. } => "set down",
    };
    let reply = arm_reply(session, config, command).await?;
    match reply.outcome {
        ArmOutcome::Done => Ok(reply),
        outcome => Err(ArmError::Refused { outcome, verb }),
    }
}

/// Why the arm did not do it, in words; `verb` tells a full gripper from an empty one.
fn in_words(outcome: ArmOutcome, verb: &str) -> String {
    match outcome {
        ArmOutcome::Done => "it is done".into(),
        ArmOutcome::OutOfReach => "it is out of my arm's reach".into(),
        ArmOutcome::NothingThere => "my arm found nothing there".into(),
        ArmOutcome::NoArm => "I have no arm for that".into(),
        ArmOutcome::NoGrasp => {
            "none of its faces fits my gripper within reach and clear of other things".into()
        }
        ArmOutcome::GripperState if verb == "grasp" => "my gripper is not free".into(),
        ArmOutcome::GripperState => "I am not holding it".into(),
        ArmOutcome::Blocked => "the place to set it down is taken".into(),
        ArmOutcome::TooHeavy => "it is too heavy for my arm".into(),
    }
}

fn failed(verb: &str, g: &Goal, why: impl std::fmt::Display) -> (ActionOutcome, String) {
    (
        ActionOutcome::Aborted,
        format!("I could not {verb} {}: {why}.", g.phrase),
    )
}

/// Sends the push estimator's evidence for each property to the world model.
async fn measure(session: &Session, config: &ManipConfig, g: &Goal, reply: &ArmReply) {
    for (property, p_true) in config.estimator.estimate(&reply.force_torque) {
        let evidence = WorldEdit::Evidence(Evidence {
            object: g.object,
            property: property.clone(),
            source: Source::Robot(config.robot.clone()),
            observation: Observation::Measured { p_true },
            unix_ms: fleet_net::unix_ms(),
        });
        tracing::info!(robot = %config.robot, object = %g.phrase, %property, p_true, "push measured");
        if let Err(e) = wire::get::<_, EditReply>(
            session,
            &config.keys.world_edit_by(&config.robot),
            &evidence,
            ARM_TIMEOUT,
        )
        .await
        {
            tracing::warn!("push evidence for {property} not recorded: {e}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_place_too_near_the_base_moves_out_along_the_same_line() {
        let pose = Pose2::new(1.0, 1.0, 0.0);
        let near = clear_of_base(pose, Vec2::new(1.5, 1.0), 1.0);
        assert!((near.x - 2.0).abs() < 1e-9 && (near.y - 1.0).abs() < 1e-9);
        let far = Vec2::new(3.0, 1.0);
        assert_eq!(clear_of_base(pose, far, 1.0), far);
        // On the base's centre: straight ahead.
        let ahead = clear_of_base(pose, Vec2::new(1.0, 1.0), 1.0);
        assert!((ahead.x - 2.0).abs() < 1e-9);
    }

    #[test]
    fn a_taken_place_is_tried_beside_as_far_from_the_base() {
        let base = Vec2::new(1.0, 1.0);
        let at = Vec2::new(2.0, 1.0);
        let spots = set_down_spots(base, at);
        assert_eq!(spots[0], at, "where it was to go, first");
        assert_eq!(spots.len(), 7);
        for s in &spots {
            assert!((s.distance(base) - 1.0).abs() < 1e-9, "{s:?}");
        }
        // Then alternately to the left and right, further round each time.
        assert!(spots[1].y > 1.0 && spots[2].y < 1.0);
        assert!(spots[3].y > spots[1].y && spots[4].y < spots[2].y);
        assert!(
            spots.iter().all(|s| s.x > 1.0),
            "never back towards where it came from"
        );
    }
}
