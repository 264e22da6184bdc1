//! The synthetic corpus generator: random worlds of 0 to 99 objects, and instructions that
//! refer to them the ways people do, each checked and annotated phrase by phrase by the
//! interpreter. Seeded, so one command regenerates the shipped files exactly.

use std::collections::BTreeMap;

use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::format::{CorpusObject, CorpusWorld, Example};
use crate::parse::Parser;
use crate::semantics::interpret::{Interpreter, Meaning, Target, phrase_symbols};
use crate::semantics::symbols::{ActionKind, Relation, Sequencing};
use crate::semantics::world::GroundingWorld;

/// Classes objects are drawn from, with the word the generator uses for each.
const CLASSES: &[(&str, &str)] = &[
    ("barrel", "barrel"),
    ("cone", "cone"),
    ("crate", "crate"),
    ("pelican-case", "pelican case"),
    ("gas-can", "gas can"),
    ("trash-bin", "trash bin"),
    ("debris", "debris"),
    ("doorway", "doorway"),
    ("light-pole", "light pole"),
    ("bench", "bench"),
    ("generator", "generator"),
    ("backpack", "backpack"),
    ("barrier", "barrier"),
    ("chair", "chair"),
    ("table", "table"),
    ("bicycle", "bicycle"),
];
const COLOURS: &[&str] = &[
    "red", "blue", "green", "orange", "yellow", "black", "white", "gray",
];
const PROPERTIES: &[&str] = &["full", "empty", "heavy", "light", "dangerous", "safe"];
const WAYPOINTS: &[&str] = &["alpha", "bravo", "charlie"];

#[derive(Debug, Clone)]
pub struct GeneratorConfig {
    pub seed: u64,
    pub worlds: usize,
    pub per_world: usize,
    pub max_objects: usize,
}

impl Default for GeneratorConfig {
    fn default() -> Self {
        Self {
            seed: 1,
            worlds: 300,
            per_world: 8,
            max_objects: 99,
        }
    }
}

/// What an instruction was generated to mean.
#[derive(Debug, Clone, PartialEq)]
enum Intent {
    Command {
        steps: Vec<(ActionKind, Option<String>, Option<Relation>)>,
        sequencing: Option<Sequencing>,
    },
    Ambiguous {
        candidates: Vec<String>,
    },
    Facts(Vec<(String, String, String)>),
}

pub fn generate(config: &GeneratorConfig, parser: &Parser) -> (Vec<CorpusWorld>, Vec<Example>) {
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut worlds = Vec::new();
    let mut examples = Vec::new();
    for w in 0..config.worlds {
        // Object counts spread evenly over 0..=max so every bin of ten has worlds.
        let n = (w * (config.max_objects + 1) / config.worlds.max(1)).min(config.max_objects);
        let world = random_world(&mut rng, w, n);
        let gw = world.grounding_world();
        let mut made = 0;
        let mut attempts = 0;
        while made < config.per_world && attempts < config.per_world * 40 {
            attempts += 1;
            let Some((text, intent)) = instruction(&mut rng, &gw, parser) else {
                continue;
            };
            let Some(example) = annotate(parser, &gw, examples.len(), w, &text, &intent) else {
                continue;
            };
            examples.push(example);
            made += 1;
        }
        worlds.push(world);
    }
    (worlds, examples)
}

