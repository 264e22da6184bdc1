//! The lexicon: words and multi-word phrases, each with a part-of-speech tag (a preterminal of
//! the grammar) and a sense (what it means), from data files.
//!
//! - `data/lexicon.toml`, written by hand: the fleet's own words, the grammar's function
//!   words, the fillers that carry no meaning.
//! - `data/lexicon-wordnet.toml`, generated from WordNet by `scripts/wordnet-lexicon`: the
//!   other words people use for the same things ("drum", "pylon", "rubble", "head over"),
//!   plurals and -ing forms. A hand entry is preferred where both read a span.
//! - Any number of extra files a site adds (`--lexicon-extra`), in the same format.
//!
//! `data/english-words.txt` (also generated from WordNet) tells a real English word the
//! lexicon does not know from a typing error, so "salt" is never read as "halt".

use std::collections::{BTreeMap, HashMap, HashSet};
use std::sync::OnceLock;

use serde::Deserialize;

/// The hand-written lexicon shipped with the service.
pub const DEFAULT_LEXICON: &str = include_str!("../data/lexicon.toml");
/// The words generated from WordNet, shipped with the service.
pub const WORDNET_LEXICON: &str = include_str!("../data/lexicon-wordnet.toml");
/// English words, one a line, for telling unknown words from typing errors.
const ENGLISH_WORDS: &str = include_str!("../data/english-words.txt");

#[derive(Debug, thiserror::Error)]
#[error("lexicon {file}: {message}")]
pub struct LexiconError {
    pub file: String,
    pub message: String,
}

/// Where an entry comes from: a hand-written reading wins over a generated one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Origin {
    Hand,
    Site,
    WordNet,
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
    pub origin: Origin,
}

#[derive(Debug, Deserialize)]
struct File {
    #[serde(default)]
    ignore: Vec<String>,
    /// Properties that hold exactly when the other does not: `full = "empty"`.
    #[serde(default)]
    antonyms: BTreeMap<String, String>,
    /// Words written short, as in a chat, by the word they stand for: `u = "you"`.
    #[serde(default)]
    shorthand: BTreeMap<String, String>,
    /// Words with which a speaker corrects themselves mid-sentence ("no wait", "I mean").
    #[serde(default)]
    repair: Vec<String>,
    #[serde(flatten)]
    tags: BTreeMap<String, BTreeMap<String, Vec<String>>>,
}

/// Tags a generated file may use for what the grammar reads under another tag: an -ing form
/// is read as its verb ("would you mind driving", "before going to …").
fn grammar_tag(tag: &str) -> &str {
    match tag {
        "VBG" => "VB",
        other => other,
    }
}

/// A sentence the speaker corrected mid-way: what came before the marker, what after.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Repair<'t> {
    pub before: &'t str,
    pub after: &'t str,
    /// The marker has no other reading ("sorry", "I mean", "actually"), unlike "no" or
    /// "wait": the correction is read first, not only when the sentence does not read.
    pub only_a_marker: bool,
}

#[derive(Debug, Clone)]
pub struct Lexicon {
    entries: Vec<Entry>,
    /// Entry indices by their words.
    by_words: HashMap<Vec<String>, Vec<usize>>,
    /// Every single word of any entry or filler, sorted, for spelling correction.
    vocabulary: Vec<String>,
    /// The words of `vocabulary` that only generated entries use.
    generated_only: HashSet<String>,
    ignore: Vec<String>,
    /// Chat shorthand, read as the word it stands for.
    shorthand: BTreeMap<String, String>,
    /// Self-repair markers, as words, longest first.
    repair: Vec<Vec<String>>,
    /// Both ways round.
    antonyms: BTreeMap<String, String>,
    /// Each property the world model keeps (`full`), by its opposite (`empty`).
    canonical: BTreeMap<String, String>,
    /// Longest phrase, in words.
    longest: usize,
}

impl Lexicon {
    /// The entries of one file.
    pub fn parse(file: &str, text: &str) -> Result<Lexicon, LexiconError> {
        let mut lex = Lexicon::empty();
        lex.add(file, text, Origin::Hand)?;
        Ok(lex)
    }

    fn empty() -> Lexicon {
        Lexicon {
            entries: Vec::new(),
            by_words: HashMap::new(),
            vocabulary: Vec::new(),
            generated_only: HashSet::new(),
            ignore: Vec::new(),
            shorthand: BTreeMap::new(),
            repair: Vec::new(),
            antonyms: BTreeMap::new(),
            canonical: BTreeMap::new(),
            longest: 1,
        }
    }

