//! Deliberate interactive estimation (paper §3.3.5): after a push, two hidden Markov models
//! per property give p(Z | true) and p(Z | false) of the force/torque sequence Z; their
//! likelihood ratio is the evidence that updates the property's Beta belief in the world model.
//!
//! [`hmm`] holds the models and Baum–Welch; this module the per-property estimator, its file
//! (`data/push-hmm.json`, trained by `robot-agent train-push` on `data/push-train.json`) and the
//! evaluation behind `robot-agent eval-push`.

pub mod hmm;

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use hmm::{Hmm, Obs};

/// The shipped estimator.
pub const SHIPPED: &str = include_str!("../../data/push-hmm.json");

/// Hidden states of each model: no contact, contact, and slipping or holding.
pub const STATES: usize = 4;
/// A single push is never taken as certain: evidence is clamped to this range.
const P_LIMITS: (f64, f64) = (0.02, 0.98);

/// Force and torque scaled to about unit size.
pub fn features(samples: &[[f32; 2]]) -> Vec<Obs> {
    samples
        .iter()
        .map(|s| [f64::from(s[0]) / 100.0, f64::from(s[1]) / 30.0])
        .collect()
}

#[derive(Debug, thiserror::Error)]
pub enum EstimationError {
    #[error("cannot read {path}: {source}")]
    Read {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: {problem}")]
    Format { path: String, problem: String },
    #[error("property {0:?}: the training data has no examples of both values")]
    OneSided(String),
}

/// The two models of one property.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PropertyModels {
    pub if_true: Hmm,
    pub if_false: Hmm,
}

impl PropertyModels {
    /// log p(Z | true) − log p(Z | false).
    pub fn log_ratio(&self, z: &[Obs]) -> f64 {
        self.if_true.log_likelihood(z) - self.if_false.log_likelihood(z)
    }

    /// P(property | Z) from equal priors, clamped: the measurement for the world model.
    pub fn p_true(&self, z: &[Obs]) -> f64 {
        let p = 1.0 / (1.0 + (-self.log_ratio(z)).exp());
        p.clamp(P_LIMITS.0, P_LIMITS.1)
    }
}

/// The estimator: models per property ("full", "heavy").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PushEstimator {
    pub properties: BTreeMap<String, PropertyModels>,
}

/// A labelled push, as the training and test files hold them.
#[derive(Debug, Clone, Deserialize, Serialize)]
pub struct LabelledPush {
    pub full: bool,
    pub heavy: bool,
    pub samples: Vec<[f32; 2]>,
}

impl LabelledPush {
    fn label(&self, property: &str) -> Option<bool> {
        match property {
            "full" => Some(self.full),
            "heavy" => Some(self.heavy),
            _ => None,
        }
    }
}

/// Reads a JSON list of labelled pushes.
pub fn load_pushes(path: &Path) -> Result<Vec<LabelledPush>, EstimationError> {
    let text = std::fs::read_to_string(path).map_err(|source| EstimationError::Read {
        path: path.display().to_string(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|e| EstimationError::Format {
        path: path.display().to_string(),
        problem: e.to_string(),
    })
}

impl PushEstimator {
    pub fn shipped() -> Result<Self, EstimationError> {
        Self::parse(SHIPPED, "robot-agent/data/push-hmm.json")
    }

    pub fn parse(text: &str, path: &str) -> Result<Self, EstimationError> {
        serde_json::from_str(text).map_err(|e| EstimationError::Format {
            path: path.into(),
            problem: e.to_string(),
        })
    }

    /// Trains both models of each property on `pushes`.
    pub fn train(pushes: &[LabelledPush], iterations: usize) -> Result<Self, EstimationError> {
        let mut properties = BTreeMap::new();
        for property in ["full", "heavy"] {
            let split = |value: bool| -> Vec<Vec<Obs>> {
                pushes
                    .iter()
                    .filter(|p| p.label(property) == Some(value))
                    .map(|p| features(&p.samples))
                    .collect()
            };
            let (yes, no) = (split(true), split(false));
            if yes.is_empty() || no.is_empty() {
                return Err(EstimationError::OneSided(property.into()));
            }
            let fit = |data: &[Vec<Obs>]| {
                let mut m = Hmm::left_to_right(STATES, data);
                m.train(data, iterations, 1e-3);
                m
            };
            properties.insert(
                property.to_string(),
                PropertyModels {
                    if_true: fit(&yes),
                    if_false: fit(&no),
                },
            );
        }
        Ok(Self { properties })
    }

    /// P(property | push) for every property the estimator knows.
    pub fn estimate(&self, samples: &[[f32; 2]]) -> Vec<(String, f64)> {
        let z = features(samples);
        self.properties
            .iter()
            .map(|(name, m)| (name.clone(), m.p_true(&z)))
            .collect()
    }
}

/// Counts of (truth, estimate) for one property.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Confusion {
    pub true_positive: usize,
    pub false_negative: usize,
    pub false_positive: usize,
    pub true_negative: usize,
}

impl Confusion {
    pub fn accuracy(&self) -> f64 {
        let right = self.true_positive + self.true_negative;
        let all = right + self.false_negative + self.false_positive;
        right as f64 / all.max(1) as f64
    }
}

/// Judges each push by whether P(property | push) > 0.5.
pub fn evaluate(estimator: &PushEstimator, pushes: &[LabelledPush]) -> BTreeMap<String, Confusion> {
    let mut out: BTreeMap<String, Confusion> = BTreeMap::new();
    for push in pushes {
        for (name, p) in estimator.estimate(&push.samples) {
            let Some(truth) = push.label(&name) else {
                continue;
            };
            let c = out.entry(name).or_default();
            match (truth, p > 0.5) {
                (true, true) => c.true_positive += 1,
                (true, false) => c.false_negative += 1,
                (false, true) => c.false_positive += 1,
                (false, false) => c.true_negative += 1,
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_estimator_tells_full_from_empty_barrels() {
        let estimator = PushEstimator::shipped().expect("shipped models");
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/data/push-test.json");
        let pushes = load_pushes(Path::new(path)).expect("test pushes");
        let results = evaluate(&estimator, &pushes[..60]);
        let full = &results["full"];
        assert!(full.accuracy() >= 0.9, "{full:?}");
        // The evidence is never certain.
        for (_, p) in estimator.estimate(&pushes[0].samples) {
            assert!((0.02..=0.98).contains(&p), "{p}");
        }
    }

    #[test]
    fn training_needs_both_values_of_each_property() {
        let pushes = vec![LabelledPush {
            full: true,
            heavy: true,
            samples: vec![[0.0, 0.0]; 10],
        }];
        let err = PushEstimator::train(&pushes, 2)
            .expect_err("one-sided")
            .to_string();
        assert!(err.contains("no examples of both values"), "{err}");
    }
}