fn random_world(rng: &mut ChaCha8Rng, index: usize, n: usize) -> CorpusWorld {
    let mut objects: Vec<CorpusObject> = Vec::new();
    let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
    // Few classes per world, so references need spatial words to be unique.
    let palette: Vec<(&str, &str)> = (0..rng.random_range(2..=6usize))
        .map(|_| CLASSES[rng.random_range(0..CLASSES.len())])
        .collect();
    let place = |rng: &mut ChaCha8Rng, objects: &[CorpusObject]| {
        for _ in 0..200 {
            let (x, y) = (
                rng.random_range(2.0..40.0f64),
                rng.random_range(-20.0..20.0f64),
            );
            if objects.iter().all(|o| (o.x - x).hypot(o.y - y) > 1.0) {
                return Some((x, y));
            }
        }
        None
    };
    for _ in 0..n {
        let (class, _) = palette[rng.random_range(0..palette.len())];
        let Some((x, y)) = place(rng, &objects) else {
            break;
        };
        let k = counts.entry(class).or_insert(0);
        *k += 1;
        let mut properties = BTreeMap::new();
        if rng.random_bool(0.3) {
            let p = PROPERTIES[rng.random_range(0..PROPERTIES.len())];
            properties.insert(p.to_string(), 0.9);
        }
        objects.push(CorpusObject {
            id: format!("{class}-{k}"),
            class: class.to_string(),
            x: round(x),
            y: round(y),
            color: rng
                .random_bool(0.5)
                .then(|| COLOURS[rng.random_range(0..COLOURS.len())].to_string()),
            label: None,
            properties,
            subtype: None,
            category: None,
        });
    }
    for name in WAYPOINTS {
        let Some((x, y)) = place(rng, &objects) else {
            break;
        };
        objects.push(CorpusObject {
            id: name.to_string(),
            class: "waypoint".into(),
            x: round(x),
            y: round(y),
            color: None,
            label: Some(name.to_string()),
            properties: BTreeMap::new(),
            subtype: None,
            category: None,
        });
    }
    CorpusWorld {
        world: index,
        objects,
        robot: None,
        speaker: None,
    }
}

fn round(v: f64) -> f64 {
    (v * 100.0).round() / 100.0
}

fn pick<'a, T>(rng: &mut ChaCha8Rng, items: &'a [T]) -> &'a T {
    &items[rng.random_range(0..items.len())]
}

fn word_for(class: &str) -> &'static str {
    CLASSES
        .iter()
        .find(|(c, _)| *c == class)
        .map_or("object", |(_, w)| w)
}

/// How often a reference by a landmark is tried before the thing's own words.
const RELATIONAL_FIRST: f64 = 0.2;

/// Ways to refer to object `i` that might single it out; the interpreter decides which do.
/// Returns those by the thing's own words and those by a landmark ([`relational`]).
fn references(
    rng: &mut ChaCha8Rng,
    parser: &Parser,
    gw: &GroundingWorld,
    i: usize,
) -> (Vec<String>, Vec<String>) {
    let t = &gw.things[i];
    if t.class == "waypoint" {
        return (vec![format!("waypoint {}", t.id)], Vec::new());
    }
    let w = word_for(&t.class);
    let mut refs = vec![format!("the {w}")];
    for sel in [
        "leftmost",
        "rightmost",
        "nearest",
        "closest",
        "farthest",
        "left",
        "right",
        "middle",
        "far",
    ] {
        refs.push(format!("the {sel} {w}"));
    }
    refs.push(format!("the {w} on the left"));
    refs.push(format!("the {w} on the right"));
    for (n, ord) in ["first", "second", "third"].iter().enumerate() {
        if n < 3 {
            refs.push(format!("the {ord} {w} from the left"));
            refs.push(format!("the {ord} {w} from the right"));
        }
    }
    if let Some(c) = &t.color {
        refs.push(format!("the {c} {w}"));
        refs.push(format!("the leftmost {c} {w}"));
    }
    for p in t.properties.keys() {
        refs.push(format!("the {p} {w}"));
    }
    (refs, relational(rng, parser, gw, i))
}

