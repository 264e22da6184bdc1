//! The simulated sensors: wheel odometry, a camera with a limited field of view, range
//! noise and occasional misses, and a 360° lidar cluster tracker for people. Noise comes from one seeded stream so a run is reproducible.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use schemas::common::{Pose2, Vec2};
use schemas::sim::{Detection, Detections, LidarFrame, Odometry};

use crate::world::{SimRobot, SimWorld};

/// The camera every platform carries (paper §3.1.2: 60° stereo field of view, ~10 m range).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraModel {
    /// Full horizontal field of view, radians.
    pub field_of_view: f64,
    /// Farthest detection, metres.
    pub max_range: f64,
    /// Position noise at zero range (standard deviation, m).
    pub position_sigma: f64,
    /// Extra position noise per metre of range.
    pub sigma_per_metre: f64,
    /// Chance that a visible object is missed in one frame.
    pub miss_probability: f64,
}

impl Default for CameraModel {
    fn default() -> Self {
        Self {
            field_of_view: 60f64.to_radians(),
            max_range: 10.0,
            position_sigma: 0.03,
            sigma_per_metre: 0.01,
            miss_probability: 0.05,
        }
    }
}

/// The 360° lidar's cluster tracker: moving clusters (people) all around, no class.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LidarModel {
    pub max_range: f64,
    /// Position noise of a cluster's centre (standard deviation, m).
    pub position_sigma: f64,
    pub miss_probability: f64,
}

impl Default for LidarModel {
    fn default() -> Self {
        Self {
            max_range: 20.0,
            position_sigma: 0.08,
            miss_probability: 0.02,
        }
    }
}

/// Odometry noise: small and unbiased here; drift arrives with the navigation stack.
const ODOM_SIGMA: f64 = 0.005;

pub struct Sensors {
    rng: ChaCha8Rng,
    /// The lidar's own stream, so adding it left the camera's noise as it was.
    lidar_rng: ChaCha8Rng,
    pub camera: CameraModel,
    pub lidar: LidarModel,
}

