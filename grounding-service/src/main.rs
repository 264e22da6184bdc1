//! `grounding-service`: language grounding as its own process, and its offline tools.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use clap::{Parser, Subcommand};
use fleet_net::{Mode, NetArgs, Shutdown};
use grounding_service::corpus::{self, GeneratorConfig};
use grounding_service::lexicon::Lexicon;
use grounding_service::model::ModelKind;
use grounding_service::{GroundingConfig, ParseGrounder, Reader};

/// Grounds operators' utterances against the fleet's world model.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Lexicon file instead of the shipped ones [default: data/lexicon.toml and
    /// data/lexicon-wordnet.toml].
    #[arg(long, global = true)]
    lexicon: Option<PathBuf>,
    /// A lexicon file whose words are added to the lexicon (a site's own objects): the same
    /// format as data/lexicon.toml; may be given several times.
    #[arg(long = "lexicon-extra", value_name = "FILE", global = true)]
    lexicon_extra: Vec<PathBuf>,
    #[command(flatten)]
    net: NetArgs,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Serve grounding requests over Zenoh (the default).
    Serve {
        /// Grounding model.
        #[arg(long, value_enum, default_value = "adcg")]
        model: Model,
        /// Phrase groundings kept per robot and speaker in the proactive lookup table.
        #[arg(long, default_value_t = grounding_service::grounder::TABLE_CAPACITY)]
        table_capacity: usize,
        /// A site directory: record what operators' answers teach into DIR/dialogue.jsonl,
        /// and ground with DIR's retrained model when it has one (`train --with-dialogue`).
        #[arg(long, value_name = "DIR")]
        site: Option<PathBuf>,
    },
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
        /// Grounding model: the learned `adcg` or `dcg` (shipped in data/models/), or `rules`,
        /// the compositional interpreter the corpus is annotated with.
        #[arg(long, value_enum, default_value = "adcg")]
        model: Model,
        /// After each utterance's JSON, print what the learned model grounds each of its
        /// phrases to (to stderr).
        #[arg(long)]
        explain: bool,
        /// A site directory, as for `serve`: answers to questions are recorded there, and
        /// its retrained model grounds.
        #[arg(long, value_name = "DIR")]
        site: Option<PathBuf>,
        /// The utterances, in order.
        #[arg(required = true, num_args = 1..)]
        utterances: Vec<String>,
    },
    /// Evaluate the DCG and ADCG models (paper §5.1): train on 20 %…80 % of the corpus, test on
    /// the rest, several random splits each; write a markdown report with SVG plots.
    Eval {
        /// Corpus directory.
        #[arg(long, default_value = "grounding-service/data/corpus")]
        corpus: PathBuf,
        /// Random splits per training fraction.
        #[arg(long, default_value_t = 10)]
        splits: usize,
        /// Training fractions.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "0.2,0.3,0.4,0.5,0.6,0.7,0.8"
        )]
        fractions: Vec<f64>,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Directory for grounding-eval.md and its plots.
        #[arg(long, default_value = "docs")]
        out: PathBuf,
        /// Instead of the report: print up to this many wrong groundings at the last fraction.
        #[arg(long)]
        show: Option<usize>,
        /// Phrasings held out of training for the phrasing split (default: the shipped
        /// data/corpus/held-out-phrasings.toml).
        #[arg(long)]
        phrasings: Option<PathBuf>,
        /// Where the scenarios of the hand-written sets are.
        #[arg(long, default_value = "scenarios")]
        scenarios: PathBuf,
    },
    /// Train the DCG and ADCG models on the whole corpus and write the model files.
    Train {
        /// Corpus directory.
        #[arg(long, default_value = "grounding-service/data/corpus")]
        corpus: PathBuf,
        /// Directory for dcg.model and adcg.model.
        #[arg(long, default_value = "grounding-service/data/models")]
        out: PathBuf,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Also train on the examples operators' answers taught at this site directory
        /// (its dialogue.jsonl); write the models to the site with `--out DIR`.
        #[arg(long, value_name = "DIR")]
        with_dialogue: Option<PathBuf>,
    },
    /// Ground a hand-written test set and report how many come out right, by category.
    Check {
        /// The set: a file, or `handwritten` (data/handwritten.toml, the default) or
        /// `operators` (data/operators.toml, commands written as operators write them).
        #[arg(long)]
        file: Option<PathBuf>,
        /// The shipped set to check when no --file is given.
        #[arg(long, value_enum, default_value = "handwritten")]
        set: Set,
        /// Also write the accuracy by category, and every wrong case, as markdown here.
        #[arg(long)]
        report: Option<PathBuf>,
        /// Where the scenarios the cases name are.
        #[arg(long, default_value = "scenarios")]
        scenarios: PathBuf,
        /// Grounding model.
        #[arg(long, value_enum, default_value = "adcg")]
        model: Model,
    },
    /// What the shipped DCG and ADCG learned words mean: each word's observations with the
    /// strongest weights (docs/language-model.md).
    Weights {
        /// The words (each shown under every sense the lexicon gives it).
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "left,leftmost,right,closest,farthest,middle,behind,between,near"
        )]
        words: Vec<String>,
        /// Observations shown per word and model.
        #[arg(long, default_value_t = 4)]
        top: usize,
        /// Also write the table as markdown here.
        #[arg(long)]
        report: Option<PathBuf>,
        /// A site directory: its retrained models instead of the shipped ones (where it has
        /// them), to see what its operators' answers taught.
        #[arg(long, value_name = "DIR")]
        site: Option<PathBuf>,
    },
    /// Annotate instructions people wrote for corpus worlds, phrase by phrase: each phrase's
    /// grounding is proposed as the rules read it, and the person accepts or corrects it
    /// (docs/corpus.md, "Instructions people wrote").
    Annotate {
        /// The worlds the instructions were written for.
        #[arg(long, default_value = "grounding-service/data/corpus/worlds.jsonl")]
        worlds: PathBuf,
        /// The written instructions: JSON lines of {"world", "text", "writer"}.
        #[arg(long)]
        instructions: PathBuf,
        /// Annotations are appended here (a corpus instructions.jsonl with the corrected
        /// phrases and the writer); those already there are passed over.
        #[arg(long)]
        out: PathBuf,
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
        #[arg(long, default_value_t = 8)]
        per_world: usize,
    },
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum Set {
    Handwritten,
    Operators,
    /// data/constructs.toml: a case or two per construct, every one required right.
    Constructs,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum Model {
    Adcg,
    Dcg,
    Rules,
}

impl Model {
    fn reader(self) -> anyhow::Result<Reader> {
        Ok(match self {
            Model::Adcg => Reader::shipped(ModelKind::Adcg)?,
            Model::Dcg => Reader::shipped(ModelKind::Dcg)?,
            Model::Rules => Reader::Rules,
        })
    }

    fn kind(self) -> Option<ModelKind> {
        match self {
            Model::Adcg => Some(ModelKind::Adcg),
            Model::Dcg => Some(ModelKind::Dcg),
            Model::Rules => None,
        }
    }
}

/// A grounder reading with `model`; with a site, its retrained model where it has one, and
/// recording what answers teach into it.
fn grounder_at(
    lexicon: Lexicon,
    model: Model,
    site: Option<&std::path::Path>,
) -> anyhow::Result<ParseGrounder> {
    let parser = parser_with(lexicon)?;
    let Some(dir) = site else {
        return Ok(ParseGrounder::new(parser, model.reader()?));
    };
    Ok(grounding_service::site::Site::open(dir)?.grounder(parser, model.kind())?)
}

fn load_lexicon(path: &Option<PathBuf>, extra: &[PathBuf]) -> anyhow::Result<Lexicon> {
    let read = |path: &PathBuf| {
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))
    };
    let mut lexicon = match path {
        Some(path) => Lexicon::parse(&path.display().to_string(), &read(path)?)?,
        None => Lexicon::shipped(),
    };
    for path in extra {
        lexicon.add_extra(&path.display().to_string(), &read(path)?)?;
    }
    Ok(lexicon)
}