/// Ways to refer to object `i` by a landmark: "the barrel behind the cone", "the case between
/// the bench and the pole". Landmarks are of other classes; the interpreter decides which
/// references single `i` out.
fn relational(rng: &mut ChaCha8Rng, parser: &Parser, gw: &GroundingWorld, i: usize) -> Vec<String> {
    let t = &gw.things[i];
    let w = word_for(&t.class);
    let others: Vec<usize> = (0..gw.things.len())
        .filter(|&j| gw.things[j].class != t.class && gw.things[j].class != "waypoint")
        .collect();
    let mut refs = Vec::new();
    if others.is_empty() {
        return refs;
    }
    // Landmarks the listener can find, of those near the thing: each named so that it is
    // the only one ("the bench", "the nearest cone").
    let mut near = others.clone();
    near.sort_by(|&a, &b| {
        let d = |j: usize| gw.things[j].position.distance(t.position);
        d(a).total_cmp(&d(b))
    });
    let named: Vec<(usize, String)> = near
        .into_iter()
        .take(LANDMARKS_TRIED)
        .filter_map(|j| landmark_name(parser, gw, j).map(|n| (j, n)))
        .collect();
    let lw = match named.as_slice() {
        [] => format!("the {}", word_for(&gw.things[*pick(rng, &others)].class)),
        some => pick(rng, some).1.clone(),
    };
    for prep in [
        "near",
        "next to",
        "behind",
        "in front of",
        "to the left of",
        "to the right of",
    ] {
        refs.push(format!("the {w} {prep} {lw}"));
    }
    // Two landmarks that the thing lies between (closest to the segment joining them).
    let mut best: Option<(f64, usize, usize)> = None;
    for (k, (a, _)) in named.iter().enumerate() {
        for (b, _) in &named[k + 1..] {
            let (a, b) = (*a, *b);
            if let Some(d) = aside_of_segment(gw, i, a, b)
                && best.is_none_or(|(bd, ..)| d < bd)
            {
                best = Some((d, a, b));
            }
        }
    }
    if let Some((_, a, b)) = best {
        let name = |j: usize| named.iter().find(|(k, _)| *k == j).map(|(_, n)| n.as_str());
        if let (Some(la), Some(lb)) = (name(a), name(b)) {
            refs.push(format!("the {w} between {la} and {lb}"));
        }
    }
    refs
}

/// Things near a referent tried as its landmarks.
const LANDMARKS_TRIED: usize = 8;

/// A phrase that picks out thing `j` alone, by its class and at most one selector.
fn landmark_name(parser: &Parser, gw: &GroundingWorld, j: usize) -> Option<String> {
    let w = word_for(&gw.things[j].class);
    // Shortest and commonest first, as people name a landmark.
    [
        "",
        "nearest ",
        "left ",
        "right ",
        "farthest ",
        "leftmost ",
        "rightmost ",
    ]
    .iter()
    .map(|sel| format!("the {sel}{w}"))
    .find(|phrase| referents(parser, gw, phrase).is_some_and(|ids| ids == [j]))
}

/// How far thing `i` lies from the segment joining things `a` and `b`, if it lies along it.
fn aside_of_segment(gw: &GroundingWorld, i: usize, a: usize, b: usize) -> Option<f64> {
    let (p, pa, pb) = (
        gw.things[i].position,
        gw.things[a].position,
        gw.things[b].position,
    );
    let (ax, ay) = (pb.x - pa.x, pb.y - pa.y);
    let length2 = ax * ax + ay * ay;
    if length2 < 1e-9 {
        return None;
    }
    let (vx, vy) = (p.x - pa.x, p.y - pa.y);
    let t = (vx * ax + vy * ay) / length2;
    (0.05..=0.95)
        .contains(&t)
        .then(|| (vx * ay - vy * ax).abs() / length2.sqrt())
}

/// Resolves `phrase` in `gw`; returns the referents.
fn referents(parser: &Parser, gw: &GroundingWorld, phrase: &str) -> Option<Vec<usize>> {
    let parsed = parser.parse(phrase, &gw.names());
    let tree = parsed.trees.first()?.simplified();
    match Interpreter::new(gw).meaning(&tree) {
        Meaning::Answer { referents, .. } => Some(referents),
        _ => None,
    }
}

