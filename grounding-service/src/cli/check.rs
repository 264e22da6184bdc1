//! `check`: a hand-written test set grounded, and how many come out right, by category.

use std::path::PathBuf;

use anyhow::Context;
use grounding_service::lexicon::Lexicon;

use super::{Model, parser_with};

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum Set {
    Handwritten,
    Operators,
    /// data/constructs.toml: a case or two per construct, every one required right.
    Constructs,
}

#[derive(Debug, clap::Args)]
pub struct Args {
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
}

pub fn run(args: Args, lexicon: Lexicon) -> anyhow::Result<()> {
    let Args {
        file,
        set,
        report,
        scenarios,
        model,
    } = args;
    let (name, text) = match (&file, set) {
        (Some(path), _) => (
            path.display().to_string(),
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?,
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
    let checked =
        grounding_service::handwritten::check(&parser_with(lexicon)?, &reader, &cases, &scenarios)?;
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
        let text = grounding_service::handwritten::markdown(&name, &checked, &command, elapsed);
        std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
        println!("report written to {}", path.display());
    }
    Ok(())
}
