//! `operator-hub bench-load`: the hub under many stand-in robots (`operator_hub::load`),
//! printed as a markdown table and optionally written to a report.

use std::path::PathBuf;

use anyhow::Context;
use fleet_net::NetArgs;
use operator_hub::load;

/// The `zenohd` to run: the flag, `$FLEET_ZENOHD`, or the one `scripts/install-test-deps`
/// built.
pub fn zenohd(flag: Option<PathBuf>) -> anyhow::Result<PathBuf> {
    flag.or_else(|| std::env::var_os("FLEET_ZENOHD").map(PathBuf::from))
        .or_else(|| {
            std::env::var_os("HOME")
                .map(|h| PathBuf::from(h).join(".cache/fleet-robots/zenohd/bin/zenohd"))
        })
        .context("no zenohd: pass --zenohd")
}

/// Runs the load and prints the table (and writes it to `report`).
pub async fn run(
    net: &NetArgs,
    config: &load::LoadConfig,
    report: Option<PathBuf>,
) -> anyhow::Result<i32> {
    let measured = load::run(net, config).await?;
    let table = measured.markdown();
    print!("{table}");
    if let Some(path) = report {
        std::fs::write(&path, &table).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(0)
}
