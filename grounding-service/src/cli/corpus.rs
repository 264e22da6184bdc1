//! `corpus`: the annotated synthetic corpus regenerated (docs/corpus.md).

use std::path::PathBuf;

use anyhow::Context;
use grounding_service::corpus::{self, GeneratorConfig};
use grounding_service::lexicon::Lexicon;

use super::parser_with;

#[derive(Debug, clap::Args)]
pub struct Args {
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
}

pub fn run(args: Args, lexicon: Lexicon) -> anyhow::Result<()> {
    let Args {
        out,
        seed,
        worlds,
        per_world,
    } = args;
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
    Ok(())
}
