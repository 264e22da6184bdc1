//! The manipulation behavior server (paper §3.3.4–3.3.5): pushes an object with the arm
//! through the robot's arm driver, reads the wrist force/torque, and sends the push
//! estimator's evidence for each property to the world model, which updates the property's
//! Beta belief and notes a contradiction of what an operator declared. Grasping, lifting and
//! placing are refused in words until the simulator's arms can hold objects.

use std::sync::Arc;
use std::time::Duration;

use fleet_net::wire::{self, Counters};
use fleet_net::{Shutdown, WireError};
use schemas::behavior::{ActionOutcome, BehaviorGoal, Server};
use schemas::keys::Keys;
use schemas::mission::Goal;
use schemas::sim::{ArmCommand, ArmOutcome, ArmReply, Odometry};
use schemas::world::{EditReply, Evidence, Observation, Source, WorldChange, WorldEdit};
use zenoh::Session;

use super::server::{Incoming, ServerIo};
use crate::estimation::PushEstimator;
use crate::feed;
use crate::mirror::WorldMirror;

const ARM_TIMEOUT: Duration = Duration::from_secs(3);

pub async fn run(
    session: Session,
    keys: Keys,
    robot: String,
    estimator: PushEstimator,
    counters: Arc<Counters>,
    shutdown: Shutdown,
) -> Result<(), WireError> {
    let io = ServerIo::declare(
        &session,
        &keys,
        &robot,
        Server::Manipulation,
        counters.clone(),
    )
    .await?;
    let pose_key = keys.robot_pose(&robot);
    let poses = wire::subscribe(&session, &pose_key).await?;
    let changes_key = keys.world_changes();
    let changes = wire::subscribe(&session, &changes_key).await?;
    let mut world = WorldMirror::default();
    let mut pose = None;
    let mut resync = tokio::time::interval(Duration::from_secs(2));
    loop {
        tokio::select! {
            _ = shutdown.wait() => break,
            incoming = io.next() => {
                let Some((incoming, query)) = incoming else { break };
                match incoming {
                    Incoming::Goal(g) => match &g.goal {
                        BehaviorGoal::Manipulate { verb, goal: Some(goal) } if verb == "push" => {
                            io.ack(&query, g.goal_id, None).await;
                            let (outcome, text) = push(&session, &keys, &robot, &estimator, &world, pose, goal).await;
                            io.result(g.goal_id, outcome, text).await;
                        }
                        BehaviorGoal::Manipulate { verb, .. } => {
                            let why = format!("I can't {} yet: my arm cannot hold objects in this simulator", verb.replace('_', " "));
                            io.ack(&query, g.goal_id, Some(why)).await;
                        }
                        other => io.ack(&query, g.goal_id, Some(format!("{other:?} is not a manipulation goal"))).await,
                    },
                    // A push takes one request; nothing runs to cancel.
                    Incoming::Cancel(id) => io.ack(&query, id, None).await,
                }
            }
            sample = poses.recv_async() => {
                let Ok(sample) = sample else { break };
                if let Some(odom) = wire::decode_sample::<Odometry>(&sample, &counters) {
                    pose = Some(odom.pose);
                }
            }
            sample = changes.recv_async() => {
                let Ok(sample) = sample else { break };
                if let Some(change) = wire::decode_sample::<WorldChange>(&sample, &counters) {
                    feed::apply(&session, &keys, &mut world, change).await;
                }
            }
            _ = resync.tick() => {
                if !world.is_ready() {
                    feed::fetch(&session, &keys, &mut world).await;
                }
            }
        }
    }
    Ok(())
}

/// Pushes `goal`, estimates its properties and tells the world model.
async fn push(
    session: &Session,
    keys: &Keys,
    robot: &str,
    estimator: &PushEstimator,
    world: &WorldMirror,
    pose: Option<schemas::common::Pose2>,
    goal: &Goal,
) -> (ActionOutcome, String) {
    let Some(pose) = pose else {
        return (ActionOutcome::Aborted, "I do not know where I am.".into());
    };
    let at = world
        .get(goal.object)
        .map_or(goal.position, |o| o.pose.position());
    let target = pose.to_local(at);
    let reply: ArmReply = match wire::get(
        session,
        &keys.sim_arm(robot),
        &ArmCommand::Push { target },
        ARM_TIMEOUT,
    )
    .await
    {
        Ok(r) => r,
        Err(e) => {
            return (
                ActionOutcome::Aborted,
                format!(
                    "I could not push {}: my arm does not answer ({e}).",
                    goal.phrase
                ),
            );
        }
    };
    match reply.outcome {
        ArmOutcome::Done => {}
        ArmOutcome::OutOfReach => {
            return (
                ActionOutcome::Aborted,
                format!(
                    "I could not push {}: it is out of my arm's reach.",
                    goal.phrase
                ),
            );
        }
        ArmOutcome::NothingThere => {
            return (
                ActionOutcome::Aborted,
                format!(
                    "I could not push {}: my arm found nothing there.",
                    goal.phrase
                ),
            );
        }
        ArmOutcome::NoArm => {
            return (
                ActionOutcome::Aborted,
                format!(
                    "I could not push {}: I have no arm to push with.",
                    goal.phrase
                ),
            );
        }
    }
    for (property, p_true) in estimator.estimate(&reply.force_torque) {
        let evidence = WorldEdit::Evidence(Evidence {
            object: goal.object,
            property: property.clone(),
            source: Source::Robot(robot.to_string()),
            observation: Observation::Measured { p_true },
            unix_ms: fleet_net::unix_ms(),
        });
        tracing::info!(%robot, object = %goal.phrase, %property, p_true, "push measured");
        if let Err(e) =
            wire::get::<_, EditReply>(session, &keys.world_edit(), &evidence, ARM_TIMEOUT).await
        {
            tracing::warn!("push evidence for {property} not recorded: {e}");
        }
    }
    (ActionOutcome::Succeeded, String::new())
}
