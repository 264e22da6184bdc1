//! The wrist force/torque sensor during a push (paper §3.3.5): what the arm feels when it
//! pushes an object depends on what is inside it, which only the simulator knows.
//!
//! A push lasts 2 s at 50 Hz. The gripper closes in (no contact), touches (the force ramps
//! with the contact's stiffness), then either the object slides (a light, empty barrel: the
//! force peaks at static friction and falls to kinetic friction) or it does not (a full,
//! heavy one: the force climbs to the arm's push limit and holds). An empty drum's wall gives
//! under the gripper, so its force also ramps more softly, but an empty drum on a grippy floor
//! can hold like a full one. Mass, friction, stiffness, the moment of contact and the contact
//! height vary from barrel to barrel; the sensor adds noise and the odd spike.

use std::collections::BTreeMap;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

/// Samples per second.
pub const RATE_HZ: f64 = 50.0;
/// Samples in one push.
pub const SAMPLES: usize = 100;
/// The most the arm pushes with, N.
const PUSH_LIMIT: f64 = 140.0;
const G: f64 = 9.81;

/// One push as the wrist sensor measured it: force (N) and torque about the wrist (N·m) per
/// sample, with what was really inside (for training and evaluation only).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PushRecord {
    pub full: bool,
    pub heavy: bool,
    pub samples: Vec<[f32; 2]>,
}

/// Generates pushes; seeded so a data set is reproducible.
pub struct PushModel {
    rng: ChaCha8Rng,
}

fn normal(rng: &mut ChaCha8Rng, mean: f64, sd: f64) -> f64 {
    Normal::new(mean, sd).map_or(mean, |n| n.sample(rng))
}

impl PushModel {
    pub fn new(seed: u64) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x7075_7368),
        }
    }

    /// One push of a barrel that is `full` (and so `heavy`) or not.
    pub fn push(&mut self, full: bool, heavy: bool) -> PushRecord {
        let rng = &mut self.rng;
        // A 200 l drum: ~15 kg empty, ~150–220 kg full of water or sand.
        let mass = if full {
            normal(rng, 185.0, 25.0).max(90.0)
        } else {
            normal(rng, 16.0, 4.0).max(6.0)
        } + if heavy && !full { 40.0 } else { 0.0 };
        let mu_static = rng.random_range(0.45..0.75);
        let mu_kinetic = mu_static * rng.random_range(0.55..0.8);
        // An empty drum's wall gives under the gripper; a full one is rigid. N per second.
        let stiffness = if full {
            rng.random_range(420.0..700.0)
        } else {
            rng.random_range(220.0..480.0)
        };
        let contact_at = rng.random_range(0.25..0.6);
        let lever = rng.random_range(0.18..0.32); // contact height above the wrist, m
        let static_limit = (mu_static * mass * G).min(PUSH_LIMIT * 1.5);
        let kinetic = mu_kinetic * mass * G;
        let mut samples = Vec::with_capacity(SAMPLES);
        let mut sliding = false;
        let mut force = 0.0f64;
        for i in 0..SAMPLES {
            let t = i as f64 / RATE_HZ;
            let target = if t < contact_at {
                0.0
            } else if sliding {
                kinetic.min(PUSH_LIMIT)
            } else {
                (stiffness * (t - contact_at)).min(PUSH_LIMIT)
            };
            if !sliding && t >= contact_at && force >= static_limit {
                sliding = true;
            }
            // The arm's compliance smooths the force.
            force += 0.35 * (target - force);
            let mut f = force + normal(rng, 0.0, 2.5);
            if rng.random_bool(0.01) {
                f += normal(rng, 0.0, 25.0);
            }
            let tau = force * lever + normal(rng, 0.0, 0.6);
            samples.push([f as f32, tau as f32]);
        }
        PushRecord {
            full,
            heavy,
            samples,
        }
    }

    /// The wrist's vertical load while lifting an object of `mass_kg` for 1 s: the
    /// compliant arm takes the weight up gradually, so the force rises to `m·g` without a
    /// jerk; noise as for a push.
    pub fn lift(&mut self, mass_kg: f64) -> Vec<[f32; 2]> {
        let rng = &mut self.rng;
        let weight = mass_kg * G;
        let lever = rng.random_range(0.05..0.12);
        let mut force = 0.0f64;
        (0..SAMPLES / 2)
            .map(|_| {
                force += 0.12 * (weight - force);
                let f = force + normal(rng, 0.0, 2.5);
                let tau = force * lever + normal(rng, 0.0, 0.6);
                [f as f32, tau as f32]
            })
            .collect()
    }

    /// A mass for an object the truth calls `heavy` or not, kg.
    pub fn mass(&mut self, heavy: bool) -> f64 {
        if heavy {
            normal(&mut self.rng, 60.0, 10.0).max(35.0)
        } else {
            normal(&mut self.rng, 8.0, 2.5).clamp(2.0, 15.0)
        }
    }

    /// `count` pushes of barrels that are full (and heavy) half of the time.
    pub fn dataset(&mut self, count: usize) -> Vec<PushRecord> {
        (0..count)
            .map(|_| {
                let full = self.rng.random_bool(0.5);
                self.push(full, full)
            })
            .collect()
    }
}

