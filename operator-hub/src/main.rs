//! `operator-hub`: the hub, the embedded demo, and the operator's command line.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, bail};
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use fleet_net::{Mode, NetArgs, Shutdown};
use hub_service::acl;
use operator_hub::console::{self, SayOptions};
use operator_hub::demo::DemoOptions;
use operator_hub::embedded::Services;
use operator_hub::experiments::ExperimentsOptions;
use operator_hub::web::WebArgs;
use operator_hub::{load, recording, roster, world_cli};
use scenario::Scenario;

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
        /// A site directory: what operators' answers to the robots' questions teach is
        /// recorded in DIR/dialogue.jsonl, and grounding uses DIR/adcg.model once
        /// `grounding-service train --with-dialogue DIR --out DIR` has written it.
        #[arg(long, value_name = "DIR")]
        site: Option<PathBuf>,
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
    /// Run the paper's experiments one after another, each on a fresh fleet in this process,
    /// printing each transcript; with --report, write docs/experiments.md: transcripts and
    /// each stage's timings (grounding, generation, planning, execution) beside the paper's.
    Experiments {
        /// The experiments: scene, script and the paper's numbers for each.
        #[arg(long, default_value = "scenarios/experiments.toml")]
        list: PathBuf,
        /// Only these experiments (by id; repeatable).
        #[arg(long = "only", value_name = "ID")]
        only: Vec<String>,
        /// Simulated seconds per wall-clock second.
        #[arg(long, default_value_t = 1.0)]
        speed: f64,
        /// Write the markdown report here.
        #[arg(long, value_name = "FILE")]
        report: Option<PathBuf>,
        #[command(flatten)]
        operator: OperatorArgs,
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
    /// Operator name; the hub keeps one dialogue context per operator. Not given, a process
    /// that logs in (`transport/auth/usrpwd/user`) speaks as its login.
    #[arg(long, env = "FLEET_OPERATOR", default_value = "operator")]
    operator: String,
    /// Seconds to wait for a mission to end.
    #[arg(long, default_value_t = 300)]
    timeout: u64,
}

impl OperatorArgs {
    fn options(&self, robot: Option<String>, json: bool) -> anyhow::Result<SayOptions> {
        if let Err(e) = schemas::keys::check_name(&self.operator) {
            let shown: String = self
                .operator
                .chars()
                .take(schemas::keys::MAX_NAME_BYTES)
                .collect();
            bail!("operator name {shown:?}: {e}");
        }
        Ok(SayOptions {
            operator: self.operator.clone(),
            robot,
            json,
            // The hub may try a slow robot three times (2, 4 and 8 s) before it answers.
            answer_timeout: Duration::from_secs(20),
            mission_timeout: Duration::from_secs(self.timeout),
            hub_grace: operator_hub::console::HUB_GRACE,
        })
    }
}

/// Logged in (`transport/auth/usrpwd/user`) and no operator named: speak as the login, the
/// one operator the router lets that login speak as.
fn speak_as_the_login(cli: &mut Cli, matches: &clap::ArgMatches) {
    let Some((_, sub)) = matches.subcommand() else {
        return;
    };
    let named = sub.try_get_raw("operator").ok().flatten().is_some_and(|_| {
        sub.value_source("operator") != Some(clap::parser::ValueSource::DefaultValue)
    });
    if named {
        return;
    }
    let login = cli
        .net
        .to_config(fleet_net::Mode::Client)
        .ok()
        .and_then(|c| c.get_json("transport/auth/usrpwd/user").ok())
        .and_then(|user| serde_json::from_str::<Option<String>>(&user).ok().flatten());
    let operator = match &mut cli.command {
        Command::Demo { operator, .. }
        | Command::Say { operator, .. }
        | Command::Experiments { operator, .. } => operator,
        _ => return,
    };
    if let Some(login) = login {
        operator.operator = login;
    }
}

/// The fleet `replay` publishes onto unless `--fleet` (or `FLEET`) names one: never the live
/// fleet by accident, where recorded poses would fight the robots' own.
const REPLAY_FLEET: &str = "replay";

fn main() {
    let matches = Cli::command().get_matches();
    let mut cli = match Cli::from_arg_matches(&matches) {
        Ok(cli) => cli,
        Err(e) => e.exit(),
    };
    let fleet_named =
        matches.value_source("fleet") != Some(clap::parser::ValueSource::DefaultValue);
    if let Command::Replay { file, .. } = &cli.command {
        if !fleet_named {
            cli.net.fleet = REPLAY_FLEET.to_string();
        }
        eprintln!(
            "operator-hub: replaying {} onto fleet {:?}",
            file.display(),
            cli.net.fleet
        );
    }
    speak_as_the_login(&mut cli, &matches);
    let quiet = matches!(
        cli.command,
        Command::Demo { .. } | Command::Say { .. } | Command::Robots { .. } | Command::World { .. }
    );
    if quiet && std::env::var_os("RUST_LOG").is_none() {
        // The transcript is the output; logs stay available with RUST_LOG.
        fleet_net::logging::set_default_level("warn,zenoh=error");
    }
    let timings = fleet_net::timing::Collector::default();
    if matches!(cli.command, Command::Experiments { .. }) {
        if std::env::var_os("RUST_LOG").is_none() {
            fleet_net::logging::set_default_level("warn,zenoh=error");
        }
        fleet_net::logging::init_collecting(Some(timings.clone()));
    } else {
        fleet_net::logging::init();
    }
    let runtime = match tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .thread_stack_size(grounding_service::GROUNDING_STACK_BYTES)
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("error: cannot start the async runtime: {e}");
            std::process::exit(1);
        }
    };
    let code = match runtime.block_on(run(cli, timings)) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            1
        }
    };
    runtime.shutdown_timeout(Duration::from_secs(2));
    std::process::exit(code);
}

async fn run(cli: Cli, timings: fleet_net::timing::Collector) -> anyhow::Result<i32> {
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
            operator_hub::demo::run(DemoOptions {
                net: cli.net.clone(),
                scenario,
                speed,
                seed,
                say: operator.options(None, false)?,
                web,
                record,
            })
            .await
        }
        Command::Serve { map, db, site, web } => {
            let initial = match &map {
                Some(path) => Scenario::load(path)?.map_knowledge(),
                None => Vec::new(),
            };
            let shutdown = Shutdown::on_signals();
            let (router, mut services) = Services::start_router(&cli.net, shutdown.clone()).await?;
            services.start_world_model(initial, db).await?;
            services.start_grounding_at(site.as_deref()).await?;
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
            // Checked before anything goes on the wire.
            let options = operator.options(robot, json)?;
            let session = fleet_net::open(cli.net.to_config(Mode::Client)?).await?;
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
                if let Err(e) = schemas::keys::check_name(name) {
                    bail!("{name:?} cannot be a user name: {e}");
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
        Command::Experiments {
            list,
            only,
            speed,
            report,
            operator,
        } => {
            operator_hub::experiments::run(ExperimentsOptions {
                net: cli.net.clone(),
                list,
                only,
                speed,
                say: operator.options(None, false)?,
                report,
                timings,
            })
            .await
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
