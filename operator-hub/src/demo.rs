//! `operator-hub demo`: the whole fleet in this process (hub, world model, grounding,
//! simulator, one agent per robot) on loopback Zenoh, and standard input played through it
//! as a command script ([`crate::script`]): typed at a prompt, or piped and run line by line.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, bail};
use fleet_net::{NetArgs, Shutdown};
use schemas::common::Platform;
use schemas::operator::{Roster, RosterQuery};
use sim_fleet::Scenario;
use tokio::io::AsyncBufReadExt;

use crate::console::{self, Outcome, SayOptions};
use crate::embedded::Services;
use crate::recording;
use crate::script::{self, ScriptLine};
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
        say: options,
        web,
        record,
    } = options;
    let web = &web;
    let mut net = net.clone();
    // Everything is in this process: no need to look for anyone on the LAN.
    net.no_multicast_scouting = true;
    let shutdown = Shutdown::on_signals();
    let (router, mut services) = Services::start_router(&net, shutdown.clone()).await?;
    let keys = net.keys();
    let robots: Vec<(String, Platform, bool)> = scenario
        .robots
        .iter()
        .map(|r| (r.name.get_ref().clone(), r.platform.into(), r.joins_later))
        .collect();
    services
        .start_world_model(scenario.map_knowledge(), None)
        .await?;
    services.start_grounding().await?;
    services.start_hub(router);
    let console = services.start_console(web).await?;
    services
        .start_simulator(scenario.clone(), speed, seed)
        .await?;
    for (name, platform, _) in robots.iter().filter(|r| !r.2) {
        services.start_agent(name, *platform).await?;
    }
    let at_start = robots.iter().filter(|r| !r.2).count();
    let session = services.session().await?;
    let recorder = match record {
        Some(path) => {
            let (session, keys, shutdown) =
                (services.session().await?, keys.clone(), shutdown.clone());
            Some(tokio::spawn(async move {
                recording::record(session, keys, &path, shutdown)
                    .await
                    .map(|s| (s, path))
            }))
        }
        None => None,
    };
    wait_for_fleet(&session, &keys, at_start, Duration::from_secs(20)).await?;
    // A few camera frames, so the world model holds what the robots see before the first command.
    tokio::time::sleep(Duration::from_millis(1200)).await;

    let interactive = std::io::stdin().is_terminal();
    let names: Vec<String> = robots
        .iter()
        .map(|(n, p, later)| {
            let later = if *later { ", joins later" } else { "" };
            format!("{n} ({p}{later})")
        })
        .collect();
    println!(
        "Fleet {:?}, scenario {:?}: {}.",
        keys.fleet(),
        scenario.name,
        names.join(", ")
    );
    println!("Hub listening on {}.", services.endpoints().join(", "));
    if let Some(addr) = console {
        println!("Operator console on http://{addr}");
    }
    if interactive {
        let example = robots
            .first()
            .map_or("husky".to_string(), |(n, _, _)| n.clone());
        println!("Type a command, e.g. \"{example}, drive to the cone\"; Ctrl-D to quit.");
    }
    let mut lines = tokio::io::BufReader::new(tokio::io::stdin()).lines();
    let mut all_ok = true;
    let mut running = Vec::new();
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
        let (text, background) = match script::parse_line(&line) {
            Ok(ScriptLine::Skip) => continue,
            Ok(ScriptLine::Quit) => break,
            Ok(ScriptLine::Sleep(d)) => {
                tokio::time::sleep(d).await;
                continue;
            }
            Ok(ScriptLine::Join(name)) => {
                if !interactive {
                    println!("> !join {name}");
                }
                all_ok &= join(&mut services, &session, &keys, &robots, &name).await;
                continue;
            }
            Ok(ScriptLine::Leave(name)) => {
                if !interactive {
                    println!("> !leave {name}");
                }
                match services.stop_agent(&name) {
                    Ok(()) => println!("hub: {name} is shutting down and leaving the fleet."),
                    Err(e) => {
                        println!("hub: {e}");
                        all_ok = false;
                    }
                }
                continue;
            }
            Ok(ScriptLine::Say { text, background }) => (text, background),
            Err(e) => {
                println!("hub: {e}");
                all_ok = false;
                continue;
            }
        };
        if !interactive {
            println!("> {text}{}", if background { " &" } else { "" });
        }
        if background {
            // Runs beside the next lines; its replies print as they come.
            let (session, keys, options) = (session.clone(), keys.clone(), options.clone());
            running.push(tokio::spawn(async move {
                console::say(&session, &keys, &options, &text, &mut std::io::stdout()).await
            }));
            continue;
        }
        let outcome = console::say(&session, &keys, &options, &text, &mut std::io::stdout()).await;
        all_ok &= outcome_ok(outcome);
    }
    for task in running {
        all_ok &= match task.await {
            Ok(outcome) => outcome_ok(outcome),
            Err(e) => {
                println!("hub: {e}");
                false
            }
        };
    }
    let _ = session.close().await;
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
    services.stop(Duration::from_secs(3)).await;
    Ok(if all_ok { 0 } else { 1 })
}

