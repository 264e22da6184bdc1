//! The simulated sensors: wheel odometry that drifts (a scale error and a heading bias per
//! robot, and noise growing with distance), a camera with a limited field of view, range
//! noise and occasional misses, a 360° planar range scanner against objects, buildings,
//! people and other robots, and the lidar's cluster tracker for people. Noise comes from
//! seeded streams, one per sensor, so a run is reproducible.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use schemas::common::{Pose2, Vec2, angle_diff};
use schemas::sim::{Detection, Detections, LaserScan, LidarFrame, Odometry};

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

/// Wheel odometry of a skid-steer base: it slips, so distance has a scale error and heading
/// a bias, both fixed per robot, plus noise growing with the distance driven.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdometryModel {
    /// Standard deviation of the per-robot scale error of distance (0.01: 1 %).
    pub scale_sigma: f64,
    /// Standard deviation of the per-robot heading bias, rad per metre driven.
    pub yaw_bias_sigma: f64,
    /// Distance noise, m per √m driven.
    pub distance_noise: f64,
    /// Heading noise, rad per √m driven, and per √rad turned.
    pub yaw_noise: f64,
}

impl Default for OdometryModel {
    fn default() -> Self {
        Self {
            scale_sigma: 0.01,
            yaw_bias_sigma: 0.002,
            distance_noise: 0.01,
            yaw_noise: 0.004,
        }
    }
}

/// The 360° planar range scanner every platform carries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScannerModel {
    pub beams: usize,
    pub max_range: f64,
    pub range_sigma: f64,
}

impl Default for ScannerModel {
    fn default() -> Self {
        Self {
            beams: 360,
            max_range: 20.0,
            range_sigma: 0.02,
        }
    }
}

/// One robot's wheel odometry: the true pose last integrated, and the drifting estimate.
#[derive(Debug, Clone, Copy)]
struct WheelOdometry {
    last_truth: Pose2,
    pose: Pose2,
    scale: f64,
    yaw_bias: f64,
}

/// Radius of a person for the range scanner, m.
const PERSON_RADIUS: f64 = 0.25;

pub struct Sensors {
    rng: ChaCha8Rng,
    /// The lidar's own stream, so adding it left the camera's noise as it was.
    lidar_rng: ChaCha8Rng,
    odom_rng: ChaCha8Rng,
    scan_rng: ChaCha8Rng,
    pub camera: CameraModel,
    pub lidar: LidarModel,
    pub odometry_model: OdometryModel,
    pub scanner: ScannerModel,
    wheels: Vec<Option<WheelOdometry>>,
}