impl Sensors {
    pub fn new(seed: u64, camera: CameraModel) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
            lidar_rng: ChaCha8Rng::seed_from_u64(seed ^ 0x6c69_6461_7200),
            camera,
            lidar: LidarModel::default(),
        }
    }

    /// One lidar sweep of robot `index`: every person within range, all around, by position.
    pub fn lidar_frame(&mut self, world: &SimWorld, index: usize, believed: Pose2) -> LidarFrame {
        let robot = &world.robots[index];
        let mut points = Vec::new();
        for p in &world.people {
            let local = robot.pose.to_local(p.pose.position());
            if local.x.hypot(local.y) > self.lidar.max_range
                || self.lidar_rng.random_bool(self.lidar.miss_probability)
            {
                continue;
            }
            let sigma = self.lidar.position_sigma;
            let noise = |rng: &mut ChaCha8Rng| match Normal::new(0.0, sigma) {
                Ok(n) => n.sample(rng),
                Err(_) => 0.0,
            };
            let noisy = Vec2::new(
                local.x + noise(&mut self.lidar_rng),
                local.y + noise(&mut self.lidar_rng),
            );
            let (s, c) = believed.yaw.sin_cos();
            points.push(Vec2::new(
                believed.x + c * noisy.x - s * noisy.y,
                believed.y + s * noisy.x + c * noisy.y,
            ));
        }
        LidarFrame {
            robot: robot.name.clone(),
            sim_time_ms: world.time_ms,
            robot_pose: believed,
            points,
        }
    }

    fn gaussian(&mut self, sigma: f64) -> f64 {
        match Normal::new(0.0, sigma) {
            Ok(n) => n.sample(&mut self.rng),
            // Only a negative or NaN sigma fails; treat it as a perfect sensor.
            Err(_) => 0.0,
        }
    }

    pub fn odometry(&mut self, robot: &SimRobot, sim_time_ms: u64) -> Odometry {
        let pose = Pose2::new(
            robot.pose.x + self.gaussian(ODOM_SIGMA),
            robot.pose.y + self.gaussian(ODOM_SIGMA),
            robot.pose.yaw + self.gaussian(ODOM_SIGMA / 2.0),
        );
        Odometry {
            sim_time_ms,
            pose,
            twist: robot.twist,
            blocked: robot.blocked,
            battery: robot.battery,
        }
    }

    /// One camera frame of robot `index`, given the pose the robot believes it has.
    pub fn camera_frame(&mut self, world: &SimWorld, index: usize, believed: Pose2) -> Detections {
        let robot = &world.robots[index];
        let mut detections = Vec::new();
        let things = world
            .objects
            .iter()
            .map(|o| (o.pose.position(), Some(o), false))
            .chain(world.people.iter().map(|p| (p.pose.position(), None, true)));
        for (position, object, is_person) in things {
            let local = robot.pose.to_local(position);
            let range = local.x.hypot(local.y);
            let bearing = local.y.atan2(local.x);
            if range > self.camera.max_range || bearing.abs() > self.camera.field_of_view / 2.0 {
                continue;
            }
            if self.rng.random_bool(self.camera.miss_probability) {
                continue;
            }
            let sigma = self.camera.position_sigma + self.camera.sigma_per_metre * range;
            let noisy = Vec2::new(
                local.x + self.gaussian(sigma),
                local.y + self.gaussian(sigma),
            );
            let (s, c) = believed.yaw.sin_cos();
            let in_map = Vec2::new(
                believed.x + c * noisy.x - s * noisy.y,
                believed.y + s * noisy.x + c * noisy.y,
            );
            let size = object.and_then(|o| o.size).map(|sz| {
                Vec2::new(
                    (sz.x + self.gaussian(0.02)).max(0.05),
                    (sz.y + self.gaussian(0.02)).max(0.05),
                )
            });
            detections.push(Detection {
                object_type: object.map_or_else(|| "person".to_string(), |o| o.object_type.clone()),
                subtype: object.and_then(|o| o.subtype.clone()),
                color: object.and_then(|o| o.color.clone()),
                position: in_map,
                size,
                confidence: (0.95 - 0.03 * range) as f32,
                is_person,
            });
        }
        Detections {
            robot: robot.name.clone(),
            sim_time_ms: world.time_ms,
            robot_pose: believed,
            detections,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;
    use schemas::common::Twist2;

    /// Runs a scripted drive and returns everything the sensors produced, as text.
    fn run(seed: u64) -> String {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/three-cones.toml");
        let scenario = Scenario::load(std::path::Path::new(path)).expect("shipped scenario");
        let mut world = SimWorld::new(&scenario);
        let mut sensors = Sensors::new(seed, CameraModel::default());
        let mut log = String::new();
        for step in 0..200u64 {
            let w = if step < 100 { 0.3 } else { -0.3 };
            world.command("husky", Twist2 { v: 0.8, w });
            world.step(50);
            let odom = sensors.odometry(&world.robots[0], world.time_ms);
            log.push_str(&format!("{odom:?}\n"));
            if step % 4 == 0 {
                log.push_str(&format!(
                    "{:?}\n",
                    sensors.camera_frame(&world, 0, odom.pose)
                ));
            }
        }
        log.push_str(&format!("{:?}", world.truth()));
        log
    }

    #[test]
    fn the_same_seed_gives_the_same_run() {
        assert_eq!(run(42), run(42));
        assert_ne!(run(42), run(43), "the seed drives the noise");
    }

    #[test]
    fn the_camera_sees_only_its_field_of_view_and_range() {
        let text = "name = \"c\"\n[[robot]]\nname = \"h\"\nplatform = \"husky\"\npose = { x = 0.0, y = 0.0 }\n\
            [[object]]\nid = \"ahead\"\ntype = \"cone\"\npose = { x = 5.0, y = 0.0 }\n\
            [[object]]\nid = \"behind\"\ntype = \"barrel\"\npose = { x = -5.0, y = 0.0 }\n\
            [[object]]\nid = \"far\"\ntype = \"crate\"\npose = { x = 15.0, y = 0.0 }\n\
            [[object]]\nid = \"side\"\ntype = \"box\"\npose = { x = 2.0, y = 4.0 }\n";
        let world = SimWorld::new(&Scenario::parse("c.toml", text).expect("valid"));
        let mut sensors = Sensors::new(
            1,
            CameraModel {
                miss_probability: 0.0,
                ..CameraModel::default()
            },
        );
        let frame = sensors.camera_frame(&world, 0, world.robots[0].pose);
        let seen: Vec<&str> = frame
            .detections
            .iter()
            .map(|d| d.object_type.as_str())
            .collect();
        assert_eq!(seen, ["cone"]);
        assert!(frame.detections[0].position.distance(Vec2::new(5.0, 0.0)) < 0.5);
    }
}
