//! Parsing (paper §3.2.1): the grammar and lexicon data files, CKY with a beam, the N best
//! parse trees, and the split of an utterance into its imperative and declarative parts.
//!
//! - [`grammar`]: `data/grammar.cfg`, production rules with log-weights.
//! - [`words`]: normalisation, fillers, spelling correction, unknown words.
//! - [`cky`]: the chart parser.
//! - [`tree`]: parse trees and their bracketed form.

pub mod cky;
pub mod grammar;
pub mod tree;
pub mod words;

use crate::lexicon::Lexicon;
pub use grammar::{Grammar, GrammarError};
pub use tree::ParseTree;
pub use words::Words;

/// Utterances longer than this are refused rather than parsed (CKY is cubic in length).
pub const MAX_WORDS: usize = 40;
/// Utterances longer than this many bytes are refused before any other work: the fleet's
/// one bound on an utterance, which the hub and the console enforce where it enters.
pub const MAX_BYTES: usize = schemas::operator::MAX_UTTERANCE_BYTES;

/// The result of parsing one utterance.
#[derive(Debug, Clone, PartialEq)]
pub struct Parsed {
    pub words: Words,
    /// The best parses, best first; empty when nothing parsed.
    pub trees: Vec<ParseTree>,
    /// Set when the utterance had more than [`MAX_WORDS`] known words.
    pub too_long: bool,
}

#[derive(Debug, Clone)]
pub struct Parser {
    pub grammar: Grammar,
    pub lexicon: Lexicon,
    /// Derivations kept per symbol and span.
    pub beam: usize,
    /// Parses returned.
    pub n_best: usize,
}

impl Parser {
    pub fn new(grammar: Grammar, lexicon: Lexicon) -> Self {
        Self {
            grammar,
            lexicon,
            beam: 6,
            n_best: 5,
        }
    }

    /// The shipped grammar and lexicon.
    pub fn shipped() -> Result<Parser, GrammarError> {
        let lexicon = Lexicon::shipped();
        let tags: Vec<String> = tags_of(&lexicon);
        let grammar = Grammar::parse(
            "data/grammar.cfg",
            grammar::DEFAULT_GRAMMAR,
            tags.iter().map(String::as_str),
        )?;
        Ok(Parser::new(grammar, lexicon))
    }

    /// Parses `text`; `names` are proper nouns known in this world (waypoint labels, robots).
    pub fn parse(&self, text: &str, names: &[&str]) -> Parsed {
        if text.len() > MAX_BYTES {
            return Parsed {
                words: Words::default(),
                trees: Vec::new(),
                too_long: true,
            };
        }
        // Twice the words the parser takes, fillers and all, is too long before any
        // spelling correction is tried on them.
        if crate::tokens::tokenize(text).len() > 2 * MAX_WORDS {
            return Parsed {
                words: Words::default(),
                trees: Vec::new(),
                too_long: true,
            };
        }
        let names: Vec<Vec<String>> = names
            .iter()
            .map(|n| crate::tokens::tokenize(n))
            .filter(|n| !n.is_empty())
            .collect();
        let words = words::prepare(text, &self.lexicon, &names);
        if words.words.len() > MAX_WORDS {
            return Parsed {
                words,
                trees: Vec::new(),
                too_long: true,
            };
        }
        let trees = cky::parse(
            &self.grammar,
            &self.lexicon,
            &names,
            &words.words,
            self.beam,
            self.n_best,
        );
        Parsed {
            words,
            trees,
            too_long: false,
        }
    }
}

impl Parser {
    /// The best parse of `text`, simplified, if any.
    pub fn best(&self, text: &str, names: &[&str]) -> Option<ParseTree> {
        self.parse(text, names)
            .trees
            .first()
            .map(ParseTree::simplified)
    }
}

/// Every tag the lexicon uses, plus `NNP` for names added at run time.
pub fn tags_of(lexicon: &Lexicon) -> Vec<String> {
    let mut tags: Vec<String> = lexicon.entries().iter().map(|e| e.tag.clone()).collect();
    tags.push("NNP".into());
    tags.sort();
    tags.dedup();
    tags
}

#[cfg(test)]
mod tests {
    use super::*;

    fn best(text: &str) -> String {
        let p = Parser::shipped().expect("shipped grammar");
        let parsed = p.parse(text, &["alpha", "bravo"]);
        parsed
            .trees
            .first()
            .map(ParseTree::bracketed)
            .unwrap_or_else(|| format!("no parse of {text:?}: {parsed:?}"))
    }

    #[test]
    fn the_papers_examples_parse_as_in_figure_4() {
        assert_eq!(
            best("drive to the leftmost barrel"),
            "(VP (VB drive) (PP (TO to) (NP (DT the) (JJS leftmost) (NN barrel))))"
        );
        assert_eq!(
            best("go behind the barrel on the left"),
            "(VP (VB go) (PP (IN behind) (NP (NP (DT the) (NN barrel)) (PP (IN on) (NP (DT the) (NN left))))))"
        );
    }

    #[test]
    fn commands_declaratives_answers_and_sequences_parse() {
        for text in [
            "report",
            "follow me",
            "go to waypoint alpha",
            "drive to the second barrel from the left",
            "navigate to the pelican case on the right and then report",
            "instead navigate to waypoint bravo",
            "after that navigate to the barrel",
            "go to the case but first go to the gascan",
            "go covertly",
            "drive quickly to the cone",
            "pick up the gas can",
            "the barrel on the left is empty",
            "your location is waypoint alpha",
            "I am your commander",
            "the far cone",
            "the left one",
            "push the two barrels",
            "go in front of the case",
            "move to the left of the barrel",
            "inspect the empty barrel",
        ] {
            let p = Parser::shipped()
                .expect("shipped grammar")
                .parse(text, &["alpha", "bravo"]);
            assert!(!p.trees.is_empty(), "no parse of {text:?}: {:?}", p.words);
        }
    }

    #[test]
    fn n_best_parses_come_best_first() {
        let p = Parser::shipped()
            .expect("shipped grammar")
            .parse("go behind the barrel on the left", &[]);
        assert!(
            p.trees.len() >= 2,
            "the PP attaches to the barrel or to the verb"
        );
        assert!(p.trees.windows(2).all(|w| w[0].score >= w[1].score));
    }

    #[test]
    fn bad_input_gets_a_clear_result() {
        let p = Parser::shipped().expect("shipped grammar");
        assert!(p.parse("", &[]).trees.is_empty());
        let noise = p.parse("xq zzkv plorb", &[]);
        assert!(noise.trees.is_empty());
        assert_eq!(noise.words.unknown, ["xq", "zzkv", "plorb"]);
        let long = "the ".repeat(3000);
        assert!(p.parse(&long, &[]).too_long);
        // Within the byte bound but more than twice the words: refused before any word is
        // looked at (no spelling correction, nothing named back).
        let many = "drvie ".repeat(2 * MAX_WORDS + 1);
        assert!(many.len() <= MAX_BYTES);
        let parsed = p.parse(&many, &[]);
        assert!(parsed.too_long);
        assert_eq!(parsed.words, Words::default());
    }
}
