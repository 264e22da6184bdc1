//! Meanings on the wire: commands (one action for each of several, places with no object,
//! turns and drives by a distance, what to keep away from), negated commands, declared facts.

use schemas::grounding::{
    DeclaredFact, FactSubject, GroundRequest, Grounding, Sequencing as WireSequencing,
};
use schemas::mission::{Action, Goal, Modifier as WireModifier};
use uuid::Uuid;

use super::dialogue::index_of;
use super::words::*;
use super::{Outcome, ParseGrounder, speaker_thing};
use crate::model::proactive::LookupTable;
use crate::semantics::interpret::{ActionMeaning, FactMeaning, Target, targets_of};
use crate::semantics::symbols::{ActionKind, Sequencing};
use crate::semantics::world::GroundingWorld;

/// `ids` in the order a robot would visit them: nearest first from where it is, then the
/// nearest from there; of two as near, the one further left.
pub(super) fn tour(world: &GroundingWorld, ids: &[usize]) -> Vec<usize> {
    let mut left = world.left_to_right(ids);
    let mut at = world.viewpoint.position();
    let mut out = Vec::with_capacity(left.len());
    while !left.is_empty() {
        let mut best = 0;
        for k in 1..left.len() {
            let d = world.things[left[k]].position.distance(at);
            let b = world.things[left[best]].position.distance(at);
            if d < b - 0.05 {
                best = k;
            }
        }
        let next = left.remove(best);
        at = world.things[next].position;
        out.push(next);
    }
    out
}

/// A place as a goal: no object of the world model, only a point.
fn place_goal(at: schemas::common::Vec2, phrase: &str) -> Goal {
    Goal {
        object: Uuid::nil(),
        phrase: phrase.to_string(),
        object_type: "place".into(),
        position: at,
    }
}

/// "go to the cone", "push the left barrel", "follow you": what not to do, in words.
fn negated_words(kind: ActionKind, relation: Option<&str>, what: &str) -> String {
    match kind {
        ActionKind::Navigate => format!("go {} {what}", relation.unwrap_or("to")),
        ActionKind::Report => "report".into(),
        other => format!("{} {what}", verb_word(other)),
    }
}

/// "OK, I won't go to the cone, and I will keep away from the barrels."
/// Then what was to be kept away from and is not in sight ("I don't see a truck.").
fn negated_text(wont: &[String], kept_from: &[String], unseen: &[String]) -> String {
    let wont = (!wont.is_empty()).then(|| format!("I won't {}", wont.join(" or ")));
    let keep = (!kept_from.is_empty())
        .then(|| format!("I will keep away from {}", kept_from.join(" and ")));
    let mut text = match (wont, keep) {
        (Some(w), Some(k)) => format!("OK, {w}, and {k}."),
        (Some(one), None) | (None, Some(one)) => format!("OK, {one}."),
        (None, None) => String::new(),
    };
    for line in unseen {
        if !text.is_empty() {
            text.push(' ');
        }
        text.push_str(line);
    }
    text
}

/// The goal a target is on the wire, and the thing it refers to; or why there is none to go
/// to (the speaker unseen, the robot itself).
fn goal_of_target(
    world: &GroundingWorld,
    target: Option<&Target>,
    phrase: Option<&str>,
) -> Result<(Option<Goal>, Option<usize>), Grounding> {
    Ok(match target {
        Some(Target::Thing(i)) => (Some(goal_of(world, *i, phrase)), Some(*i)),
        Some(Target::Speaker) => match speaker_thing(world) {
            Ok(i) => (
                Some(Goal {
                    phrase: "you".into(),
                    ..goal_of(world, i, None)
                }),
                Some(i),
            ),
            Err(unseen) => {
                return Err(Grounding::NoReferent {
                    text: unseen.to_string(),
                });
            }
        },
        Some(Target::Robot) => {
            return Err(Grounding::NoReferent {
                text: "I can't go to myself.".into(),
            });
        }
        Some(Target::Place { at, phrase }) => (Some(place_goal(*at, phrase)), None),
        None => (None, None),
    })
}