    /// Adds the entries of `text` (a lexicon file) to this lexicon.
    pub fn add(&mut self, file: &str, text: &str, origin: Origin) -> Result<(), LexiconError> {
        let parsed: File = toml::from_str(text).map_err(|e| LexiconError {
            file: file.into(),
            message: e.to_string(),
        })?;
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
                    self.entries.push(Entry {
                        words,
                        tag: grammar_tag(&tag).to_string(),
                        sense: sense.clone(),
                        origin,
                    });
                }
            }
        }
        self.ignore.extend(parsed.ignore);
        for (short, word) in parsed.shorthand {
            if word.split_whitespace().count() != 1 {
                return Err(LexiconError {
                    file: file.into(),
                    message: format!("shorthand.{short}: {word:?} is not one word"),
                });
            }
            self.shorthand
                .insert(short.to_lowercase(), word.to_lowercase());
        }
        for marker in parsed.repair {
            let words = crate::tokens::tokenize(&marker);
            if words.is_empty() {
                return Err(LexiconError {
                    file: file.into(),
                    message: format!("repair: {marker:?} has no words"),
                });
            }
            self.repair.push(words);
        }
        self.repair.sort_by_key(|w| std::cmp::Reverse(w.len()));
        for (a, b) in parsed.antonyms {
            self.antonyms.insert(b.clone(), a.clone());
            self.canonical.insert(b.clone(), a.clone());
            self.antonyms.insert(a, b);
        }
        self.reindex();
        Ok(())
    }

    /// Adds a site's extra file (`--lexicon-extra`).
    pub fn add_extra(&mut self, file: &str, text: &str) -> Result<(), LexiconError> {
        self.add(file, text, Origin::Site)
    }

    fn reindex(&mut self) {
        // One reading of a span per tag and sense: the first origin that gives it.
        self.entries.sort_by_key(|e| e.origin);
        let mut seen = HashSet::new();
        self.entries
            .retain(|e| seen.insert((e.words.clone(), e.tag.clone(), e.sense.clone())));
        self.by_words.clear();
        for (k, e) in self.entries.iter().enumerate() {
            self.by_words.entry(e.words.clone()).or_default().push(k);
        }
        self.longest = self
            .entries
            .iter()
            .map(|e| e.words.len())
            .max()
            .unwrap_or(1);
        let mut vocabulary: Vec<String> = self
            .entries
            .iter()
            .flat_map(|e| e.words.iter().cloned())
            .chain(self.ignore.iter().cloned())
            .collect();
        vocabulary.sort();
        vocabulary.dedup();
        let own: HashSet<&str> = self
            .entries
            .iter()
            .filter(|e| e.origin != Origin::WordNet)
            .flat_map(|e| e.words.iter().map(String::as_str))
            .chain(self.ignore.iter().map(String::as_str))
            .collect();
        self.generated_only = vocabulary
            .iter()
            .filter(|w| !own.contains(w.as_str()))
            .cloned()
            .collect();
        self.vocabulary = vocabulary;
    }

    /// The hand-written lexicon and the words generated from WordNet.
    pub fn shipped() -> Lexicon {
        // Both shipped files are checked by a unit test, so parsing cannot fail at run time.
        #[allow(clippy::expect_used)]
        let mut lex =
            Lexicon::parse("data/lexicon.toml", DEFAULT_LEXICON).expect("shipped lexicon parses");
        #[allow(clippy::expect_used)]
        lex.add(
            "data/lexicon-wordnet.toml",
            WORDNET_LEXICON,
            Origin::WordNet,
        )
        .expect("generated lexicon parses");
        lex
    }

    /// A copy with `names` (waypoint labels, robot names) added as proper nouns.
    pub fn with_names<'a>(&self, names: impl IntoIterator<Item = &'a str>) -> Lexicon {
        let mut lex = self.clone();
        for name in names {
            let words: Vec<String> = crate::tokens::tokenize(name);
            if words.is_empty() {
                continue;
            }
            lex.entries.push(Entry {
                sense: words.join(" "),
                words,
                tag: "NNP".into(),
                origin: Origin::Site,
            });
        }
        lex.reindex();
        lex
    }

    /// Where the speaker corrects themselves: "go to the cone, no wait, the barrel" →
    /// `("go to the cone", "the barrel")`. Only a marker after a pause mark (`,` `;` `-` `...`)
    /// counts, so "wait there" or "no matter" inside a sentence are read as ever; the last
    /// one wins.
    pub fn split_repair<'t>(&self, text: &'t str) -> Option<Repair<'t>> {
        let mut best: Option<(usize, usize, bool)> = None;
        for (at, c) in text.char_indices() {
            if !matches!(c, ',' | ';' | '-' | '.' | '\u{2014}' | '\u{2013}') || at == 0 {
                continue;
            }
            let after = &text[at + c.len_utf8()..];
            let rest = after.trim_start_matches(|c: char| c.is_whitespace() || ".,-".contains(c));
            let words = crate::tokens::tokenize(rest);
            let Some(marker) = self.repair.iter().find(|m| words.starts_with(m)) else {
                continue;
            };
            // Past the marker's words, in `rest`: skip as many words as the marker has.
            let mut end = text.len() - rest.len();
            for _ in 0..marker.len() {
                let tail = &text[end..];
                let skip = tail
                    .find(|c: char| c.is_whitespace() || ",;.".contains(c))
                    .unwrap_or(tail.len());
                end += skip;
                let tail = &text[end..];
                end += tail.len()
                    - tail
                        .trim_start_matches(|c: char| c.is_whitespace() || ",;.-".contains(c))
                        .len();
            }
            if end < text.len() && best.is_none_or(|(b, _, _)| at > b) {
                // "sorry", "I mean": a word the lexicon does not read otherwise; "no wait" is
                // all words with readings of their own.
                let only_a_marker = marker.iter().any(|w| {
                    self.is_ignored(w) || self.lookup(std::slice::from_ref(w)).next().is_none()
                });
                best = Some((at, end, only_a_marker));
            }
        }
        let (at, end, only_a_marker) = best?;
        let pause = |c: char| c.is_whitespace() || ",;.-\u{2014}\u{2013}".contains(c);
        let (before, after) = (text[..at].trim_end_matches(pause), text[end..].trim());
        (!before.is_empty() && !after.is_empty()).then_some(Repair {
            before,
            after,
            only_a_marker,
        })
    }

    /// The word a chat shorthand stands for ("u" → "you").
    pub fn shorthand(&self, word: &str) -> Option<&str> {
        self.shorthand.get(word).map(String::as_str)
    }

    pub fn is_ignored(&self, word: &str) -> bool {
        self.ignore.iter().any(|w| w == word)
    }

    pub fn longest_phrase(&self) -> usize {
        self.longest
    }

    /// Every reading of exactly these words, hand-written ones first.
    pub fn lookup(&self, words: &[String]) -> impl Iterator<Item = &Entry> {
        self.by_words
            .get(words)
            .into_iter()
            .flatten()
            .map(|&k| &self.entries[k])
    }

    /// Whether any entry reads exactly these words.
    pub fn knows(&self, words: &[String]) -> bool {
        self.by_words.contains_key(words)
    }

    /// Which of `words` some entry (or a name in `names`) covers where they stand: a word
    /// that only appears inside a phrase ("can" of "gas can") is covered only where the
    /// whole phrase is said.
    pub fn coverage(&self, words: &[String], names: &[Vec<String>]) -> Vec<bool> {
        let longest = self
            .longest
            .max(names.iter().map(Vec::len).max().unwrap_or(1));
        let mut covered = vec![false; words.len()];
        for i in 0..words.len() {
            for len in 1..=longest.min(words.len() - i) {
                let span = &words[i..i + len];
                if self.knows(span) || names.iter().any(|n| n.as_slice() == span) {
                    covered[i..i + len].iter_mut().for_each(|c| *c = true);
                }
            }
        }
        covered
    }

    /// Which of `words` a phrase of two words or more covers where they stand.
    pub fn phrase_coverage(&self, words: &[String], names: &[Vec<String>]) -> Vec<bool> {
        let longest = self
            .longest
            .max(names.iter().map(Vec::len).max().unwrap_or(1));
        let mut covered = vec![false; words.len()];
        for i in 0..words.len() {
            for len in 2..=longest.min(words.len() - i) {
                let span = &words[i..i + len];
                if self.knows(span) || names.iter().any(|n| n.as_slice() == span) {
                    covered[i..i + len].iter_mut().for_each(|c| *c = true);
                }
            }
        }
        covered
    }

    /// Whether every entry `word` appears in was generated from WordNet (none hand-written).
    pub fn only_generated(&self, word: &str) -> bool {
        self.generated_only.contains(word)
    }

    /// Every single word the lexicon knows, sorted, for spelling correction.
    pub fn vocabulary(&self) -> impl Iterator<Item = &str> {
        self.vocabulary.iter().map(String::as_str)
    }

    /// The sense of a word read with `tag`, if any.
    pub fn sense(&self, word: &str, tag: &str) -> Option<&str> {
        self.lookup(&[word.to_string()])
            .find(|e| e.tag == tag)
            .map(|e| e.sense.as_str())
    }

    /// The first phrase naming `sense` with `tag` ("pelican-case", "NN" → "pelican case"),
    /// a hand-written one if there is.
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
        "left"
            | "right"
            | "middle"
            | "one"
            | "location"
            | "commander"
            | "mission"
            | "thing"
            | "place"
            | "other"
    )
}

