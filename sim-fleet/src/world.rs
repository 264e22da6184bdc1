//! The simulated planar world: true poses, kinematics, collisions and people's walks.
//!
//! [`SimWorld::step`] is a pure function of the world, the commands and the seeded random
//! stream, which makes a run reproducible from its seed and its command log.

use schemas::common::{Platform, PlatformLimits, Pose2, Twist2, Vec2, angle_diff};
use schemas::sim::{GroundTruth, TrueObject, TrueRobot};

use scenario::{Obstacles, Scenario};

/// One simulated robot.
#[derive(Debug, Clone)]
pub struct SimRobot {
    pub name: String,
    pub platform: Platform,
    pub limits: PlatformLimits,
    pub pose: Pose2,
    /// The velocity the base actually has (after acceleration limits).
    pub twist: Twist2,
    /// The last commanded velocity and when (sim ms) it arrived.
    pub command: Twist2,
    pub command_at_ms: u64,
    /// Set when the last step could not move as commanded because of an obstacle.
    pub blocked: bool,
    pub battery: f32,
    /// What the gripper holds, if the platform has one.
    pub grip: Option<Grip>,
}

/// An object in a robot's gripper: where it sits in the robot's frame, and whether it is
/// lifted (carried, moving with the robot) or still resting on the ground.
#[derive(Debug, Clone, PartialEq)]
pub struct Grip {
    /// Index into [`SimWorld::objects`].
    pub object: usize,
    /// The object's pose in the robot's frame.
    pub offset: Pose2,
    pub lifted: bool,
}

/// A person, standing or walking a scripted path.
#[derive(Debug, Clone)]
pub struct SimPerson {
    pub id: String,
    pub pose: Pose2,
    pub path: Vec<Vec2>,
    pub next: usize,
    pub speed: f64,
    pub start: Start,
}

/// When a person's walk begins.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Start {
    Walking,
    /// Standing until a robot comes within `within` metres.
    WaitForRobot {
        within: f64,
        after_ms: u64,
    },
    /// A robot came near at `since_ms`; walking from `at_ms`.
    Leaving {
        at_ms: u64,
    },
}

/// A physical object; static in this simulator unless an arm moves it.
#[derive(Debug, Clone)]
pub struct SimObject {
    pub id: String,
    pub object_type: String,
    pub subtype: Option<String>,
    pub color: Option<String>,
    pub pose: Pose2,
    pub size: Option<Vec2>,
    /// Hidden properties ("full", "heavy") that only interaction reveals.
    pub truth: std::collections::BTreeMap<String, bool>,
}

/// Commands older than this stop the base, as a real base's watchdog would.
pub const COMMAND_TIMEOUT_MS: u64 = 500;

/// The whole true state of the simulation.
#[derive(Debug, Clone)]
pub struct SimWorld {
    pub scenario: String,
    pub time_ms: u64,
    pub robots: Vec<SimRobot>,
    pub objects: Vec<SimObject>,
    pub people: Vec<SimPerson>,
    pub obstacles: Obstacles,
}

impl SimWorld {
    pub fn new(s: &Scenario) -> SimWorld {
        SimWorld {
            scenario: s.name.clone(),
            time_ms: 0,
            robots: s
                .robots
                .iter()
                .map(|r| {
                    let platform = Platform::from(r.platform);
                    SimRobot {
                        name: r.name.get_ref().clone(),
                        platform,
                        limits: platform.limits(),
                        pose: (*r.pose.get_ref()).into(),
                        twist: Twist2::default(),
                        command: Twist2::default(),
                        command_at_ms: 0,
                        blocked: false,
                        battery: 1.0,
                        grip: None,
                    }
                })
                .collect(),
            objects: s
                .objects
                .iter()
                .map(|o| SimObject {
                    id: o.id.get_ref().clone(),
                    object_type: o.object_type.clone(),
                    subtype: o.subtype.clone(),
                    color: o.color.clone(),
                    pose: o.pose.into(),
                    size: o
                        .size
                        .as_ref()
                        .map(|s| Vec2::new(s.get_ref().x, s.get_ref().y)),
                    truth: o.truth.clone(),
                })
                .collect(),
            people: s
                .people
                .iter()
                .map(|p| SimPerson {
                    id: p.id.get_ref().clone(),
                    pose: p.pose.into(),
                    path: p.path.iter().map(|q| Vec2::new(q[0], q[1])).collect(),
                    next: 0,
                    speed: p.speed,
                    start: match &p.start {
                        None => Start::Walking,
                        Some(st) => Start::WaitForRobot {
                            within: st.get_ref().robot_within,
                            after_ms: (st.get_ref().after * 1000.0).round() as u64,
                        },
                    },
                })
                .collect(),
            obstacles: Obstacles::from_scenario(s),
        }
    }

