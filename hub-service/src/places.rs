//! Naming places: "your location is waypoint alpha" (paper §5.3) makes a waypoint of where
//! the robot is, in the world model, so that "drive to waypoint alpha" later brings it back.

use std::time::Duration;

use fleet_net::{WireError, wire};
use schemas::common::Pose2;
use schemas::keys::Keys;
use schemas::world::{
    Category, EditReply, Source, WorldEdit, WorldObject, WorldQuery, WorldSnapshot,
};
use uuid::Uuid;

/// Puts waypoint `name` at `pose` (where `robot` is): a new waypoint, or the one of that name
/// moved here. Returns what to tell the operator.
pub async fn name_place(
    session: &zenoh::Session,
    keys: &Keys,
    timeout: Duration,
    operator: &str,
    robot: &str,
    pose: Pose2,
    name: &str,
) -> Result<String, WireError> {
    let found: WorldSnapshot = wire::get(
        session,
        &keys.world_query(),
        &WorldQuery::ByLabel(name.to_string()),
        timeout,
    )
    .await?;
    let existing = found
        .objects
        .into_iter()
        .find(|o| o.category == Category::Waypoint);
    let here = format!("({:.1}, {:.1})", pose.x, pose.y);
    let (edit, said) = match existing {
        Some(mut w) => {
            let was = format!("({:.1}, {:.1})", w.pose.x, w.pose.y);
            w.pose = pose;
            w.source = Source::Operator(operator.to_string());
            (
                WorldEdit::Modify(w),
                format!("Waypoint {name} is now where {robot} is, at {here}; it was at {was}."),
            )
        }
        None => {
            let mut w = WorldObject::new(
                Uuid::new_v4(),
                Category::Waypoint,
                "waypoint",
                pose,
                Source::Operator(operator.to_string()),
            );
            w.label = Some(name.to_string());
            (
                WorldEdit::Insert(w),
                format!("Waypoint {name} is where {robot} is, at {here}."),
            )
        }
    };
    let _: EditReply = wire::get(session, &keys.world_edit(), &edit, timeout).await?;
    Ok(said)
}
