//! Questions about the world, answered in words from what the world model holds, as the
//! addressed robot sees it: where and how far (from the robot's viewpoint), how many, what
//! colour, what it sees, whether a property holds (the belief, in words and as a number),
//! whether something is there, which one. Nothing moves; only "check whether the barrel is
//! empty" becomes a push, on a robot with an arm to push with.

use schemas::common::Capability;
use schemas::grounding::{GroundRequest, Grounding};

use super::words::{article, goal_of};
use super::{Outcome, ParseGrounder};
use crate::generation::proactive::LookupTable;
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
            Question::Where(Subject::Robot) => {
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
                let text = match near {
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
                };
                (text_of(text), vec![])
            }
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
                (text_of(lines.join(" ")), ids.clone())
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
                    text_of(format!(
                        "{where_words} I see {}.",
                        self.inventory(world, &ids)
                    )),
                    ids,
                )
            }
            Question::Color(Subject::Things { ids, .. }) => {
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
                let text = if lines.is_empty() {
                    "I don't see it.".into()
                } else {
                    lines.join(" ")
                };
                (text_of(text), ids.clone())
            }
            Question::Color(_) => (text_of("I am the colour I was painted.".into()), vec![]),
            Question::Holds {
                ids,
                class,
                property,
                negated,
                check,
            } => {
                // "Check whether the barrel is empty", to a robot that can push: it goes and
                // finds out (paper §5.4).
                let can_push = request
                    .robot
                    .as_ref()
                    .is_some_and(|r| r.capabilities.contains(&Capability::Push));
                if *check
                    && can_push
                    && matches!(property.as_str(), "full" | "empty" | "heavy" | "light")
                {
                    let a = ActionMeaning {
                        action: Some(ActionKind::Push),
                        target: match ids.as_slice() {
                            [one] => Some(Target::Thing(*one)),
                            _ => None,
                        },
                        candidates: if ids.len() > 1 { ids.clone() } else { vec![] },
                        class: class.clone(),
                        unresolved: ids.is_empty(),
                        ..ActionMeaning::default()
                    };
                    return self.command(request, world, &[a], None, table);
                }
                if ids.is_empty() {
                    return (text_of(self.unseen(class.as_deref())), vec![]);
                }
                let lines: Vec<String> = ids
                    .iter()
                    .take(4)
                    .map(|&i| {
                        let name = self.name_of(world, i, table.as_deref_mut());
                        match world.things[i].properties.get(property) {
                            Some(&p) => {
                                let p = if *negated { 1.0 - p } else { p };
                                let not = if *negated { "not " } else { "" };
                                format!(
                                    "{}: {name} is {not}{property} (belief {p:.2}).",
                                    belief_words(p)
                                )
                            }
                            None => format!("I don't know whether {name} is {property}."),
                        }
                    })
                    .collect();
                (text_of(lines.join(" ")), ids.clone())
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
}
