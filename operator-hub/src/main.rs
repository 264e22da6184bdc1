//! `operator-hub`: the hub, the embedded demo, and the operator's command line. This file
//! parses the command line; each subcommand's work is in `cli/` (or, for `demo` and
//! `experiments`, the library).

mod cli;

use std::path::PathBuf;
use std::time::Duration;

use anyhow::bail;
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use fleet_net::NetArgs;
use hub_service::acl;
use operator_hub::console::SayOptions;
use operator_hub::demo::DemoOptions;
use operator_hub::experiments::ExperimentsOptions;
use operator_hub::load;
use operator_hub::web::WebArgs;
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
    /// printing each transcript; with --report, write docs/reports/experiments.md: transcripts and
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
    let net = &cli.net;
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
                net: net.clone(),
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
            cli::serve::run(net, cli::serve::ServeArgs { map, db, site, web }).await
        }
        Command::Say {
            robot,
            json,
            operator,
            text,
        } => {
            // Checked before anything goes on the wire.
            let options = operator.options(robot, json)?;
            cli::operator::say(net, &options, &text).await
        }
        Command::Robots { json } => cli::operator::robots(net, json).await,
        Command::World { json } => cli::operator::world(net, json).await,
        Command::BenchLoad {
            robots,
            rate,
            seconds,
            command_rate,
            zenohd,
            report,
            record,
        } => {
            let config = load::LoadConfig {
                robots,
                rate_hz: rate,
                seconds,
                command_rate_hz: command_rate,
                zenohd: cli::bench::zenohd(zenohd)?,
                record,
            };
            cli::bench::run(net, &config, report).await
        }
        Command::RouterConfig {
            endpoints,
            dictionary,
            hub,
            robots,
            sims,
            operators,
        } => {
            let ids = acl::Identities {
                hub,
                robots,
                sims,
                operators,
            };
            cli::router_config::run(net, &endpoints, &dictionary, ids)
        }
        Command::Record { output } => cli::recording::record(net, &output).await,
        Command::Replay {
            file,
            speed,
            no_world,
        } => cli::recording::replay(net, &file, speed, !no_world).await,
        Command::Experiments {
            list,
            only,
            speed,
            report,
            operator,
        } => {
            operator_hub::experiments::run(ExperimentsOptions {
                net: net.clone(),
                list,
                only,
                speed,
                say: operator.options(None, false)?,
                report,
                timings,
            })
            .await
        }
        Command::Inspect { file, json } => cli::recording::inspect(&file, json),
    }
}
