//! The lexicon data file (`data/lexicon.toml`): words and multi-word phrases, each with a
//! part-of-speech tag (a preterminal of the grammar) and a sense (what it means).

use std::collections::BTreeMap;

use serde::Deserialize;

/// The lexicon shipped with the service.
pub const DEFAULT_LEXICON: &str = include_str!("../data/lexicon.toml");

#[derive(Debug, thiserror::Error)]
#[error("lexicon {file}: {message}")]
pub struct LexiconError {
    pub file: String,
    pub message: String,
}

/// One reading of a word or phrase.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Entry {
    /// The words, lower case.
    pub words: Vec<String>,
    /// Part-of-speech tag, e.g. `NN`, `VB`, `JJS`.
    pub tag: String,
    /// What it means, e.g. the object class `barrel`, the action `navigate`, `leftmost`.
    pub sense: String,
}

#[derive(Debug, Deserialize)]
struct File {
    #[serde(default)]
    ignore: Vec<String>,
    /// Properties that hold exactly when the other does not: `full = "empty"`.
    #[serde(default)]
    antonyms: BTreeMap<String, String>,
    #[serde(flatten)]
    tags: BTreeMap<String, BTreeMap<String, Vec<String>>>,
}

#[derive(Debug, Clone)]
pub struct Lexicon {
    entries: Vec<Entry>,
    ignore: Vec<String>,
    /// Both ways round.
    antonyms: BTreeMap<String, String>,
    /// Each property the world model keeps (`full`), by its opposite (`empty`).
    canonical: BTreeMap<String, String>,
    /// Longest phrase, in words.
    longest: usize,
}

impl Lexicon {
    pub fn parse(file: &str, text: &str) -> Result<Lexicon, LexiconError> {
        let parsed: File = toml::from_str(text).map_err(|e| LexiconError {
            file: file.into(),
            message: e.to_string(),
        })?;
        let mut entries = Vec::new();
        for (tag, senses) in parsed.tags {
            for (sense, phrases) in senses {
                for phrase in phrases {
                    let words: Vec<String> =
                        phrase.split_whitespace().map(str::to_lowercase).collect();
                    if words.is_empty() {
                        return Err(LexiconError {
                            file: file.into(),
                            message: format!("{tag}.{sense}: an empty phrase"),
                        });
                    }
                    entries.push(Entry {
                        words,
                        tag: tag.clone(),
                        sense: sense.clone(),
                    });
                }
            }
        }
        let longest = entries.iter().map(|e| e.words.len()).max().unwrap_or(1);
        let mut antonyms = BTreeMap::new();
        let mut canonical = BTreeMap::new();
        for (a, b) in parsed.antonyms {
            antonyms.insert(b.clone(), a.clone());
            canonical.insert(b.clone(), a.clone());
            antonyms.insert(a, b);
        }
        Ok(Lexicon {
            entries,
            ignore: parsed.ignore,
            antonyms,
            canonical,
            longest,
        })
    }

    pub fn shipped() -> Lexicon {
        // The shipped lexicon is checked by a unit test, so parsing it cannot fail at run time.
        #[allow(clippy::expect_used)]
        Lexicon::parse("data/lexicon.toml", DEFAULT_LEXICON).expect("shipped lexicon parses")
    }

    /// A copy with `names` (waypoint labels, robot names) added as proper nouns.
    pub fn with_names<'a>(&self, names: impl IntoIterator<Item = &'a str>) -> Lexicon {
        let mut lex = self.clone();
        for name in names {
            let words: Vec<String> = crate::tokens::tokenize(name);
            if words.is_empty() {
                continue;
            }
            lex.longest = lex.longest.max(words.len());
            lex.entries.push(Entry {
                sense: words.join(" "),
                words,
                tag: "NNP".into(),
            });
        }
        lex
    }

    pub fn is_ignored(&self, word: &str) -> bool {
        self.ignore.iter().any(|w| w == word)
    }

    pub fn longest_phrase(&self) -> usize {
        self.longest
    }

    /// Every reading of exactly these words.
    pub fn lookup(&self, words: &[String]) -> impl Iterator<Item = &Entry> {
        self.entries.iter().filter(move |e| e.words == words)
    }

    /// Whether any entry starts with these words (so a longer phrase may still match).
    pub fn knows(&self, words: &[String]) -> bool {
        self.lookup(words).next().is_some()
    }

    /// Every single word the lexicon knows, for spelling correction.
    pub fn vocabulary(&self) -> impl Iterator<Item = &str> {
        self.entries
            .iter()
            .flat_map(|e| e.words.iter().map(String::as_str))
            .chain(self.ignore.iter().map(String::as_str))
    }

    /// The sense of a word read with `tag`, if any.
    pub fn sense(&self, word: &str, tag: &str) -> Option<&str> {
        self.entries
            .iter()
            .find(|e| e.tag == tag && e.words.len() == 1 && e.words[0] == word)
            .map(|e| e.sense.as_str())
    }

    /// The first phrase naming `sense` with `tag` ("pelican-case", "NN" → "pelican case").
    pub fn word_for(&self, sense: &str, tag: &str) -> Option<String> {
        self.entries
            .iter()
            .find(|e| e.tag == tag && e.sense == sense)
            .map(|e| e.words.join(" "))
    }

    /// The property that holds when `property` does not, for those that come in pairs.
    pub fn antonym(&self, property: &str) -> Option<&str> {
        self.antonyms.get(property).map(String::as_str)
    }

    /// A boolean property as the world model keeps it: "empty" holding is "full" not
    /// holding (the first of each antonym pair in the lexicon file is the one kept).
    pub fn canonical(&self, property: &str, holds: bool) -> (String, bool) {
        match self.canonical.get(property) {
            Some(kept) => (kept.clone(), !holds),
            None => (property.to_string(), holds),
        }
    }

    pub fn entries(&self) -> &[Entry] {
        &self.entries
    }
}

/// Whether a noun sense names a class of things, not a side, a stand-in or a role ("the
/// left", "the left one", "your location", "your commander").
pub fn is_class_noun(sense: &str) -> bool {
    !matches!(
        sense,
        "left" | "right" | "middle" | "one" | "location" | "commander"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_lexicon_has_words_tags_and_senses() {
        let lex = Lexicon::shipped();
        let w = |s: &str| s.split(' ').map(str::to_string).collect::<Vec<_>>();
        let barrel: Vec<_> = lex.lookup(&w("barrel")).collect();
        assert_eq!(barrel[0].tag, "NN");
        assert_eq!(barrel[0].sense, "barrel");
        assert!(
            lex.lookup(&w("pelican case"))
                .any(|e| e.sense == "pelican-case")
        );
        assert!(lex.lookup(&w("left")).any(|e| e.tag == "JJ"));
        assert!(lex.lookup(&w("left")).any(|e| e.tag == "NN"));
        assert_eq!(lex.sense("drive", "VB"), Some("navigate"));
        assert_eq!(lex.word_for("gas-can", "NN").as_deref(), Some("gas can"));
        assert!(lex.is_ignored("please"));
        let named = lex.with_names(["alpha"]);
        assert!(named.lookup(&w("alpha")).any(|e| e.tag == "NNP"));
    }

    #[test]
    fn empty_phrases_are_refused() {
        assert!(Lexicon::parse("x", "[NN]\nbarrel = [\"\"]\n").is_err());
    }
}
