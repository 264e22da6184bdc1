//! The proactive lookup table (paper §3.2.3): groundings of phrases, computed when the
//! service is idle or as a side effect of earlier work, reused by understanding (a parse
//! tree's sub-phrases found here are not searched again, Equation 2) and by generation
//! (Equation 4).
//!
//! The paper discards the table whenever the world changes. Here each stored grounding
//! records what it depends on: the classes and names its words mention and, when it has a
//! viewpoint word (left, nearest, behind, second …), the robot's pose. A world change
//! advances the version of only the classes, names or pose it touched; an entry whose
//! dependencies' versions moved is stale and is recomputed on its next use. With the ADCG a
//! phrase's grounding reads nothing else of the world (see `model::space::adaptive` and
//! `model::view`), so what the table returns is what a computation from scratch would give;
//! the DCG weighs every object at every phrase, so its entries depend on the whole world.

use std::collections::{BTreeMap, BTreeSet};
use std::hash::{Hash, Hasher};
use std::num::NonZeroUsize;

use lru::LruCache;

use super::ModelKind;
use super::infer::Beam;
use super::keys::Mixer;
use crate::parse::ParseTree;
use crate::semantics::symbols::Symbol;
use crate::semantics::world::GroundingWorld;

/// What a phrase's grounding depends on.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Deps {
    /// Noun senses: the things of these classes.
    pub classes: BTreeSet<String>,
    /// Names: the things so labelled.
    pub names: BTreeSet<String>,
    /// The robot's pose (the words order things as seen from it).
    pub viewpoint: bool,
    /// Everything (the DCG's complete space).
    pub everything: bool,
}

/// Tags whose words do not order things from the robot's viewpoint. Any other tag (JJ, JJS,
/// OD, CD, IN, …) may, and makes the phrase depend on the robot's pose.
const VIEW_FREE_TAGS: [&str; 14] = [
    "DT", "NN", "NNS", "NNP", "VB", "RB", "SEQ", "CC", "PRP", "PRPS", "TO", "VBZ", "VBP", "NEG",
];

impl Deps {
    /// The dependencies of a phrase of `tree` under a model of `kind`.
    pub fn of(kind: ModelKind, tree: &ParseTree) -> Deps {
        let mut d = Deps {
            everything: kind == ModelKind::Dcg,
            ..Deps::default()
        };
        for leaf in tree.leaves() {
            let Some((_, sense)) = &leaf.word else {
                continue;
            };
            match leaf.label.as_str() {
                // Every thing of a class a noun names is observed from the robot
                // (`model::geometry`): its grounding may depend on where the robot is.
                "NN" | "NNS" => {
                    d.classes.insert(sense.clone());
                    d.viewpoint = true;
                }
                "NNP" => {
                    d.names.insert(sense.clone());
                }
                tag if !VIEW_FREE_TAGS.contains(&tag) => d.viewpoint = true,
                _ => {}
            }
        }
        d
    }
}

/// A 64-bit key of a phrase: its labels, words and senses, bottom-up.
pub fn phrase_key(tree: &ParseTree) -> u64 {
    let mut h = Mixer::default();
    hash_tree(tree, &mut h);
    h.finish()
}

fn hash_tree(t: &ParseTree, h: &mut Mixer) {
    t.label.hash(h);
    t.word.hash(h);
    h.write_usize(t.children.len());
    for c in &t.children {
        hash_tree(c, h);
    }
}

/// Digests of the parts of a world a grounding can depend on.
#[derive(Debug, Clone, Default, PartialEq)]
struct Digest {
    classes: BTreeMap<String, u64>,
    names: BTreeMap<String, u64>,
    viewpoint: u64,
    everything: u64,
}

