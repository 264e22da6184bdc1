//! `eval`: the §5.1 evaluation of the DCG and ADCG and its report (docs/reports/grounding-eval.md).

use std::path::PathBuf;

use anyhow::Context;
use grounding_service::corpus;
use grounding_service::lexicon::Lexicon;
use grounding_service::model::ModelKind;

use super::{Model, parser_with};

#[derive(Debug, clap::Args)]
pub struct Args {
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
    #[arg(long, default_value = "docs/reports")]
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
}

pub fn run(args: Args, lexicon: Lexicon) -> anyhow::Result<()> {
    let Args {
        corpus: dir,
        splits,
        fractions,
        seed,
        out,
        show,
        phrasings,
        scenarios,
    } = args;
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
    let sections = more_sections(&parser, &worlds, &examples, &phrasings, &scenarios, seed)?;
    let command = format!("cargo run --release -p grounding-service -- eval --splits {splits}");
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
    Ok(())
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
