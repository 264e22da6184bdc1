//! `ground`: utterances in turn against a scenario's true world, one JSON object each.

use std::path::PathBuf;

use grounding_service::lexicon::Lexicon;

use super::{Model, grounder_at};

#[derive(Debug, clap::Args)]
pub struct Args {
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
}

pub fn run(args: Args, lexicon: Lexicon) -> anyhow::Result<()> {
    let Args {
        scenario,
        robot,
        speaker,
        model,
        explain,
        site,
        utterances,
    } = args;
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
    Ok(())
}