/// A unique way to refer to object `i`, if the generator finds one.
fn unique_reference(
    rng: &mut ChaCha8Rng,
    parser: &Parser,
    gw: &GroundingWorld,
    i: usize,
) -> Option<String> {
    let (mut own, mut by_landmark) = references(rng, parser, gw, i);
    // Prefer variety: shuffle, then take the first that singles the object out. A thing's own
    // words ("the leftmost barrel") nearly always do, so now and then a landmark is tried
    // first: without it the corpus would hardly say "behind" or "between" of a thing.
    let landmark_first = rng.random_bool(RELATIONAL_FIRST);
    own.shuffle(rng);
    by_landmark.shuffle(rng);
    // Two landmarks are rarely both the only ones of their classes; when they are, say so
    // more often than one reference in seven would.
    if rng.random_bool(0.5)
        && let Some(k) = by_landmark.iter().position(|r| r.contains(" between "))
    {
        let between = by_landmark.remove(k);
        by_landmark.insert(0, between);
    }
    let refs = if landmark_first {
        by_landmark.into_iter().chain(own).collect::<Vec<_>>()
    } else {
        let mut all: Vec<String> = own.into_iter().chain(by_landmark).collect();
        all.shuffle(rng);
        all
    };
    refs.into_iter()
        .find(|r| referents(parser, gw, r).is_some_and(|ids| ids == [i]))
}

/// One random instruction and what it should mean: a kind drawn by its share of the corpus,
/// then the instruction of that kind.
fn instruction(
    rng: &mut ChaCha8Rng,
    gw: &GroundingWorld,
    parser: &Parser,
) -> Option<(String, Intent)> {
    let draw = Draw::new(gw, parser);
    match rng.random_range(0..100u32) {
        0..=29 => draw.go_to(rng),
        30..=37 => draw.go_beside(rng),
        38..=47 => draw.act_on(rng),
        48..=53 => Some(bare_command(rng)),
        54..=57 => draw.with_manner(rng),
        58..=67 => draw.two_steps(rng),
        68..=73 => draw.sequenced(rng),
        74..=83 => draw.ambiguous(rng),
        84..=93 => draw.property_fact(rng),
        94..=97 => Some(draw.location_fact(rng)),
        _ => Some((
            "I am your commander".to_string(),
            Intent::Facts(vec![("operator".into(), "role".into(), "commander".into())]),
        )),
    }
}

/// Verbs of driving somewhere.
const DRIVE_VERBS: &[&str] = &["drive", "go", "navigate", "move", "head"];

fn verb(rng: &mut ChaCha8Rng) -> &'static str {
    // Named, or the return type would have `pick` look for a `str` among the verbs.
    pick::<&str>(rng, DRIVE_VERBS)
}

/// "report", "follow me", "stop", …: a command that names nothing.
fn bare_command(rng: &mut ChaCha8Rng) -> (String, Intent) {
    let (text, step) = pick(
        rng,
        &[
            ("report", (ActionKind::Report, None)),
            (
                "follow me",
                (ActionKind::Follow, Some("operator".to_string())),
            ),
            ("stop", (ActionKind::Stop, None)),
            ("wait", (ActionKind::Wait, None)),
            ("describe", (ActionKind::Report, None)),
        ],
    )
    .clone();
    (
        text.to_string(),
        Intent::Command {
            steps: vec![(step.0, step.1, None)],
            sequencing: None,
        },
    )
}

/// What an instruction in one world is drawn from: its things, and how to name one of them
/// uniquely. Each kind of instruction is a method; they draw from the generator's one random
/// stream in the order the corpus was generated with, so the shipped files stay reproducible.
struct Draw<'a> {
    gw: &'a GroundingWorld,
    parser: &'a Parser,
    /// Every thing but the waypoints.
    objects: Vec<usize>,
    waypoints: Vec<usize>,
}

impl<'a> Draw<'a> {
    fn new(gw: &'a GroundingWorld, parser: &'a Parser) -> Self {
        let objects: Vec<usize> = (0..gw.things.len())
            .filter(|&i| gw.things[i].class != "waypoint")
            .collect();
        let waypoints: Vec<usize> = (0..gw.things.len())
            .filter(|&i| gw.things[i].class == "waypoint")
            .collect();
        Draw {
            gw,
            parser,
            objects,
            waypoints,
        }
    }

