//! The robot's perception node: localises the robot from wheel odometry and range scans
//! ([`localise`], against the scan matcher's [`likelihood`] field), and republishes what the
//! simulator's sensors give in the odometry frame in the map frame, for the world model and
//! the rest of the agent. Nothing else in the fleet sees the raw odometry: the estimate, not
//! the truth nor the drifting odometry, is the robot's pose.

pub mod likelihood;
pub mod localise;

use std::sync::{Arc, Mutex, MutexGuard};

use fleet_net::wire::{self, Counters};
use fleet_net::{Shutdown, WireError};
use schemas::keys::Keys;
use schemas::sim::{Detections, LaserScan, LidarFrame, Odometry};
use schemas::world::WorldObject;
use zenoh::Session;

use crate::perception::localise::Localiser;
use fleet_net::world_feed::SharedWorld;

/// The localiser, shared with the navigation server (which plans around the robot's own map).
pub type SharedLocaliser = Arc<Mutex<Localiser>>;

/// Locks the shared localiser; a panic elsewhere while it was held leaves plain data, still
/// usable.
pub fn lock(shared: &SharedLocaliser) -> MutexGuard<'_, Localiser> {
    shared.lock().unwrap_or_else(|e| e.into_inner())
}

pub async fn run(
    session: Session,
    keys: Keys,
    robot: String,
    localiser: SharedLocaliser,
    world: SharedWorld,
    counters: Arc<Counters>,
    shutdown: Shutdown,
) -> Result<(), WireError> {
    let odometry = wire::subscribe(&session, &keys.sim_odom(&robot)).await?;
    let scans = wire::subscribe(&session, &keys.sim_scan(&robot)).await?;
    let camera = wire::subscribe(&session, &keys.sim_camera(&robot)).await?;
    let people = wire::subscribe(&session, &keys.sim_people(&robot)).await?;
    // Scan matching runs on a thread of its own, on the newest scan, so the pose keeps
    // flowing at the odometry's rate however long a match takes.
    let (scan_tx, scan_rx) = std::sync::mpsc::channel::<(LaserScan, Arc<Vec<WorldObject>>)>();
    let matcher = {
        let localiser = localiser.clone();
        let counters = counters.clone();
        std::thread::Builder::new()
            .name(format!("scan-matcher-{robot}"))
            .spawn(move || match_scans(scan_rx, localiser, counters))
    };
    let matcher = match matcher {
        Ok(handle) => Some(handle),
        Err(e) => {
            tracing::error!("cannot start the scan matcher, localising by odometry alone: {e}");
            None
        }
    };
    let mut known: (Option<u64>, Arc<Vec<WorldObject>>) = (None, Arc::new(Vec::new()));
    let (pose_key, detections_key, lidar_key) = (
        keys.robot_pose(&robot),
        keys.detections(&robot),
        keys.lidar(&robot),
    );
    loop {
        tokio::select! {
            _ = shutdown.wait() => break,
            sample = odometry.recv_async() => {
                let Ok(sample) = sample else { break };
                let Some(mut odom) = wire::decode_sample::<Odometry>(&sample, &counters) else { continue };
                odom.pose = lock(&localiser).estimate(odom.pose);
                if let Err(e) = wire::put(&session, &pose_key, &odom).await {
                    tracing::debug!("pose: {e}");
                }
            }
            sample = scans.recv_async() => {
                let Ok(sample) = sample else { break };
                let Some(scan) = wire::decode_sample::<LaserScan>(&sample, &counters) else { continue };
                let world = world.current();
                if known.0 != world.revision() {
                    known = (world.revision(), Arc::new(world.objects()));
                }
                if matcher.is_some() && scan_tx.send((scan, known.1.clone())).is_err() {
                    tracing::error!("the scan matcher stopped");
                }
            }
            sample = camera.recv_async() => {
                let Ok(sample) = sample else { break };
                let Some(mut frame) = wire::decode_sample::<Detections>(&sample, &counters) else { continue };
                {
                    let l = lock(&localiser);
                    frame.robot_pose = l.estimate(frame.robot_pose);
                    for d in &mut frame.detections {
                        d.position = l.to_map(d.position);
                    }
                }
                if let Err(e) = wire::put(&session, &detections_key, &frame).await {
                    tracing::warn!("detections: {e}");
                }
            }
            sample = people.recv_async() => {
                let Ok(sample) = sample else { break };
                let Some(mut sweep) = wire::decode_sample::<LidarFrame>(&sample, &counters) else { continue };
                {
                    let l = lock(&localiser);
                    sweep.robot_pose = l.estimate(sweep.robot_pose);
                    for p in &mut sweep.points {
                        *p = l.to_map(*p);
                    }
                }
                if let Err(e) = wire::put(&session, &lidar_key, &sweep).await {
                    tracing::warn!("lidar: {e}");
                }
            }
        }
    }
    drop(scan_tx);
    if let Some(handle) = matcher
        && handle.join().is_err()
    {
        tracing::error!("the scan matcher panicked");
    }
    Ok(())
}

/// Matches the newest scan waiting, holding the localiser only to read the prediction and
/// to write the result.
fn match_scans(
    scans: std::sync::mpsc::Receiver<(LaserScan, Arc<Vec<WorldObject>>)>,
    localiser: SharedLocaliser,
    counters: Arc<Counters>,
) {
    while let Ok(mut next) = scans.recv() {
        while let Ok(newer) = scans.try_recv() {
            next = newer;
        }
        let (scan, known) = next;
        let job = lock(&localiser).prepare(&scan);
        let outcome = job.run(&scan, &known);
        let (scans_done, accepted) = {
            let mut l = lock(&localiser);
            l.finish(&scan, &outcome);
            (l.scans, l.accepted)
        };
        counters.set("scans", scans_done);
        counters.set("scans_matched", accepted);
        tracing::trace!(report = ?outcome.report, "scan matched");
    }
}
