//! From raw text to the words the parser reads: normalisation, fillers dropped, every other
//! word accounted for.
//!
//! Nothing is set aside silently. A word the lexicon covers is read; a number is read as a
//! number; a filler on the lexicon's short list ("please", "okay", "now") is dropped. Any
//! other word is either
//! - a real English word the lexicon does not know ("salt", "fridge"): not understood, and
//!   never read as a known word it happens to resemble;
//! - a typing error close to a known function word ("teh", "ot"): read as that word;
//! - a typing error close to a known content word ("drom", "barel", "alpah"): asked about,
//!   never acted on until the operator says yes;
//! - nothing close to anything known: not understood.

use crate::lexicon::{Lexicon, is_english_word};
use crate::tokens::tokenize;
use std::collections::HashMap;

/// The words of an utterance, ready for parsing.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Words {
    /// What the parser reads: fillers dropped, function words' typing errors mended.
    pub words: Vec<String>,
    /// Words not understood: unknown to the lexicon and no typing error of a known word.
    pub unknown: Vec<String>,
    /// `(as typed, as read)` for mended typing errors of function words.
    pub corrected: Vec<(String, String)>,
    /// `(as typed, as it may have been meant)` for content words to ask about; `words`
    /// holds them as meant, so the reading is ready if the operator says yes.
    pub asked: Vec<(String, String)>,
}

/// How far a typed word may be from a lexicon word to be read as it: one edit for words of
/// four or five letters, two for longer ones; a shorter word only as a swap of two letters
/// ("ot", "teh", "cna"). A content word is only asked about, never acted on, and a real
/// English word is never read as another, so a generous reach costs a question at most.
fn max_edits(len: usize) -> usize {
    match len {
        0..=5 => 1,
        _ => 2,
    }
}

/// Whether `a` is `b` with two neighbouring letters swapped.
fn is_swap(a: &str, b: &str) -> bool {
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    if a.len() != b.len() {
        return false;
    }
    let diff: Vec<usize> = (0..a.len()).filter(|&i| a[i] != b[i]).collect();
    matches!(diff.as_slice(), [i, j] if *j == i + 1 && a[*i] == b[*j] && a[*j] == b[*i])
}

/// Whether a word is read as a number (digits, or a decimal).
pub fn is_number(word: &str) -> bool {
    word.chars().next().is_some_and(|c| c.is_ascii_digit()) && word.parse::<f64>().is_ok()
}

/// Tags whose words carry no content of their own: a typing error of one is mended without
/// asking.
fn is_function_reading(tag: &str, sense: &str) -> bool {
    match tag {
        "DT" | "TO" | "CC" | "PRP" | "PRPS" | "WDT" | "POL" | "POLT" => true,
        "IN" => matches!(sense, "of" | "from" | "at" | "on" | "in"),
        _ => false,
    }
}

/// The known word a typing error most likely stands for, and whether it is a function word.
fn closest<'a>(
    word: &str,
    lexicon: &'a Lexicon,
    names: &'a [Vec<String>],
) -> Option<(&'a str, bool)> {
    let len = word.chars().count();
    let limit = max_edits(len);
    // Among equally close words: one of the fleet's own (hand-written or a name) before one
    // from WordNet, then one that starts alike, then the first in order.
    let mut best: Option<((usize, bool, bool), &str)> = None;
    for (v, named) in lexicon
        .vocabulary()
        .map(|v| (v, false))
        .chain(names.iter().flatten().map(|n| (n.as_str(), true)))
    {
        // The edit distance is at least the difference in length (and a short word is
        // mended only by a swap, of the same length): most of the vocabulary is ruled out
        // before any distance is computed.
        let v_len = v.chars().count();
        if v_len < 2 || v_len.abs_diff(len) > limit || (len <= 3 && v_len != len) {
            continue;
        }
        if v.chars().any(|c| c.is_ascii_digit()) {
            continue;
        }
        let d = strsim::damerau_levenshtein(word, v);
        if d == 0 || d > limit || (len <= 3 && !is_swap(word, v)) {
            continue;
        }
        let generated = !named && lexicon.only_generated(v);
        let same_start = word.chars().next() == v.chars().next();
        let rank = (d, generated, !same_start);
        if best.is_none_or(|(b, bv)| (rank, v) < (b, bv)) {
            best = Some((rank, v));
        }
    }
    let (_, v) = best?;
    let single = [v.to_string()];
    let readings: Vec<_> = lexicon.lookup(&single).collect();
    let function = lexicon.is_ignored(v)
        || (!readings.is_empty()
            && readings
                .iter()
                .all(|e| is_function_reading(&e.tag, &e.sense)));
    Some((v, function))
}

/// The most distinct unknown words of one utterance that are looked up as typing errors.
pub const MAX_GUESSED_WORDS: usize = 8;