    /// A thing and a phrase that picks it out alone: mostly an object; a waypoint now and
    /// then when `places` are targets too (one can drive to a waypoint, not push it).
    fn target_of(&self, rng: &mut ChaCha8Rng, places: bool) -> Option<(usize, String)> {
        let pool = if !self.objects.is_empty() && (!places || rng.random_bool(0.85)) {
            &self.objects
        } else if places {
            &self.waypoints
        } else {
            return None;
        };
        let i = *pick(rng, pool);
        unique_reference(rng, self.parser, self.gw, i).map(|r| (i, r))
    }

    /// A thing or a place to go to, and its phrase.
    fn target(&self, rng: &mut ChaCha8Rng) -> Option<(usize, String)> {
        self.target_of(rng, true)
    }

    fn id(&self, i: usize) -> String {
        self.gw.things[i].id.clone()
    }

    /// "drive to the red barrel", and now and then "come to me".
    fn go_to(&self, rng: &mut ChaCha8Rng) -> Option<(String, Intent)> {
        if rng.random_bool(0.06) {
            // The operator as a place to go: "come to me".
            let v = *pick(rng, &["come", "drive", "go", "head", "move"]);
            return Some((
                format!("{v} to me"),
                Intent::Command {
                    steps: vec![(ActionKind::Navigate, Some(self.gw.speaker.clone()), None)],
                    sequencing: None,
                },
            ));
        }
        let (i, r) = self.target(rng)?;
        Some((
            format!("{} to {r}", verb(rng)),
            Intent::Command {
                steps: vec![(ActionKind::Navigate, Some(self.id(i)), None)],
                sequencing: None,
            },
        ))
    }

    /// "go behind the cone": a drive to a place beside a thing.
    fn go_beside(&self, rng: &mut ChaCha8Rng) -> Option<(String, Intent)> {
        let (i, r) = self.target(rng)?;
        let (prep, rel) = *pick(
            rng,
            &[
                ("behind", Relation::Behind),
                ("in front of", Relation::InFrontOf),
                ("to the left of", Relation::LeftOf),
                ("to the right of", Relation::RightOf),
                ("near", Relation::Near),
            ],
        );
        Some((
            format!("{} {prep} {r}", verb(rng)),
            Intent::Command {
                steps: vec![(ActionKind::Navigate, Some(self.id(i)), Some(rel))],
                sequencing: None,
            },
        ))
    }

    /// "push the crate": an action on an object.
    fn act_on(&self, rng: &mut ChaCha8Rng) -> Option<(String, Intent)> {
        let (i, r) = self.target_of(rng, false)?;
        let (v, a) = *pick(
            rng,
            &[
                ("push", ActionKind::Push),
                ("clear", ActionKind::Clear),
                ("pick up", ActionKind::PickUp),
                ("inspect", ActionKind::Inspect),
                ("grab", ActionKind::PickUp),
            ],
        );
        Some((
            format!("{v} {r}"),
            Intent::Command {
                steps: vec![(a, Some(self.id(i)), None)],
                sequencing: None,
            },
        ))
    }

    /// "go slowly", or a drive with a manner: "move carefully to the cone".
    fn with_manner(&self, rng: &mut ChaCha8Rng) -> Option<(String, Intent)> {
        let m = *pick(rng, &["quickly", "slowly", "covertly", "carefully"]);
        if rng.random_bool(0.4) {
            return Some((
                format!("go {m}"),
                Intent::Command {
                    steps: vec![(ActionKind::Modify, None, None)],
                    sequencing: None,
                },
            ));
        }
        let (i, r) = self.target(rng)?;
        let text = if rng.random_bool(0.5) {
            format!("{} {m} to {r}", verb(rng))
        } else {
            format!("{} to {r} {m}", verb(rng))
        };
        Some((
            text,
            Intent::Command {
                steps: vec![(ActionKind::Navigate, Some(self.id(i)), None)],
                sequencing: None,
            },
        ))
    }

