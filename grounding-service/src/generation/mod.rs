//! Language generation (paper §3.2.3–3.2.4): phrases generated from the parser's grammar and
//! lexicon, chosen by inverse semantics with the same learned model that grounds, and a
//! proactive lookup table of groundings shared by understanding and generation.
//!
//! - [`book`]: the phrase book, generated once per grammar.
//! - [`proactive`]: the lookup table of phrase groundings, with per-dependency validity.
//! - [`describe`]: inverse semantics: identifying phrases and corrections.

pub mod book;
pub mod describe;
pub mod proactive;
