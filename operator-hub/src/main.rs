//! `operator-hub`: the hub, the embedded demo, and the operator's command line.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, bail};
use clap::{Parser, Subcommand};
use fleet_net::{Mode, NetArgs, Shutdown};
use operator_hub::console::{self, Outcome, SayOptions};
use operator_hub::embedded::Services;
use operator_hub::script::{self, ScriptLine};
use operator_hub::web::WebArgs;
use operator_hub::{acl, load, recording, roster, world_cli};
use schemas::common::Platform;
use schemas::operator::{Roster, RosterQuery};
use sim_fleet::Scenario;
use tokio::io::AsyncBufReadExt;

/// Command field robots in plain English over Zenoh.
#[derive(Debug, Parser)]
#[command(version, about, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    #[command(flatten)]
    net: NetArgs,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The whole fleet in this process (hub, world model, grounding, simulator, one agent per
    /// robot) on loopback Zenoh, then a prompt. Piped input runs line by line and exits.
    Demo {
        /// Scenario file.
        #[arg(long, default_value = "scenarios/field.toml")]
        scenario: PathBuf,
        /// Simulated seconds per wall-clock second.
        #[arg(long, default_value_t = 1.0)]
        speed: f64,
        /// Random seed for sensor noise [default: the scenario's].
        #[arg(long)]
        seed: Option<u64>,
        #[command(flatten)]
        operator: OperatorArgs,
        #[command(flatten)]
        web: WebArgs,
        /// Record the run into this MCAP file.
        #[arg(long, value_name = "FILE")]
        record: Option<PathBuf>,
    },
    /// The hub alone (with its world model and grounding), as the fleet's router.
    Serve {
        /// Scenario file whose map knowledge (regions, waypoints, known objects) the world
        /// model starts with.
        #[arg(long)]
        map: Option<PathBuf>,
        /// Database file that keeps the world model across restarts (created if missing);
        /// without one it lives in memory.
        #[arg(long)]
        db: Option<PathBuf>,
        #[command(flatten)]
        web: WebArgs,
    },
    /// Send one utterance to a running fleet and print every reply until the mission ends.
    /// Exit codes: 0 succeeded, 1 failed or refused, 2 not understood, 3 a question was asked.
    Say {
        /// The robot addressed [default: a name said first, or the only robot].
        #[arg(long)]
        robot: Option<String>,
        /// One JSON object per reply.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        operator: OperatorArgs,
        /// What to say, e.g. "drive to the cone".
        #[arg(required = true, num_args = 1..)]
        text: Vec<String>,
    },
    /// List the robots that are alive.
    Robots {
        #[arg(long)]
        json: bool,
    },
    /// Print what the world model holds: every object with its type, label and position.
    World {
        #[arg(long)]
        json: bool,
    },
    /// Record every message of the fleet into an MCAP file (with Foxglove viewer channels)
    /// until Ctrl-C.
    Record {
        #[arg(long, short)]
        output: PathBuf,
    },
    /// Republish a recording's messages on Zenoh with their recorded timing, onto `--fleet`.
    Replay {
        file: PathBuf,
        /// Times as fast as recorded.
        #[arg(long, default_value_t = 1.0)]
        speed: f64,
        /// Do not answer world-model queries from the recording (a live world model does).
        #[arg(long)]
        no_world: bool,
    },
    /// Summarise a recording: channels, counts, time span, robots, utterances and groundings.
    Inspect {
        file: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Measure the hub under load: a zenohd router, the hub as its own process, ROBOTS
    /// stand-in robots publishing state at RATE Hz through the router for SECONDS, and
    /// commands at COMMAND_RATE Hz timed from the operator's side; prints a markdown table.
    BenchLoad {
        #[arg(long, default_value_t = 50)]
        robots: usize,
        #[arg(long, default_value_t = 10.0)]
        rate: f64,
        #[arg(long, default_value_t = 30.0)]
        seconds: f64,
        #[arg(long, default_value_t = 5.0)]
        command_rate: f64,
        /// The zenohd 1.10 binary [default: $FLEET_ZENOHD, or the one scripts/install-test-deps built].
        #[arg(long)]
        zenohd: Option<PathBuf>,
        /// Also write the table to this file.
        #[arg(long)]
        report: Option<PathBuf>,
        /// Record the fleet meanwhile into this MCAP file and report what it cost.
        #[arg(long)]
        record: Option<PathBuf>,
    },
    /// Print a zenohd configuration (JSON) that admits only the fleet's identities, each to
    /// its own keys: user/password authentication against DICTIONARY, access control that
    /// denies by default (docs/security.md).
    RouterConfig {
        /// Where the router listens, e.g. tcp/0.0.0.0:7447 (repeat for several).
        #[arg(long = "endpoint", required = true)]
        endpoints: Vec<String>,
        /// The `user:password` dictionary file the router checks logins against.
        #[arg(long)]
        dictionary: String,
        /// User names of the hub (repeatable).
        #[arg(long = "hub-user", default_value = "hub")]
        hub: Vec<String>,
        /// Robot names; each robot logs in under its own name (repeatable).
        #[arg(long = "robot")]
        robots: Vec<String>,
        /// User names of simulators (repeatable).
        #[arg(long = "sim-user")]
        sims: Vec<String>,
        /// Operator names; each logs in under its own name (repeatable).
        #[arg(long = "operator")]
        operators: Vec<String>,
    },
}

#[derive(Debug, Clone, clap::Args)]
struct OperatorArgs {
    /// Operator name; the hub keeps one dialogue context per operator.
    #[arg(long, env = "FLEET_OPERATOR", default_value = "operator")]
    operator: String,
    /// Seconds to wait for a mission to end.
    #[arg(long, default_value_t = 300)]
    timeout: u64,
}

impl OperatorArgs {
    fn options(&self, robot: Option<String>, json: bool) -> anyhow::Result<SayOptions> {
        if !schemas::keys::valid_name(&self.operator) {
            bail!(
                "operator name {:?} cannot contain spaces or any of / * $ ? # @",
                self.operator
            );
        }
        Ok(SayOptions {
            operator: self.operator.clone(),
            robot,
            json,
            // The hub may try a slow robot three times (2, 4 and 8 s) before it answers.
            answer_timeout: Duration::from_secs(20),
            mission_timeout: Duration::from_secs(self.timeout),
        })
    }
}

fn main() {
    let cli = Cli::parse();
    let quiet = matches!(
        cli.command,
        Command::Demo { .. } | Command::Say { .. } | Command::Robots { .. } | Command::World { .. }
    );
    if quiet && std::env::var_os("RUST_LOG").is_none() {
        // The transcript is the output; logs stay available with RUST_LOG.
        fleet_net::logging::set_default_level("warn,zenoh=error");
    }
    fleet_net::logging::init();
    let runtime = match tokio::runtime::Runtime::new() {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("error: cannot start the async runtime: {e}");
            std::process::exit(1);
        }
    };
    let code = match runtime.block_on(run(cli)) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            1
        }
    };
    runtime.shutdown_timeout(Duration::from_secs(2));
    std::process::exit(code);
}