/// The wrist sensor of one simulator run. Each contact with an object draws its noise from
/// a stream of its own, seeded by (run seed, object, how many times it was touched before):
/// what one barrel feels does not depend on which others were pushed first, or on a push an
/// agent sent twice because a reply was late. A run stays reproducible from its seed.
pub struct ContactStreams {
    seed: u64,
    touched: BTreeMap<String, u64>,
}

impl ContactStreams {
    pub fn new(seed: u64) -> Self {
        Self {
            seed,
            touched: BTreeMap::new(),
        }
    }

    /// The model for the next contact with `object`.
    pub fn next(&mut self, object: &str) -> PushModel {
        let n = self.touched.entry(object.to_string()).or_insert(0);
        let contact = *n;
        *n += 1;
        PushModel::new(stream_seed(self.seed, object, contact))
    }
}

/// FNV-1a over the seed, the object's id and the contact's number: stable across
/// platforms and Rust versions, unlike `std`'s hasher.
fn stream_seed(seed: u64, object: &str, contact: u64) -> u64 {
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let bytes = seed
        .to_le_bytes()
        .into_iter()
        .chain(object.bytes())
        .chain(contact.to_le_bytes());
    for b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(PRIME);
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_barrel_resists_and_an_empty_one_slides() {
        let mut model = PushModel::new(1);
        let late_mean =
            |r: &PushRecord| r.samples[80..].iter().map(|s| f64::from(s[0])).sum::<f64>() / 20.0;
        // Usually: a light drum with a grippy floor can hold like a full one.
        let (mut full_held, mut empty_slid) = (0, 0);
        for _ in 0..50 {
            full_held += usize::from(late_mean(&model.push(true, true)) > 110.0);
            empty_slid += usize::from(late_mean(&model.push(false, false)) < 100.0);
        }
        assert!(full_held >= 48, "{full_held} of 50 full barrels held");
        assert!(
            (40..50).contains(&empty_slid),
            "{empty_slid} of 50 empty barrels slid"
        );
    }

    #[test]
    fn an_objects_pushes_do_not_depend_on_what_was_pushed_before() {
        let alone = ContactStreams::new(9).next("right").push(true, true);
        let mut streams = ContactStreams::new(9);
        let _ = streams.next("left").push(false, false);
        let _ = streams.next("left").push(false, false);
        assert_eq!(streams.next("right").push(true, true), alone);
        // A second contact with the same object is a new draw, and another seed another run.
        assert_ne!(streams.next("right").push(true, true), alone);
        assert_ne!(
            ContactStreams::new(10).next("right").push(true, true),
            alone
        );
    }

    #[test]
    fn the_same_seed_gives_the_same_pushes() {
        assert_eq!(PushModel::new(3).dataset(5), PushModel::new(3).dataset(5));
    }
}
