//! The learned grounding models of paper §3.2.2: the Distributed Correspondence Graph (DCG)
//! and its adaptive variant (ADCG). One binary correspondence variable per phrase and symbol;
//! p(φ | γ, Φ_children, λ, Υ) from a log-linear model; inference bottom-up over the parse tree
//! with a beam (Equation 1). The two differ in the symbols searched: the DCG searches the
//! complete space for every phrase, the ADCG only symbols built from what the phrase's words
//! and children already expressed.
//!
//! - [`view`]: what a factor sees of a phrase.
//! - [`features`]: hashed language × grounding × world features.
//! - [`space`]: the complete and the adaptive symbol spaces.
//! - [`loglinear`]: the weights, training by L-BFGS, model files.
//! - [`infer`]: beam inference and its search-space counts.

pub mod features;
pub mod infer;
pub mod loglinear;
pub mod space;
pub mod view;

pub use infer::{Inference, infer};
pub use loglinear::{Model, ModelKind, TrainStats, train};
