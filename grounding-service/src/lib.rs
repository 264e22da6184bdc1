//! Language grounding (paper §3.2): an utterance, the world model's snapshot, the addressed
//! robot and the dialogue context become grounded action symbols, a question, or a clear
//! "not understood".
//!
//! # Layout
//! The grounder and what it rests on, then the service; then the offline tools (feature
//! `tools`). The binary's subcommands are its own `src/cli/`, not part of the library.
//! - [`tokens`]: normalisation: case and punctuation do not matter, contractions spelt out.
//! - [`lexicon`]: the word data files (by hand, from WordNet, a site's) and the English words.
//! - [`parse`]: the grammar `data/grammar.cfg`, the CKY parser with a beam, the safety gate.
//! - [`semantics`]: the symbol space, the grounding world, the compositional interpreter.
//! - [`model`]: the learned DCG and ADCG: features, inference, the proactive table, reading.
//! - [`generation`]: the phrase book and inverse semantics: identifying phrases, corrections.
//! - [`corpus`]: the annotated corpus: format, generator, alignment, dialogue examples.
//! - [`grounder`]: the [`Grounder`] seam and [`ParseGrounder`]: parse, read, ask, answer.
//! - [`dialogue`]: how an exchange changes an operator's context (the hub's and `ground`'s).
//! - [`site`]: a site's own learning: the examples its answers annotated, its retrained models.
//! - [`service`]: [`service::run`], grounding over Zenoh (`grounding/ground`).
//! - [`scenario_world`]: a scenario's world, true poses and scenario ids (`ground`, `check`).
//! - [`ground_cli`]: the `ground` command: utterances in turn against a scenario; `--explain`.
//! - [`handwritten`]: the hand-written sets and `check` (`data/handwritten.toml` and others).
//! - [`eval`]: the §5.1 evaluation: splits, learning curve, phrasing split, permutation test.
//! - [`report`]: the evaluation's markdown report and SVG plots (`docs/reports/grounding-eval.md`).
//! - [`annotator`]: the `annotate` command: a person accepts or corrects each phrase's reading.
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