/// What a drive keeps away from: what the command said (`commanded`), then what the dialogue
/// still holds (`standing`), each once, but not the thing it goes to; named as the operator's
/// own words named it, where they did.
fn avoid_goals(
    request: &GroundRequest,
    world: &GroundingWorld,
    commanded: &[usize],
    standing: &[usize],
    goal_thing: Option<usize>,
) -> Vec<Goal> {
    commanded
        .iter()
        .chain(standing)
        .copied()
        .filter(|i| Some(*i) != goal_thing)
        .fold(Vec::new(), |mut seen: Vec<usize>, i| {
            if !seen.contains(&i) {
                seen.push(i);
            }
            seen
        })
        .into_iter()
        .map(|i| {
            let said = request
                .context
                .avoid
                .iter()
                .find(|c| index_of(world, c.object) == Some(i))
                .map(|c| c.phrase.as_str());
            goal_of(world, i, said)
        })
        .collect()
}

/// An action of `kind` on the wire; `None` for one that sends nothing of its own (going
/// back, keeping away from a thing); an error when it needs a goal and has none.
fn wire_action(
    a: &ActionMeaning,
    kind: ActionKind,
    goal: Option<Goal>,
    modifiers: Vec<WireModifier>,
    avoid: Vec<Goal>,
) -> Result<Option<Action>, Grounding> {
    Ok(Some(match (kind, goal) {
        (ActionKind::Navigate, Some(goal)) => Action::Navigate {
            goal,
            relation: wire_relation(a.relation),
            modifiers,
            avoid,
        },
        (ActionKind::Follow, Some(goal)) => Action::Follow { goal },
        (ActionKind::Push, Some(goal)) => Action::Push { goal },
        (ActionKind::Clear, Some(goal)) => Action::Clear { goal },
        (ActionKind::PickUp, Some(goal)) => Action::PickUp { goal },
        (ActionKind::Place, Some(goal)) => Action::Place { goal },
        (ActionKind::Inspect, Some(goal)) => Action::Inspect { goal },
        (ActionKind::Report, _) => Action::Report,
        (ActionKind::Stop, _) => Action::Stop,
        (ActionKind::Wait, _) => Action::Wait,
        (ActionKind::Modify, _) => Action::Modify { modifiers },
        (ActionKind::Turn, _) => Action::Turn {
            degrees: a.amount.unwrap_or(0.0),
        },
        (ActionKind::Move, _) => Action::Move {
            metres: a.amount.unwrap_or(0.0),
        },
        (_, None) => {
            return Err(Grounding::NoReferent {
                text: format!("What should I {}?", verb_word(kind)),
            });
        }
        (ActionKind::Return | ActionKind::Avoid, Some(_)) => return Ok(None),
    }))
}

/// The actions of a command, sequenced after the last command, instead of it, or anew, with
/// the summary said back ("after that, navigate to …, then report").
fn actions_grounding(
    actions: Vec<Action>,
    words: &[String],
    sequencing: Option<Sequencing>,
) -> Grounding {
    let sequencing = match sequencing {
        Some(Sequencing::Then) => WireSequencing::Append,
        Some(Sequencing::Instead) => WireSequencing::Replace,
        _ => WireSequencing::New,
    };
    let lead = match sequencing {
        WireSequencing::Append => "after that, ",
        WireSequencing::Replace => "instead, ",
        WireSequencing::New => "",
    };
    Grounding::Actions {
        actions,
        sequencing,
        summary: format!("{lead}{}", words.join(", then ")),
    }
}

impl ParseGrounder {
    /// What the operator said to keep away from, still standing, as world indices.
    fn standing_avoid(&self, request: &GroundRequest, world: &GroundingWorld) -> Vec<usize> {
        request
            .context
            .avoid
            .iter()
            .filter_map(|c| index_of(world, c.object))
            .collect()
    }

