//! Meaning (paper §3.2.2): the symbolic representation, the world as grounding sees it, and
//! the compositional interpretation of parse trees that annotates the corpus.
//!
//! - [`symbols`]: [`symbols::Symbol`] and its parts (relations, actions, modifiers, sequencing).
//! - [`world`]: [`world::GroundingWorld`], things seen from the addressed robot.
//! - [`interpret`]: [`interpret::Interpreter`], the meaning of a tree: commands, facts,
//!   answers, negations, questions; [`reference`](mod@reference) what its noun phrases refer to;
//!   [`question`] what its questions ask.
//! - [`annotate`]: the symbols each phrase expresses, the corpus's labels.

pub mod annotate;
pub mod interpret;
pub mod question;
pub mod reference;
pub mod symbols;
pub mod world;
