//! `robot-agent`: one robot's agent as its own process.

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Parser;
use fleet_net::{Mode, NetArgs, Shutdown};
use robot_agent::AgentConfig;
use schemas::common::Platform;

/// Runs one robot: takes grounded commands, plans and executes missions, reports back.
#[derive(Debug, Parser)]
#[command(version, about, args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// The robot's name, as operators address it (and as the scenario names it). Required
    /// to run the agent.
    #[arg(long)]
    name: Option<String>,
    /// Platform: husky, husky-ur5 or roman. Required to run the agent.
    #[arg(long, value_parser = parse_platform)]
    platform: Option<Platform>,
    /// Planning domain file (conditions and action templates); the shipped one by default.
    #[arg(long)]
    domain: Option<std::path::PathBuf>,
    /// Covert planner weights (from `train-covert`); the shipped ones by default.
    #[arg(long)]
    covert: Option<std::path::PathBuf>,
    #[command(flatten)]
    net: NetArgs,
}

fn parse_platform(s: &str) -> anyhow::Result<Platform> {
    Platform::from_name(s).ok_or_else(|| {
        anyhow::anyhow!("unknown platform {s:?}: expected husky, husky-ur5 or roman")
    })
}

#[derive(Debug, clap::Subcommand)]
enum Command {
    /// Trains the push estimator's hidden Markov models (Baum–Welch) on labelled
    /// force/torque recordings (`sim-fleet push-data`).
    TrainPush {
        #[arg(long, default_value = "robot-agent/data/push-train.json")]
        data: PathBuf,
        #[arg(long, default_value = "robot-agent/data/push-hmm.json")]
        output: PathBuf,
        #[arg(long, default_value_t = 25)]
        iterations: usize,
    },
    /// Evaluates the push estimator on held-out recordings: accuracy and confusion matrix
    /// per property, as markdown.
    EvalPush {
        #[arg(long, default_value = "robot-agent/data/push-test.json")]
        data: PathBuf,
        #[arg(long, default_value = "robot-agent/data/push-hmm.json")]
        models: PathBuf,
        /// Where to write the report (docs/reports/estimation-eval.md in the repository).
        #[arg(long)]
        report: Option<PathBuf>,
    },
    /// Learns the covert planner's weights from recorded demonstrations (maximum-entropy
    /// inverse optimal control) and writes them where the agent loads them from.
    TrainCovert {
        /// Demonstrations, as `sim-fleet demonstrate` records them.
        #[arg(long, default_value = "robot-agent/data/covert-demos.json")]
        demos: PathBuf,
        #[arg(long, default_value = "robot-agent/data/covert.toml")]
        output: PathBuf,
        /// Gradient steps.
        #[arg(long, default_value_t = 150)]
        iterations: usize,
    },
}

/// The demonstrations file of `sim-fleet demonstrate`.
#[derive(Debug, serde::Deserialize)]
struct Demonstrations {
    scenario: String,
    objects: Vec<schemas::world::WorldObject>,
    demos: Vec<Demo>,
}

#[derive(Debug, serde::Deserialize)]
struct Demo {
    path: Vec<schemas::common::Vec2>,
}

fn train_covert(demos: &Path, output: &Path, iterations: usize) -> anyhow::Result<()> {
    let text =
        std::fs::read_to_string(demos).with_context(|| format!("reading {}", demos.display()))?;
    let file: Demonstrations = serde_json::from_str(&text)
        .with_context(|| format!("{} is not a demonstrations file", demos.display()))?;
    let paths: Vec<Vec<schemas::common::Vec2>> = file.demos.into_iter().map(|d| d.path).collect();
    let report =
        robot_agent::navigation::covert::train(&file.objects, &paths, &file.scenario, iterations)?;
    let text = toml::to_string(&report.weights)?;
    std::fs::write(
        output,
        format!(
            "# Covert planner weights, learned by `robot-agent train-covert` from {}.\n{text}",
            demos.display()
        ),
    )
    .with_context(|| format!("writing {}", output.display()))?;
    println!(
        "trained on {} demonstrations in {:.2} s ({} iterations, log-likelihood per step {:.3}); weights written to {}",
        report.weights.demonstrations,
        report.elapsed.as_secs_f64(),
        report.weights.iterations,
        report.weights.log_likelihood,
        output.display()
    );
    for (name, w) in report.weights.features.iter().zip(&report.weights.weights) {
        println!("  {name:>14} {w:+.3}");
    }
    Ok(())
}

