//! The grounding interface and the walking skeleton's grounder.
//!
//! [`Grounder`] is the seam the CKY parser and DCG/ADCG models plug into: utterance, world
//! snapshot, addressed robot and dialogue context in; grounded symbols out.
//! [`MinimalGrounder`] understands "drive/go/navigate to the <class>", "… to waypoint <name>",
//! an optional spatial word ("the left cone"), "report", and answers to its own questions.

use schemas::common::Pose2;
use schemas::grounding::{Candidate, GroundReply, GroundRequest, Grounding};
use schemas::mission::{Action, Goal, Relation};
use schemas::world::{Category, WorldObject, WorldSnapshot};

use crate::lexicon::Lexicon;
use crate::tokens::tokenize;

/// Language grounding: the meaning of an utterance in a world, from a robot's perspective.
pub trait Grounder: Send + Sync {
    fn ground(&self, request: &GroundRequest, world: &WorldSnapshot) -> GroundReply;
}

pub struct MinimalGrounder {
    lexicon: Lexicon,
}

impl MinimalGrounder {
    pub fn new(lexicon: Lexicon) -> Self {
        Self { lexicon }
    }
}

impl Default for MinimalGrounder {
    fn default() -> Self {
        Self::new(Lexicon::shipped())
    }
}

/// What a reference phrase asks for.
#[derive(Debug, Default)]
struct Reference {
    class: Option<String>,
    label: Option<String>,
    spatial: Option<String>,
    ordinal: Option<usize>,
}

impl Grounder for MinimalGrounder {
    fn ground(&self, request: &GroundRequest, world: &WorldSnapshot) -> GroundReply {
        let tokens = tokenize(&request.utterance);
        let viewpoint = request.robot.as_ref().map(|r| r.pose).unwrap_or_default();
        let verb = tokens.iter().find_map(|t| verb(&self.lexicon, t));
        let (reference, unknown) = self.reference(&tokens);

        if verb.is_none()
            && let Some(pending) = &request.context.pending
        {
            return self.answer(request, world, pending, &reference, unknown, viewpoint);
        }
        let reply = |grounding, considered| GroundReply {
            grounding,
            world_revision: world.revision,
            considered,
        };
        match verb {
            Some("report") => reply(
                Grounding::Actions {
                    actions: vec![Action::Report],
                    summary: "report what I see".into(),
                },
                vec![],
            ),
            Some("navigate") if reference.class.is_some() => {
                let candidates = self.candidates(world, &reference, viewpoint);
                let ids = candidates.iter().map(|o| o.id).collect();
                reply(self.navigate(&reference, &candidates, viewpoint), ids)
            }
            _ => {
                let text = if unknown.is_empty() {
                    format!(
                        "I did not understand \"{}\": try \"drive to the cone\" or \"report\".",
                        request.utterance.trim()
                    )
                } else {
                    format!(
                        "I don't know the word{} {}.",
                        if unknown.len() > 1 { "s" } else { "" },
                        quoted(&unknown)
                    )
                };
                reply(
                    Grounding::NotUnderstood {
                        unknown_words: unknown,
                        text,
                    },
                    vec![],
                )
            }
        }
    }
}

/// The skeleton's two verbs, read from the lexicon.
fn verb(lexicon: &Lexicon, word: &str) -> Option<&'static str> {
    match lexicon.sense(word, "VB")? {
        "navigate" => Some("navigate"),
        "report" => Some("report"),
        _ => None,
    }
}

/// The longest object-class phrase at the start of `tokens`: (class, words used).
fn class_at(lexicon: &Lexicon, tokens: &[String]) -> Option<(String, usize)> {
    lexicon
        .entries()
        .iter()
        .filter(|e| matches!(e.tag.as_str(), "NN" | "NNS"))
        .filter(|e| {
            !matches!(
                e.sense.as_str(),
                "left" | "right" | "middle" | "one" | "location" | "commander"
            )
        })
        .filter(|e| {
            e.words.len() <= tokens.len() && e.words.iter().zip(tokens).all(|(w, t)| w == t)
        })
        .max_by_key(|e| e.words.len())
        .map(|e| (e.sense.clone(), e.words.len()))
}

/// A spatial word, reduced to the skeleton's five orderings.
fn spatial(lexicon: &Lexicon, word: &str) -> Option<&'static str> {
    let sense = lexicon
        .sense(word, "JJ")
        .or_else(|| lexicon.sense(word, "JJS"))?;
    match sense {
        "left" | "leftmost" => Some("left"),
        "right" | "rightmost" => Some("right"),
        "middle" => Some("middle"),
        "near" | "nearest" => Some("near"),
        "far" | "farthest" => Some("far"),
        _ => None,
    }
}

fn ordinal(lexicon: &Lexicon, word: &str) -> Option<usize> {
    lexicon.sense(word, "OD")?.parse().ok()
}

