//! The annotated synthetic corpus (paper §4: instructions, parse trees, worlds and the true
//! symbols of every phrase): its file format, its generator, annotations carried onto a
//! different parse, and the examples operators' answers annotate.

pub mod align;
pub mod dialogue;
pub mod format;
pub mod generate;

pub use format::{CorpusObject, CorpusWorld, Example};
pub use generate::{GeneratorConfig, generate};
