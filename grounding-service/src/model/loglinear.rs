//! The log-linear factor model: weights over hashed features, and its model files. Training
//! (maximum conditional log-likelihood with an L2 penalty, by L-BFGS) is in `train`.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::features::DIMENSION;
use crate::parse::ParseTree;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ModelKind {
    Dcg,
    Adcg,
}

impl ModelKind {
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Dcg => "dcg",
            ModelKind::Adcg => "adcg",
        }
    }
}

/// A trained model.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    pub kind: ModelKind,
    /// Single precision, as the model file keeps them: half the memory, so that the weights
    /// a phrase reads stay in cache.
    pub weights: Vec<f32>,
    /// How often each word occurs in the training instructions: a prior over phrases, so
    /// that generation says what people say.
    pub words: BTreeMap<String, u32>,
    /// For the permutation test only (`eval::permute`): word keys read as other words'.
    /// Empty in every trained or loaded model, and never saved.
    pub swapped_words: BTreeMap<u64, u64>,
}

#[derive(Serialize, Deserialize)]
struct ModelFile {
    kind: ModelKind,
    /// Non-zero weights: `(feature index, weight)`.
    weights: Vec<(u32, f32)>,
    words: Vec<(String, u32)>,
}

#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("model file: {0}")]
    Format(String),
    #[error("training failed: {0}")]
    Training(String),
}

impl Model {
    /// The log-odds the features give.
    pub fn logit(&self, feats: &[u32]) -> f64 {
        feats
            .iter()
            .map(|&f| f64::from(self.weights[f as usize]))
            .sum()
    }

    /// Log-probability of a phrase's words under a unigram model of the training
    /// instructions, add-one smoothed.
    pub fn word_prior(&self, text: &str) -> f64 {
        let total: f64 = self.words.values().map(|&n| f64::from(n)).sum();
        let vocabulary = self.words.len() as f64 + 1.0;
        crate::tokens::tokenize(text)
            .iter()
            .map(|w| {
                let n = self.words.get(w).copied().map_or(0.0, f64::from);
                ((n + 1.0) / (total + vocabulary)).ln()
            })
            .sum()
    }

    pub fn to_bytes(&self) -> Result<Vec<u8>, ModelError> {
        let weights = self
            .weights
            .iter()
            .enumerate()
            .filter(|(_, w)| w.abs() > 1e-6)
            .map(|(i, w)| (i as u32, *w))
            .collect();
        postcard::to_allocvec(&ModelFile {
            kind: self.kind,
            weights,
            words: self.words.iter().map(|(w, n)| (w.clone(), *n)).collect(),
        })
        .map_err(|e| ModelError::Format(e.to_string()))
    }

    pub fn from_bytes(bytes: &[u8]) -> Result<Model, ModelError> {
        let file: ModelFile =
            postcard::from_bytes(bytes).map_err(|e| ModelError::Format(e.to_string()))?;
        let mut weights = vec![0.0; DIMENSION];
        for (i, w) in file.weights {
            let slot = weights
                .get_mut(i as usize)
                .ok_or_else(|| ModelError::Format(format!("feature {i} out of range")))?;
            *slot = w;
        }
        Ok(Model {
            kind: file.kind,
            weights,
            words: file.words.into_iter().collect(),
            swapped_words: BTreeMap::new(),
        })
    }
}

/// Nodes of `t` in pre-order.
pub fn preorder<'a>(t: &'a ParseTree, out: &mut Vec<&'a ParseTree>) {
    out.push(t);
    for c in &t.children {
        preorder(c, out);
    }
}

/// For each node in pre-order, the pre-order positions of its children.
pub fn child_positions(t: &ParseTree, next: &mut usize, out: &mut Vec<Vec<usize>>) -> usize {
    let me = *next;
    *next += 1;
    out.push(Vec::new());
    let mut mine = Vec::new();
    for c in &t.children {
        mine.push(child_positions(c, next, out));
    }
    out[me] = mine;
    me
}