/// `!join NAME`: starts the agent of the scenario's robot `name` and waits until the hub
/// has it on the roster; whether it joined (what went wrong is printed).
async fn join(
    services: &mut Services,
    session: &zenoh::Session,
    keys: &schemas::keys::Keys,
    robots: &[(String, Platform, bool)],
    name: &str,
) -> bool {
    let Some((_, platform, _)) = robots.iter().find(|r| r.0 == name) else {
        let known: Vec<&str> = robots.iter().map(|r| r.0.as_str()).collect();
        println!(
            "hub: the scenario has no robot {name:?} (robots: {}).",
            known.join(", ")
        );
        return false;
    };
    if let Err(e) = services.start_agent(name, *platform).await {
        println!("hub: {e:#}");
        return false;
    }
    let deadline = tokio::time::Instant::now() + Duration::from_secs(20);
    loop {
        let roster: Option<Roster> = fleet_net::wire::get(
            session,
            &keys.hub_roster(),
            &RosterQuery,
            Duration::from_secs(1),
        )
        .await
        .ok();
        let on = roster.is_some_and(|r| {
            r.robots
                .iter()
                .any(|e| e.robot == name && e.platform.is_some())
        });
        if on {
            println!("hub: {name} joined the fleet.");
            // A few camera frames, as at the start, so the world model holds what it sees.
            tokio::time::sleep(Duration::from_millis(1200)).await;
            return true;
        }
        if tokio::time::Instant::now() > deadline {
            println!("hub: {name} did not join the fleet within 20 s.");
            return false;
        }
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
}

/// Waits until the hub sees `expected` robots with their state.
async fn wait_for_fleet(
    session: &zenoh::Session,
    keys: &schemas::keys::Keys,
    expected: usize,
    within: Duration,
) -> anyhow::Result<()> {
    let deadline = tokio::time::Instant::now() + within;
    loop {
        let roster: Option<Roster> = fleet_net::wire::get(
            session,
            &keys.hub_roster(),
            &RosterQuery,
            Duration::from_secs(1),
        )
        .await
        .ok();
        let ready = roster.as_ref().map_or(0, |r| {
            r.robots.iter().filter(|e| e.platform.is_some()).count()
        });
        if ready >= expected {
            return Ok(());
        }
        if tokio::time::Instant::now() > deadline {
            bail!("only {ready} of {expected} robots came up within {within:?}");
        }
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
}

/// Whether an exchange of a script went as a script wants (a question is fine: the next line
/// answers it; so is a mission a later line replaced or stopped); what went wrong is printed.
fn outcome_ok(outcome: anyhow::Result<Outcome>) -> bool {
    match outcome {
        Ok(Outcome::Succeeded | Outcome::Asked | Outcome::Canceled) => true,
        Ok(_) => false,
        Err(e) => {
            println!("hub: {e:#}");
            false
        }
    }
}