impl Sensors {
    pub fn new(seed: u64, camera: CameraModel) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
            lidar_rng: ChaCha8Rng::seed_from_u64(seed ^ 0x6c69_6461_7200),
            odom_rng: ChaCha8Rng::seed_from_u64(seed ^ 0x6f64_6f6d),
            scan_rng: ChaCha8Rng::seed_from_u64(seed ^ 0x7363_616e),
            camera,
            lidar: LidarModel::default(),
            odometry_model: OdometryModel::default(),
            scanner: ScannerModel::default(),
            wheels: Vec::new(),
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
        gaussian(&mut self.rng, sigma)
    }

    /// Robot `index`'s wheel odometry after the last step. It starts at the robot's true
    /// pose (robots are placed at a known start) and drifts from there.
    pub fn odometry(&mut self, index: usize, robot: &SimRobot, sim_time_ms: u64) -> Odometry {
        if self.wheels.len() <= index {
            self.wheels.resize(index + 1, None);
        }
        let model = self.odometry_model;
        let rng = &mut self.odom_rng;
        let wheel = self.wheels[index].get_or_insert_with(|| WheelOdometry {
            last_truth: robot.pose,
            pose: robot.pose,
            scale: 1.0 + gaussian(rng, model.scale_sigma),
            yaw_bias: gaussian(rng, model.yaw_bias_sigma),
        });
        // The true motion since the last step, in the robot's frame at its start.
        let local = wheel.last_truth.to_local(robot.pose.position());
        let distance = local.x.hypot(local.y).copysign(local.x);
        let turned = angle_diff(robot.pose.yaw, wheel.last_truth.yaw);
        wheel.last_truth = robot.pose;
        let d = distance.abs();
        let measured = distance * wheel.scale + gaussian(rng, model.distance_noise * d.sqrt());
        let measured_turn = turned
            + wheel.yaw_bias * d
            + gaussian(rng, model.yaw_noise * (d + turned.abs()).sqrt());
        let mid = wheel.pose.yaw + measured_turn / 2.0;
        wheel.pose = Pose2::new(
            wheel.pose.x + measured * mid.cos(),
            wheel.pose.y + measured * mid.sin(),
            angle_diff(wheel.pose.yaw + measured_turn, 0.0),
        );
        Odometry {
            sim_time_ms,
            pose: wheel.pose,
            twist: robot.twist,
            blocked: robot.blocked,
            battery: robot.battery,
        }
    }

    /// One 360° sweep of robot `index`'s range scanner, stamped with its odometry pose.
    pub fn laser_scan(&mut self, world: &SimWorld, index: usize, odom_pose: Pose2) -> LaserScan {
        let robot = &world.robots[index];
        let model = self.scanner;
        let origin = robot.pose.position();
        let increment = std::f64::consts::TAU / model.beams as f64;
        let angle_min = -std::f64::consts::PI;
        // Bodies the scanner also sees: people and the other robots.
        let bodies: Vec<(Vec2, f64)> = world
            .people
            .iter()
            .map(|p| (p.pose.position(), PERSON_RADIUS))
            .chain(
                world
                    .robots
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| *i != index)
                    .map(|(_, r)| (r.pose.position(), r.limits.radius)),
            )
            .filter(|(c, r)| c.distance(origin) - r < model.max_range)
            .collect();
        let ranges = (0..model.beams)
            .map(|i| {
                let local_angle = angle_min + i as f64 * increment;
                let angle = robot.pose.yaw + local_angle;
                let mut hit = world.obstacles.cast_ray(origin, angle, model.max_range);
                for &(c, r) in &bodies {
                    if let Some(t) = ray_circle(origin, angle, c, r)
                        && hit.is_none_or(|h| t < h)
                    {
                        hit = Some(t);
                    }
                }
                match hit {
                    Some(t) if t <= model.max_range => {
                        (t + gaussian(&mut self.scan_rng, model.range_sigma)).max(0.0) as f32
                    }
                    _ => f32::INFINITY,
                }
            })
            .collect();
        LaserScan {
            robot: robot.name.clone(),
            sim_time_ms: world.time_ms,
            odom_pose,
            angle_min: angle_min as f32,
            angle_increment: increment as f32,
            max_range: model.max_range as f32,
            ranges,
        }
    }

    /// One camera frame of robot `index`, given the pose the robot believes it has.
    pub fn camera_frame(&mut self, world: &SimWorld, index: usize, believed: Pose2) -> Detections {
        let robot = &world.robots[index];
        let mut detections = Vec::new();
        let things = world
            .objects
            .iter()
            .enumerate()
            // A carried object is in the gripper, not a thing out in the scene.
            .filter(|(i, _)| !world.carried(*i))
            .map(|(_, o)| (o.pose.position(), Some(o), false))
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

fn gaussian(rng: &mut ChaCha8Rng, sigma: f64) -> f64 {
    match Normal::new(0.0, sigma) {
        Ok(n) => n.sample(rng),
        // Only a negative or NaN sigma fails; treat it as a perfect sensor.
        Err(_) => 0.0,
    }
}

/// Distance along the ray from `o` at `angle` to the circle (`c`, `r`), if it hits it.
fn ray_circle(o: Vec2, angle: f64, c: Vec2, r: f64) -> Option<f64> {
    let (dx, dy) = (angle.cos(), angle.sin());
    let (fx, fy) = (o.x - c.x, o.y - c.y);
    let b = fx * dx + fy * dy;
    let disc = b * b - (fx * fx + fy * fy - r * r);
    if disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    (t >= 0.0).then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use scenario::Scenario;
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
            let odom = sensors.odometry(0, &world.robots[0], world.time_ms);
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