impl Digest {
    fn of(world: &GroundingWorld) -> Digest {
        let mut classes: BTreeMap<String, Mixer> = BTreeMap::new();
        let mut names: BTreeMap<String, Mixer> = BTreeMap::new();
        let mut everything = Mixer::default();
        world.speaker.hash(&mut everything);
        world.robot.hash(&mut everything);
        // In world order: ties in an ordering fall to it.
        for t in &world.things {
            let mut thing = Mixer::default();
            t.id.hash(&mut thing);
            t.class.hash(&mut thing);
            t.position.x.to_bits().hash(&mut thing);
            t.position.y.to_bits().hash(&mut thing);
            t.label.hash(&mut thing);
            t.color.hash(&mut thing);
            for (k, v) in &t.properties {
                k.hash(&mut thing);
                v.to_bits().hash(&mut thing);
            }
            let print = thing.finish();
            classes.entry(t.class.clone()).or_default().write_u64(print);
            if let Some(label) = &t.label {
                names.entry(label.clone()).or_default().write_u64(print);
            }
            everything.write_u64(print);
        }
        let pose = world.viewpoint;
        let mut viewpoint = Mixer::default();
        for v in [pose.x, pose.y, pose.yaw] {
            v.to_bits().hash(&mut viewpoint);
        }
        let viewpoint = viewpoint.finish();
        everything.write_u64(viewpoint);
        Digest {
            classes: classes.into_iter().map(|(k, h)| (k, h.finish())).collect(),
            names: names.into_iter().map(|(k, h)| (k, h.finish())).collect(),
            viewpoint,
            everything: everything.finish(),
        }
    }
}

/// How many times each part of the world has changed since the table began.
#[derive(Debug, Default)]
struct Versions {
    classes: BTreeMap<String, u64>,
    names: BTreeMap<String, u64>,
    viewpoint: u64,
    everything: u64,
}

impl Versions {
    fn stamp(&self, deps: &Deps) -> u64 {
        let mut h = Mixer::default();
        for c in &deps.classes {
            h.write_u64(self.classes.get(c).copied().unwrap_or(0));
        }
        for n in &deps.names {
            h.write_u64(self.names.get(n).copied().unwrap_or(0));
        }
        if deps.viewpoint {
            h.write_u64(self.viewpoint);
        }
        if deps.everything {
            h.write_u64(self.everything);
        }
        h.finish()
    }
}

/// Counters of the table's use.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TableStats {
    pub hits: u64,
    pub misses: u64,
    /// Entries found stale because something they depend on changed.
    pub invalidations: u64,
    /// Entries dropped to stay within the capacity.
    pub evictions: u64,
    pub size: usize,
    pub capacity: usize,
    /// Microseconds of idle time spent grounding ahead.
    pub idle_us: u64,
}

struct Entry {
    stamp: u64,
    beam: Beam,
}

/// Groundings of phrases in one world as one robot sees it, for one model.
pub struct LookupTable {
    entries: LruCache<u64, Entry>,
    last: Option<Digest>,
    versions: Versions,
    stats: TableStats,
}

impl LookupTable {
    /// A table holding at most `capacity` phrase groundings.
    pub fn new(capacity: NonZeroUsize) -> Self {
        Self {
            entries: LruCache::new(capacity),
            last: None,
            versions: Versions::default(),
            stats: TableStats {
                capacity: capacity.get(),
                ..TableStats::default()
            },
        }
    }

    /// Takes note of the world as it is now: what changed since the last look makes the
    /// entries that depend on it stale.
    pub fn observe(&mut self, world: &GroundingWorld) {
        let now = Digest::of(world);
        let Some(before) = self.last.take() else {
            self.last = Some(now);
            return;
        };
        if before == now {
            self.last = Some(before);
            return;
        }
        let changed = |a: &BTreeMap<String, u64>, b: &BTreeMap<String, u64>| {
            a.keys()
                .chain(b.keys())
                .filter(|k| a.get(*k) != b.get(*k))
                .cloned()
                .collect::<BTreeSet<String>>()
        };
        for class in changed(&before.classes, &now.classes) {
            *self.versions.classes.entry(class).or_default() += 1;
        }
        for name in changed(&before.names, &now.names) {
            *self.versions.names.entry(name).or_default() += 1;
        }
        if before.viewpoint != now.viewpoint {
            self.versions.viewpoint += 1;
        }
        if before.everything != now.everything {
            self.versions.everything += 1;
        }
        self.last = Some(now);
    }