fn train_push(data: &Path, output: &Path, iterations: usize) -> anyhow::Result<()> {
    use robot_agent::estimation::{PushEstimator, load_pushes};
    let pushes = load_pushes(data)?;
    let began = std::time::Instant::now();
    let estimator = PushEstimator::train(&pushes, iterations)?;
    std::fs::write(output, serde_json::to_string_pretty(&estimator)? + "\n")
        .with_context(|| format!("writing {}", output.display()))?;
    println!(
        "trained on {} pushes in {:.2} s; models written to {}",
        pushes.len(),
        began.elapsed().as_secs_f64(),
        output.display()
    );
    Ok(())
}

fn eval_push(data: &Path, models: &Path, report: Option<&Path>) -> anyhow::Result<()> {
    use robot_agent::estimation::{PushEstimator, evaluate, load_pushes};
    let pushes = load_pushes(data)?;
    let text =
        std::fs::read_to_string(models).with_context(|| format!("reading {}", models.display()))?;
    let estimator = PushEstimator::parse(&text, &models.display().to_string())?;
    let results = evaluate(&estimator, &pushes);
    let mut md = format!(
        "# Interactive estimation: one push\n\nGenerated by `cargo run --release -p robot-agent -- eval-push --report docs/reports/estimation-eval.md`.\n\n\
         {} pushes of random barrels (`{}`, generated by `sim-fleet push-data --seed 2`), each judged by\n\
         P(property | force/torque sequence) > 0.5 from the two hidden Markov models per property\n\
         (`{}`, trained by `robot-agent train-push` on `sim-fleet push-data --seed 1`).\n",
        pushes.len(),
        data.display(),
        models.display()
    );
    for (name, c) in &results {
        md.push_str(&format!(
            "\n## {name}\n\naccuracy {:.1} %\n\n| truth \\ estimate | {name} | not {name} |\n|---|---|---|\n| {name} | {} | {} |\n| not {name} | {} | {} |\n",
            100.0 * c.accuracy(),
            c.true_positive,
            c.false_negative,
            c.false_positive,
            c.true_negative
        ));
    }
    print!("{md}");
    if let Some(path) = report {
        std::fs::write(path, &md).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

#[tokio::main]
async fn main() -> anyhow::Result<()> {
    fleet_net::logging::init();
    let cli = Cli::parse();
    match &cli.command {
        Some(Command::TrainCovert {
            demos,
            output,
            iterations,
        }) => return train_covert(demos, output, *iterations),
        Some(Command::TrainPush {
            data,
            output,
            iterations,
        }) => return train_push(data, output, *iterations),
        Some(Command::EvalPush {
            data,
            models,
            report,
        }) => return eval_push(data, models, report.as_deref()),
        None => {}
    }
    let (Some(name), Some(platform)) = (cli.name.clone(), cli.platform) else {
        use clap::CommandFactory;
        Cli::command()
            .error(
                clap::error::ErrorKind::MissingRequiredArgument,
                "running the agent needs --name NAME and --platform husky|husky-ur5|roman",
            )
            .exit();
    };
    if let Err(e) = schemas::keys::check_name(&name) {
        let shown: String = name.chars().take(schemas::keys::MAX_NAME_BYTES).collect();
        anyhow::bail!("robot name {shown:?}: {e}");
    }
    let mut config = AgentConfig::new(name, platform, cli.net.keys())?;
    if let Some(path) = &cli.domain {
        config.domain = robot_agent::planning::domain::Library::load(path)?;
    }
    if let Some(path) = &cli.covert {
        config.covert = robot_agent::navigation::covert::CovertWeights::load(path)?;
    }
    tracing::info!(connect = ?cli.net.connect, "joining the fleet");
    let session = fleet_net::open(cli.net.to_service_config(Mode::Client)?).await?;
    robot_agent::run(session, config, Shutdown::on_signals()).await?;
    Ok(())
}
