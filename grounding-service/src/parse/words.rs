//! From raw text to the words the parser reads: normalisation, fillers dropped, close
//! misspellings corrected, unknown words set aside and reported.

use crate::lexicon::Lexicon;
use crate::tokens::tokenize;

/// The words of an utterance, ready for parsing.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Words {
    pub words: Vec<String>,
    /// Words the lexicon does not know and that are too far from any it does.
    pub unknown: Vec<String>,
    /// `(as typed, as read)` for corrected misspellings.
    pub corrected: Vec<(String, String)>,
}

/// How far a typed word may be from a lexicon word to be read as it: one edit for words of
/// four letters or more, two for eight or more; shorter words must be exact.
fn max_edits(len: usize) -> usize {
    match len {
        0..=3 => 0,
        4..=7 => 1,
        _ => 2,
    }
}

pub fn prepare(text: &str, lexicon: &Lexicon, names: &[Vec<String>]) -> Words {
    let mut out = Words::default();
    let known = |w: &str| {
        lexicon.vocabulary().any(|v| v == w) || names.iter().any(|n| n.iter().any(|x| x == w))
    };
    for word in tokenize(text) {
        if lexicon.is_ignored(&word) {
            continue;
        }
        if known(&word) || word.chars().all(|c| c.is_ascii_digit()) {
            out.words.push(word);
            continue;
        }
        let limit = max_edits(word.chars().count());
        let best = lexicon
            .vocabulary()
            .chain(names.iter().flatten().map(String::as_str))
            .filter(|v| v.len() > 1)
            .map(|v| (strsim::damerau_levenshtein(&word, v), v))
            .filter(|(d, _)| *d <= limit)
            .min_by(|a, b| a.0.cmp(&b.0).then_with(|| a.1.cmp(b.1)));
        match best {
            Some((_, v)) => {
                out.corrected.push((word.clone(), v.to_string()));
                out.words.push(v.to_string());
            }
            None => out.unknown.push(word),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn misspellings_are_corrected_and_unknown_words_set_aside() {
        let lex = Lexicon::shipped();
        let w = prepare("Please drvie to the barel, flarb!", &lex, &[]);
        assert_eq!(w.words, ["drive", "to", "the", "barrel"]);
        assert_eq!(w.unknown, ["flarb"]);
        assert_eq!(
            w.corrected,
            [
                ("drvie".to_string(), "drive".to_string()),
                ("barel".to_string(), "barrel".to_string())
            ]
        );
        let names = vec![vec!["alpha".to_string()]];
        assert_eq!(
            prepare("go to waypoint alpah", &lex, &names).words,
            ["go", "to", "waypoint", "alpha"]
        );
        assert_eq!(prepare("", &lex, &[]), Words::default());
    }
}
