//! Annotations carried onto a different parse. A corpus instruction stores the tree it was
//! annotated on; when today's grammar reads the sentence differently (a grammar change, a
//! hand-written instruction annotated on another reading), the phrases both trees share (same
//! label over the same words) keep their annotations and the rest go unsupervised, instead of
//! the whole instruction being dropped from training.

use thiserror::Error;

use crate::parse::ParseTree;

#[derive(Debug, Error, PartialEq)]
pub enum BracketError {
    #[error("bracketed parse: {what} at token {at}")]
    Malformed { what: &'static str, at: usize },
}

/// A phrase of a tree: its label and the words it covers, `start..end`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Span {
    pub label: String,
    pub start: usize,
    pub end: usize,
}

fn tokens(text: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, c) in text.char_indices() {
        let boundary = c == '(' || c == ')' || c.is_whitespace();
        if boundary {
            if let Some(s) = start.take() {
                out.push(&text[s..i]);
            }
            if c == '(' || c == ')' {
                out.push(&text[i..i + 1]);
            }
        } else if start.is_none() {
            start = Some(i);
        }
    }
    if let Some(s) = start {
        out.push(&text[s..]);
    }
    out
}

/// The phrases of a bracketed parse (`ParseTree::bracketed`'s form), in pre-order.
pub fn read_spans(text: &str) -> Result<Vec<Span>, BracketError> {
    let tokens = tokens(text);
    let mut out = Vec::new();
    let mut at = 0;
    let mut word = 0;
    node(&tokens, &mut at, &mut word, &mut out)?;
    if at != tokens.len() {
        return Err(BracketError::Malformed {
            what: "text after the tree",
            at,
        });
    }
    Ok(out)
}

/// One `(LABEL words… children…)` from `tokens[*at]`; `word` counts words read so far.
fn node(
    tokens: &[&str],
    at: &mut usize,
    word: &mut usize,
    out: &mut Vec<Span>,
) -> Result<(), BracketError> {
    if tokens.get(*at) != Some(&"(") {
        return Err(BracketError::Malformed {
            what: "expected '('",
            at: *at,
        });
    }
    let label = match tokens.get(*at + 1) {
        Some(&l) if l != "(" && l != ")" => l,
        _ => {
            return Err(BracketError::Malformed {
                what: "expected a label",
                at: *at + 1,
            });
        }
    };
    *at += 2;
    let me = out.len();
    out.push(Span {
        label: label.to_string(),
        start: *word,
        end: *word,
    });
    loop {
        match tokens.get(*at) {
            Some(&")") => {
                *at += 1;
                break;
            }
            Some(&"(") => node(tokens, at, word, out)?,
            Some(_) => {
                *word += 1;
                *at += 1;
            }
            None => {
                return Err(BracketError::Malformed {
                    what: "unclosed '('",
                    at: *at,
                });
            }
        }
    }
    out[me].end = *word;
    Ok(())
}

/// For each phrase of `tree` in pre-order, the pre-order position of the phrase of `stored`
/// with the same label over the same words, if there is one.
pub fn align(tree: &ParseTree, stored: &str) -> Result<Vec<Option<usize>>, BracketError> {
    let stored = read_spans(stored)?;
    let mine = read_spans(&tree.bracketed())?;
    Ok(mine
        .iter()
        .map(|span| stored.iter().position(|s| s == span))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spans_count_words_of_multiword_leaves() {
        let spans = read_spans("(VP (VB pick up) (NP (DT the) (NN cone)))").expect("reads");
        let got: Vec<(&str, usize, usize)> = spans
            .iter()
            .map(|s| (s.label.as_str(), s.start, s.end))
            .collect();
        assert_eq!(
            got,
            [
                ("VP", 0, 4),
                ("VB", 0, 2),
                ("NP", 2, 4),
                ("DT", 2, 3),
                ("NN", 3, 4)
            ]
        );
    }

    #[test]
    fn a_malformed_parse_says_where() {
        assert_eq!(
            read_spans("(VP (VB go)"),
            Err(BracketError::Malformed {
                what: "unclosed '('",
                at: 6
            })
        );
        assert!(read_spans("VP go").is_err());
        assert!(read_spans("(VP go) (NP x)").is_err());
        assert!(read_spans("(").is_err());
    }

    /// Two readings of one sentence share the phrases over the same words: the verb, the
    /// determiner and nouns, but not the noun phrase one of them attaches differently.
    #[test]
    fn shared_phrases_align_and_the_others_do_not() {
        let parser = crate::parse::Parser::shipped().expect("the shipped grammar");
        let tree = parser
            .best("go to the barrel near the cone", &[])
            .expect("parses");
        let mine = read_spans(&tree.bracketed()).expect("reads");
        // The same words with the prepositional phrase attached to the verb instead.
        let stored = "(VP (VB go) (PP (TO to) (NP (DT the) (NN barrel))) (PP (IN near) (NP (DT the) (NN cone))))";
        let alignment = align(&tree, stored).expect("aligns");
        assert_eq!(alignment.len(), mine.len());
        let mut nodes = Vec::new();
        crate::model::loglinear::preorder(&tree, &mut nodes);
        assert_eq!(alignment.len(), nodes.len());
        assert_eq!(
            alignment[0],
            Some(0),
            "the whole sentence: {}",
            tree.bracketed()
        );
        let stored_spans = read_spans(stored).expect("reads");
        for (k, a) in alignment.iter().enumerate() {
            match a {
                Some(i) => assert_eq!(stored_spans[*i], mine[k]),
                None => assert!(!stored_spans.contains(&mine[k])),
            }
        }
        assert!(
            alignment.iter().any(Option::is_none),
            "{}",
            tree.bracketed()
        );
        assert!(alignment.iter().filter(|a| a.is_some()).count() >= 6);
    }
}