fn english_words() -> &'static HashSet<&'static str> {
    static WORDS: OnceLock<HashSet<&'static str>> = OnceLock::new();
    WORDS.get_or_init(|| ENGLISH_WORDS.lines().map(str::trim).collect())
}

/// Whether `word` is an English word (in WordNet, as itself or inflected): a word the lexicon
/// does not know but that is no typing error, so it is never read as a known one.
pub fn is_english_word(word: &str) -> bool {
    let words = english_words();
    if words.contains(word) {
        return true;
    }
    // Regular inflections, as WordNet's morphy strips them.
    const ENDINGS: &[(&str, &str)] = &[
        ("ies", "y"),
        ("es", ""),
        ("es", "e"),
        ("s", ""),
        ("ed", ""),
        ("ed", "e"),
        ("ing", ""),
        ("ing", "e"),
        ("er", ""),
        ("er", "e"),
        ("est", ""),
        ("est", "e"),
    ];
    ENDINGS.iter().any(|(ending, base)| {
        // "gass" is no plural of "gas": a noun in -ss takes -es.
        if *ending == "s" && word.ends_with("ss") {
            return false;
        }
        word.strip_suffix(ending).is_some_and(|stem| {
            stem.len() >= 2 && {
                let base = format!("{stem}{base}");
                words.contains(base.as_str())
            }
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn w(s: &str) -> Vec<String> {
        s.split(' ').map(str::to_string).collect()
    }

    #[test]
    fn the_shipped_lexicon_has_words_tags_and_senses() {
        let lex = Lexicon::shipped();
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
    fn a_word_inside_a_phrase_is_covered_only_with_the_phrase() {
        let lex = Lexicon::shipped();
        assert_eq!(
            lex.coverage(&w("go to the gas can"), &[]),
            [true, true, true, true, true]
        );
        let cov = lex.coverage(&w("go to the zork can"), &[]);
        assert!(!cov[3], "zork");
        let names = vec![w("waypoint zulu")];
        assert!(lex.coverage(&w("go to waypoint zulu"), &names)[3]);
    }

    #[test]
    fn an_extra_file_adds_to_the_shipped_words() {
        let mut lex = Lexicon::shipped();
        lex.add_extra(
            "site.toml",
            "[NN]\nfridge = [\"fridge\", \"refrigerator\"]\n",
        )
        .expect("parses");
        assert_eq!(lex.sense("fridge", "NN"), Some("fridge"));
        assert_eq!(
            lex.sense("barrel", "NN"),
            Some("barrel"),
            "the shipped words stay"
        );
        let err = lex.add_extra("site.toml", "[NN\n").expect_err("broken");
        assert!(err.to_string().contains("site.toml"), "{err}");
        assert!(err.to_string().contains("line 1"), "{err}");
    }

    #[test]
    fn empty_phrases_are_refused() {
        assert!(Lexicon::parse("x", "[NN]\nbarrel = [\"\"]\n").is_err());
    }

    #[test]
    fn a_correction_after_a_pause_is_split_where_it_is() {
        let lex = Lexicon::shipped();
        fn split<'t>(lex: &Lexicon, t: &'t str) -> Option<(&'t str, &'t str, bool)> {
            lex.split_repair(t)
                .map(|r| (r.before, r.after, r.only_a_marker))
        }
        assert_eq!(
            split(&lex, "go to the cone, no wait, the barrel"),
            Some(("go to the cone", "the barrel", false))
        );
        assert_eq!(
            split(&lex, "go behind the cone... I mean the drum"),
            Some(("go behind the cone", "the drum", true))
        );
        assert_eq!(
            split(&lex, "go to the cone - sorry, push it"),
            Some(("go to the cone", "push it", true))
        );
        // No pause before it, nothing after it, or nothing before it: no correction.
        assert_eq!(split(&lex, "go to the cone no wait the barrel"), None);
        assert_eq!(split(&lex, "go to the cone, sorry"), None);
        assert_eq!(split(&lex, "sorry, go to the cone"), None);
        assert_eq!(split(&lex, "move 2.5 meters"), None);
    }
}
