//! Questions about the world, answered in words from what the world model holds, as the
//! addressed robot sees it: where and how far (from the robot's viewpoint), how many, what
//! colour, what it sees, whether a property holds (the belief, in words and as a number),
//! whether something is there, which one. Nothing moves; only "check whether the barrel is
//! empty" becomes a push, on a robot with an arm to push with.

use schemas::common::Capability;
use schemas::grounding::{GroundRequest, Grounding};

use super::words::{article, goal_of};
use super::{Outcome, ParseGrounder};
use crate::model::proactive::LookupTable;
use crate::semantics::interpret::{ActionMeaning, Target};
use crate::semantics::question::{Question, Subject};
use crate::semantics::symbols::{ActionKind, Relation};
use crate::semantics::world::GroundingWorld;

/// A number as a word, for counts people say ("four barrels").
fn number_word(n: usize) -> String {
    const WORDS: [&str; 11] = [
        "no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
    ];
    WORDS
        .get(n)
        .map_or_else(|| n.to_string(), |w| w.to_string())
}

/// "ahead of me", "to my left", "behind me to my right": a direction seen from the robot.
fn direction(local: schemas::common::Vec2) -> &'static str {
    let bearing = local.y.atan2(local.x).to_degrees();
    let side_left = bearing > 0.0;
    match bearing.abs() {
        b if b < 20.0 => "ahead of me",
        b if b < 70.0 => {
            if side_left {
                "ahead of me, to my left"
            } else {
                "ahead of me, to my right"
            }
        }
        b if b < 110.0 => {
            if side_left {
                "to my left"
            } else {
                "to my right"
            }
        }
        b if b < 160.0 => {
            if side_left {
                "behind me, to my left"
            } else {
                "behind me, to my right"
            }
        }
        _ => "behind me",
    }
}

/// A belief as words people weigh: "Yes", "Probably", "I don't know", "Probably not", "No".
fn belief_words(p: f64) -> &'static str {
    match p {
        p if p >= 0.95 => "Yes",
        p if p >= 0.65 => "Probably",
        p if p > 0.35 => "I don't know",
        p if p > 0.05 => "Probably not",
        _ => "No",
    }
}

/// Capitalised first letter, for a phrase that opens a sentence.
fn capital(s: &str) -> String {
    let mut c = s.chars();
    c.next().map_or_else(String::new, |f| {
        f.to_uppercase().collect::<String>() + c.as_str()
    })
}

impl ParseGrounder {
    /// The plural of a class noun as the lexicon has it ("barrels", "people").
    pub(super) fn plural(&self, class: &str) -> String {
        self.parser
            .lexicon
            .word_for(class, "NNS")
            .unwrap_or_else(|| format!("{}s", self.noun(class)))
    }

    /// "four barrels", "one cone", "no tanks".
    fn count_words(&self, n: usize, class: &str) -> String {
        let noun = if n == 1 {
            self.noun(class)
        } else {
            self.plural(class)
        };
        format!("{} {noun}", number_word(n))
    }

