//! Hidden Markov models with diagonal Gaussian emissions, trained by Baum–Welch (scaled
//! forward–backward), for force/torque sequences.

// Forward–backward is matrix arithmetic over states and time; indices say it plainest.
#![allow(clippy::needless_range_loop)]

use serde::{Deserialize, Serialize};

/// Dimensions of an observation (force, torque).
pub const DIM: usize = 2;
pub type Obs = [f64; DIM];

const MIN_VARIANCE: f64 = 1e-3;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hmm {
    pub initial: Vec<f64>,
    pub transition: Vec<Vec<f64>>,
    pub means: Vec<Obs>,
    pub variances: Vec<Obs>,
}

impl Hmm {
    /// A left-to-right start: each sequence cut into `states` equal parts, each part's
    /// statistics a state's emission, staying likelier than moving on.
    pub fn left_to_right(states: usize, sequences: &[Vec<Obs>]) -> Self {
        let mut sums = vec![[0.0; DIM]; states];
        let mut squares = vec![[0.0; DIM]; states];
        let mut counts = vec![0.0; states];
        for seq in sequences {
            for (t, o) in seq.iter().enumerate() {
                let k = (t * states / seq.len().max(1)).min(states - 1);
                counts[k] += 1.0;
                for d in 0..DIM {
                    sums[k][d] += o[d];
                    squares[k][d] += o[d] * o[d];
                }
            }
        }
        let mut means = vec![[0.0; DIM]; states];
        let mut variances = vec![[1.0; DIM]; states];
        for k in 0..states {
            let n = counts[k];
            if n > 0.0 {
                for d in 0..DIM {
                    means[k][d] = sums[k][d] / n;
                    variances[k][d] =
                        (squares[k][d] / n - means[k][d] * means[k][d]).max(MIN_VARIANCE);
                }
            }
        }
        let transition = (0..states)
            .map(|i| {
                (0..states)
                    .map(|j| match j {
                        _ if states == 1 => 1.0,
                        j if j == i => 0.9,
                        j if j == i + 1 => 0.09,
                        _ => 0.01 / (states - 1).max(1) as f64,
                    })
                    .collect::<Vec<f64>>()
            })
            .map(normalise)
            .collect();
        let mut initial = vec![0.01; states];
        initial[0] = 1.0;
        Self {
            initial: normalise(initial),
            transition,
            means,
            variances,
        }
    }

    fn states(&self) -> usize {
        self.initial.len()
    }

    /// Emission density of `o` in state `k`.
    fn emission(&self, k: usize, o: &Obs) -> f64 {
        let mut log = 0.0;
        for d in 0..DIM {
            let v = self.variances[k][d];
            let diff = o[d] - self.means[k][d];
            log += -0.5 * (diff * diff / v + v.ln() + std::f64::consts::TAU.ln());
        }
        log.exp().max(1e-300)
    }

    /// Scaled forward pass: the scaled α and the scales (their logs sum to the likelihood).
    fn forward(&self, seq: &[Obs]) -> (Vec<Vec<f64>>, Vec<f64>) {
        let n = self.states();
        let mut alpha = vec![vec![0.0; n]; seq.len()];
        let mut scale = vec![0.0; seq.len()];
        for t in 0..seq.len() {
            for j in 0..n {
                let prior = if t == 0 {
                    self.initial[j]
                } else {
                    (0..n)
                        .map(|i| alpha[t - 1][i] * self.transition[i][j])
                        .sum()
                };
                alpha[t][j] = prior * self.emission(j, &seq[t]);
            }
            let c: f64 = alpha[t].iter().sum::<f64>().max(1e-300);
            for a in &mut alpha[t] {
                *a /= c;
            }
            scale[t] = c;
        }
        (alpha, scale)
    }

    /// log p(sequence | model).
    pub fn log_likelihood(&self, seq: &[Obs]) -> f64 {
        if seq.is_empty() {
            return 0.0;
        }
        self.forward(seq).1.iter().map(|c| c.ln()).sum()
    }