    /// Whether object `index` is lifted in some robot's gripper.
    pub fn carried(&self, index: usize) -> bool {
        self.robots.iter().any(|r| {
            r.grip
                .as_ref()
                .is_some_and(|g| g.lifted && g.object == index)
        })
    }

    pub fn robot_mut(&mut self, name: &str) -> Option<&mut SimRobot> {
        self.robots.iter_mut().find(|r| r.name == name)
    }

    /// Sets a robot's commanded velocity (clamped to its limits later, in `step`).
    pub fn command(&mut self, name: &str, twist: Twist2) -> bool {
        let now = self.time_ms;
        match self.robot_mut(name) {
            Some(r) => {
                r.command = twist;
                r.command_at_ms = now;
                true
            }
            None => false,
        }
    }

    /// Advances the world by `dt_ms`.
    pub fn step(&mut self, dt_ms: u64) {
        let dt = dt_ms as f64 / 1000.0;
        self.time_ms += dt_ms;
        let now = self.time_ms;
        for r in &mut self.robots {
            let target = if now.saturating_sub(r.command_at_ms) > COMMAND_TIMEOUT_MS {
                Twist2::default()
            } else {
                Twist2 {
                    v: r.command.v.clamp(-r.limits.max_speed, r.limits.max_speed),
                    w: r.command
                        .w
                        .clamp(-r.limits.max_turn_rate, r.limits.max_turn_rate),
                }
            };
            r.twist.v = approach(r.twist.v, target.v, r.limits.max_accel * dt);
            r.twist.w = approach(r.twist.w, target.w, r.limits.max_turn_accel * dt);
            let yaw = r.pose.yaw + r.twist.w * dt / 2.0;
            let next = Pose2::new(
                r.pose.x + r.twist.v * dt * yaw.cos(),
                r.pose.y + r.twist.v * dt * yaw.sin(),
                angle_diff(r.pose.yaw + r.twist.w * dt, 0.0),
            );
            let moved_into = self
                .obstacles
                .colliding(next.position(), r.limits.radius)
                .is_some()
                && next.position() != r.pose.position();
            let was_free = self
                .obstacles
                .colliding(r.pose.position(), r.limits.radius)
                .is_none();
            if moved_into && was_free {
                // Bumped: turning in place is still allowed, driving on is not.
                r.pose.yaw = next.yaw;
                r.twist.v = 0.0;
                r.blocked = true;
            } else {
                r.pose = next;
                r.blocked = false;
            }
            let drain = 0.00002 * dt_ms as f32 * (0.2 + r.twist.v.abs() as f32);
            r.battery = (r.battery - drain).max(0.0);
            if let Some(grip) = r.grip.as_ref().filter(|g| g.lifted)
                && let Some(o) = self.objects.get_mut(grip.object)
            {
                o.pose = r.pose.compose(grip.offset);
            }
        }
        for p in &mut self.people {
            match p.start {
                Start::Walking => {}
                Start::WaitForRobot { within, after_ms } => {
                    let here = p.pose.position();
                    if self
                        .robots
                        .iter()
                        .any(|r| r.pose.position().distance(here) <= within)
                    {
                        p.start = Start::Leaving {
                            at_ms: self.time_ms + after_ms,
                        };
                    }
                    continue;
                }
                Start::Leaving { at_ms } if self.time_ms < at_ms => continue,
                Start::Leaving { .. } => p.start = Start::Walking,
            }
            let Some(target) = p.path.get(p.next).copied() else {
                continue;
            };
            let here = p.pose.position();
            let d = here.distance(target);
            let stepd = p.speed * dt;
            if d <= stepd {
                p.pose.x = target.x;
                p.pose.y = target.y;
                p.next += 1;
            } else {
                p.pose.yaw = (target.y - here.y).atan2(target.x - here.x);
                p.pose.x += stepd * p.pose.yaw.cos();
                p.pose.y += stepd * p.pose.yaw.sin();
            }
        }
    }

