//! The simulator as a Zenoh service: steps the world on a clock, takes velocity commands,
//! publishes odometry and detections, and answers ground-truth queries for evaluation.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use fleet_net::wire::{self, Counters};
use fleet_net::{Shutdown, WireError};
use schemas::keys::Keys;
use schemas::sim::{DriveCommand, TruthQuery};
use zenoh::Session;

use crate::sensors::{CameraModel, Sensors};
use crate::world::SimWorld;
use scenario::Scenario;

#[derive(Debug, Clone)]
pub struct SimConfig {
    pub scenario: Scenario,
    pub seed: u64,
    /// Simulated seconds per wall-clock second.
    pub speed: f64,
    pub keys: Keys,
    /// Simulation step, ms of simulated time.
    pub step_ms: u64,
    /// A camera frame every this many steps.
    pub camera_every: u64,
}

impl SimConfig {
    pub fn new(scenario: Scenario, keys: Keys) -> Self {
        Self {
            seed: scenario.seed,
            scenario,
            speed: 1.0,
            keys,
            step_ms: 50,
            camera_every: 4,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Wire(#[from] WireError),
    #[error("--speed must be a positive number, got {0}")]
    BadSpeed(f64),
}

/// Runs the simulator until `shutdown` fires.
pub async fn run(session: Session, config: SimConfig, shutdown: Shutdown) -> Result<(), SimError> {
    if !(config.speed > 0.0 && config.speed.is_finite()) {
        return Err(SimError::BadSpeed(config.speed));
    }
    let keys = config.keys.clone();
    let world = Arc::new(Mutex::new(SimWorld::new(&config.scenario)));
    let counters = Arc::new(Counters::default());

    let _presence = fleet_net::presence::declare(
        &session,
        &keys,
        "sim",
        &config.scenario.name,
        counters.clone(),
    )
    .await?;

    let cmd_key = keys.sim_cmd_vel("*");
    let commands = session
        .declare_subscriber(&cmd_key)
        .await
        .map_err(wire::zenoh_err(&cmd_key))?;
    let truth_key = keys.sim_truth();
    let truth = session
        .declare_queryable(&truth_key)
        .await
        .map_err(wire::zenoh_err(&truth_key))?;

    let arm_key = keys.sim_arm_all();
    let arms = session
        .declare_queryable(&arm_key)
        .await
        .map_err(wire::zenoh_err(&arm_key))?;
    let mut pushes = crate::forcetorque::ContactStreams::new(config.seed);

    let mut sensors = Sensors::new(config.seed, CameraModel::default());
    let period = Duration::from_secs_f64(config.step_ms as f64 / 1000.0 / config.speed);
    let mut ticker = tokio::time::interval(period);
    ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut step: u64 = 0;
    tracing::info!(
        scenario = %config.scenario.name,
        robots = config.scenario.robots.len(),
        speed = config.speed,
        "simulator running"
    );
    loop {
        tokio::select! {
            _ = shutdown.wait() => break,
            sample = commands.recv_async() => {
                let Ok(sample) = sample else { break };
                let Some(robot) = keys.robot_from_key(sample.key_expr().as_str()).map(str::to_string) else { continue };
                if let Some(cmd) = wire::decode_sample::<DriveCommand>(&sample, &counters) {
                    let known = lock(&world).command(&robot, cmd.twist);
                    if !known {
                        tracing::debug!("velocity command for unknown robot {robot:?}");
                    }
                }
            }
            query = arms.recv_async() => {
                let Ok(query) = query else { break };
                let Some(robot) = keys.robot_from_key(query.key_expr().as_str()).map(str::to_string) else { continue };
                if let Some(cmd) = wire::decode_query::<schemas::sim::ArmCommand>(&query, &counters).await {
                    let reply = crate::arm::act(&mut lock(&world), &mut pushes, &robot, &cmd);
                    tracing::debug!(%robot, ?cmd, outcome = ?reply.outcome, "arm");
                    if let Err(e) = wire::reply(&query, &reply).await {
                        tracing::warn!("arm reply: {e}");
                    }
                }
            }
            query = truth.recv_async() => {
                let Ok(query) = query else { break };
                if wire::decode_query::<TruthQuery>(&query, &counters).await.is_some() {
                    let snapshot = lock(&world).truth();
                    if let Err(e) = wire::reply(&query, &snapshot).await {
                        tracing::warn!("truth reply: {e}");
                    }
                }
            }
            _ = ticker.tick() => {
                step += 1;
                let (odometry, frames) = {
                    let mut w = lock(&world);
                    w.step(config.step_ms);
                    let odometry: Vec<_> = w.robots.iter().enumerate().map(|(i, r)| (r.name.clone(), sensors.odometry(i, r, w.time_ms))).collect();
                    let frames: Vec<_> = if step.is_multiple_of(config.camera_every) {
                        (0..w.robots.len()).map(|i| (sensors.camera_frame(&w, i, odometry[i].1.pose), sensors.lidar_frame(&w, i, odometry[i].1.pose), sensors.laser_scan(&w, i, odometry[i].1.pose))).collect()
                    } else {
                        Vec::new()
                    };
                    (odometry, frames)
                };
                for (name, odom) in &odometry {
                    if let Err(e) = wire::put(&session, &keys.sim_odom(name), odom).await {
                        tracing::warn!("odometry: {e}");
                    }
                }
                // Raw sensor data in each robot's odometry frame: its agent localises them.
                for (frame, sweep, scan) in &frames {
                    if let Err(e) = wire::put(&session, &keys.sim_camera(&frame.robot), frame).await {
                        tracing::warn!("camera: {e}");
                    }
                    if let Err(e) = wire::put(&session, &keys.sim_scan(&scan.robot), scan).await {
                        tracing::warn!("scan: {e}");
                    }
                    // People only ever show up here when the scenario has some.
                    if !sweep.points.is_empty()
                        && let Err(e) = wire::put(&session, &keys.sim_people(&sweep.robot), sweep).await
                    {
                        tracing::warn!("lidar: {e}");
                    }
                }
            }
        }
    }
    Ok(())
}

fn lock(world: &Mutex<SimWorld>) -> std::sync::MutexGuard<'_, SimWorld> {
    // A panic while holding the lock would already have ended the service; recover the data.
    world
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}