    /// Two steps in one instruction: "… and then report", "… but first …", "… then …".
    fn two_steps(&self, rng: &mut ChaCha8Rng) -> Option<(String, Intent)> {
        let (i, r) = self.target(rng)?;
        let (j, s) = self.target(rng)?;
        let id = |i: usize| self.id(i);
        Some(match rng.random_range(0..4u32) {
            0 => (
                format!("{} to {r} and then report", verb(rng)),
                Intent::Command {
                    steps: vec![
                        (ActionKind::Navigate, Some(id(i)), None),
                        (ActionKind::Report, None, None),
                    ],
                    sequencing: None,
                },
            ),
            1 => (
                format!("{} to {r} and then {} to {s}", verb(rng), verb(rng)),
                Intent::Command {
                    steps: vec![
                        (ActionKind::Navigate, Some(id(i)), None),
                        (ActionKind::Navigate, Some(id(j)), None),
                    ],
                    sequencing: None,
                },
            ),
            2 => (
                format!("{} to {r} but first {} to {s}", verb(rng), verb(rng)),
                Intent::Command {
                    steps: vec![
                        (ActionKind::Navigate, Some(id(j)), None),
                        (ActionKind::Navigate, Some(id(i)), None),
                    ],
                    sequencing: None,
                },
            ),
            _ => (
                format!("{} to {r} then {} to {s}", verb(rng), verb(rng)),
                Intent::Command {
                    steps: vec![
                        (ActionKind::Navigate, Some(id(i)), None),
                        (ActionKind::Navigate, Some(id(j)), None),
                    ],
                    sequencing: None,
                },
            ),
        })
    }

    /// A drive said as following the last command or replacing it: "after that go to …".
    fn sequenced(&self, rng: &mut ChaCha8Rng) -> Option<(String, Intent)> {
        let (i, r) = self.target(rng)?;
        let (lead, seq) = *pick(
            rng,
            &[
                ("after that", Sequencing::Then),
                ("then", Sequencing::Then),
                ("instead", Sequencing::Instead),
            ],
        );
        Some((
            format!("{lead} {} to {r}", verb(rng)),
            Intent::Command {
                steps: vec![(ActionKind::Navigate, Some(self.id(i)), None)],
                sequencing: Some(seq),
            },
        ))
    }

    /// Deliberately ambiguous: a class with several instances and no way to tell.
    fn ambiguous(&self, rng: &mut ChaCha8Rng) -> Option<(String, Intent)> {
        let gw = self.gw;
        let mut by_class: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
        for &i in &self.objects {
            by_class
                .entry(gw.things[i].class.as_str())
                .or_default()
                .push(i);
        }
        let several: Vec<(&str, Vec<usize>)> =
            by_class.into_iter().filter(|(_, v)| v.len() > 1).collect();
        if several.is_empty() {
            return None;
        }
        let (class, ids) = pick(rng, &several).clone();
        // Now and then by a colour several of them share: "the red barrel" of two red
        // barrels is as much a question as "the barrel".
        let mut by_colour: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
        for &i in &ids {
            if let Some(c) = gw.things[i].color.as_deref() {
                by_colour.entry(c).or_default().push(i);
            }
        }
        let shared: Vec<(&str, Vec<usize>)> =
            by_colour.into_iter().filter(|(_, v)| v.len() > 1).collect();
        let (words, ids) = if !shared.is_empty() && rng.random_bool(0.4) {
            let (colour, ids) = pick(rng, &shared).clone();
            (format!("{colour} {}", word_for(class)), ids)
        } else {
            (word_for(class).to_string(), ids)
        };
        Some((
            format!("{} to the {words}", verb(rng)),
            Intent::Ambiguous {
                candidates: ids.iter().map(|&i| self.id(i)).collect(),
            },
        ))
    }

    /// A declaration of a property: "the left barrel is not full".
    fn property_fact(&self, rng: &mut ChaCha8Rng) -> Option<(String, Intent)> {
        if self.objects.is_empty() {
            return None;
        }
        let i = *pick(rng, &self.objects);
        let r = unique_reference(rng, self.parser, self.gw, i)?;
        let p = *pick(rng, PROPERTIES);
        let negated = rng.random_bool(0.25);
        let text = if negated {
            format!("{r} is not {p}")
        } else {
            format!("{r} is {p}")
        };
        Some((
            text,
            Intent::Facts(vec![(self.id(i), p.to_string(), (!negated).to_string())]),
        ))
    }

