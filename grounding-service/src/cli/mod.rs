//! The `grounding-service` binary's subcommands, one module each, and what they share: the
//! model flag, the lexicon flags and the grammar over the lexicon they give. `main` parses the
//! command line and hands each subcommand its module's `run`.

use std::path::PathBuf;

use anyhow::Context;
use grounding_service::lexicon::Lexicon;
use grounding_service::model::ModelKind;
use grounding_service::{ParseGrounder, Reader};

pub mod annotate;
pub mod check;
pub mod corpus;
pub mod eval;
pub mod ground;
pub mod serve;
pub mod train;
pub mod weights;

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum Model {
    Adcg,
    Dcg,
    Rules,
}

impl Model {
    pub fn reader(self) -> anyhow::Result<Reader> {
        Ok(match self {
            Model::Adcg => Reader::shipped(ModelKind::Adcg)?,
            Model::Dcg => Reader::shipped(ModelKind::Dcg)?,
            Model::Rules => Reader::Rules,
        })
    }

    pub fn kind(self) -> Option<ModelKind> {
        match self {
            Model::Adcg => Some(ModelKind::Adcg),
            Model::Dcg => Some(ModelKind::Dcg),
            Model::Rules => None,
        }
    }
}

/// A grounder reading with `model`; with a site, its retrained model where it has one, and
/// recording what answers teach into it.
pub fn grounder_at(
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

pub fn load_lexicon(path: &Option<PathBuf>, extra: &[PathBuf]) -> anyhow::Result<Lexicon> {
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

/// The shipped grammar over `lexicon`.
pub fn parser_with(lexicon: Lexicon) -> anyhow::Result<grounding_service::parse::Parser> {
    let tags = grounding_service::parse::tags_of(&lexicon);
    let grammar = grounding_service::parse::Grammar::parse(
        "data/grammar.cfg",
        grounding_service::parse::grammar::DEFAULT_GRAMMAR,
        tags.iter().map(String::as_str),
    )?;
    Ok(grounding_service::parse::Parser::new(grammar, lexicon))
}
