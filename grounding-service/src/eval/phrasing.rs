//! The phrasing-held-out split: whole word choices and constructions kept out of training
//! ("nearest" only in testing, "closest" in training; "the barrel on the left" only in testing,
//! "the left barrel" in training), so the report says how far a model reaches beyond the
//! phrasing it saw. The held-out phrasings are data (`data/corpus/held-out-phrasings.toml`).

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::accuracy;
use crate::corpus::{CorpusWorld, Example};
use crate::model::loglinear::ModelError;
use crate::model::{ModelKind, train};
use crate::parse::Parser;

/// The shipped held-out phrasings.
pub const SHIPPED: &str = include_str!("../../data/corpus/held-out-phrasings.toml");

/// One phrasing kept out of training.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Phrasing {
    /// What is held out, as the report names it.
    pub name: String,
    /// What training sees instead, as the report names it.
    pub seen: String,
    /// An instruction is held out when it says any of these (whole words, lower case).
    pub phrases: Vec<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    phrasing: Vec<Phrasing>,
}

#[derive(Debug, thiserror::Error)]
pub enum PhrasingError {
    #[error("reading {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{origin}: {source}")]
    Format {
        origin: String,
        source: toml::de::Error,
    },
    #[error("{origin}: phrasing {name:?} holds out nothing (an empty phrase list or phrase)")]
    Empty { origin: String, name: String },
}

/// Reads held-out phrasings from `path`.
pub fn read(path: &Path) -> Result<Vec<Phrasing>, PhrasingError> {
    let text = std::fs::read_to_string(path).map_err(|source| PhrasingError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&path.display().to_string(), &text)
}

/// Parses held-out phrasings; `origin` names the text in errors.
pub fn parse(origin: &str, text: &str) -> Result<Vec<Phrasing>, PhrasingError> {
    let file: File = toml::from_str(text).map_err(|source| PhrasingError::Format {
        origin: origin.to_string(),
        source,
    })?;
    for p in &file.phrasing {
        if p.phrases.is_empty() || p.phrases.iter().any(|w| w.trim().is_empty()) {
            return Err(PhrasingError::Empty {
                origin: origin.to_string(),
                name: p.name.clone(),
            });
        }
    }
    Ok(file.phrasing)
}

/// Whether `text` says `phrase` as whole words, ignoring case.
pub fn says(text: &str, phrase: &str) -> bool {
    let words: Vec<String> = text
        .split(|c: char| !c.is_alphanumeric() && c != '\'')
        .filter(|w| !w.is_empty())
        .map(str::to_lowercase)
        .collect();
    let wanted: Vec<String> = phrase.split_whitespace().map(str::to_lowercase).collect();
    !wanted.is_empty() && words.windows(wanted.len()).any(|w| w == wanted.as_slice())
}

impl Phrasing {
    /// Whether `text` uses this phrasing.
    pub fn in_text(&self, text: &str) -> bool {
        self.phrases.iter().any(|p| says(text, p))
    }
}

/// How one model did on one held-out phrasing (`name` "all held out" for their union).
#[derive(Debug, Clone, PartialEq)]
pub struct PhrasingResult {
    pub kind: ModelKind,
    pub name: String,
    pub seen: String,
    /// Held-out instructions with this phrasing.
    pub held_out: usize,
    /// Of them, those today's parser reads as annotated (the others cannot be scored).
    pub tested: usize,
    pub root: f64,
    pub complete: f64,
}

/// Trains each model on the instructions that use none of `phrasings` and tests it on those
/// that use each. Returns the results and how many instructions training had.
pub fn phrasing_split(
    parser: &Parser,
    worlds: &[CorpusWorld],
    examples: &[Example],
    phrasings: &[Phrasing],
    seed: u64,
) -> Result<(Vec<PhrasingResult>, usize), ModelError> {
    let held = |ex: &Example| phrasings.iter().any(|p| p.in_text(&ex.text));
    let training: Vec<&Example> = examples.iter().filter(|ex| !held(ex)).collect();
    let mut out = Vec::new();
    for kind in [ModelKind::Adcg, ModelKind::Dcg] {
        let (model, _) = train(kind, parser, worlds, &training, seed)?;
        let score = |name: &str, seen: &str, chosen: Vec<&Example>| {
            let a = accuracy(&model, parser, worlds, &chosen);
            PhrasingResult {
                kind,
                name: name.to_string(),
                seen: seen.to_string(),
                held_out: chosen.len(),
                tested: a.tested,
                root: a.root,
                complete: a.complete,
            }
        };
        for p in phrasings {
            let chosen = examples.iter().filter(|ex| p.in_text(&ex.text)).collect();
            out.push(score(&p.name, &p.seen, chosen));
        }
        out.push(score(
            "all held out",
            "",
            examples.iter().filter(|ex| held(ex)).collect(),
        ));
    }
    Ok((out, training.len()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_phrase_is_matched_as_whole_words_only() {
        assert!(says("Go to the barrel on the left.", "on the left"));
        assert!(says("go to the NEAREST cone", "nearest"));
        assert!(!says("go to the leftmost barrel", "left"));
        assert!(!says("go to the left barrel", "on the left"));
        assert!(!says("anything", ""));
    }

    #[test]
    fn the_shipped_phrasings_parse_and_a_bad_file_names_its_line() {
        let shipped = parse("shipped", SHIPPED).expect("the shipped phrasings parse");
        assert!(shipped.len() >= 3);
        let err = parse(
            "bad.toml",
            "[[phrasing]]\nname = \"x\"\nseen = \"y\"\nwords = []\n",
        )
        .expect_err("an unknown field");
        assert!(err.to_string().contains("line 4"), "{err}");
        let err = parse(
            "e.toml",
            "[[phrasing]]\nname = \"x\"\nseen = \"y\"\nphrases = []\n",
        )
        .expect_err("nothing held out");
        assert!(err.to_string().contains("\"x\""), "{err}");
    }
}