pub fn prepare(text: &str, lexicon: &Lexicon, names: &[Vec<String>]) -> Words {
    let mut out = Words::default();
    let mut all = tokenize(text);
    // Chat shorthand is read as what it stands for, and said so ("u" as "you").
    for word in &mut all {
        if let Some(full) = lexicon.shorthand(word) {
            out.corrected.push((word.clone(), full.to_string()));
            *word = full.to_string();
        }
    }
    // A filler is dropped unless a phrase reads it ("so" of "would you be so kind as to").
    let in_phrase = lexicon.phrase_coverage(&all, names);
    let tokens: Vec<String> = all
        .into_iter()
        .zip(in_phrase)
        .filter(|(w, phrase)| *phrase || !lexicon.is_ignored(w))
        .map(|(w, _)| w)
        .collect();
    let covered = lexicon.coverage(&tokens, names);
    // First the typing errors, read as the known words they are closest to; then whatever
    // is still not covered where it stands is not understood ("pelican" of "pelican csae" is
    // covered once "csae" is read as "case").
    let mut read: Vec<(String, Option<(String, bool)>)> = Vec::with_capacity(tokens.len());
    let mut guessed: HashMap<String, Option<(String, bool)>> = HashMap::new();
    for (word, covered) in tokens.into_iter().zip(covered) {
        if covered || is_number(&word) || is_english_word(&word) {
            read.push((word, None));
            continue;
        }
        // Each distinct word is looked up once, and only the first few: a sentence of more
        // typing errors than that is not worth mending (and each lookup scans the
        // vocabulary), so the rest are simply not understood.
        let guess = match guessed.get(&word) {
            Some(guess) => guess.clone(),
            None if guessed.len() < MAX_GUESSED_WORDS => {
                let guess =
                    closest(&word, lexicon, names).map(|(v, function)| (v.to_string(), function));
                guessed.insert(word.clone(), guess.clone());
                guess
            }
            None => None,
        };
        read.push((word, guess));
    }
    let words: Vec<String> = read
        .iter()
        .map(|(w, guess)| guess.as_ref().map_or_else(|| w.clone(), |(v, _)| v.clone()))
        .collect();
    let covered = lexicon.coverage(&words, names);
    let mut kept = Vec::with_capacity(words.len());
    for ((typed, guess), (word, covered)) in read.into_iter().zip(words.into_iter().zip(covered)) {
        if !covered && !is_number(&word) && !lexicon.is_ignored(&word) {
            out.unknown.push(typed);
            continue;
        }
        match guess {
            Some((read, true)) => {
                out.corrected.push((typed, read.clone()));
                if !lexicon.is_ignored(&read) {
                    kept.push(read);
                }
            }
            Some((read, false)) => {
                out.asked.push((typed, read.clone()));
                kept.push(read);
            }
            None => kept.push(word),
        }
    }
    out.words = kept;
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn prep(text: &str) -> Words {
        prepare(text, &Lexicon::shipped(), &[])
    }

    #[test]
    fn only_the_first_few_distinct_unknown_words_are_looked_up() {
        // Each lookup scans the vocabulary: a sentence of garbage must not cost one per word.
        let typos = [
            "drvie", "barel", "conne", "folow", "cratte", "buildng", "waypiont", "reprot",
            "barrrel",
        ];
        assert!(typos.len() > MAX_GUESSED_WORDS);
        let w = prep(&typos.join(" "));
        assert_eq!(
            w.asked.len() + w.corrected.len(),
            MAX_GUESSED_WORDS,
            "{w:?}"
        );
        assert_eq!(w.unknown, vec![typos[MAX_GUESSED_WORDS].to_string()]);
        // A word said again is read the same way, and costs no second lookup.
        let again = prep("barel barel barel");
        assert_eq!(again.asked.len(), 3, "{again:?}");
    }

    #[test]
    fn content_words_that_look_mistyped_are_asked_about() {
        let w = prep("Please drvie to the barel, flarb!");
        assert_eq!(w.words, ["drive", "to", "the", "barrel"]);
        assert_eq!(w.unknown, ["flarb"]);
        assert_eq!(
            w.asked,
            [
                ("drvie".to_string(), "drive".to_string()),
                ("barel".to_string(), "barrel".to_string())
            ]
        );
        assert!(w.corrected.is_empty());
        let names = vec![vec!["alpha".to_string()]];
        let w = prepare("go to waypoint alpah", &Lexicon::shipped(), &names);
        assert_eq!(w.words, ["go", "to", "waypoint", "alpha"]);
        assert_eq!(w.asked, [("alpah".to_string(), "alpha".to_string())]);
        assert_eq!(prep(""), Words::default());
    }

    #[test]
    fn chat_shorthand_is_read_as_the_word_it_stands_for() {
        let w = prep("can u go to ur left");
        assert_eq!(w.words, ["can", "you", "go", "to", "your", "left"]);
        assert_eq!(w.corrected.len(), 2, "{w:?}");
        assert!(w.unknown.is_empty() && w.asked.is_empty(), "{w:?}");
    }

    #[test]
    fn function_words_that_look_mistyped_are_read_through() {
        let w = prep("go ot teh cone");
        assert_eq!(w.words, ["go", "to", "the", "cone"]);
        assert!(w.asked.is_empty() && w.unknown.is_empty(), "{w:?}");
        assert_eq!(w.corrected.len(), 2);
    }

    #[test]
    fn real_words_are_never_read_as_other_words() {
        for (text, word) in [
            ("go to the salt", "salt"),
            ("pick up the cake", "cake"),
            ("go to the fridge", "fridge"),
        ] {
            let w = prep(text);
            assert_eq!(w.unknown, [word], "{text}: {w:?}");
            assert!(w.asked.is_empty(), "{text}: {w:?}");
        }
    }

    #[test]
    fn a_word_known_only_inside_a_phrase_is_not_understood_alone() {
        let w = prep("can you drive to the cone");
        assert!(w.unknown.is_empty(), "{w:?}");
        // "gas" of "gas can", "pelican" of "pelican case": known only inside their phrase.
        for (text, word) in [("go to the gas", "gas"), ("go to the pelican", "pelican")] {
            let w = prep(text);
            assert_eq!(w.unknown, [word], "{text}: {w:?}");
        }
        let w = prep("zork you drive to the cone");
        assert_eq!(w.unknown, ["zork"], "{w:?}");
    }

    #[test]
    fn numbers_are_read() {
        let w = prep("move forward 2.5 m");
        assert!(w.words.contains(&"2.5".to_string()), "{w:?}");
        assert!(w.unknown.is_empty(), "{w:?}");
    }
}
