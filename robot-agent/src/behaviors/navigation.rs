//! The navigation behavior server: approach, drive to a point, follow, hold. It keeps its
//! own odometry and world mirror, and is the only publisher of the base's velocity while a
//! goal runs.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use fleet_net::wire::{self, Counters};
use fleet_net::{Shutdown, WireError};
use schemas::behavior::{ActionOutcome, Server};
use schemas::common::{PlatformLimits, Twist2, Vec2};
use schemas::keys::Keys;
use schemas::sim::{DriveCommand, Odometry};
use uuid::Uuid;
use zenoh::Session;

use super::drive::{Drive, NavInput, Step};
use super::manipulation::SharedPayload;
use super::server::{Incoming, ServerIo};
use crate::navigation::covert::CovertWeights;
use crate::navigation::grid::RESOLUTION;
use crate::navigation::lattice::Lattice;
use crate::perception::{self, SharedLocaliser};
use fleet_net::world_feed::SharedWorld;

/// The path being followed, shared with the agent for the robot's state.
pub type SharedPath = Arc<Mutex<Vec<Vec2>>>;

#[derive(Debug, Clone)]
pub struct NavConfig {
    pub robot: String,
    pub keys: Keys,
    pub limits: PlatformLimits,
    pub tick: Duration,
    /// The covert planner's learned weights.
    pub covert: CovertWeights,
}

const FEEDBACK_EVERY: Duration = Duration::from_secs(1);
/// How far around the robot its own scans count as obstacles for planning, m.
const OWN_MAP_RADIUS: f64 = 25.0;

/// The tightest turn the global planner plans, 1/m (paper §3.3.3).
pub const MAX_CURVATURE: f64 = 0.4;

/// What the navigation server shares with the rest of the agent.
pub struct NavShared {
    /// The path it follows, for the robot's state.
    pub path: SharedPath,
    /// The perception node's localiser, whose occupancy grid it plans around.
    pub localiser: SharedLocaliser,
    /// What the gripper holds, which is no obstacle.
    pub payload: SharedPayload,
    /// The robot's copy of the world model.
    pub world: SharedWorld,
}

pub async fn run(
    session: Session,
    config: NavConfig,
    shared: NavShared,
    counters: Arc<Counters>,
    shutdown: Shutdown,
) -> Result<(), WireError> {
    let NavShared {
        path,
        localiser,
        payload,
        world,
    } = shared;
    let keys = &config.keys;
    let robot = config.robot.as_str();
    let io = ServerIo::declare(&session, keys, robot, Server::Navigation, counters.clone()).await?;
    let odom_key = keys.robot_pose(robot);
    let odometry = wire::subscribe(&session, &odom_key).await?;
    // Built once: the motion primitives for 0.2 m cells and curvature at most 0.4 1/m.
    let lattice = Arc::new(Lattice::new(RESOLUTION, MAX_CURVATURE));
    let covert = config.covert.clone();
    let (mut pose, mut twist) = (None, Twist2::default());
    let mut active: Option<(Uuid, Drive)> = None;
    let mut last_feedback = Instant::now();
    let mut tick = tokio::time::interval(config.tick);
    let set_path = |p: &[Vec2]| {
        if let Ok(mut shared) = path.lock() {
            shared.clear();
            shared.extend_from_slice(p);
        }
    };
    loop {
        tokio::select! {
            _ = shutdown.wait() => break,
            incoming = io.next() => {
                let Some((incoming, query)) = incoming else { break };
                match incoming {
                    Incoming::Goal(goal) => match Drive::new(&goal.goal) {
                        None => io.ack(&query, goal.goal_id, Some(format!("{:?} is not a navigation goal", goal.goal))).await,
                        Some(drive) => {
                            if let Some((old, _)) = active.take() {
                                io.result(old, ActionOutcome::Canceled, "Preempted by a new goal.".into()).await;
                            }
                            io.ack(&query, goal.goal_id, None).await;
                            tracing::debug!(robot, goal = ?goal.goal, "navigation goal");
                            active = Some((goal.goal_id, drive));
                            last_feedback = Instant::now();
                        }
                    },
                    Incoming::Cancel(id) => {
                        if active.as_ref().is_some_and(|(a, _)| *a == id) {
                            active = None;
                            set_path(&[]);
                            send_drive(&session, keys, robot, Twist2::default()).await;
                            io.result(id, ActionOutcome::Canceled, "Canceled.".into()).await;
                        }
                        io.ack(&query, id, None).await;
                    }
                }
            }
            sample = odometry.recv_async() => {
                let Ok(sample) = sample else { break };
                if let Some(odom) = wire::decode_sample::<Odometry>(&sample, &counters) {
                    pose = Some(odom.pose);
                    twist = odom.twist;
                }
            }
            _ = tick.tick() => {
                let Some((id, drive)) = active.as_mut() else { continue };
                let occupied = pose.map(|p: schemas::common::Pose2| perception::lock(&localiser).map.occupied_near(p.position(), OWN_MAP_RADIUS)).unwrap_or_default();
                // What the gripper carries moves with the robot: it is no obstacle.
                let held = *payload.lock().unwrap_or_else(|p| p.into_inner());
                let world = world.current();
                let input = NavInput { now: Instant::now(), pose, twist, world: &world, limits: config.limits, lattice: &lattice, occupied: &occupied, covert: &covert, held };
                let step = drive.step(&input);
                set_path(drive.path());
                let id = *id;
                match step {
                    Step::Drive { twist, remaining } => {
                        send_drive(&session, keys, robot, twist).await;
                        if last_feedback.elapsed() >= FEEDBACK_EVERY {
                            last_feedback = Instant::now();
                            let text = remaining.map_or_else(String::new, |r| format!("{r:.1} m to go"));
                            io.feedback(id, remaining, text).await;
                        }
                    }
                    Step::Succeeded(text) => {
                        active = None;
                        set_path(&[]);
                        send_drive(&session, keys, robot, Twist2::default()).await;
                        io.result(id, ActionOutcome::Succeeded, text).await;
                    }
                    Step::Aborted(text) => {
                        active = None;
                        set_path(&[]);
                        send_drive(&session, keys, robot, Twist2::default()).await;
                        io.result(id, ActionOutcome::Aborted, text).await;
                    }
                }
            }
        }
    }
    send_drive(&session, keys, robot, Twist2::default()).await;
    Ok(())
}

pub async fn send_drive(session: &Session, keys: &Keys, robot: &str, twist: Twist2) {
    if let Err(e) = wire::put(session, &keys.sim_cmd_vel(robot), &DriveCommand { twist }).await {
        tracing::warn!("drive command: {e}");
    }
}
