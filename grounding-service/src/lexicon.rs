//! The lexicon data file: which words name which classes, verbs and spatial relations.

use std::collections::BTreeMap;

use serde::Deserialize;

/// The lexicon shipped with the service (`data/lexicon.toml`).
pub const DEFAULT_LEXICON: &str = include_str!("../data/lexicon.toml");

#[derive(Debug, thiserror::Error)]
#[error("lexicon {file}: {message}")]
pub struct LexiconError {
    pub file: String,
    pub message: String,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lexicon {
    pub function_words: Vec<String>,
    pub verbs: BTreeMap<String, Vec<String>>,
    pub classes: BTreeMap<String, Vec<String>>,
    pub spatial: BTreeMap<String, Vec<String>>,
    pub ordinals: BTreeMap<String, usize>,
}

impl Lexicon {
    pub fn parse(file: &str, text: &str) -> Result<Lexicon, LexiconError> {
        toml::from_str(text).map_err(|e| LexiconError {
            file: file.into(),
            message: e.to_string(),
        })
    }

    pub fn shipped() -> Lexicon {
        // The shipped lexicon is checked by a unit test, so parsing it cannot fail at run time.
        #[allow(clippy::expect_used)]
        Lexicon::parse("data/lexicon.toml", DEFAULT_LEXICON).expect("shipped lexicon parses")
    }

    pub fn verb(&self, word: &str) -> Option<&str> {
        self.verbs
            .iter()
            .find(|(_, ws)| ws.iter().any(|w| w == word))
            .map(|(v, _)| v.as_str())
    }

    pub fn spatial(&self, word: &str) -> Option<&str> {
        self.spatial
            .iter()
            .find(|(_, ws)| ws.iter().any(|w| w == word))
            .map(|(s, _)| s.as_str())
    }

    pub fn is_function_word(&self, word: &str) -> bool {
        self.function_words.iter().any(|w| w == word)
    }

    /// The longest class phrase starting at `tokens[0]`: (class, tokens used).
    pub fn class_at(&self, tokens: &[String]) -> Option<(&str, usize)> {
        let mut best: Option<(&str, usize)> = None;
        for (class, phrases) in &self.classes {
            for phrase in phrases {
                let words: Vec<&str> = phrase.split_whitespace().collect();
                let matches =
                    words.len() <= tokens.len() && words.iter().zip(tokens).all(|(w, t)| w == t);
                if matches && best.is_none_or(|(_, n)| words.len() > n) {
                    best = Some((class.as_str(), words.len()));
                }
            }
        }
        best
    }

    /// The word people use for a class ("pelican-case" → "pelican case").
    pub fn class_word<'a>(&'a self, class: &'a str) -> &'a str {
        self.classes
            .get(class)
            .and_then(|p| p.first())
            .map(String::as_str)
            .unwrap_or(class)
    }
}
