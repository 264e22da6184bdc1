//! `train`: the DCG and ADCG on the whole corpus, and on a site's dialogue if asked, to model
//! files.

use std::path::PathBuf;

use anyhow::Context;
use grounding_service::corpus;
use grounding_service::lexicon::Lexicon;
use grounding_service::model::ModelKind;

use super::parser_with;

#[derive(Debug, clap::Args)]
pub struct Args {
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
}

pub fn run(args: Args, lexicon: Lexicon) -> anyhow::Result<()> {
    let Args {
        corpus: dir,
        out,
        seed,
        with_dialogue,
    } = args;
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
        let (model, stats) = grounding_service::model::train(kind, &parser, &worlds, &all, seed)?;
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
    Ok(())
}