    /// A stamp that changes whenever something `deps` names changes.
    pub fn stamp_of(&self, deps: &Deps) -> u64 {
        self.versions.stamp(deps)
    }

    /// The stored grounding of the phrase `key`, if it is still valid.
    pub(crate) fn get(&mut self, key: u64, deps: &Deps) -> Option<Beam> {
        let stamp = self.versions.stamp(deps);
        match self.entries.get(&key) {
            Some(e) if e.stamp == stamp => {
                self.stats.hits += 1;
                Some(e.beam.clone())
            }
            Some(_) => {
                self.entries.pop(&key);
                self.stats.invalidations += 1;
                self.stats.misses += 1;
                None
            }
            None => {
                self.stats.misses += 1;
                None
            }
        }
    }

    /// The best grounding of the phrase `key` and its log-probability, if stored and valid.
    pub(crate) fn root_of(&mut self, key: u64, deps: &Deps) -> Option<(BTreeSet<Symbol>, f64)> {
        let stamp = self.versions.stamp(deps);
        match self.entries.get(&key) {
            Some(e) if e.stamp == stamp => {
                self.stats.hits += 1;
                e.beam.root().map(|(g, s)| (g.clone(), s))
            }
            _ => None,
        }
    }

    pub(crate) fn put(&mut self, key: u64, deps: &Deps, beam: Beam) {
        let stamp = self.versions.stamp(deps);
        if let Some((old, _)) = self.entries.push(key, Entry { stamp, beam })
            && old != key
        {
            self.stats.evictions += 1;
        }
    }

    pub fn add_idle(&mut self, micros: u64) {
        self.stats.idle_us += micros;
    }