async fn run(cli: Cli) -> anyhow::Result<i32> {
    let keys = cli.net.keys();
    match cli.command {
        Command::Demo {
            scenario,
            speed,
            seed,
            operator,
            web,
            record,
        } => {
            let scenario = Scenario::load(&scenario)?;
            demo(&cli.net, scenario, speed, seed, &operator, &web, record).await
        }
        Command::Serve { map, db, web } => {
            let initial = match &map {
                Some(path) => Scenario::load(path)?.map_knowledge(),
                None => Vec::new(),
            };
            let shutdown = Shutdown::on_signals();
            let (router, mut services) = Services::start_router(&cli.net, shutdown.clone()).await?;
            services.start_world_model(initial, db).await?;
            services.start_grounding().await?;
            services.start_hub(router);
            let console = services.start_console(&web).await?;
            let how = match cli.net.mode {
                None | Some(Mode::Router) => "listening on",
                Some(_) => "connected through",
            };
            eprintln!(
                "operator-hub: fleet {:?} {how} {}",
                keys.fleet(),
                services.endpoints().join(", ")
            );
            if let Some(addr) = console {
                eprintln!("operator-hub: web console on http://{addr}");
            }
            tokio::select! {
                _ = shutdown.wait() => {}
                exit = services.next_exit() => {
                    if let Some((name, Err(e))) = exit {
                        services.stop(Duration::from_secs(2)).await;
                        return Err(e.context(format!("{name} stopped")));
                    }
                }
            }
            services.stop(Duration::from_secs(2)).await;
            Ok(0)
        }
        Command::Say {
            robot,
            json,
            operator,
            text,
        } => {
            let session = fleet_net::open(cli.net.to_config(Mode::Client)?).await?;
            let options = operator.options(robot, json)?;
            let outcome = console::say(
                &session,
                &keys,
                &options,
                &text.join(" "),
                &mut std::io::stdout(),
            )
            .await?;
            let _ = session.close().await;
            Ok(outcome.exit_code())
        }
        Command::Robots { json } => {
            let session = fleet_net::open(cli.net.to_config(Mode::Client)?).await?;
            roster::print(&session, &keys, json, &mut std::io::stdout()).await?;
            let _ = session.close().await;
            Ok(0)
        }
        Command::BenchLoad {
            robots,
            rate,
            seconds,
            command_rate,
            zenohd,
            report,
            record,
        } => {
            let zenohd = zenohd
                .or_else(|| std::env::var_os("FLEET_ZENOHD").map(PathBuf::from))
                .or_else(|| {
                    std::env::var_os("HOME")
                        .map(|h| PathBuf::from(h).join(".cache/fleet-robots/zenohd/bin/zenohd"))
                })
                .context("no zenohd: pass --zenohd")?;
            let config = load::LoadConfig {
                robots,
                rate_hz: rate,
                seconds,
                command_rate_hz: command_rate,
                zenohd,
                record,
            };
            let measured = load::run(&cli.net, &config).await?;
            let table = measured.markdown();
            print!("{table}");
            if let Some(path) = report {
                std::fs::write(&path, &table)
                    .with_context(|| format!("writing {}", path.display()))?;
            }
            Ok(0)
        }
        Command::RouterConfig {
            endpoints,
            dictionary,
            hub,
            robots,
            sims,
            operators,
        } => {
            for name in robots.iter().chain(&operators).chain(&hub).chain(&sims) {
                if !schemas::keys::valid_name(name) {
                    bail!("{name:?} cannot be a user name: no spaces or any of / * $ ? # @");
                }
            }
            let ids = acl::Identities {
                hub,
                robots,
                sims,
                operators,
            };
            let config = acl::router_config(&keys, &ids, &endpoints, &dictionary);
            println!("{}", serde_json::to_string_pretty(&config)?);
            Ok(0)
        }
        Command::World { json } => {
            let session = fleet_net::open(cli.net.to_config(Mode::Client)?).await?;
            let printed = world_cli::print(&session, &keys, json, &mut std::io::stdout()).await;
            let _ = session.close().await;
            printed.map(|()| 0)
        }
        Command::Record { output } => {
            let session = fleet_net::open(cli.net.to_config(Mode::Client)?).await?;
            eprintln!(
                "operator-hub: recording fleet {:?} into {}",
                keys.fleet(),
                output.display()
            );
            let stats = recording::record(session, keys, &output, Shutdown::on_signals()).await?;
            eprintln!(
                "operator-hub: recorded {} messages of the fleet ({} with the viewer channels, {} bytes of payload) into {}",
                stats.fleet_messages,
                stats.messages,
                stats.bytes,
                output.display()
            );
            Ok(0)
        }
        Command::Replay {
            file,
            speed,
            no_world,
        } => {
            let session = fleet_net::open(cli.net.to_config(Mode::Client)?).await?;
            let stats = recording::replay::replay(
                &session,
                &keys,
                &file,
                speed,
                !no_world,
                Shutdown::on_signals(),
            )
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
        Command::Inspect { file, json } => {
            let summary = recording::replay::inspect(&file)?;
            if json {
                println!("{summary}");
            } else {
                print_summary(&summary);
            }
            Ok(0)
        }
    }
}

async fn demo(
    net: &NetArgs,
    scenario: Scenario,
    speed: f64,
    seed: Option<u64>,
    operator: &OperatorArgs,
    web: &WebArgs,
    record: Option<PathBuf>,
) -> anyhow::Result<i32> {
    let mut net = net.clone();
    // Everything is in this process: no need to look for anyone on the LAN.
    net.no_multicast_scouting = true;
    let shutdown = Shutdown::on_signals();
    let (router, mut services) = Services::start_router(&net, shutdown.clone()).await?;
    let keys = net.keys();
    let robots: Vec<(String, Platform)> = scenario
        .robots
        .iter()
        .map(|r| (r.name.get_ref().clone(), r.platform.into()))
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
    for (name, platform) in &robots {
        services.start_agent(name, *platform).await?;
    }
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
    wait_for_fleet(&session, &keys, robots.len(), Duration::from_secs(20)).await?;
    // A few camera frames, so the world model holds what the robots see before the first command.
    tokio::time::sleep(Duration::from_millis(1200)).await;

    let options = operator.options(None, false)?;
    let interactive = std::io::stdin().is_terminal();
    let names: Vec<String> = robots.iter().map(|(n, p)| format!("{n} ({p})")).collect();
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
            .map_or("husky".to_string(), |(n, _)| n.clone());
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
