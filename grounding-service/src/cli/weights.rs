//! `weights`: what the learned models learned words mean, as tables (docs/language-model.md).

use std::path::PathBuf;

use anyhow::Context;
use grounding_service::Reader;
use grounding_service::lexicon::Lexicon;
use grounding_service::model::ModelKind;

#[derive(Debug, clap::Args)]
pub struct Args {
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
}

pub fn run(args: Args, lexicon: Lexicon) -> anyhow::Result<()> {
    let Args {
        words,
        top,
        report,
        site,
    } = args;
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
        std::fs::write(&path, doc).with_context(|| format!("writing {}", path.display()))?;
        println!("report written to {}", path.display());
    }
    Ok(())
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
