//! `operator-hub world`: what the fleet's world model holds now, an object a line.

use std::io::Write;
use std::time::Duration;

use fleet_net::wire;
use schemas::keys::Keys;
use schemas::world::{WorldQuery, WorldSnapshot};
use serde_json::json;
use zenoh::Session;

/// Prints the world model's objects (id, type, label, position), or one JSON object.
pub async fn print(
    session: &Session,
    keys: &Keys,
    json_output: bool,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    let world: WorldSnapshot = wire::get(
        session,
        &keys.world_query(),
        &WorldQuery::All,
        Duration::from_secs(5),
    )
    .await?;
    if json_output {
        let objects: Vec<_> = world
            .objects
            .iter()
            .map(|o| {
                json!({
                    "id": o.id.to_string(),
                    "type": o.object_type,
                    "label": o.label,
                    "x": o.pose.x,
                    "y": o.pose.y,
                    "revision": o.revision,
                })
            })
            .collect();
        writeln!(
            out,
            "{}",
            json!({"revision": world.revision, "objects": objects})
        )?;
    } else {
        writeln!(
            out,
            "revision {}, {} objects",
            world.revision,
            world.objects.len()
        )?;
        for o in &world.objects {
            let label = o.label.as_deref().unwrap_or("");
            writeln!(
                out,
                "{}  {:<12} {:<10} ({:.1}, {:.1})",
                o.id, o.object_type, label, o.pose.x, o.pose.y
            )?;
        }
    }
    Ok(())
}
