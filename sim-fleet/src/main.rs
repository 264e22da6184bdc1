//! `sim-fleet`: the simulator as its own process.

use std::path::PathBuf;

use anyhow::Context;
use clap::Parser;
use fleet_net::{Mode, NetArgs, Shutdown};
use scenario::Scenario;
use sim_fleet::SimConfig;

/// Simulates a fleet's platforms, sensors and world from a scenario file.
#[derive(Debug, Parser)]
#[command(version, about, args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Scenario file (TOML, see docs/scenario.md).
    #[arg(long, default_value = "scenarios/field.toml")]
    scenario: PathBuf,
    /// Random seed for sensor noise [default: the scenario's `seed`].
    #[arg(long)]
    seed: Option<u64>,
    /// Simulated seconds per wall-clock second.
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    #[command(flatten)]
    net: NetArgs,
}

#[derive(Debug, clap::Subcommand)]
enum Command {
    /// Generates labelled wrist force/torque recordings of pushes against barrels, full half
    /// of the time, for `robot-agent train-push` and `eval-push`.
    PushData {
        #[arg(long, default_value_t = 200)]
        count: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long)]
        output: PathBuf,
    },
    /// Records covert-driving demonstrations (a scripted driver keeping to the road's edge)
    /// from the first robot's start to every waypoint and back, for `robot-agent
    /// train-covert`.
    Demonstrate {
        #[arg(long, default_value = "scenarios/covert.toml")]
        scenario: PathBuf,
        #[arg(long, default_value = "robot-agent/data/covert-demos.json")]
        output: PathBuf,
    },
    /// Prints the ground truth of the simulator running on `--fleet` (robots, objects and
    /// people where they really are) as one JSON line: for tests and evaluation only.
    Truth,
}

/// Asks the running simulator for its ground truth and prints it.
async fn truth(net: &NetArgs) -> anyhow::Result<()> {
    let session = fleet_net::open(net.to_config(Mode::Client)?).await?;
    let truth: schemas::sim::GroundTruth = fleet_net::wire::get(
        &session,
        &net.keys().sim_truth(),
        &schemas::sim::TruthQuery,
        std::time::Duration::from_secs(5),
    )
    .await?;
    println!("{}", serde_json::to_string(&truth)?);
    Ok(())
}

fn demonstrate(scenario: &std::path::Path, output: &std::path::Path) -> anyhow::Result<()> {
    let scenario = Scenario::load(scenario)?;
    let start = scenario
        .robots
        .first()
        .map(|r| schemas::common::Vec2::new(r.pose.get_ref().x, r.pose.get_ref().y))
        .context("the scenario has no robot")?;
    let mut places = Vec::new();
    for w in &scenario.waypoints {
        let p = schemas::common::Vec2::new(w.pose.x, w.pose.y);
        places.push((start, p));
        places.push((p, start));
    }
    let demos = sim_fleet::demonstrator::demonstrate(&scenario, &places)?;
    let text = serde_json::to_string_pretty(&demos)?;
    std::fs::write(output, text + "\n").with_context(|| format!("writing {}", output.display()))?;
    let points: usize = demos.demos.iter().map(|d| d.path.len()).sum();
    println!(
        "{} demonstrations ({points} recorded positions) in {} written to {}",
        demos.demos.len(),
        demos.scenario,
        output.display()
    );
    Ok(())
}

#[tokio::main]
async fn main() -> anyhow::Result<()> {
    fleet_net::logging::init();
    let cli = Cli::parse();
    match &cli.command {
        Some(Command::Demonstrate { scenario, output }) => return demonstrate(scenario, output),
        Some(Command::Truth) => return truth(&cli.net).await,
        Some(Command::PushData {
            count,
            seed,
            output,
        }) => {
            let pushes = sim_fleet::forcetorque::PushModel::new(*seed).dataset(*count);
            std::fs::write(output, serde_json::to_string(&pushes)? + "\n")
                .with_context(|| format!("writing {}", output.display()))?;
            let full = pushes.iter().filter(|p| p.full).count();
            println!(
                "{count} pushes ({full} full, {} empty), seed {seed}, written to {}",
                count - full,
                output.display()
            );
            return Ok(());
        }
        None => {}
    }
    let scenario = Scenario::load(&cli.scenario)?;
    let mut config = SimConfig::new(scenario, cli.net.keys());
    config.speed = cli.speed;
    if let Some(seed) = cli.seed {
        config.seed = seed;
    }
    tracing::info!(connect = ?cli.net.connect, "joining the fleet");
    let session = fleet_net::open(cli.net.to_service_config(Mode::Client)?).await?;
    sim_fleet::run(session, config, Shutdown::on_signals())
        .await
        .context("simulator stopped")
}
