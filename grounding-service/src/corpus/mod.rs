//! The annotated synthetic corpus (paper §4: instructions, parse trees, worlds and the true
//! symbols of every phrase): its file format, its generator, annotations carried onto a
//! different parse, and the examples operators' answers annotate. The generator and the
//! alignment serve only the offline tools (feature `tools`); the grounder reads the format
//! and makes dialogue examples.

#[cfg(feature = "tools")]
pub mod align;
pub mod dialogue;
pub mod format;
#[cfg(feature = "tools")]
pub mod generate;

pub use format::{CorpusObject, CorpusWorld, Example};
#[cfg(feature = "tools")]
pub use generate::{GeneratorConfig, generate};