    /// The robot told where it is: "your location is waypoint alpha".
    fn location_fact(&self, rng: &mut ChaCha8Rng) -> (String, Intent) {
        let i = *pick(rng, &self.waypoints);
        (
            format!("your location is waypoint {}", self.gw.things[i].id),
            Intent::Facts(vec![(
                "husky".into(),
                "location".into(),
                self.gw.things[i].id.clone(),
            )]),
        )
    }
}

/// Parses and interprets `text`; if it means what it was generated to mean, annotates it.
fn annotate(
    parser: &Parser,
    gw: &GroundingWorld,
    id: usize,
    world: usize,
    text: &str,
    intent: &Intent,
) -> Option<Example> {
    let parsed = parser.parse(text, &gw.names());
    if !parsed.words.unknown.is_empty() || !parsed.words.asked.is_empty() {
        return None;
    }
    let tree = parsed.trees.first()?.simplified();
    let interp = Interpreter::new(gw);
    let thing = |t: &Option<Target>| match t {
        Some(Target::Thing(i)) => Some(gw.things[*i].id.clone()),
        Some(Target::Speaker) => Some(gw.speaker.clone()),
        Some(Target::Robot) => Some(gw.robot.clone()),
        Some(Target::Place { .. }) | None => None,
    };
    let got = match interp.meaning(&tree) {
        Meaning::Command {
            actions,
            sequencing,
        } => {
            if let [a] = actions.as_slice() {
                if !a.candidates.is_empty() {
                    Intent::Ambiguous {
                        candidates: a
                            .candidates
                            .iter()
                            .map(|&i| gw.things[i].id.clone())
                            .collect(),
                    }
                } else {
                    Intent::Command {
                        steps: vec![(a.action?, thing(&a.target), a.relation)],
                        sequencing,
                    }
                }
            } else {
                let steps = actions
                    .iter()
                    .map(|a| a.action.map(|k| (k, thing(&a.target), a.relation)))
                    .collect::<Option<Vec<_>>>()?;
                Intent::Command { steps, sequencing }
            }
        }
        Meaning::Facts(facts) => Intent::Facts(
            facts
                .iter()
                .map(|f| {
                    (
                        thing(&Some(f.subject.clone())).unwrap_or_default(),
                        f.property.clone(),
                        f.value.clone(),
                    )
                })
                .collect(),
        ),
        // The corpus holds commands, facts and references only.
        Meaning::Answer { .. }
        | Meaning::Correction { .. }
        | Meaning::Negated { .. }
        | Meaning::Question(_)
        | Meaning::Yes
        | Meaning::No => return None,
    };
    if &got != intent {
        return None;
    }
    let phrases = phrase_symbols(&interp, &tree)
        .into_iter()
        .map(|s| s.into_iter().collect())
        .collect();
    Some(Example {
        id,
        world,
        text: text.to_string(),
        parse: tree.bracketed(),
        phrases,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_small_corpus_is_annotated_and_reproducible() {
        let parser = Parser::shipped().expect("grammar");
        let config = GeneratorConfig {
            seed: 3,
            worlds: 20,
            per_world: 3,
            max_objects: 30,
        };
        let (worlds, examples) = generate(&config, &parser);
        assert_eq!(worlds.len(), 20);
        assert!(examples.len() >= 50, "{} examples", examples.len());
        assert!(
            examples
                .iter()
                .all(|e| !e.phrases.is_empty() && !e.phrases[0].is_empty()),
            "every root phrase has symbols"
        );
        let again = generate(&config, &parser);
        assert_eq!(again.1, examples, "same seed, same corpus");
        let texts: Vec<&str> = examples.iter().map(|e| e.text.as_str()).collect();
        assert!(texts.iter().any(|t| t.contains(" is ")), "declaratives");
        assert!(
            texts
                .iter()
                .any(|t| t.contains("and then") || t.contains("but first")),
            "sequences"
        );
    }
}