    /// One Baum–Welch re-estimation over `sequences`; returns their total log-likelihood
    /// before the step.
    pub fn baum_welch_step(&mut self, sequences: &[Vec<Obs>]) -> f64 {
        let n = self.states();
        let mut initial = vec![1e-6; n];
        let mut trans_num = vec![vec![1e-6; n]; n];
        let mut occupancy = vec![1e-6; n];
        let mut sums = vec![[0.0; DIM]; n];
        let mut squares = vec![[0.0; DIM]; n];
        let mut total = 0.0;
        for seq in sequences.iter().filter(|s| !s.is_empty()) {
            let (alpha, scale) = self.forward(seq);
            total += scale.iter().map(|c| c.ln()).sum::<f64>();
            let len = seq.len();
            let mut beta = vec![vec![1.0; n]; len];
            for t in (0..len - 1).rev() {
                for i in 0..n {
                    beta[t][i] = (0..n)
                        .map(|j| {
                            self.transition[i][j] * self.emission(j, &seq[t + 1]) * beta[t + 1][j]
                        })
                        .sum::<f64>()
                        / scale[t + 1];
                }
            }
            for t in 0..len {
                let gamma: Vec<f64> = normalise((0..n).map(|i| alpha[t][i] * beta[t][i]).collect());
                for i in 0..n {
                    if t == 0 {
                        initial[i] += gamma[i];
                    }
                    occupancy[i] += gamma[i];
                    for d in 0..DIM {
                        sums[i][d] += gamma[i] * seq[t][d];
                        squares[i][d] += gamma[i] * seq[t][d] * seq[t][d];
                    }
                }
                if t + 1 < len {
                    for i in 0..n {
                        for j in 0..n {
                            trans_num[i][j] += alpha[t][i]
                                * self.transition[i][j]
                                * self.emission(j, &seq[t + 1])
                                * beta[t + 1][j]
                                / scale[t + 1];
                        }
                    }
                }
            }
        }
        self.initial = normalise(initial);
        self.transition = trans_num.into_iter().map(normalise).collect();
        for i in 0..n {
            for d in 0..DIM {
                let mean = sums[i][d] / occupancy[i];
                self.means[i][d] = mean;
                self.variances[i][d] =
                    (squares[i][d] / occupancy[i] - mean * mean).max(MIN_VARIANCE);
            }
        }
        total
    }

    /// Baum–Welch until the log-likelihood gains less than `tolerance` or after
    /// `iterations`; returns the log-likelihood after each step.
    pub fn train(&mut self, sequences: &[Vec<Obs>], iterations: usize, tolerance: f64) -> Vec<f64> {
        let mut trace = Vec::new();
        for _ in 0..iterations {
            let ll = self.baum_welch_step(sequences);
            let gained = trace.last().map_or(f64::INFINITY, |last: &f64| ll - last);
            trace.push(ll);
            if gained.abs() < tolerance {
                break;
            }
        }
        trace
    }
}

fn normalise(v: Vec<f64>) -> Vec<f64> {
    let s: f64 = v.iter().sum::<f64>().max(1e-300);
    v.into_iter().map(|x| x / s).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sequences that sit at one level, then jump to another at a random time.
    fn steps(level: f64, n: usize, seed: u64) -> Vec<Vec<Obs>> {
        let mut x = seed;
        let mut next = move || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 33) as f64 / (1u64 << 31) as f64 - 0.5
        };
        (0..n)
            .map(|_| {
                let jump = 10 + (next().abs() * 20.0) as usize;
                (0..40)
                    .map(|t| {
                        let v = if t < jump { 0.0 } else { level };
                        [v + 0.1 * next(), 0.5 * v + 0.1 * next()]
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn baum_welch_raises_the_likelihood_and_separates_the_classes() {
        let high = steps(1.0, 30, 1);
        let low = steps(0.4, 30, 2);
        let mut a = Hmm::left_to_right(3, &high);
        let mut b = Hmm::left_to_right(3, &low);
        let trace = a.train(&high, 30, 1e-4);
        assert!(trace.windows(2).all(|w| w[1] >= w[0] - 1e-6), "{trace:?}");
        b.train(&low, 30, 1e-4);
        let test_high = steps(1.0, 10, 3);
        let test_low = steps(0.4, 10, 4);
        for s in &test_high {
            assert!(a.log_likelihood(s) > b.log_likelihood(s));
        }
        for s in &test_low {
            assert!(b.log_likelihood(s) > a.log_likelihood(s));
        }
    }
}
