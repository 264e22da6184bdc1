//! `annotate`: a person accepts or corrects each phrase's proposed grounding of instructions
//! people wrote.

use std::path::PathBuf;

use anyhow::Context;
use grounding_service::corpus;
use grounding_service::lexicon::Lexicon;

use super::parser_with;

#[derive(Debug, clap::Args)]
pub struct Args {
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
}

pub fn run(args: Args, lexicon: Lexicon) -> anyhow::Result<()> {
    let Args {
        worlds,
        instructions,
        out,
    } = args;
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
    Ok(())
}