    pub(super) fn command(
        &self,
        request: &GroundRequest,
        world: &GroundingWorld,
        actions: &[ActionMeaning],
        sequencing: Option<Sequencing>,
        mut table: Option<&mut LookupTable>,
    ) -> (Outcome, Vec<usize>) {
        let standing = self.standing_avoid(request, world);
        let mut out = Vec::new();
        let mut words = Vec::new();
        let mut referred = Vec::new();
        for a in actions {
            let Some(kind) = a.action else {
                return (Err(not_understood("", vec![])), vec![]);
            };
            // Only a drive keeps away from things on its way: a constraint on anything else
            // is said back, never dropped.
            if !a.avoid.is_empty() && kind != ActionKind::Navigate {
                return (
                    Err(Grounding::NotUnderstood {
                        unknown_words: vec![],
                        text: format!(
                            "I can keep away from things only on my way to a place, not while I {}: tell me where to go and what to keep away from, then what to do there. Nothing was sent.",
                            verb_word(kind)
                        ),
                    }),
                    vec![],
                );
            }
            if !a.candidates.is_empty() {
                return self.ask_which(world, a, table.as_deref_mut());
            }
            for (target, phrase) in self.targets(world, a, table.as_deref_mut()) {
                if let Some(text) = self.missing(world, a, kind, target.as_ref()) {
                    return (Err(Grounding::NoReferent { text }), referred);
                }
                let goal = match goal_of_target(world, target.as_ref(), phrase.as_deref()) {
                    Ok((goal, thing)) => {
                        referred.extend(thing);
                        goal
                    }
                    Err(e) => return (Err(e), referred),
                };
                let modifiers: Vec<WireModifier> =
                    a.modifiers.iter().map(|m| wire_modifier(*m)).collect();
                // Keep away from what this command and the dialogue said, but not from
                // where the operator now sends the robot.
                let goal_thing = match &target {
                    Some(Target::Thing(i)) => Some(*i),
                    _ => None,
                };
                let avoid = avoid_goals(request, world, &a.avoid, &standing, goal_thing);
                for &v in &a.via {
                    referred.push(v);
                    let step = Action::Navigate {
                        goal: goal_of(world, v, None),
                        relation: wire_relation(None),
                        modifiers: modifiers.clone(),
                        avoid: avoid.clone(),
                    };
                    words.push(step.summary());
                    out.push(step);
                }
                let action = match wire_action(a, kind, goal, modifiers, avoid) {
                    Ok(Some(action)) => action,
                    Ok(None) => continue,
                    Err(e) => return (Err(e), referred),
                };
                words.push(action.summary());
                out.push(action);
            }
        }
        if out.is_empty() {
            return (Err(not_understood("", vec![])), referred);
        }
        (Ok(actions_grounding(out, &words, sequencing)), referred)
    }

    /// "Which cone?": the candidates of an action's target, each named by its own phrase,
    /// with why the robot asks when it is not that several fit.
    fn ask_which(
        &self,
        world: &GroundingWorld,
        a: &ActionMeaning,
        table: Option<&mut LookupTable>,
    ) -> (Outcome, Vec<usize>) {
        let class = a.class.clone().unwrap_or_else(|| "one".into());
        let word = self.noun(&class);
        let ordered = world.left_to_right(&a.candidates);
        let candidates = self.candidates(world, &ordered, &word, table);
        let phrases: Vec<&str> = candidates.iter().map(|c| c.phrase.as_str()).collect();
        let mut question = which_one(&phrases, &self.plural(&class));
        if !a.unlearned.is_empty() {
            let quoted: Vec<String> = a.unlearned.iter().map(|w| format!("\"{w}\"")).collect();
            let quoted: Vec<&str> = quoted.iter().map(String::as_str).collect();
            question = format!(
                "I have not learned what {} means yet. {question}",
                and_list(&quoted)
            );
        } else if a.unsure {
            question = format!(
                "I am not sure which {word} \"{}\" is. {question}",
                a.phrase.as_deref().unwrap_or(&word)
            );
        }
        (
            Err(Grounding::Ambiguous {
                question,
                candidates,
            }),
            ordered,
        )
    }

