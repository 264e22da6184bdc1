//! Language grounding (paper §3.2): an utterance, the world model's snapshot, the addressed
//! robot and the dialogue context become grounded action symbols, a question, or a clear
//! "not understood".
//!
//! # Layout
//! - [`tokens`]: normalisation (case and punctuation do not matter).
//! - [`lexicon`]: the word data file `data/lexicon.toml` (tags and senses).
//! - [`parse`]: the grammar data file `data/grammar.cfg` and the CKY parser with a beam.
//! - [`semantics`]: the symbol space, the grounding world, and the compositional interpreter
//!   that annotates the corpus.
//! - [`corpus`]: the annotated synthetic corpus: format and seeded generator.
//! - [`grounder`]: the [`Grounder`] seam and [`ParseGrounder`]: CKY parse, then meaning read
//!   by the learned ADCG/DCG model (the default) or by the compositional interpreter.
//! - [`scenario_world`]: a scenario's world with ground-truth poses and scenario ids, for the
//!   `ground` command and evaluations.
//! - [`service`]: [`service::run`], grounding over Zenoh (`grounding/ground`).

pub mod corpus;
pub mod eval;
pub mod generation;
pub mod ground_cli;
pub mod grounder;
pub mod handwritten;
pub mod lexicon;
pub mod model;
pub mod parse;
pub mod report;
pub mod scenario_world;
pub mod semantics;
pub mod service;
pub mod tokens;

pub use grounder::{Grounder, ParseGrounder, Reader};
pub use service::{GroundingConfig, run};
