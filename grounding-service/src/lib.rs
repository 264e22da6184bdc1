//! Language grounding (paper §3.2): an utterance, the world model's snapshot, the addressed
//! robot and the dialogue context become grounded action symbols, a question, or a clear
//! "not understood".
//!
//! # Layout
//! - [`tokens`]: normalisation (case and punctuation do not matter; contractions spelt out).
//! - [`lexicon`]: the word data files: `data/lexicon.toml` (by hand), `data/lexicon-wordnet.toml`
//!   (generated from WordNet), a site's extra files; and the English word list that tells an
//!   unknown word from a typing error.
//! - [`parse`]: the grammar data file `data/grammar.cfg` and the CKY parser with a beam.
//! - [`semantics`]: the symbol space, the grounding world, and the compositional interpreter
//!   that annotates the corpus.
//! - [`corpus`]: the annotated synthetic corpus: format and seeded generator.
//! - [`grounder`]: the [`Grounder`] seam and [`ParseGrounder`]: CKY parse, then meaning read
//!   by the learned ADCG/DCG model (the default) or by the compositional interpreter.
//! - [`dialogue`]: how an exchange changes an operator's dialogue context (the hub's and the
//!   `ground` command's).
//! - [`scenario_world`]: a scenario's world with ground-truth poses and scenario ids, for the
//!   `ground` command and evaluations.
//! - [`ground_cli`], [`handwritten`], [`eval`], [`report`], [`annotator`]: the offline tools
//!   (`ground`, `check`, `eval`, `annotate`).
//! - [`site`]: a site's own learning: the examples its operators' answers annotated, and the
//!   models retrained with them.
//! - [`service`]: [`service::run`], grounding over Zenoh (`grounding/ground`).
//!
//! # Features
//! - `tools` (default): the offline tools and the `grounding-service` binary: corpus
//!   generation, training, evaluation and its report, the hand-written checks, annotation and
//!   `ground` against a scenario. A dependent that only grounds and serves (the hub) turns
//!   default features off and links none of it, nor argmin, rand or the scenario format.

#[cfg(feature = "tools")]
pub mod annotator;
pub mod corpus;
pub mod dialogue;
#[cfg(feature = "tools")]
pub mod eval;
pub mod generation;
#[cfg(feature = "tools")]
pub mod ground_cli;
pub mod grounder;
#[cfg(feature = "tools")]
pub mod handwritten;
pub mod lexicon;
pub mod model;
pub mod parse;
#[cfg(feature = "tools")]
pub mod report;
#[cfg(feature = "tools")]
pub mod scenario_world;
pub mod semantics;
pub mod service;
pub mod site;
pub mod tokens;

pub use grounder::{Grounder, ParseGrounder, Reader};

/// The stack a thread that grounds utterances needs: the parse and its reading recurse over
/// the tree, and a debug build's frames are large. Every runtime that hosts grounding (the
/// service, the hub) gives its workers this much; the robustness tests run on it.
pub const GROUNDING_STACK_BYTES: usize = 16 * 1024 * 1024;
pub use service::{GroundingConfig, run};