    /// An action's targets with their phrases: the one it names, or each of several, in the
    /// order the robot would visit them.
    fn targets(
        &self,
        world: &GroundingWorld,
        a: &ActionMeaning,
        mut table: Option<&mut LookupTable>,
    ) -> Vec<(Option<Target>, Option<String>)> {
        if a.each.is_empty() {
            return vec![(a.target.clone(), a.phrase.clone())];
        }
        tour(world, &a.each)
            .into_iter()
            .map(|i| {
                (
                    Some(Target::Thing(i)),
                    Some(self.name_of(world, i, table.as_deref_mut())),
                )
            })
            .collect()
    }

    /// Why an action cannot be done as said, in words: nothing fits, or it was not said
    /// where, which way or how far.
    fn missing(
        &self,
        world: &GroundingWorld,
        a: &ActionMeaning,
        kind: ActionKind,
        target: Option<&Target>,
    ) -> Option<String> {
        let no_target = target.is_none() && kind.needs_target() && kind != ActionKind::Modify;
        if !a.unresolved && !no_target {
            return None;
        }
        Some(match kind {
            ActionKind::Turn => "Which way should I turn?".into(),
            ActionKind::Move => "How far should I go?".into(),
            ActionKind::Return => "I don't know where to go back to.".into(),
            _ if a.there => "I don't know where \"there\" is.".into(),
            _ => match (&a.class, &a.phrase) {
                // Things of the class are in sight, but none is as described: say what was
                // looked for ("I don't see the red cone."), not that there are no cones.
                (Some(class), Some(phrase)) if !world.of_class(class).is_empty() => {
                    format!("I don't see {phrase}.")
                }
                (Some(class), _) => self.unseen(Some(class)),
                (None, Some(phrase)) => format!("I don't know {phrase}."),
                (None, None) => format!("What should I {}?", verb_word(kind)),
            },
        })
    }

    /// A negated command: acknowledged, nothing moves; its targets become constraints the
    /// hub keeps for the operator's next commands. "Don't move": stop.
    pub(super) fn negated(
        &self,
        request: &GroundRequest,
        world: &GroundingWorld,
        actions: &[ActionMeaning],
        table: Option<&mut LookupTable>,
    ) -> (Outcome, Vec<usize>) {
        let still = actions.iter().all(|a| {
            a.action.is_none_or(ActionKind::moves)
                && a.target.is_none()
                && targets_of(a).is_empty()
                && !a.unresolved
        });
        if still {
            return self.command(
                request,
                world,
                &[ActionMeaning {
                    action: Some(ActionKind::Stop),
                    ..ActionMeaning::default()
                }],
                None,
                table,
            );
        }
        let mut wire = Vec::new();
        let mut said = Vec::new();
        let mut kept_from = Vec::new();
        let mut unseen: Vec<String> = Vec::new();
        let mut referred = Vec::new();
        for a in actions {
            let Some(kind) = a.action else { continue };
            let relation = a.relation.and_then(|r| r.goal_name()).map(|r| match r {
                "in_front_of" => "in front of",
                "left_of" => "to the left of",
                "right_of" => "to the right of",
                other => other,
            });
            let things = targets_of(a);
            let what = match (&a.target, things.as_slice()) {
                (Some(Target::Speaker), _) => "you".to_string(),
                (_, [one]) => a
                    .phrase
                    .clone()
                    .unwrap_or_else(|| goal_of(world, *one, None).phrase),
                (_, [_, ..]) => {
                    let word = self.noun(a.class.as_deref().unwrap_or("one"));
                    format!("any {word}")
                }
                _ => a.phrase.clone().unwrap_or_default(),
            };
            if kind == ActionKind::Avoid && things.is_empty() {
                // Nothing seen to keep away from: say so, rather than promise it.
                unseen.push(self.unseen(a.class.as_deref()));
            } else if kind == ActionKind::Avoid {
                kept_from.push(a.phrase.clone().unwrap_or(what));
            } else {
                said.push(negated_words(kind, relation, &what));
            }
            let goals: Vec<Goal> = match &a.target {
                Some(Target::Speaker) => speaker_thing(world)
                    .ok()
                    .map(|i| Goal {
                        phrase: "you".into(),
                        ..goal_of(world, i, None)
                    })
                    .into_iter()
                    .collect(),
                Some(Target::Place { at, phrase }) => vec![place_goal(*at, phrase)],
                _ => things.iter().map(|&i| goal_of(world, i, None)).collect(),
            };
            referred.extend(things.iter().copied());
            for goal in goals {
                wire.push(match kind {
                    ActionKind::Follow => Action::Follow { goal },
                    ActionKind::Push => Action::Push { goal },
                    ActionKind::Clear => Action::Clear { goal },
                    ActionKind::PickUp => Action::PickUp { goal },
                    ActionKind::Place => Action::Place { goal },
                    ActionKind::Inspect => Action::Inspect { goal },
                    _ => Action::Navigate {
                        goal,
                        relation: wire_relation(a.relation),
                        modifiers: vec![],
                        avoid: vec![],
                    },
                });
            }
            if matches!(kind, ActionKind::Report) {
                wire.push(Action::Report);
            }
        }
        (
            Ok(Grounding::Negated {
                actions: wire,
                text: negated_text(&said, &kept_from, &unseen),
            }),
            referred,
        )
    }