fn quoted(words: &[String]) -> String {
    let q: Vec<String> = words.iter().map(|w| format!("\"{w}\"")).collect();
    q.join(", ")
}

impl MinimalGrounder {
    /// Reads the reference out of the tokens; returns it and the words the lexicon lacks.
    fn reference(&self, tokens: &[String]) -> (Reference, Vec<String>) {
        let mut r = Reference::default();
        let mut unknown = Vec::new();
        let mut i = 0;
        while i < tokens.len() {
            let t = &tokens[i];
            if let Some((class, used)) = class_at(&self.lexicon, &tokens[i..]) {
                if class == "waypoint" {
                    r.label = tokens.get(i + used).cloned();
                    i += used + 1;
                } else {
                    i += used;
                }
                r.class.get_or_insert_with(|| class.to_string());
                continue;
            }
            if let Some(s) = spatial(&self.lexicon, t) {
                r.spatial = Some(s.to_string());
            } else if let Some(n) = ordinal(&self.lexicon, t) {
                r.ordinal = Some(n);
            } else if !self.lexicon.vocabulary().any(|v| v == t) {
                unknown.push(t.clone());
            }
            i += 1;
        }
        (r, unknown)
    }

    /// World objects that fit the reference's class or label, ordered left to right as the
    /// robot sees them.
    fn candidates(
        &self,
        world: &WorldSnapshot,
        r: &Reference,
        viewpoint: Pose2,
    ) -> Vec<WorldObject> {
        let mut found: Vec<WorldObject> = world
            .objects
            .iter()
            .filter(|o| match (&r.class, &r.label) {
                (Some(c), Some(label)) if c == "waypoint" => {
                    o.category == Category::Waypoint
                        && o.label
                            .as_ref()
                            .is_some_and(|l| l.eq_ignore_ascii_case(label))
                }
                (Some(c), _) => {
                    o.object_type == *c
                        && matches!(
                            o.category,
                            Category::Object | Category::Person | Category::Region
                        )
                }
                _ => false,
            })
            .cloned()
            .collect();
        found.sort_by(|a, b| {
            let ya = viewpoint.to_local(a.pose.position()).y;
            let yb = viewpoint.to_local(b.pose.position()).y;
            yb.total_cmp(&ya)
        });
        found
    }

    fn navigate(&self, r: &Reference, candidates: &[WorldObject], viewpoint: Pose2) -> Grounding {
        let class = r.class.as_deref().unwrap_or("object");
        let word = self
            .lexicon
            .word_for(class, "NN")
            .unwrap_or_else(|| class.to_string());
        let word = word.as_str();
        let chosen = select(candidates, r.spatial.as_deref(), r.ordinal, viewpoint);
        match chosen.as_slice() {
            [] if class == "waypoint" => Grounding::NoReferent {
                text: format!(
                    "I don't know a waypoint {}.",
                    r.label.as_deref().unwrap_or("with that name")
                ),
            },
            [] => Grounding::NoReferent {
                text: format!("I don't see {} {word}.", article(word)),
            },
            [one] => {
                let phrase = match (&one.label, class) {
                    (Some(l), "waypoint") => format!("waypoint {l}"),
                    _ => match &r.spatial {
                        Some(s) => format!("the {s} {word}"),
                        None => format!("the {word}"),
                    },
                };
                Grounding::Actions {
                    actions: vec![Action::Navigate {
                        goal: Goal {
                            object: one.id,
                            phrase: phrase.clone(),
                            object_type: one.object_type.clone(),
                            position: one.pose.position(),
                        },
                        relation: Relation::At,
                        modifiers: vec![],
                    }],
                    summary: format!("navigate to {phrase}"),
                }
            }
            many => {
                let candidates: Vec<Candidate> = describe(many, word);
                let phrases: Vec<&str> = candidates.iter().map(|c| c.phrase.as_str()).collect();
                Grounding::Ambiguous {
                    question: format!("Did you mean {}?", or_list(&phrases)),
                    candidates,
                }
            }
        }
    }

