//! `operator-hub robots`: which robots are alive, and what the hub knows of them.

use std::io::Write;
use std::time::Duration;

use fleet_net::wire;
use schemas::keys::Keys;
use schemas::operator::{Roster, RosterQuery};
use serde_json::json;
use zenoh::Session;

/// Robots with a liveliness token, by name, as the routers see them now.
pub async fn alive_robots(
    session: &Session,
    keys: &Keys,
    timeout: Duration,
) -> anyhow::Result<Vec<String>> {
    let replies = session
        .liveliness()
        .get(keys.alive_robots())
        .timeout(timeout)
        .await
        .map_err(|e| anyhow::anyhow!("liveliness query: {e}"))?;
    let mut names = Vec::new();
    while let Ok(reply) = replies.recv_async().await {
        if let Ok(sample) = reply.result()
            && let Some(name) = keys.robot_from_alive(sample.key_expr().as_str())
        {
            names.push(name.to_string());
        }
    }
    names.sort();
    names.dedup();
    Ok(names)
}

/// Prints the alive robots, with the hub's details where the hub answers.
pub async fn print(
    session: &Session,
    keys: &Keys,
    json_output: bool,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    let names = alive_robots(session, keys, Duration::from_secs(2)).await?;
    let roster: Option<Roster> = wire::get(
        session,
        &keys.hub_roster(),
        &RosterQuery,
        Duration::from_secs(2),
    )
    .await
    .ok();
    let detail = |name: &str| {
        roster
            .as_ref()
            .and_then(|r| r.robots.iter().find(|e| e.robot == name))
    };
    if json_output {
        let robots: Vec<_> = names
            .iter()
            .map(|n| hub_service::json::roster_entry(n, detail(n)))
            .collect();
        writeln!(out, "{}", json!({"robots": robots}))?;
        return Ok(());
    }
    if names.is_empty() {
        writeln!(out, "no robots alive in fleet {:?}", keys.fleet())?;
        return Ok(());
    }
    writeln!(
        out,
        "{:<12} {:<10} {:>18} {:>8} {:>10}",
        "ROBOT", "PLATFORM", "POSE (x, y, yaw)", "BATTERY", "LAST SEEN"
    )?;
    for n in &names {
        let d = detail(n);
        let platform = d
            .and_then(|d| d.platform)
            .map_or("?".to_string(), |p| p.name().to_string());
        let pose = d.and_then(|d| d.pose).map_or("?".to_string(), |p| {
            format!("{:.1}, {:.1}, {:.2}", p.x, p.y, p.yaw)
        });
        let battery = d
            .and_then(|d| d.battery)
            .map_or("?".to_string(), |b| format!("{:.0}%", b * 100.0));
        let seen = d
            .and_then(|d| d.last_seen_ms)
            .map_or("?".to_string(), |ms| {
                format!("{:.1}s ago", ms as f64 / 1000.0)
            });
        writeln!(
            out,
            "{n:<12} {platform:<10} {pose:>18} {battery:>8} {seen:>10}"
        )?;
    }
    Ok(())
}