/// The report's sections beyond the random splits: the learning curve, the phrasing split,
/// and the hand-written sets grounded by the shipped models and the rules.
fn more_sections(
    parser: &grounding_service::parse::Parser,
    worlds: &[corpus::CorpusWorld],
    examples: &[corpus::Example],
    phrasings: &[grounding_service::eval::phrasing::Phrasing],
    scenarios: &std::path::Path,
    seed: u64,
) -> anyhow::Result<grounding_service::report::Sections> {
    use grounding_service::handwritten;
    let curve =
        grounding_service::eval::curve::learning_curve(parser, worlds, examples, seed, |p| {
            eprintln!(
                "learning curve: {} on {} instructions: root {:.1} %",
                p.kind.name(),
                p.count,
                100.0 * p.root
            );
        })?;
    let (phrasing, phrasing_trained) = grounding_service::eval::phrasing::phrasing_split(
        parser, worlds, examples, phrasings, seed,
    )?;
    let permutation =
        grounding_service::eval::permute::permutation_test(parser, worlds, examples, seed)?;
    for row in &permutation {
        eprintln!(
            "permutation test: {} root {:.1} % intact, {:.1} % with {} words swapped",
            row.kind.name(),
            100.0 * row.intact_root,
            100.0 * row.permuted_root,
            row.words
        );
    }
    let mut human = Vec::new();
    for (set, text) in [
        ("operators", handwritten::OPERATORS_SET),
        ("handwritten", handwritten::DEFAULT_SET),
        ("constructs", handwritten::CONSTRUCTS_SET),
    ] {
        let cases = handwritten::parse(text)?;
        for model in [Model::Rules, Model::Dcg, Model::Adcg] {
            let reader = model.reader()?;
            let checked = handwritten::check(parser, &reader, &cases, scenarios)?;
            human.push(grounding_service::report::HumanRow {
                set: set.to_string(),
                reader: reader.name().to_string(),
                right: checked.iter().filter(|c| c.ok()).count(),
                total: checked.len(),
            });
        }
    }
    Ok(grounding_service::report::Sections {
        curve,
        phrasing,
        phrasing_trained,
        human,
        permutation,
    })
}