    /// What the world holds, by kind, most first: "four barrels, a cone and a gas can".
    fn inventory(&self, world: &GroundingWorld, ids: &[usize]) -> String {
        let mut kinds: Vec<(String, usize)> = Vec::new();
        for &i in ids {
            let class = &world.things[i].class;
            if matches!(class.as_str(), "waypoint" | "road" | "grass" | "building") {
                continue;
            }
            match kinds.iter_mut().find(|(c, _)| c == class) {
                Some(k) => k.1 += 1,
                None => kinds.push((class.clone(), 1)),
            }
        }
        kinds.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        let parts: Vec<String> = kinds
            .iter()
            .take(6)
            .map(|(class, n)| match n {
                1 => {
                    let w = self.noun(class);
                    format!("{} {w}", article(&w))
                }
                n => self.count_words(*n, class),
            })
            .collect();
        match parts.as_slice() {
            [] => "nothing I know of".into(),
            [one] => one.clone(),
            [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
        }
    }

    pub(super) fn answer(
        &self,
        request: &GroundRequest,
        world: &GroundingWorld,
        question: &Question,
        mut table: Option<&mut LookupTable>,
    ) -> (Outcome, Vec<usize>) {
        let text_of = |t: String| Ok(Grounding::Answer { text: t });
        match question {
            Question::Where(Subject::Robot) => (text_of(where_am_i(world)), vec![]),
            Question::Where(Subject::Speaker) => (
                text_of("I don't know where you are; I only know what I see.".into()),
                vec![],
            ),
            Question::Where(Subject::Things { ids, class })
            | Question::HowFar(Subject::Things { ids, class }) => {
                let how_far = matches!(question, Question::HowFar(_));
                if ids.is_empty() {
                    return (text_of(self.unseen(class.as_deref())), vec![]);
                }
                (
                    text_of(self.where_things(world, ids, how_far, table)),
                    ids.clone(),
                )
            }
            Question::HowFar(_) => (text_of("I am here.".into()), vec![]),
            Question::Count { ids, class } => {
                let class = class.clone().unwrap_or_else(|| "thing".into());
                let text = match ids.len() {
                    0 => format!("I don't see any {}.", self.plural(&class)),
                    n => format!("I see {}.", self.count_words(n, &class)),
                };
                (text_of(text), ids.clone())
            }
            Question::WhatSee => {
                let all: Vec<usize> = (0..world.things.len()).collect();
                (
                    text_of(format!("I see {}.", self.inventory(world, &all))),
                    vec![],
                )
            }
            Question::WhatToward(way) => {
                let (text, ids) = self.what_toward(world, *way);
                (text_of(text), ids)
            }
            Question::Color(Subject::Things { ids, .. }) => {
                (text_of(self.colours(world, ids, table)), ids.clone())
            }
            Question::Color(_) => (text_of("I am the colour I was painted.".into()), vec![]),
            Question::Holds {
                ids,
                class,
                property,
                negated,
                check,
            } => {
                if *check && let Some(a) = push_to_find_out(request, ids, class, property) {
                    return self.command(request, world, &[a], None, table);
                }
                if ids.is_empty() {
                    return (text_of(self.unseen(class.as_deref())), vec![]);
                }
                (
                    text_of(self.beliefs(world, ids, property, *negated, table)),
                    ids.clone(),
                )
            }
            Question::Exists { ids, class } => {
                let class = class.clone().unwrap_or_else(|| "thing".into());
                let text = match ids.as_slice() {
                    [] => {
                        let word = self.noun(&class);
                        format!("No, I don't see {} {word}.", article(&word))
                    }
                    [one] => format!(
                        "Yes, I see {}.",
                        self.name_of(world, *one, table.as_deref_mut())
                    ),
                    many => format!("Yes, I see {}.", self.count_words(many.len(), &class)),
                };
                (text_of(text), ids.clone())
            }
            Question::Which { ids, class } => {
                let text = match ids.as_slice() {
                    [] => format!(
                        "None of the {} I see.",
                        self.plural(class.as_deref().unwrap_or("thing"))
                    ),
                    [one] => format!("{}.", capital(&self.name_of(world, *one, table))),
                    many => format!("{} of them.", capital(&number_word(many.len()))),
                };
                (text_of(text), ids.clone())
            }
        }
    }

    /// "The left barrel is 7 m ahead of me to my left.", or how far, for up to four things.
    fn where_things(
        &self,
        world: &GroundingWorld,
        ids: &[usize],
        how_far: bool,
        mut table: Option<&mut LookupTable>,
    ) -> String {
        let lines: Vec<String> = ids
            .iter()
            .take(4)
            .map(|&i| {
                let name = capital(&self.name_of(world, i, table.as_deref_mut()));
                let d = world.distance(i);
                if how_far {
                    format!("{name} is {d:.0} m away.")
                } else {
                    format!("{name} is {d:.0} m {}.", direction(world.local(i)))
                }
            })
            .collect();
        lines.join(" ")
    }

    /// What the robot sees toward one side ("To my left I see …"), and those things.
    fn what_toward(&self, world: &GroundingWorld, way: Relation) -> (String, Vec<usize>) {
        let ids: Vec<usize> = (0..world.things.len())
            .filter(|&i| {
                let p = world.local(i);
                match way {
                    Relation::Left => p.y > 0.5 && p.y > p.x.abs() * 0.25,
                    Relation::Right => p.y < -0.5 && -p.y > p.x.abs() * 0.25,
                    Relation::Behind => p.x < 0.0,
                    _ => p.x > 0.0,
                }
            })
            .collect();
        let where_words = match way {
            Relation::Left => "To my left",
            Relation::Right => "To my right",
            Relation::Behind => "Behind me",
            _ => "Ahead of me",
        };
        (
            format!("{where_words} I see {}.", self.inventory(world, &ids)),
            ids,
        )
    }

    /// The colours of up to four things, or that it is not known.
    fn colours(
        &self,
        world: &GroundingWorld,
        ids: &[usize],
        mut table: Option<&mut LookupTable>,
    ) -> String {
        let lines: Vec<String> = ids
            .iter()
            .take(4)
            .map(|&i| {
                let name = capital(&self.name_of(world, i, table.as_deref_mut()));
                match &world.things[i].color {
                    Some(c) => format!("{name} is {c}."),
                    None => format!("I don't know what colour {} is.", name.to_lowercase()),
                }
            })
            .collect();
        if lines.is_empty() {
            "I don't see it.".into()
        } else {
            lines.join(" ")
        }
    }

    /// Whether `property` holds (or, `negated`, does not) of up to four things: the belief,
    /// in words and as a number.
    fn beliefs(
        &self,
        world: &GroundingWorld,
        ids: &[usize],
        property: &str,
        negated: bool,
        mut table: Option<&mut LookupTable>,
    ) -> String {
        let lines: Vec<String> = ids
            .iter()
            .take(4)
            .map(|&i| {
                let name = self.name_of(world, i, table.as_deref_mut());
                match world.things[i].properties.get(property) {
                    Some(&p) => {
                        let p = if negated { 1.0 - p } else { p };
                        let not = if negated { "not " } else { "" };
                        format!(
                            "{}: {name} is {not}{property} (belief {p:.2}).",
                            belief_words(p)
                        )
                    }
                    None => format!("I don't know whether {name} is {property}."),
                }
            })
            .collect();
        lines.join(" ")
    }
}

/// "I am at waypoint alpha.", or where the robot is and how far from the nearest waypoint.
fn where_am_i(world: &GroundingWorld) -> String {
    let here = world.viewpoint.position();
    let near = world
        .things
        .iter()
        .enumerate()
        .filter(|(_, t)| t.class == "waypoint")
        .min_by(|a, b| {
            a.1.position
                .distance(here)
                .total_cmp(&b.1.position.distance(here))
        });
    match near {
        Some((i, t)) if t.position.distance(here) < 2.0 => {
            format!("I am at {}.", goal_of(world, i, None).phrase)
        }
        Some((i, t)) => format!(
            "I am at x {:.1}, y {:.1}, {:.0} m from {}.",
            here.x,
            here.y,
            t.position.distance(here),
            goal_of(world, i, None).phrase
        ),
        None => format!("I am at x {:.1}, y {:.1}.", here.x, here.y),
    }
}

/// "Check whether the barrel is empty", to a robot that can push: it goes and finds out
/// (paper §5.4), by pushing what was asked about. `None` when the robot cannot push, or
/// pushing says nothing of the property.
fn push_to_find_out(
    request: &GroundRequest,
    ids: &[usize],
    class: &Option<String>,
    property: &str,
) -> Option<ActionMeaning> {
    let can_push = request
        .robot
        .as_ref()
        .is_some_and(|r| r.capabilities.contains(&Capability::Push));
    if !(can_push && matches!(property, "full" | "empty" | "heavy" | "light")) {
        return None;
    }
    Some(ActionMeaning {
        action: Some(ActionKind::Push),
        target: match ids {
            [one] => Some(Target::Thing(*one)),
            _ => None,
        },
        candidates: if ids.len() > 1 { ids.to_vec() } else { vec![] },
        class: class.clone(),
        unresolved: ids.is_empty(),
        ..ActionMeaning::default()
    })
}