    pub(super) fn facts_grounding(
        &self,
        world: &GroundingWorld,
        facts: &[FactMeaning],
        mut table: Option<&mut LookupTable>,
    ) -> (Outcome, Vec<usize>) {
        if facts.is_empty() {
            return (Err(not_understood("", vec![])), vec![]);
        }
        if let Some((seen, class)) = facts.iter().find_map(|f| f.missing.clone()) {
            let word = self.noun(&class);
            let text = match seen {
                0 => format!("I don't see {} {word}.", article(&word)),
                1 => format!("I see only one {word}."),
                n => format!("I see only {n} of them."),
            };
            return (Err(Grounding::NoReferent { text }), vec![]);
        }
        let mut out = Vec::new();
        let mut words = Vec::new();
        let mut referred = Vec::new();
        for f in facts {
            if !f.candidates.is_empty() {
                let class = self.noun(&world.things[f.candidates[0]].class);
                let ordered = world.left_to_right(&f.candidates);
                let candidates = self.candidates(world, &ordered, &class, table.as_deref_mut());
                let phrases: Vec<&str> = candidates.iter().map(|c| c.phrase.as_str()).collect();
                return (
                    Err(Grounding::Ambiguous {
                        question: format!("Which one is {}: {}?", f.property, or_list(&phrases)),
                        candidates,
                    }),
                    ordered,
                );
            }
            let (subject, who) = match f.subject {
                Target::Thing(i) => {
                    referred.push(i);
                    (
                        FactSubject::Object(uuid_of(world, i)),
                        format!("the {}", world.things[i].class.replace('-', " ")),
                    )
                }
                Target::Robot | Target::Place { .. } => (FactSubject::Robot, world.robot.clone()),
                Target::Speaker => (FactSubject::Speaker, "you".into()),
            };
            words.push(match (f.property.as_str(), f.value.as_str()) {
                ("location", place) => format!("{who} is at {place}"),
                ("role", role) => format!("{who} are my {role}"),
                (p, "false") => format!("{who} is not {p}"),
                (p, _) => format!("{who} is {p}"),
            });
            // "The barrel is empty" is recorded as "full" not holding, so a push that
            // measures "full" can confirm or contradict it.
            let (property, value) = match f.value.as_str() {
                "true" | "false" => {
                    let (p, holds) = self
                        .parser
                        .lexicon
                        .canonical(&f.property, f.value == "true");
                    (p, holds.to_string())
                }
                _ => (f.property.clone(), f.value.clone()),
            };
            out.push(DeclaredFact {
                subject,
                property,
                value,
            });
        }
        (
            Ok(Grounding::Facts {
                facts: out,
                summary: words.join("; "),
            }),
            referred,
        )
    }
}
