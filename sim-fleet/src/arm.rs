//! The arms of `husky-ur5` and `roman` as the simulator's arm driver sees them: a command in
//! the robot's frame, acted on whatever is really there, within the arm's reach (paper
//! §3.3.4–3.3.5). Both arms push, grasp, lift, carry and place, within their gripper's
//! opening and their payload ([`ArmSpec`]): RoMan clears debris, a UR5 only small things.
//!
//! A grasp is tried at each face of the object's footprint (the fingers close across the
//! face's width, which must fit the gripper); the first pose whose wrist the arm reaches on
//! the robot's side, without touching another body, is taken. A lifted object is carried
//! tucked over the chassis and moves with the robot until placed.

use schemas::common::{Capability, Platform, Pose2, Vec2, box_distance};
use schemas::sim::{ArmCommand, ArmOutcome, ArmReply};

use crate::forcetorque::ContactStreams;
use crate::world::{Grip, SimObject, SimRobot, SimWorld};

/// How far beyond the base's footprint the arm reaches, m.
pub const REACH: f64 = 0.7;
/// How near the target an object's footprint must be for the arm to find it, m.
const FIND_WITHIN: f64 = 0.35;
/// The wrist stands this far off the face it grasps, m.
const WRIST_STANDOFF: f64 = 0.12;
/// The wrist's own size for collision checks, m.
const WRIST_RADIUS: f64 = 0.06;

/// One platform's arm and gripper.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmSpec {
    /// The widest face the gripper closes across, m.
    pub opening: f64,
    /// The most the arm lifts, kg.
    pub payload_kg: f64,
}

impl ArmSpec {
    /// RoMan's arms hug a 0.6 m face and lift 25 kg; the UR5's two-finger gripper opens
    /// 0.14 m and the arm carries 5 kg.
    pub fn of(platform: Platform) -> ArmSpec {
        match platform {
            Platform::Roman => ArmSpec {
                opening: 0.6,
                payload_kg: 25.0,
            },
            Platform::HuskyUr5 | Platform::Husky => ArmSpec {
                opening: 0.14,
                payload_kg: 5.0,
            },
        }
    }
}
/// Where a lifted object rides, ahead of the base's centre, as a fraction of its radius.
const CARRY_AHEAD: f64 = 0.4;

/// Half the extents of a footprint of `size`, as [`box_distance`] measures it.
fn half(size: Vec2) -> Vec2 {
    Vec2::new(size.x / 2.0, size.y / 2.0)
}

fn reply(outcome: ArmOutcome) -> ArmReply {
    ArmReply {
        outcome,
        force_torque: vec![],
    }
}

/// Carries out `command` for robot `robot`.
pub fn act(
    world: &mut SimWorld,
    contacts: &mut ContactStreams,
    robot: &str,
    command: &ArmCommand,
) -> ArmReply {
    let Some(index) = world.robots.iter().position(|r| r.name == robot) else {
        return reply(ArmOutcome::NoArm);
    };
    let needs = match command {
        ArmCommand::Push { .. } => Capability::Push,
        ArmCommand::Grasp { .. } => Capability::Grasp,
        ArmCommand::Lift { .. } => Capability::Lift,
        ArmCommand::Place { .. } => Capability::Place,
    };
    if !world.robots[index].platform.capabilities().contains(&needs) {
        return reply(ArmOutcome::NoArm);
    }
    match command {
        ArmCommand::Push { target } => push(world, contacts, index, *target),
        ArmCommand::Grasp { target } => grasp(world, index, *target),
        ArmCommand::Lift { .. } => lift(world, contacts, index),
        ArmCommand::Place { target } => place(world, index, *target),
    }
}

/// The object whose footprint is at `at` (world frame), nearest first.
fn object_at(objects: &[SimObject], at: Vec2) -> Option<usize> {
    objects
        .iter()
        .enumerate()
        .filter_map(|(i, o)| {
            let size = o.size?;
            (box_distance(o.pose, half(size), at) <= FIND_WITHIN).then_some(i)
        })
        .min_by(|&a, &b| {
            objects[a]
                .pose
                .position()
                .distance(at)
                .total_cmp(&objects[b].pose.position().distance(at))
        })
}

fn in_reach(r: &SimRobot, o: &SimObject, size: Vec2) -> bool {
    box_distance(o.pose, half(size), r.pose.position()) <= r.limits.radius + REACH
}