    /// Resolves an answer ("the left one", "the second cone") against the pending question.
    fn answer(
        &self,
        request: &GroundRequest,
        world: &WorldSnapshot,
        pending: &schemas::grounding::PendingQuestion,
        answer: &Reference,
        unknown: Vec<String>,
        viewpoint: Pose2,
    ) -> GroundReply {
        let asked: Vec<WorldObject> = pending
            .candidates
            .iter()
            .filter_map(|c| world.objects.iter().find(|o| o.id == c.object).cloned())
            .collect();
        let mut ordered = asked.clone();
        ordered.sort_by(|a, b| {
            viewpoint
                .to_local(b.pose.position())
                .y
                .total_cmp(&viewpoint.to_local(a.pose.position()).y)
        });
        let chosen = select(
            &ordered,
            answer.spatial.as_deref(),
            answer.ordinal,
            viewpoint,
        );
        let narrowed = if answer.spatial.is_none() && answer.ordinal.is_none() {
            ordered.clone()
        } else {
            chosen
        };
        if narrowed.len() == ordered.len() && !unknown.is_empty() {
            let text = format!(
                "I don't know the word{} {}.",
                if unknown.len() > 1 { "s" } else { "" },
                quoted(&unknown)
            );
            return GroundReply {
                grounding: Grounding::NotUnderstood {
                    unknown_words: unknown,
                    text,
                },
                world_revision: world.revision,
                considered: vec![],
            };
        }
        // Re-ground the original command in a world holding only the chosen candidates.
        let restricted = WorldSnapshot {
            revision: world.revision,
            objects: narrowed,
        };
        let original = GroundRequest {
            utterance: pending.utterance.clone(),
            robot: request.robot.clone(),
            context: Default::default(),
        };
        let mut reply = self.ground(&original, &restricted);
        if let Grounding::Actions { actions, summary } = &mut reply.grounding {
            let mut by_answer = None;
            for a in actions.iter_mut() {
                if let Action::Navigate { goal, .. } = a
                    && let Some(c) = pending.candidates.iter().find(|c| c.object == goal.object)
                {
                    goal.phrase = c.phrase.clone();
                    by_answer = Some(c.phrase.clone());
                }
            }
            if let Some(phrase) = by_answer {
                *summary = format!("navigate to {phrase}");
            }
        }
        reply
    }
}

/// Picks candidates (ordered left to right) by a spatial word or an ordinal.
fn select(
    ordered: &[WorldObject],
    spatial: Option<&str>,
    ordinal: Option<usize>,
    viewpoint: Pose2,
) -> Vec<WorldObject> {
    let dist = |o: &WorldObject| viewpoint.position().distance(o.pose.position());
    let pick = |o: Option<&WorldObject>| o.cloned().into_iter().collect::<Vec<_>>();
    if ordered.len() <= 1 {
        return ordered.to_vec();
    }
    if let Some(n) = ordinal {
        return pick(ordered.get(n.saturating_sub(1)));
    }
    match spatial {
        Some("left") => pick(ordered.first()),
        Some("right") => pick(ordered.last()),
        Some("middle") if ordered.len() % 2 == 1 => pick(ordered.get(ordered.len() / 2)),
        Some("near") => pick(ordered.iter().min_by(|a, b| dist(a).total_cmp(&dist(b)))),
        Some("far") => pick(ordered.iter().max_by(|a, b| dist(a).total_cmp(&dist(b)))),
        _ => ordered.to_vec(),
    }
}

/// A phrase for each candidate (ordered left to right) that tells it from the others.
fn describe(ordered: &[WorldObject], word: &str) -> Vec<Candidate> {
    let n = ordered.len();
    ordered
        .iter()
        .enumerate()
        .map(|(i, o)| {
            let phrase = match (n, i) {
                (2, 0) => format!("the left {word}"),
                (2, _) => format!("the right {word}"),
                (3, 1) => format!("the middle {word}"),
                (_, 0) => format!("the leftmost {word}"),
                (_, i) if i == n - 1 => format!("the rightmost {word}"),
                (_, i) => format!("the {} {word} from the left", ordinal_word(i + 1)),
            };
            Candidate {
                object: o.id,
                phrase,
            }
        })
        .collect()
}

fn ordinal_word(n: usize) -> String {
    match n {
        1 => "first".into(),
        2 => "second".into(),
        3 => "third".into(),
        4 => "fourth".into(),
        5 => "fifth".into(),
        n => format!("{n}th"),
    }
}

fn or_list(items: &[&str]) -> String {
    match items {
        [] => String::new(),
        [one] => (*one).to_string(),
        [a, b] => format!("{a} or {b}"),
        [rest @ .., last] => format!("{}, or {last}", rest.join(", ")),
    }
}

