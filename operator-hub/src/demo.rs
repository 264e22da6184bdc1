//! `operator-hub demo`: the whole fleet in this process (hub, world model, grounding,
//! simulator, one agent per robot) on loopback Zenoh, and standard input played through it
//! as a command script ([`crate::script`]): typed at a prompt, or piped and run line by line.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context;
use fleet_net::{NetArgs, Shutdown};
use scenario::Scenario;
use tokio::io::AsyncBufReadExt;

use crate::console::SayOptions;
use crate::player::{Fleet, Flow, Player};
use crate::recording;
use crate::transcript::Out;
use crate::web::WebArgs;

/// What `demo` runs.
pub struct DemoOptions {
    pub net: NetArgs,
    pub scenario: Scenario,
    /// Simulated seconds per wall-clock second.
    pub speed: f64,
    pub seed: Option<u64>,
    /// How the operator's exchanges are made (`say`'s options).
    pub say: SayOptions,
    pub web: WebArgs,
    pub record: Option<PathBuf>,
}

/// Runs the fleet of `options.scenario` in this process and plays standard input through it
/// as a command script; the exit code: 0 when every exchange went as the script wants.
pub async fn run(options: DemoOptions) -> anyhow::Result<i32> {
    let DemoOptions {
        net,
        scenario,
        speed,
        seed,
        say,
        web,
        record,
    } = options;
    let shutdown = Shutdown::on_signals();
    let mut fleet = Fleet::start(&net, &scenario, speed, seed, &web, shutdown.clone()).await?;
    let recorder = match record {
        Some(path) => {
            let (session, keys, shutdown) = (
                fleet.services.session().await?,
                fleet.keys.clone(),
                shutdown.clone(),
            );
            Some(tokio::spawn(async move {
                recording::record(session, keys, &path, shutdown)
                    .await
                    .map(|s| (s, path))
            }))
        }
        None => None,
    };
    fleet.ready().await?;

    let interactive = std::io::stdin().is_terminal();
    let names: Vec<String> = fleet
        .robots
        .iter()
        .map(|(n, p, later)| {
            let later = if *later { ", joins later" } else { "" };
            format!("{n} ({p}{later})")
        })
        .collect();
    println!(
        "Fleet {:?}, scenario {:?}: {}.",
        fleet.keys.fleet(),
        scenario.name,
        names.join(", ")
    );
    println!(
        "Hub listening on {}.",
        fleet.services.endpoints().join(", ")
    );
    if let Some(addr) = fleet.console {
        println!("Operator console on http://{addr}");
    }
    if interactive {
        let example = fleet
            .robots
            .first()
            .map_or("husky".to_string(), |(n, _, _)| n.clone());
        println!("Type a command, e.g. \"{example}, drive to the cone\"; Ctrl-D to quit.");
    }
    let mut out = Out::stdout();
    let mut player = Player::new(say, !interactive);
    let mut lines = tokio::io::BufReader::new(tokio::io::stdin()).lines();
    loop {
        if interactive {
            print!("> ");
            let _ = std::io::Write::flush(&mut std::io::stdout());
        }
        let line = tokio::select! {
            _ = shutdown.wait() => break,
            line = lines.next_line() => line.context("reading commands")?,
        };
        let Some(line) = line else { break };
        if player.play(&mut fleet, &line, &mut out).await == Flow::Quit {
            break;
        }
    }
    let mut all_ok = player.finish(&mut out).await;
    if let Some(recorder) = recorder {
        // The recorder ends with the shutdown: its summary and indexes are written then.
        shutdown.trigger();
        match recorder.await {
            Ok(Ok((stats, path))) => println!(
                "Recorded {} messages of the fleet into {}.",
                stats.fleet_messages,
                path.display()
            ),
            Ok(Err(e)) => {
                println!("hub: the recording failed: {e:#}");
                all_ok = false;
            }
            Err(e) => {
                println!("hub: the recorder stopped: {e}");
                all_ok = false;
            }
        }
    }
    fleet.stop(Duration::from_secs(3)).await;
    Ok(if all_ok { 0 } else { 1 })
}