/// What a push or a grasp needs first: a free hand, an object with a footprint at `target`
/// (robot frame), within reach. The object's index and footprint, or why not.
fn reachable(world: &SimWorld, r: &SimRobot, target: Vec2) -> Result<(usize, Vec2), ArmOutcome> {
    if r.grip.is_some() {
        return Err(ArmOutcome::GripperState);
    }
    let i = object_at(&world.objects, r.pose.to_world(target)).ok_or(ArmOutcome::NothingThere)?;
    let object = &world.objects[i];
    let size = object.size.ok_or(ArmOutcome::NothingThere)?;
    if !in_reach(r, object, size) {
        return Err(ArmOutcome::OutOfReach);
    }
    Ok((i, size))
}

fn push(world: &SimWorld, contacts: &mut ContactStreams, index: usize, target: Vec2) -> ArmReply {
    let r = &world.robots[index];
    let object = match reachable(world, r, target) {
        Ok((i, _)) => &world.objects[i],
        Err(outcome) => return reply(outcome),
    };
    let full = object.truth.get("full").copied().unwrap_or(false);
    let heavy = object.truth.get("heavy").copied().unwrap_or(full);
    tracing::debug!(robot = %r.name, object = %object.id, full, heavy, "arm pushes");
    ArmReply {
        outcome: ArmOutcome::Done,
        force_torque: contacts.next(&object.id).push(full, heavy).samples,
    }
}

/// The wrist positions of the grasps of a `size` footprint at `pose`: one per face a
/// gripper opening `opening` spans, the wrist off the face's centre.
pub fn grasp_poses(pose: Pose2, size: Vec2, opening: f64) -> Vec<Vec2> {
    let faces = [
        (Vec2::new(1.0, 0.0), size.x / 2.0, size.y),
        (Vec2::new(-1.0, 0.0), size.x / 2.0, size.y),
        (Vec2::new(0.0, 1.0), size.y / 2.0, size.x),
        (Vec2::new(0.0, -1.0), size.y / 2.0, size.x),
    ];
    faces
        .into_iter()
        .filter(|(_, _, span)| *span <= opening)
        .map(|(normal, half, _)| {
            let d = half + WRIST_STANDOFF;
            pose.to_world(Vec2::new(normal.x * d, normal.y * d))
        })
        .collect()
}

fn grasp(world: &mut SimWorld, index: usize, target: Vec2) -> ArmReply {
    let r = &world.robots[index];
    let (i, size) = match reachable(world, r, target) {
        Ok(found) => found,
        Err(outcome) => return reply(outcome),
    };
    let object = &world.objects[i];
    let base = r.pose.position();
    let centre = object.pose.position();
    let mut poses = grasp_poses(object.pose, size, ArmSpec::of(r.platform).opening);
    poses.sort_by(|a, b| a.distance(base).total_cmp(&b.distance(base)));
    let chosen = poses.into_iter().find(|wrist| {
        // On the robot's side of the object (the arm does not reach through it), within
        // reach, and touching nothing but the object.
        let toward =
            (wrist.x - centre.x) * (base.x - centre.x) + (wrist.y - centre.y) * (base.y - centre.y);
        toward > 0.0
            && wrist.distance(base) <= r.limits.radius + REACH
            && world
                .obstacles
                .colliding_except(*wrist, WRIST_RADIUS, Some(&object.id))
                .is_none()
            && world.robots.iter().enumerate().all(|(j, other)| {
                j == index
                    || other.pose.position().distance(*wrist) > other.limits.radius + WRIST_RADIUS
            })
    });
    if chosen.is_none() {
        return reply(ArmOutcome::NoGrasp);
    }
    let offset = r.pose.relative(object.pose);
    world.robots[index].grip = Some(Grip {
        object: i,
        offset,
        lifted: false,
    });
    reply(ArmOutcome::Done)
}

fn lift(world: &mut SimWorld, contacts: &mut ContactStreams, index: usize) -> ArmReply {
    let Some(grip) = world.robots[index].grip.clone().filter(|g| !g.lifted) else {
        return reply(ArmOutcome::GripperState);
    };
    let Some(object) = world.objects.get(grip.object) else {
        return reply(ArmOutcome::GripperState);
    };
    let heavy = object.truth.get("heavy").copied().unwrap_or(false);
    let mut model = contacts.next(&object.id);
    let mass = model.mass(heavy);
    let payload = ArmSpec::of(world.robots[index].platform).payload_kg;
    let force_torque = model.lift(mass.min(payload * 1.2));
    if mass > payload {
        // Compliance: the arm gives before it strains; the object stays down and the
        // gripper lets go.
        world.robots[index].grip = None;
        return ArmReply {
            outcome: ArmOutcome::TooHeavy,
            force_torque,
        };
    }
    let r = &world.robots[index];
    let offset = Pose2::new(CARRY_AHEAD * r.limits.radius, 0.0, grip.offset.yaw);
    let id = object.id.clone();
    let pose = r.pose.compose(offset);
    world.objects[grip.object].pose = pose;
    world.obstacles.set_object(&id, pose, true);
    world.robots[index].grip = Some(Grip {
        offset,
        lifted: true,
        ..grip
    });
    ArmReply {
        outcome: ArmOutcome::Done,
        force_torque,
    }
}

