//! The description behavior server: answers a `Describe` goal with a sentence about what
//! the camera sees now (paper §3.3.6).

use std::collections::VecDeque;
use std::sync::Arc;

use fleet_net::wire::{self, Counters};
use fleet_net::{Shutdown, WireError};
use schemas::behavior::{ActionOutcome, BehaviorGoal, Server};
use schemas::keys::Keys;
use schemas::sim::{Detections, Odometry};
use zenoh::Session;

use super::server::{Incoming, ServerIo};
use crate::behaviors::describe::describe;

/// Camera frames a description looks back over (a detection missed in one frame is not a
/// missing object).
const FRAMES: usize = 3;

pub async fn run(
    session: Session,
    keys: Keys,
    robot: String,
    counters: Arc<Counters>,
    shutdown: Shutdown,
) -> Result<(), WireError> {
    let io = ServerIo::declare(
        &session,
        &keys,
        &robot,
        Server::Description,
        counters.clone(),
    )
    .await?;
    let det_key = keys.detections(&robot);
    let detections = wire::subscribe(&session, &det_key).await?;
    let odom_key = keys.robot_pose(&robot);
    let odometry = wire::subscribe(&session, &odom_key).await?;
    let mut frames: VecDeque<Detections> = VecDeque::new();
    let mut pose = None;
    loop {
        tokio::select! {
            _ = shutdown.wait() => break,
            incoming = io.next() => {
                let Some((incoming, query)) = incoming else { break };
                match incoming {
                    Incoming::Goal(goal) if goal.goal == BehaviorGoal::Describe => {
                        io.ack(&query, goal.goal_id, None).await;
                        let recent: Vec<Detections> = frames.iter().cloned().collect();
                        let text = fleet_net::timing::timed(
                            fleet_net::timing::Stage::Generation,
                            "scene description",
                            || describe(&recent, pose.unwrap_or_default()),
                        );
                        io.result(goal.goal_id, ActionOutcome::Succeeded, text).await;
                    }
                    Incoming::Goal(goal) => {
                        io.ack(&query, goal.goal_id, Some("the description behavior only describes".into())).await;
                    }
                    // Describing is instantaneous: nothing runs to cancel.
                    Incoming::Cancel(id) => io.ack(&query, id, None).await,
                }
            }
            sample = detections.recv_async() => {
                let Ok(sample) = sample else { break };
                if let Some(frame) = wire::decode_sample::<Detections>(&sample, &counters) {
                    frames.push_back(frame);
                    while frames.len() > FRAMES {
                        frames.pop_front();
                    }
                }
            }
            sample = odometry.recv_async() => {
                let Ok(sample) = sample else { break };
                if let Some(odom) = wire::decode_sample::<Odometry>(&sample, &counters) {
                    pose = Some(odom.pose);
                }
            }
        }
    }
    Ok(())
}
