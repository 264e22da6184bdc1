//! The arms of `husky-ur5` and `roman` as the simulator's arm driver sees them: a command in
//! the robot's frame, acted on whatever is really there, within the arm's reach.

use schemas::common::{Capability, Vec2};
use schemas::sim::{ArmCommand, ArmOutcome, ArmReply};

use crate::forcetorque::PushModel;
use crate::world::SimWorld;

/// How far beyond the base's footprint the arm reaches, m.
pub const REACH: f64 = 0.7;
/// How near the target an object's footprint must be for the arm to find it, m.
const FIND_WITHIN: f64 = 0.35;

fn box_distance(centre: Vec2, yaw: f64, size: Vec2, p: Vec2) -> f64 {
    let (s, c) = yaw.sin_cos();
    let (dx, dy) = (p.x - centre.x, p.y - centre.y);
    let lx = (c * dx + s * dy).abs() - size.x / 2.0;
    let ly = (-s * dx + c * dy).abs() - size.y / 2.0;
    lx.max(0.0).hypot(ly.max(0.0))
}

/// Carries out `command` for robot `robot`.
pub fn act(
    world: &SimWorld,
    pushes: &mut PushModel,
    robot: &str,
    command: &ArmCommand,
) -> ArmReply {
    let reply = |outcome| ArmReply {
        outcome,
        force_torque: vec![],
    };
    let Some(r) = world.robots.iter().find(|r| r.name == robot) else {
        return reply(ArmOutcome::NoArm);
    };
    match command {
        ArmCommand::Push { target } => {
            if !r.platform.capabilities().contains(&Capability::Push) {
                return reply(ArmOutcome::NoArm);
            }
            let (s, c) = r.pose.yaw.sin_cos();
            let at = Vec2::new(
                r.pose.x + c * target.x - s * target.y,
                r.pose.y + s * target.x + c * target.y,
            );
            let found = world
                .objects
                .iter()
                .filter_map(|o| {
                    let size = o.size?;
                    let d = box_distance(o.pose.position(), o.pose.yaw, size, at);
                    (d <= FIND_WITHIN).then_some((o, size))
                })
                .min_by(|a, b| {
                    a.0.pose
                        .position()
                        .distance(at)
                        .total_cmp(&b.0.pose.position().distance(at))
                });
            let Some((object, size)) = found else {
                return reply(ArmOutcome::NothingThere);
            };
            let gap = box_distance(
                object.pose.position(),
                object.pose.yaw,
                size,
                r.pose.position(),
            );
            if gap > r.limits.radius + REACH {
                return reply(ArmOutcome::OutOfReach);
            }
            let full = object.truth.get("full").copied().unwrap_or(false);
            let heavy = object.truth.get("heavy").copied().unwrap_or(full);
            ArmReply {
                outcome: ArmOutcome::Done,
                force_torque: pushes.push(full, heavy).samples,
            }
        }
    }
}
