//! `grounding-service`: language grounding as its own process, and its offline tools. Here
//! the command line is parsed and each subcommand handed to its module in `cli/`.

mod cli;

use std::path::PathBuf;

use clap::{Parser, Subcommand};
use fleet_net::NetArgs;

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
    Serve(cli::serve::Args),
    /// Ground utterances in turn against a scenario's world (ground-truth poses), sharing
    /// dialogue context; prints one JSON object per utterance.
    Ground(cli::ground::Args),
    /// Evaluate the DCG and ADCG models (paper §5.1): train on 20 %…80 % of the corpus, test on
    /// the rest, several random splits each; write a markdown report with SVG plots.
    Eval(cli::eval::Args),
    /// Train the DCG and ADCG models on the whole corpus and write the model files.
    Train(cli::train::Args),
    /// Ground a hand-written test set and report how many come out right, by category.
    Check(cli::check::Args),
    /// What the shipped DCG and ADCG learned words mean: each word's observations with the
    /// strongest weights (docs/language-model.md).
    Weights(cli::weights::Args),
    /// Annotate instructions people wrote for corpus worlds, phrase by phrase: each phrase's
    /// grounding is proposed as the rules read it, and the person accepts or corrects it
    /// (docs/corpus.md, "Instructions people wrote").
    Annotate(cli::annotate::Args),
    /// Regenerate the annotated synthetic corpus (docs/corpus.md).
    Corpus(cli::corpus::Args),
}

/// No subcommand is `serve` with its defaults.
impl Default for Command {
    fn default() -> Self {
        Command::Serve(cli::serve::Args::default())
    }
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
    let lexicon = cli::load_lexicon(&cli.lexicon, &cli.lexicon_extra)?;
    match cli.command.unwrap_or_default() {
        Command::Serve(args) => cli::serve::run(args, lexicon, &cli.net).await,
        Command::Ground(args) => cli::ground::run(args, lexicon),
        Command::Eval(args) => cli::eval::run(args, lexicon),
        Command::Train(args) => cli::train::run(args, lexicon),
        Command::Check(args) => cli::check::run(args, lexicon),
        Command::Weights(args) => cli::weights::run(args, lexicon),
        Command::Annotate(args) => cli::annotate::run(args, lexicon),
        Command::Corpus(args) => cli::corpus::run(args, lexicon),
    }
}