fn article(word: &str) -> &'static str {
    if word.starts_with(['a', 'e', 'i', 'o', 'u']) {
        "an"
    } else {
        "a"
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use schemas::common::Vec2;
    use schemas::grounding::{DialogueContext, PendingQuestion, RobotContext};
    use schemas::world::{Geometry, Source};
    use std::collections::BTreeMap;
    use uuid::Uuid;

    fn obj(t: &str, cat: Category, label: Option<&str>, x: f64, y: f64) -> WorldObject {
        WorldObject {
            id: Uuid::new_v4(),
            category: cat,
            object_type: t.into(),
            subtype: None,
            label: label.map(str::to_string),
            pose: Pose2::new(x, y, 0.0),
            velocity: Vec2::default(),
            geometry: Geometry::Point,
            color: None,
            properties: BTreeMap::new(),
            source: Source::Map,
            observations: 1,
            updated_unix_ms: 0,
            revision: 1,
        }
    }

    fn world(objects: Vec<WorldObject>) -> WorldSnapshot {
        WorldSnapshot {
            revision: 5,
            objects,
        }
    }

    fn request(text: &str) -> GroundRequest {
        GroundRequest {
            utterance: text.into(),
            robot: Some(RobotContext {
                name: "husky".into(),
                pose: Pose2::default(),
                capabilities: vec![],
            }),
            context: DialogueContext::default(),
        }
    }

    fn goal_of(g: &Grounding) -> Uuid {
        match g {
            Grounding::Actions { actions, .. } => match &actions[0] {
                Action::Navigate { goal, .. } => goal.object,
                other => panic!("not a navigation: {other:?}"),
            },
            other => panic!("not actions: {other:?}"),
        }
    }

    #[test]
    fn one_cone_is_a_navigation_goal() {
        let cone = obj("cone", Category::Object, None, 6.0, 1.5);
        let w = world(vec![
            cone.clone(),
            obj("barrel", Category::Object, None, 3.0, 0.0),
        ]);
        let g = MinimalGrounder::default();
        for text in [
            "drive to the cone",
            "Go to the CONE.",
            "navigate to the traffic cone",
        ] {
            assert_eq!(
                goal_of(&g.ground(&request(text), &w).grounding),
                cone.id,
                "{text}"
            );
        }
    }

    #[test]
    fn waypoints_are_found_by_name() {
        let alpha = obj("waypoint", Category::Waypoint, Some("alpha"), 10.0, -3.0);
        let w = world(vec![alpha.clone()]);
        let g = MinimalGrounder::default();
        assert_eq!(
            goal_of(&g.ground(&request("go to waypoint alpha"), &w).grounding),
            alpha.id
        );
        assert!(matches!(
            g.ground(&request("go to waypoint zulu"), &w).grounding,
            Grounding::NoReferent { .. }
        ));
    }

    #[test]
    fn two_cones_ask_and_the_answer_resolves() {
        let left = obj("cone", Category::Object, None, 6.0, 2.0);
        let right = obj("cone", Category::Object, None, 6.0, -2.0);
        let w = world(vec![right.clone(), left.clone()]);
        let g = MinimalGrounder::default();
        let reply = g.ground(&request("drive to the cone"), &w);
        let Grounding::Ambiguous {
            question,
            candidates,
        } = reply.grounding
        else {
            panic!("should ask")
        };
        assert_eq!(question, "Did you mean the left cone or the right cone?");
        let mut answer = request("the right one");
        answer.context.pending = Some(PendingQuestion {
            utterance: "drive to the cone".into(),
            question,
            candidates,
        });
        assert_eq!(goal_of(&g.ground(&answer, &w).grounding), right.id);
        answer.utterance = "the left cone".into();
        assert_eq!(goal_of(&g.ground(&answer, &w).grounding), left.id);
        assert_eq!(
            goal_of(&g.ground(&request("drive to the left cone"), &w).grounding),
            left.id
        );
    }

    #[test]
    fn three_cones_get_three_distinct_phrases() {
        let w = world(vec![
            obj("cone", Category::Object, None, 6.0, 2.0),
            obj("cone", Category::Object, None, 6.0, 0.0),
            obj("cone", Category::Object, None, 6.0, -2.0),
        ]);
        let reply = MinimalGrounder::default().ground(&request("drive to the cone"), &w);
        let Grounding::Ambiguous { question, .. } = reply.grounding else {
            panic!("should ask")
        };
        assert_eq!(
            question,
            "Did you mean the leftmost cone, the middle cone, or the rightmost cone?"
        );
    }

    #[test]
    fn unknown_words_are_named_and_missing_objects_explained() {
        let g = MinimalGrounder::default();
        let w = world(vec![]);
        match g.ground(&request("flarb to the zorp"), &w).grounding {
            Grounding::NotUnderstood {
                unknown_words,
                text,
            } => {
                assert_eq!(unknown_words, ["flarb", "zorp"]);
                assert!(text.contains("\"flarb\""), "{text}");
            }
            other => panic!("{other:?}"),
        }
        match g.ground(&request("drive to the barrel"), &w).grounding {
            Grounding::NoReferent { text } => assert_eq!(text, "I don't see a barrel."),
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            g.ground(&request("report"), &w).grounding,
            Grounding::Actions { ref actions, .. } if actions == &vec![Action::Report]
        ));
    }

    #[test]
    fn the_shipped_lexicon_parses() {
        let l =
            Lexicon::parse("data/lexicon.toml", crate::lexicon::DEFAULT_LEXICON).expect("parses");
        assert_eq!(verb(&l, "drive"), Some("navigate"));
    }
}