    pub fn stats(&self) -> TableStats {
        TableStats {
            size: self.entries.len(),
            ..self.stats
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::corpus::format::{read_dir, shipped_dir};
    use crate::corpus::{CorpusWorld, Example};
    use crate::model::{Model, SHIPPED_ADCG, SHIPPED_DCG, infer, infer_with};
    use crate::parse::Parser;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use schemas::common::Vec2;

    fn corpus() -> (Vec<CorpusWorld>, Vec<Example>) {
        read_dir(&shipped_dir()).unwrap()
    }

    /// Moves, removes, adds or relabels a thing, or moves the robot.
    fn change(world: &mut GroundingWorld, rng: &mut ChaCha8Rng, serial: &mut usize) {
        let n = world.things.len();
        match rng.random_range(0..5) {
            0 if n > 0 => {
                let i = rng.random_range(0..n);
                world.things[i].position =
                    Vec2::new(rng.random_range(-20.0..20.0), rng.random_range(-20.0..20.0));
            }
            1 if n > 0 => {
                world.things.remove(rng.random_range(0..n));
            }
            2 if n > 0 => {
                let mut t = world.things[rng.random_range(0..n)].clone();
                *serial += 1;
                t.id = format!("new-{serial}");
                t.position.x += 1.5;
                world.things.push(t);
            }
            3 if n > 0 => {
                let i = rng.random_range(0..n);
                let p = if rng.random_bool(0.5) { "full" } else { "red" };
                world.things[i]
                    .properties
                    .insert(p.into(), rng.random_range(0.0..1.0));
                world.things[i].color = rng.random_bool(0.5).then(|| "red".into());
            }
            _ => {
                world.viewpoint.x += rng.random_range(-3.0..3.0);
                world.viewpoint.yaw += rng.random_range(-1.0..1.0);
            }
        }
    }

    #[test]
    fn the_table_gives_what_a_computation_from_scratch_gives_after_random_changes() {
        let (worlds, examples) = corpus();
        let parser = Parser::shipped().unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut serial = 0;
        for (bytes, instructions) in [(SHIPPED_ADCG, 60), (SHIPPED_DCG, 12)] {
            let model = Model::from_bytes(bytes).unwrap();
            let mut table = LookupTable::new(NonZeroUsize::new(500).unwrap());
            let mut world = worlds[examples[0].world].grounding_world();
            table.observe(&world);
            for ex in examples.iter().step_by(7).take(instructions) {
                // Several utterances in one changing world, then a new world.
                if rng.random_bool(0.3) {
                    world = worlds[ex.world].grounding_world();
                    table.observe(&world);
                }
                for _ in 0..3 {
                    let Some(tree) = parser.best(&ex.text, &world.names()) else {
                        continue;
                    };
                    for _ in 0..2 {
                        let fresh = infer(&model, &world, &tree);
                        let reused = infer_with(&model, &world, &tree, Some(&mut table));
                        assert_eq!(
                            reused.phrases, fresh.phrases,
                            "{:?}: {}",
                            model.kind, ex.text
                        );
                        assert_eq!(reused.score, fresh.score, "{:?}: {}", model.kind, ex.text);
                    }
                    change(&mut world, &mut rng, &mut serial);
                    table.observe(&world);
                }
            }
            let stats = table.stats();
            assert!(stats.hits > 0 && stats.invalidations > 0, "{stats:?}");
            assert!(stats.size <= 500);
        }
    }

    #[test]
    fn a_change_stales_only_what_depends_on_it() {
        let parser = Parser::shipped().unwrap();
        let model = Model::from_bytes(SHIPPED_ADCG).unwrap();
        let (worlds, examples) = corpus();
        let mut world = worlds[examples[0].world].grounding_world();
        let class_of = |w: &GroundingWorld, c: &str| w.things.iter().any(|t| t.class == c);
        world
            .things
            .retain(|t| t.class != "cone" && t.class != "barrel");
        let thing = |id: &str, class: &str, x: f64, y: f64| crate::semantics::world::Thing {
            id: id.into(),
            class: class.into(),
            category: schemas::world::Category::Object,
            position: Vec2::new(x, y),
            label: None,
            color: None,
            subtype: None,
            properties: Default::default(),
        };
        world.things.push(thing("c1", "cone", 5.0, 1.0));
        world.things.push(thing("c2", "cone", 5.0, -1.0));
        world.things.push(thing("b1", "barrel", 8.0, 0.0));
        assert!(class_of(&world, "cone"));
        let mut table = LookupTable::new(NonZeroUsize::new(100).unwrap());
        table.observe(&world);
        let tree = |text: &str| parser.parse(text, &world.names()).trees[0].simplified();
        let (cone, barrel) = (tree("go to the cone"), tree("go to the barrel"));
        infer_with(&model, &world, &cone, Some(&mut table));
        infer_with(&model, &world, &barrel, Some(&mut table));
        // Another barrel appears: what mentions barrels is stale, cones are not.
        world.things.push(thing("b2", "barrel", 9.0, 3.0));
        table.observe(&world);
        let before = table.stats();
        infer_with(&model, &world, &cone, Some(&mut table));
        assert_eq!(
            table.stats().hits,
            before.hits + 1,
            "the cone phrase is still valid"
        );
        infer_with(&model, &world, &barrel, Some(&mut table));
        assert!(table.stats().invalidations > before.invalidations);
        // The robot turns: the cones are observed from where it faces, so "go to the cone" is
        // grounded again.
        world.viewpoint.yaw = 1.0;
        table.observe(&world);
        let before = table.stats();
        infer_with(&model, &world, &cone, Some(&mut table));
        assert!(table.stats().invalidations > before.invalidations);
    }
}