/// Markdown tables of what the shipped models weigh most for each of `words`.
fn weights_table(
    lexicon: &Lexicon,
    words: &[String],
    top: usize,
    site: Option<&std::path::Path>,
) -> anyhow::Result<String> {
    use std::fmt::Write;
    let site = site.map(grounding_service::site::Site::open).transpose()?;
    let models = [ModelKind::Dcg, ModelKind::Adcg].map(|kind| {
        let reader = match &site {
            Some(site) => site.reader(kind)?,
            None => Reader::shipped(kind)?,
        };
        match reader {
            Reader::Learned(model) => Ok(model),
            Reader::Rules => anyhow::bail!("{} is not a learned model", kind.name()),
        }
    });
    let [dcg, adcg] = models;
    let (dcg, adcg) = (dcg?, adcg?);
    let mut out = String::new();
    for word in words {
        let wanted: Vec<String> = word.split_whitespace().map(str::to_lowercase).collect();
        let mut senses: Vec<&str> = lexicon
            .entries()
            .iter()
            .filter(|e| e.words == wanted)
            .map(|e| e.sense.as_str())
            .collect();
        senses.sort_unstable();
        senses.dedup();
        if senses.is_empty() {
            anyhow::bail!("{word:?} is not in the lexicon");
        }
        for sense in senses {
            let _ = writeln!(
                out,
                "## \"{word}\" (sense *{sense}*)\n\n| model | observation | weight |\n|---|---|---|"
            );
            for (name, model) in [("DCG", &dcg), ("ADCG", &adcg)] {
                let learned = grounding_service::model::explain::learned(model, sense);
                let shown: Vec<_> = learned
                    .iter()
                    .filter(|l| l.weight > 0.0)
                    .take(top)
                    .collect();
                if shown.is_empty() {
                    let _ = writeln!(out, "| {name} | (no positive weight) | |");
                }
                for l in shown {
                    let _ = writeln!(
                        out,
                        "| {name} | {}{} | {:+.2} |",
                        l.observation.name,
                        if l.observation.of_landmark {
                            " (landmark)"
                        } else {
                            ""
                        },
                        l.weight
                    );
                }
            }
            let _ = writeln!(out);
        }
    }
    Ok(out)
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

fn main() -> anyhow::Result<()> {
    tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .thread_stack_size(grounding_service::GROUNDING_STACK_BYTES)
        .build()?
        .block_on(run_cli())
}

async fn run_cli() -> anyhow::Result<()> {
    fleet_net::logging::init();
    let cli = Cli::parse();
    let lexicon = load_lexicon(&cli.lexicon, &cli.lexicon_extra)?;
    let serve = Command::Serve {
        model: Model::Adcg,
        table_capacity: grounding_service::grounder::TABLE_CAPACITY,
        site: None,
    };
    match cli.command.unwrap_or(serve) {
        Command::Serve {
            model,
            table_capacity,
            site,
        } => {
            let capacity = std::num::NonZeroUsize::new(table_capacity)
                .context("--table-capacity must be at least 1")?;
            let grounder =
                grounder_at(lexicon, model, site.as_deref())?.with_table_capacity(capacity);
            let config = GroundingConfig {
                keys: cli.net.keys(),
                grounder: Arc::new(grounder),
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
            model,
            explain,
            site,
            utterances,
        } => {
            let scenario = scenario::Scenario::load(&scenario)?;
            let grounder = grounder_at(lexicon, model, site.as_deref())?;
            let lines = grounding_service::ground_cli::ground_utterances(
                &grounder,
                &scenario,
                robot.as_deref(),
                &speaker,
                &utterances,
            )?;
            for (line, utterance) in lines.iter().zip(&utterances) {
                println!("{line}");
                if explain {
                    for phrase in grounding_service::ground_cli::explain(
                        &grounder,
                        &scenario,
                        robot.as_deref(),
                        &speaker,
                        utterance,
                    ) {
                        eprintln!("  {phrase}");
                    }
                }
            }
        }
        Command::Eval {
            corpus: dir,
            splits,
            fractions,
            seed,
            out,
            show,
            phrasings,
            scenarios,
        } => {
            let (worlds, examples) = corpus::format::read_dir(&dir)?;
            let parser = parser_with(lexicon)?;
            let phrasings = match &phrasings {
                Some(path) => grounding_service::eval::phrasing::read(path)?,
                None => grounding_service::eval::phrasing::parse(
                    "data/corpus/held-out-phrasings.toml",
                    grounding_service::eval::phrasing::SHIPPED,
                )?,
            };
            if fractions.iter().any(|f| !(0.0 < *f && *f < 1.0)) {
                anyhow::bail!("--fractions must lie strictly between 0 and 1");
            }
            let last = fractions.last().copied().unwrap_or(0.8);
            if let Some(show) = show {
                for kind in [ModelKind::Adcg, ModelKind::Dcg] {
                    println!("{}:", kind.name());
                    for (text, diffs) in grounding_service::eval::failures(
                        kind, &parser, &worlds, &examples, last, seed, show,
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
                return Ok(());
            }
            let results = grounding_service::eval::run_all(
                &parser,
                &worlds,
                &examples,
                &fractions,
                splits,
                seed,
                |done, total, r| {
                    let width = 30;
                    let filled = done * width / total.max(1);
                    eprint!(
                        "\r[{}{}] {done}/{total} {} {:.0} % split {}: root {:.1} %, complete {:.1} %, trained in {:.1} s   ",
                        "#".repeat(filled),
                        ".".repeat(width - filled),
                        r.kind.name(),
                        100.0 * r.fraction,
                        r.split + 1,
                        100.0 * r.root_accuracy(),
                        100.0 * r.complete_accuracy(),
                        r.train_seconds
                    );
                },
            )?;
            eprintln!();
            let sections =
                more_sections(&parser, &worlds, &examples, &phrasings, &scenarios, seed)?;
            let command =
                format!("cargo run --release -p grounding-service -- eval --splits {splits}");
            std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
            let (accuracy_svg, space_svg) = grounding_service::report::plots(&results);
            let write = |name: &str, text: &str| {
                let path = out.join(name);
                std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))
            };
            write(
                "grounding-eval.md",
                &grounding_service::report::markdown(&results, &sections, splits, &command),
            )?;
            write("grounding-accuracy.svg", &accuracy_svg)?;
            write("grounding-search-space.svg", &space_svg)?;
            println!(
                "report written to {}",
                out.join("grounding-eval.md").display()
            );
        }
        Command::Train {
            corpus: dir,
            out,
            seed,
            with_dialogue,
        } => {
            let (mut worlds, mut examples) = corpus::format::read_dir(&dir)?;
            if let Some(site) = &with_dialogue {
                let learned = grounding_service::site::Site::open(site)?.examples()?;
                println!(
                    "{} examples from the dialogue at {}",
                    learned.len(),
                    site.display()
                );
                corpus::dialogue::fold_in(&mut worlds, &mut examples, &learned);
            }
            let parser = parser_with(lexicon)?;
            let all: Vec<&corpus::Example> = examples.iter().collect();
            std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
            for kind in [ModelKind::Adcg, ModelKind::Dcg] {
                let started = std::time::Instant::now();
                let (model, stats) =
                    grounding_service::model::train(kind, &parser, &worlds, &all, seed)?;
                let path = out.join(format!("{}.model", kind.name()));
                std::fs::write(&path, model.to_bytes()?)
                    .with_context(|| format!("writing {}", path.display()))?;
                println!(
                    "{}: {} instructions ({} on a realigned parse, {} skipped), {} factors, {} L-BFGS iterations, {:.1} s -> {}",
                    kind.name(),
                    stats.instructions,
                    stats.realigned,
                    stats.parse_mismatches,
                    stats.factors,
                    stats.iterations,
                    started.elapsed().as_secs_f64(),
                    path.display()
                );
            }
        }
        Command::Check {
            file,
            set,
            report,
            scenarios,
            model,
        } => {
            let (name, text) = match (&file, set) {
                (Some(path), _) => (
                    path.display().to_string(),
                    std::fs::read_to_string(path)
                        .with_context(|| format!("reading {}", path.display()))?,
                ),
                (None, Set::Handwritten) => (
                    "data/handwritten.toml".into(),
                    grounding_service::handwritten::DEFAULT_SET.to_string(),
                ),
                (None, Set::Operators) => (
                    "data/operators.toml".into(),
                    grounding_service::handwritten::OPERATORS_SET.to_string(),
                ),
                (None, Set::Constructs) => (
                    "data/constructs.toml".into(),
                    grounding_service::handwritten::CONSTRUCTS_SET.to_string(),
                ),
            };
            let cases = grounding_service::handwritten::parse(&text)?;
            let reader = model.reader()?;
            let started = std::time::Instant::now();
            let checked = grounding_service::handwritten::check(
                &parser_with(lexicon)?,
                &reader,
                &cases,
                &scenarios,
            )?;
            let elapsed = started.elapsed();
            let right = checked.iter().filter(|c| c.ok()).count();
            for c in checked.iter().filter(|c| !c.ok()) {
                println!(
                    "wrong: {:?}: expected {:?}, got {:?}",
                    c.said, c.expected, c.got
                );
            }
            for (category, ok, total) in grounding_service::handwritten::by_category(&checked) {
                println!(
                    "  {category}: {ok} of {total} ({:.0} %)",
                    100.0 * ok as f64 / total.max(1) as f64
                );
            }
            println!(
                "{right} of {} instructions of {name} grounded right ({:.1} %)",
                checked.len(),
                100.0 * right as f64 / checked.len().max(1) as f64
            );
            if let grounding_service::grounder::Reader::Learned(_) = reader {
                let (learned, reasons) = grounding_service::handwritten::model_share(&checked);
                println!(
                    "{learned} of {} read wholly by the model; rules decided:",
                    checked.len()
                );
                for (reason, n) in reasons {
                    println!("  {n:4}  {reason}");
                }
            }
            if let Some(path) = report {
                let command = format!(
                    "cargo run --release -p grounding-service -- check --set {} --model {} --report {}",
                    match set {
                        Set::Handwritten => "handwritten",
                        Set::Operators => "operators",
                        Set::Constructs => "constructs",
                    },
                    reader.name(),
                    path.display()
                );
                let text =
                    grounding_service::handwritten::markdown(&name, &checked, &command, elapsed);
                std::fs::write(&path, text)
                    .with_context(|| format!("writing {}", path.display()))?;
                println!("report written to {}", path.display());
            }
        }
        Command::Weights {
            words,
            top,
            report,
            site,
        } => {
            let text = weights_table(&lexicon, &words, top, site.as_deref())?;
            print!("{text}");
            if let Some(path) = report {
                let command = format!(
                    "cargo run --release -p grounding-service -- weights --top {top} --report {}",
                    path.display()
                );
                let doc = format!(
                    "# What the learned models learned words mean\n\nProduced by `{command}`. The DCG and ADCG see no rule's choice: each candidate referent is observed from the robot (its rank from the left, from the right, by distance, from the centre; its lateral and range fifth among the things it is compared with; how many those are) and, for a prepositional phrase, from its landmark (which side of it, which half-plane and rank by distance there, where along the segment between two landmarks). Every word of an object phrase is crossed with every observation (`grounding-service/src/model/geometry.rs`, `features.rs`), and L-BFGS on the annotated corpus sets the weights. Below, for each word (by its lexicon sense), the observations the shipped models weigh most in object phrases (*landmark* marks an observation relative to the phrase's landmark). A sense with no weights was not in the training corpus as a word that picks a thing out.\n\n{text}"
                );
                std::fs::write(&path, doc)
                    .with_context(|| format!("writing {}", path.display()))?;
                println!("report written to {}", path.display());
            }
        }
        Command::Annotate {
            worlds,
            instructions,
            out,
        } => {
            use grounding_service::annotator::{self, Annotated, Written};
            use grounding_service::corpus::format::read_lines;
            let open = |path: &PathBuf| {
                std::fs::File::open(path)
                    .map(std::io::BufReader::new)
                    .with_context(|| format!("reading {}", path.display()))
            };
            let worlds: Vec<corpus::CorpusWorld> =
                read_lines(&worlds.display().to_string(), open(&worlds)?)?;
            let written: Vec<Written> =
                read_lines(&instructions.display().to_string(), open(&instructions)?)?;
            let done: Vec<Annotated> = if out.exists() {
                read_lines(&out.display().to_string(), open(&out)?)?
            } else {
                Vec::new()
            };
            let mut file = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&out)
                .with_context(|| format!("opening {}", out.display()))?;
            let session = annotator::run(
                &parser_with(lexicon)?,
                &worlds,
                &written,
                &done,
                &mut std::io::stdin().lock(),
                &mut std::io::stderr(),
                &mut file,
            )?;
            println!(
                "{} annotated ({} with a phrase corrected), {} skipped, {} already in {}",
                session.annotated,
                session.with_corrections,
                session.skipped,
                session.already,
                out.display()
            );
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