    pub fn truth(&self) -> GroundTruth {
        GroundTruth {
            scenario: self.scenario.clone(),
            sim_time_ms: self.time_ms,
            robots: self
                .robots
                .iter()
                .map(|r| TrueRobot {
                    name: r.name.clone(),
                    platform: r.platform,
                    pose: r.pose,
                })
                .collect(),
            objects: self
                .objects
                .iter()
                .map(|o| TrueObject {
                    id: o.id.clone(),
                    object_type: o.object_type.clone(),
                    pose: o.pose,
                })
                .collect(),
            people: self
                .people
                .iter()
                .map(|p| TrueObject {
                    id: p.id.clone(),
                    object_type: "person".into(),
                    pose: p.pose,
                })
                .collect(),
        }
    }
}

fn approach(current: f64, target: f64, max_delta: f64) -> f64 {
    current + (target - current).clamp(-max_delta, max_delta)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world(extra: &str) -> SimWorld {
        let text = format!(
            "name = \"w\"\n[[robot]]\nname = \"h\"\nplatform = \"husky\"\npose = {{ x = 0.0, y = 0.0, yaw = 0.0 }}\n{extra}"
        );
        SimWorld::new(&Scenario::parse("w.toml", &text).expect("valid"))
    }

    #[test]
    fn a_commanded_base_drives_forward_within_limits() {
        let mut w = world("");
        for _ in 0..40 {
            w.command("h", Twist2 { v: 5.0, w: 0.0 });
            w.step(50);
        }
        let r = &w.robots[0];
        assert!((r.twist.v - 1.0).abs() < 1e-9, "speed clamped to 1 m/s");
        assert!(r.pose.x > 1.0 && r.pose.x < 2.0, "x = {}", r.pose.x);
        assert!(r.pose.y.abs() < 1e-9);
    }

    #[test]
    fn a_stale_command_stops_the_base() {
        let mut w = world("");
        w.command("h", Twist2 { v: 1.0, w: 0.0 });
        for _ in 0..60 {
            w.step(50);
        }
        assert_eq!(w.robots[0].twist.v, 0.0);
    }

    #[test]
    fn obstacles_block_the_base() {
        let mut w = world(
            "[[object]]\nid = \"b\"\ntype = \"barrel\"\npose = { x = 2.0, y = 0.0 }\nsize = { x = 0.6, y = 0.6 }\n",
        );
        for _ in 0..200 {
            w.command("h", Twist2 { v: 1.0, w: 0.0 });
            w.step(50);
        }
        let r = &w.robots[0];
        assert!(r.blocked);
        assert!(
            r.pose.x < 2.0 - 0.3 - 0.45 + 0.06,
            "stopped before the barrel at x = {}",
            r.pose.x
        );
    }

    #[test]
    fn people_walk_their_path_and_stop() {
        let mut w = world(
            "[[person]]\nid = \"p\"\npose = { x = 0.0, y = 3.0 }\npath = [[0.0, 3.0], [9.0, 3.0]]\n",
        );
        for _ in 0..400 {
            w.step(50);
        }
        let p = &w.people[0];
        assert!((p.pose.x - 9.0).abs() < 1e-9 && (p.pose.y - 3.0).abs() < 1e-9);
    }

    #[test]
    fn a_person_may_wait_for_a_robot_before_walking() {
        let mut w = world(
            "[[person]]\nid = \"p\"\npose = { x = 6.0, y = 0.0 }\npath = [[6.0, 0.0], [15.0, 0.0]]\nstart = { robot_within = 3.0, after = 2.0 }\n",
        );
        for _ in 0..100 {
            w.step(50);
        }
        assert_eq!(w.people[0].pose.x, 6.0, "nobody came: still standing");
        // The robot drives up to within three metres of them and stops.
        while w.robots[0].pose.x < 3.1 {
            w.command("h", Twist2 { v: 1.0, w: 0.0 });
            w.step(50);
        }
        let came = w.time_ms;
        while w.time_ms < came + 1_900 {
            w.step(50);
        }
        assert_eq!(w.people[0].pose.x, 6.0, "waits two seconds");
        for _ in 0..400 {
            w.step(50);
        }
        assert!(
            (w.people[0].pose.x - 15.0).abs() < 1e-9,
            "{:?}",
            w.people[0].pose
        );
    }
}
