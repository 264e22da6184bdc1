//! Recordings from the command line: `record` (the fleet into MCAP until Ctrl-C), `replay`
//! (a recording back onto a fleet) and `inspect` (a recording's summary).

use std::path::Path;

use fleet_net::{Mode, NetArgs, Shutdown};
use operator_hub::recording;

/// `record`: every message of the fleet into `output`, until a signal.
pub async fn record(net: &NetArgs, output: &Path) -> anyhow::Result<i32> {
    let keys = net.keys();
    let session = fleet_net::open(net.to_config(Mode::Client)?).await?;
    eprintln!(
        "operator-hub: recording fleet {:?} into {}",
        keys.fleet(),
        output.display()
    );
    let stats = recording::record(session, keys, output, Shutdown::on_signals()).await?;
    eprintln!(
        "operator-hub: recorded {} messages of the fleet ({} with the viewer channels, {} bytes of payload) into {}",
        stats.fleet_messages,
        stats.messages,
        stats.bytes,
        output.display()
    );
    Ok(0)
}

/// `replay`: the recording's messages with their timing, onto `--fleet`.
pub async fn replay(net: &NetArgs, file: &Path, speed: f64, world: bool) -> anyhow::Result<i32> {
    let keys = net.keys();
    let session = fleet_net::open(net.to_config(Mode::Client)?).await?;
    let stats =
        recording::replay::replay(&session, &keys, file, speed, world, Shutdown::on_signals())
            .await?;
    eprintln!(
        "operator-hub: replayed {} messages ({:.1} s of recording) onto fleet {:?}",
        stats.published,
        stats.span.as_secs_f64(),
        keys.fleet()
    );
    let _ = session.close().await;
    Ok(0)
}

/// `inspect`: the summary as JSON or as text.
pub fn inspect(file: &Path, json: bool) -> anyhow::Result<i32> {
    let summary = recording::replay::inspect(file)?;
    if json {
        println!("{summary}");
    } else {
        print_summary(&summary);
    }
    Ok(0)
}

/// `inspect`'s human-readable form.
fn print_summary(summary: &serde_json::Value) {
    println!(
        "{}: {} messages over {:.1} s; robots: {}",
        summary["file"].as_str().unwrap_or_default(),
        summary["messages"],
        summary["span_s"].as_f64().unwrap_or_default(),
        summary["robots"]
            .as_array()
            .map(|r| r
                .iter()
                .filter_map(|v| v.as_str())
                .collect::<Vec<_>>()
                .join(", "))
            .unwrap_or_default()
    );
    println!("channels:");
    for c in summary["channels"].as_array().into_iter().flatten() {
        println!(
            "  {:>7}  {}  [{} {}]",
            c["messages"],
            c["topic"].as_str().unwrap_or_default(),
            c["schema"].as_str().unwrap_or_default(),
            c["encoding"].as_str().unwrap_or_default()
        );
    }
    println!("utterances:");
    for u in summary["utterances"].as_array().into_iter().flatten() {
        println!(
            "  {}: \"{}\" → {} {}",
            u["operator"].as_str().unwrap_or_default(),
            u["text"].as_str().unwrap_or_default(),
            u["answer"].as_str().unwrap_or_default(),
            u["grounding"].as_str().unwrap_or_default()
        );
    }
}
