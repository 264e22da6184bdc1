//! Language generation (paper §3.2.4): phrases generated from the parser's grammar and
//! lexicon, chosen by inverse semantics with the same learned model that grounds, through the
//! proactive lookup table understanding shares ([`crate::model::proactive`]: the table holds
//! the model's beams, so it is the model's, below both).
//!
//! - [`book`]: the phrase book, generated once per grammar.
//! - [`describe`]: inverse semantics: identifying phrases and corrections.

pub mod book;
pub mod describe;