fn place(world: &mut SimWorld, index: usize, target: Vec2) -> ArmReply {
    let Some(grip) = world.robots[index].grip.clone().filter(|g| g.lifted) else {
        return reply(ArmOutcome::GripperState);
    };
    let r = &world.robots[index];
    let Some(object) = world.objects.get(grip.object) else {
        return reply(ArmOutcome::GripperState);
    };
    let size = object.size.unwrap_or_default();
    let at = r.pose.to_world(target);
    // Set down keeping the heading it was carried with.
    let pose = Pose2::new(at.x, at.y, r.pose.yaw + grip.offset.yaw);
    let base = r.pose.position();
    if box_distance(pose, half(size), base) > r.limits.radius + REACH {
        return reply(ArmOutcome::OutOfReach);
    }
    let on_a_robot = world
        .robots
        .iter()
        .any(|other| box_distance(pose, half(size), other.pose.position()) <= other.limits.radius);
    if on_a_robot
        || world
            .obstacles
            .box_colliding(pose, size, Some(&object.id))
            .is_some()
    {
        return reply(ArmOutcome::Blocked);
    }
    let id = object.id.clone();
    world.objects[grip.object].pose = pose;
    world.obstacles.set_object(&id, pose, false);
    world.robots[index].grip = None;
    reply(ArmOutcome::Done)
}

#[cfg(test)]
mod tests {
    use super::*;
    use scenario::Scenario;
    use schemas::common::Twist2;

    fn world(objects: &str) -> SimWorld {
        let text = format!(
            "name = \"w\"\n[[robot]]\nname = \"r\"\nplatform = \"roman\"\npose = {{ x = 0.0, y = 0.0, yaw = 0.0 }}\n\
             [[robot]]\nname = \"h\"\nplatform = \"husky\"\npose = {{ x = 0.0, y = 5.0, yaw = 0.0 }}\n{objects}"
        );
        SimWorld::new(&Scenario::parse("w.toml", &text).expect("valid"))
    }

    const DEBRIS: &str = "[[object]]\nid = \"d\"\ntype = \"debris\"\npose = { x = 1.2, y = 0.0, yaw = 0.0 }\nsize = { x = 0.5, y = 0.3 }\n";

    fn model() -> ContactStreams {
        ContactStreams::new(1)
    }

    #[test]
    fn grasp_lift_carry_and_place_move_the_object_and_its_footprint() {
        let mut w = world(DEBRIS);
        let mut m = model();
        let at = |w: &SimWorld| w.objects[0].pose.position();
        assert_eq!(
            act(&mut w, &mut m, "r", &ArmCommand::Lift { height: 0.3 }).outcome,
            ArmOutcome::GripperState
        );
        let grasp = act(
            &mut w,
            &mut m,
            "r",
            &ArmCommand::Grasp {
                target: Vec2::new(1.2, 0.0),
            },
        );
        assert_eq!(grasp.outcome, ArmOutcome::Done);
        assert!(w.robots[0].grip.is_some());
        let lift = act(&mut w, &mut m, "r", &ArmCommand::Lift { height: 0.3 });
        assert_eq!(lift.outcome, ArmOutcome::Done);
        // The wrist felt the load: a light object, a few kilograms.
        let load = f64::from(lift.force_torque.last().expect("samples")[0]);
        assert!((15.0..200.0).contains(&load), "{load} N");
        assert!(w.carried(0));
        // Lifted, it is no obstacle: the robot drives where it lay, and it comes along.
        assert!(w.obstacles.colliding(Vec2::new(1.2, 0.0), 0.1).is_none());
        for _ in 0..40 {
            w.command("r", Twist2 { v: 0.5, w: 0.0 });
            w.step(50);
        }
        let moved = w.robots[0].pose.position();
        assert!(moved.x > 0.5, "{moved:?}");
        assert!(at(&w).distance(moved) < 0.5, "carried along: {:?}", at(&w));
        // Set down to the left; there it is an obstacle again.
        let place = act(
            &mut w,
            &mut m,
            "r",
            &ArmCommand::Place {
                target: Vec2::new(0.0, 1.2),
            },
        );
        assert_eq!(place.outcome, ArmOutcome::Done);
        let down = at(&w);
        assert!(
            (down.y - 1.2).abs() < 0.05 && (down.x - moved.x).abs() < 0.05,
            "{down:?}"
        );
        assert!(w.obstacles.colliding(down, 0.1).is_some());
        assert!(w.robots[0].grip.is_none() && !w.carried(0));
    }

