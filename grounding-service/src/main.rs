//! `grounding-service`: language grounding as its own process, and its offline tools.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use clap::{Parser, Subcommand};
use fleet_net::{Mode, NetArgs, Shutdown};
use grounding_service::corpus::{self, GeneratorConfig};
use grounding_service::lexicon::Lexicon;
use grounding_service::{GroundingConfig, RuleGrounder};

/// Grounds operators' utterances against the fleet's world model.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Lexicon file [default: the shipped data/lexicon.toml].
    #[arg(long, global = true)]
    lexicon: Option<PathBuf>,
    #[command(flatten)]
    net: NetArgs,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Serve grounding requests over Zenoh (the default).
    Serve,
    /// Ground utterances in turn against a scenario's world (ground-truth poses), sharing
    /// dialogue context; prints one JSON object per utterance.
    Ground {
        /// Scenario file.
        #[arg(long)]
        scenario: PathBuf,
        /// The robot whose viewpoint grounds spatial words [default: the scenario's first].
        #[arg(long)]
        robot: Option<String>,
        /// Who "me" is: a person's id in the scenario.
        #[arg(long, default_value = "operator")]
        speaker: String,
        /// Grounding model: `rules`, the parser and compositional interpreter (the learned
        /// DCG and ADCG models are not trained yet).
        #[arg(long, value_enum, default_value = "rules")]
        model: Model,
        /// The utterances, in order.
        #[arg(required = true, num_args = 1..)]
        utterances: Vec<String>,
    },
    /// Train on part of the corpus and test on the rest, once per model (a quick check; the
    /// full evaluation writes a report).
    Eval {
        /// Corpus directory.
        #[arg(long, default_value = "grounding-service/data/corpus")]
        corpus: PathBuf,
        /// Fraction of the corpus to train on.
        #[arg(long, default_value_t = 0.8)]
        fraction: f64,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Print the first wrong phrase of up to this many failures.
        #[arg(long, default_value_t = 0)]
        show: usize,
    },
    /// Regenerate the annotated synthetic corpus (docs/corpus.md).
    Corpus {
        /// Directory for worlds.jsonl and instructions.jsonl.
        #[arg(long, default_value = "grounding-service/data/corpus")]
        out: PathBuf,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Number of worlds; object counts spread evenly over 0..=99.
        #[arg(long, default_value_t = 300)]
        worlds: usize,
        /// Instructions per world.
        #[arg(long, default_value_t = 4)]
        per_world: usize,
    },
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum Model {
    Rules,
}

fn load_lexicon(path: &Option<PathBuf>) -> anyhow::Result<Lexicon> {
    Ok(match path {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            Lexicon::parse(&path.display().to_string(), &text)?
        }
        None => Lexicon::shipped(),
    })
}

/// The shipped grammar over `lexicon`.
fn parser_with(lexicon: Lexicon) -> anyhow::Result<grounding_service::parse::Parser> {
    let tags = grounding_service::parse::tags_of(&lexicon);
    let grammar = grounding_service::parse::Grammar::parse(
        "data/grammar.cfg",
        grounding_service::parse::grammar::DEFAULT_GRAMMAR,
        tags.iter().map(String::as_str),
    )?;
    Ok(grounding_service::parse::Parser::new(grammar, lexicon))
}

#[tokio::main]
async fn main() -> anyhow::Result<()> {
    fleet_net::logging::init();
    let cli = Cli::parse();
    let lexicon = load_lexicon(&cli.lexicon)?;
    match cli.command.unwrap_or(Command::Serve) {
        Command::Serve => {
            let config = GroundingConfig {
                keys: cli.net.keys(),
                grounder: Arc::new(RuleGrounder::new(parser_with(lexicon)?)),
                world_timeout: Duration::from_secs(2),
            };
            tracing::info!(connect = ?cli.net.connect, "joining the fleet");
            let session = fleet_net::open(cli.net.to_service_config(Mode::Client)?).await?;
            grounding_service::run(session, config, Shutdown::on_signals()).await?;
        }
        Command::Ground {
            scenario,
            robot,
            speaker,
            model: Model::Rules,
            utterances,
        } => {
            let scenario = sim_fleet::Scenario::load(&scenario)?;
            let lines = grounding_service::ground_cli::ground_utterances(
                parser_with(lexicon)?,
                &scenario,
                robot.as_deref(),
                &speaker,
                &utterances,
            )?;
            for line in lines {
                println!("{line}");
            }
        }
        Command::Eval {
            corpus: dir,
            fraction,
            seed,
            show,
        } => {
            let open = |name: &str| {
                let path = dir.join(name);
                std::fs::File::open(&path)
                    .map(std::io::BufReader::new)
                    .with_context(|| format!("opening {}", path.display()))
            };
            let worlds: Vec<corpus::CorpusWorld> =
                corpus::format::read_lines("worlds.jsonl", open("worlds.jsonl")?)?;
            let examples: Vec<corpus::Example> =
                corpus::format::read_lines("instructions.jsonl", open("instructions.jsonl")?)?;
            let parser = parser_with(lexicon)?;
            for kind in [
                grounding_service::model::ModelKind::Adcg,
                grounding_service::model::ModelKind::Dcg,
            ] {
                let r = grounding_service::eval::run_split(
                    kind, &parser, &worlds, &examples, fraction, 0, seed,
                )?;
                let mean =
                    r.trials.iter().map(|t| t.seconds).sum::<f64>() / r.trials.len().max(1) as f64;
                println!(
                    "{}: trained on {} ({} factors, {} pooled, {} unreachable, {} iterations) in {:.1} s; tested {}: root {:.1} %, complete {:.1} %, mean {:.2} ms",
                    kind.name(),
                    r.stats.instructions,
                    r.stats.factors,
                    r.stats.pooled_rows,
                    r.stats.unreachable,
                    r.stats.iterations,
                    r.train_seconds,
                    r.trials.len(),
                    100.0 * r.root_accuracy(),
                    100.0 * r.complete_accuracy(),
                    1000.0 * mean
                );
                if show > 0 {
                    for (text, diffs) in grounding_service::eval::failures(
                        kind, &parser, &worlds, &examples, fraction, seed, show,
                    )? {
                        println!("  {text:?}");
                        for d in diffs {
                            println!(
                                "    phrase {} {}: missing {:?}, extra {:?}",
                                d.position, d.label, d.missing, d.extra
                            );
                        }
                    }
                }
            }
        }
        Command::Corpus {
            out,
            seed,
            worlds,
            per_world,
        } => {
            let parser = parser_with(lexicon)?;
            let config = GeneratorConfig {
                seed,
                worlds,
                per_world,
                max_objects: 99,
            };
            let (worlds, examples) = corpus::generate(&config, &parser);
            std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
            let create = |name: &str| {
                let path = out.join(name);
                std::fs::File::create(&path)
                    .map(std::io::BufWriter::new)
                    .with_context(|| format!("creating {}", path.display()))
            };
            corpus::format::write_lines("worlds.jsonl", create("worlds.jsonl")?, &worlds)?;
            corpus::format::write_lines(
                "instructions.jsonl",
                create("instructions.jsonl")?,
                &examples,
            )?;
            println!(
                "{} worlds, {} instructions written to {}",
                worlds.len(),
                examples.len(),
                out.display()
            );
        }
    }
    Ok(())
}