    #[test]
    fn out_of_reach_nothing_there_no_arm_and_a_taken_place_are_told_apart() {
        let mut w = world(&format!(
            "{DEBRIS}[[object]]\nid = \"far\"\ntype = \"crate\"\npose = {{ x = 4.0, y = 0.0, yaw = 0.0 }}\nsize = {{ x = 0.4, y = 0.4 }}\n\
             [[object]]\nid = \"wall\"\ntype = \"barrier\"\npose = {{ x = 0.0, y = -1.5, yaw = 0.0 }}\nsize = {{ x = 2.0, y = 0.4 }}\n"
        ));
        let mut m = model();
        let grasp = |w: &mut SimWorld, m: &mut ContactStreams, x, y| {
            act(
                w,
                m,
                "r",
                &ArmCommand::Grasp {
                    target: Vec2::new(x, y),
                },
            )
            .outcome
        };
        assert_eq!(grasp(&mut w, &mut m, 4.0, 0.0), ArmOutcome::OutOfReach);
        assert_eq!(grasp(&mut w, &mut m, 0.0, 2.5), ArmOutcome::NothingThere);
        assert_eq!(
            act(
                &mut w,
                &mut m,
                "h",
                &ArmCommand::Grasp {
                    target: Vec2::new(0.0, 0.0)
                }
            )
            .outcome,
            ArmOutcome::NoArm
        );
        assert_eq!(grasp(&mut w, &mut m, 1.2, 0.0), ArmOutcome::Done);
        assert_eq!(
            grasp(&mut w, &mut m, 1.2, 0.0),
            ArmOutcome::GripperState,
            "the hand is full"
        );
        assert_eq!(
            act(&mut w, &mut m, "r", &ArmCommand::Lift { height: 0.3 }).outcome,
            ArmOutcome::Done
        );
        // Onto the barrier: refused, and still held.
        let onto = act(
            &mut w,
            &mut m,
            "r",
            &ArmCommand::Place {
                target: Vec2::new(0.0, -1.4),
            },
        );
        assert_eq!(onto.outcome, ArmOutcome::Blocked);
        assert!(w.carried(0));
    }

    #[test]
    fn a_face_wider_than_the_gripper_or_blocked_gives_no_grasp() {
        // A 1 m square crate: no face fits the gripper.
        let mut w = world(
            "[[object]]\nid = \"c\"\ntype = \"crate\"\npose = { x = 1.3, y = 0.0, yaw = 0.0 }\nsize = { x = 1.0, y = 1.0 }\n",
        );
        let mut m = model();
        assert_eq!(
            act(
                &mut w,
                &mut m,
                "r",
                &ArmCommand::Grasp {
                    target: Vec2::new(1.3, 0.0)
                }
            )
            .outcome,
            ArmOutcome::NoGrasp
        );
        // Debris hemmed in on the robot's side by another body: the near faces are taken.
        let mut w = world(&format!(
            "{DEBRIS}[[object]]\nid = \"b\"\ntype = \"box\"\npose = {{ x = 0.85, y = 0.0, yaw = 0.0 }}\nsize = {{ x = 0.1, y = 0.9 }}\n"
        ));
        assert_eq!(
            act(
                &mut w,
                &mut m,
                "r",
                &ArmCommand::Grasp {
                    target: Vec2::new(1.2, 0.0)
                }
            )
            .outcome,
            ArmOutcome::NoGrasp
        );
        assert_eq!(
            grasp_poses(Pose2::new(0.0, 0.0, 0.0), Vec2::new(0.5, 0.3), 0.6).len(),
            4
        );
        // A UR5's fingers span neither face of the debris.
        assert!(grasp_poses(Pose2::new(0.0, 0.0, 0.0), Vec2::new(0.5, 0.3), 0.14).is_empty());
    }

    #[test]
    fn a_heavy_load_is_not_lifted_and_the_gripper_lets_go() {
        let mut w = world(&DEBRIS.replace("size", "truth = { heavy = true }\nsize"));
        let mut m = model();
        act(
            &mut w,
            &mut m,
            "r",
            &ArmCommand::Grasp {
                target: Vec2::new(1.2, 0.0),
            },
        );
        let lift = act(&mut w, &mut m, "r", &ArmCommand::Lift { height: 0.3 });
        assert_eq!(lift.outcome, ArmOutcome::TooHeavy);
        assert!(w.robots[0].grip.is_none() && !w.carried(0));
    }
}
