//! What the dialogue lends to an utterance (the pending question, what was referred to, the
//! last command, where its mission began), and the answers to the robot's own questions:
//! "the left one" to "which cone?", "yes" to "did you mean the drum?".

use schemas::grounding::{Correction, GroundRequest, Grounding, PendingQuestion};
use schemas::mission::{Action, Relation as WireRelation};

use super::words::{name_as_asked, not_understood, or_list, uuid_of_thing, which_one};
use super::{Outcome, ParseGrounder};
use crate::model::proactive::LookupTable;
use crate::parse::{ParseTree, Parsed};
use crate::semantics::interpret::{ActionMeaning, Discourse, Target};
use crate::semantics::symbols::{ActionKind, Modifier, Relation};
use crate::semantics::world::GroundingWorld;

/// The world index of the thing with this uuid.
pub(super) fn index_of(world: &GroundingWorld, id: uuid::Uuid) -> Option<usize> {
    world.things.iter().position(|t| uuid_of_thing(t) == id)
}

/// The candidates of a pending "which one?" question, as world indices.
pub(super) fn pending_candidates(
    request: &GroundRequest,
    world: &GroundingWorld,
) -> Option<Vec<usize>> {
    let p = request.context.pending.as_ref()?;
    if p.corrected.is_some() {
        return None;
    }
    Some(
        p.candidates
            .iter()
            .filter_map(|c| index_of(world, c.object))
            .collect(),
    )
}

/// The first action of the last command, as an action kind and relation.
fn previous(request: &GroundRequest) -> Option<(ActionKind, Option<Relation>, Vec<Modifier>)> {
    let action = request.context.previous_actions.first()?;
    Some(match action {
        Action::Navigate {
            relation,
            modifiers,
            ..
        } => (
            ActionKind::Navigate,
            match relation {
                WireRelation::At => None,
                WireRelation::Behind => Some(Relation::Behind),
                WireRelation::InFrontOf => Some(Relation::InFrontOf),
                WireRelation::LeftOf => Some(Relation::LeftOf),
                WireRelation::RightOf => Some(Relation::RightOf),
                WireRelation::Near => Some(Relation::Near),
            },
            modifiers
                .iter()
                .map(|m| match m {
                    schemas::mission::Modifier::Quickly => Modifier::Quickly,
                    schemas::mission::Modifier::Slowly => Modifier::Slowly,
                    schemas::mission::Modifier::Covertly => Modifier::Covertly,
                    schemas::mission::Modifier::Carefully => Modifier::Carefully,
                })
                .collect(),
        ),
        Action::Follow { .. } => (ActionKind::Follow, None, vec![]),
        Action::Push { .. } => (ActionKind::Push, None, vec![]),
        Action::Clear { .. } => (ActionKind::Clear, None, vec![]),
        Action::PickUp { .. } => (ActionKind::PickUp, None, vec![]),
        Action::Place { .. } => (ActionKind::Place, None, vec![]),
        Action::Inspect { .. } => (ActionKind::Inspect, None, vec![]),
        _ => return None,
    })
}

/// What the dialogue lends the interpreter.
pub(super) fn discourse(request: &GroundRequest, world: &GroundingWorld) -> Discourse {
    Discourse {
        referents: request
            .context
            .referents
            .iter()
            .filter_map(|c| index_of(world, c.object))
            .collect(),
        previous: previous(request).map(|(a, r, _)| (a, r)),
        mission_start: request.context.mission_start,
    }
}

/// Whether a parse is a bare "yes" or "no".
fn yes_or_no(parsed: &Parsed) -> Option<bool> {
    let tree = parsed.trees.first()?.simplified();
    match tree.label.as_str() {
        "YES" => Some(true),
        "NO" => Some(false),
        _ => None,
    }
}

impl ParseGrounder {
    /// The answer to "did you mean …?": yes grounds the utterance as corrected, no drops
    /// it; anything else is a new utterance (`None`).
    pub(super) fn confirmation(
        &self,
        request: &GroundRequest,
        world: &GroundingWorld,
        parsed: &Parsed,
        table: Option<&mut LookupTable>,
    ) -> Option<(Outcome, Vec<usize>)> {
        let pending = request.context.pending.as_ref()?;
        let said = yes_or_no(parsed)?;
        let Some(corrected) = &pending.corrected else {
            // "no" to "which one?": nothing is done.
            return (!said).then(|| {
                (
                    Ok(Grounding::Dismissed {
                        text: "OK, never mind.".into(),
                    }),
                    vec![],
                )
            });
        };
        if !said {
            return Some((
                Ok(Grounding::Dismissed {
                    text: format!("OK, I won't \"{corrected}\"."),
                }),
                vec![],
            ));
        }
        let again = GroundRequest {
            utterance: corrected.clone(),
            context: schemas::grounding::DialogueContext {
                pending: None,
                ..request.context.clone()
            },
            ..request.clone()
        };
        Some(self.ground_in(&again, world, table))
    }

    /// Records what the operator's answer taught, with a site's dialogue log: the question's
    /// utterance annotated with the thing chosen (`corpus::dialogue`). A failure to record is
    /// logged and costs the operator nothing.
    fn learn_from_answer(
        &self,
        world: &GroundingWorld,
        pending: &PendingQuestion,
        candidates: &[usize],
        chosen: usize,
        answer: &str,
    ) {
        let Some(log) = &self.dialogue_log else {
            return;
        };
        let Some(example) = crate::corpus::dialogue::from_answer(
            &self.parser,
            world,
            &pending.utterance,
            candidates,
            chosen,
            &pending.question,
            answer,
        ) else {
            tracing::debug!(utterance = %pending.utterance, "an answer that makes no example");
            return;
        };
        // A poisoned lock only means another grounding panicked mid-append; the file is
        // line-oriented, so appending on is safe.
        let mut log = log
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        match log.append(&example) {
            Ok(true) => tracing::info!(utterance = %pending.utterance, "learned from an answer"),
            Ok(false) => {}
            Err(e) => tracing::warn!("recording a dialogue example: {e}"),
        }
    }

    /// "I don't know "drom". Did you mean "go to the drum"?": the utterance with the words
    /// read as their close known ones, asked about; refused if even that is not understood.
    pub(super) fn ask_about_typing(
        &self,
        request: &GroundRequest,
        world: &GroundingWorld,
        parsed: &Parsed,
    ) -> Outcome {
        let typed: Vec<String> = parsed.words.asked.iter().map(|(t, _)| t.clone()).collect();
        let corrected = parsed.words.words.join(" ");
        let again = GroundRequest {
            utterance: corrected.clone(),
            ..request.clone()
        };
        let (outcome, _) = self.ground_in(&again, world, None);
        if let Err(Grounding::NotUnderstood { .. }) = outcome {
            return Err(not_understood(&request.utterance, typed));
        }
        let quoted_words: Vec<String> = typed.iter().map(|w| format!("\"{w}\"")).collect();
        let words: Vec<&str> = quoted_words.iter().map(String::as_str).collect();
        Ok(Grounding::Confirm {
            question: format!(
                "I don't know {}. Did you mean \"{corrected}\"?",
                or_list(&words)
            ),
            corrected,
            corrections: parsed
                .words
                .asked
                .iter()
                .map(|(typed, read)| Correction {
                    typed: typed.clone(),
                    read: read.clone(),
                })
                .collect(),
        })
    }

    /// A bare reference: the answer to the pending question ("the left one"), or, with none
    /// pending, the last command again on it ("now the other crate"; `correction`: "no, the
    /// other one", instead of it).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn reply_to_question(
        &self,
        request: &GroundRequest,
        world: &GroundingWorld,
        tree: &ParseTree,
        referents: &[usize],
        pending: Option<&[usize]>,
        correction: bool,
        table: Option<&mut LookupTable>,
    ) -> (Outcome, Vec<usize>) {
        match (&request.context.pending, pending) {
            (Some(p), Some(candidates)) => {
                let chosen: Vec<usize> = referents
                    .iter()
                    .copied()
                    .filter(|r| candidates.contains(r))
                    .collect();
                let chosen = if chosen.is_empty()
                    && tree
                        .leaves()
                        .iter()
                        .all(|l| l.label == "DT" || l.label == "NN")
                {
                    candidates.to_vec()
                } else {
                    chosen
                };
                if chosen.is_empty() {
                    return (
                        Err(Grounding::NoReferent {
                            text: format!(
                                "None of those fits \"{}\". {}",
                                request.utterance.trim(),
                                p.question
                            ),
                        }),
                        candidates.to_vec(),
                    );
                }
                // Ground the original command in a world where only the chosen ones remain.
                let dropped: Vec<usize> = candidates
                    .iter()
                    .copied()
                    .filter(|c| !chosen.contains(c))
                    .collect();
                let mut narrowed = world.clone();
                let keep: Vec<bool> = (0..world.things.len())
                    .map(|i| !dropped.contains(&i))
                    .collect();
                let mut k = keep.iter();
                narrowed.things.retain(|_| *k.next().unwrap_or(&true));
                let original = GroundRequest {
                    utterance: p.utterance.clone(),
                    context: schemas::grounding::DialogueContext {
                        pending: None,
                        ..request.context.clone()
                    },
                    ..request.clone()
                };
                let (outcome, referred) = self.ground_in(&original, &narrowed, None);
                // The narrowed world's indices, in the whole world.
                let referred: Vec<usize> = referred
                    .into_iter()
                    .filter_map(|i| index_of(world, uuid_of_thing(&narrowed.things[i])))
                    .collect();
                let outcome = match outcome {
                    Ok(mut grounding) => {
                        if let ([one], Grounding::Actions { .. }) = (chosen.as_slice(), &grounding)
                        {
                            self.learn_from_answer(world, p, candidates, *one, &request.utterance);
                        }
                        name_as_asked(&mut grounding, &p.candidates);
                        Ok(grounding)
                    }
                    // Still several: ask again about those left, named as in the whole
                    // world, where the operator will answer.
                    Err(Grounding::Ambiguous {
                        question,
                        candidates,
                    }) => {
                        let left: Vec<usize> = candidates
                            .iter()
                            .filter_map(|c| index_of(world, c.object))
                            .collect();
                        let class = left
                            .first()
                            .map(|&i| world.things[i].class.clone())
                            .unwrap_or_default();
                        let word = self.noun(&class);
                        let ordered = world.left_to_right(&left);
                        let candidates = self.candidates(world, &ordered, &word, table);
                        let phrases: Vec<&str> =
                            candidates.iter().map(|c| c.phrase.as_str()).collect();
                        Err(Grounding::Ambiguous {
                            question: if question.starts_with("Did you mean")
                                || question.starts_with("I see ")
                            {
                                which_one(&phrases, &self.plural(&class))
                            } else {
                                question
                            },
                            candidates,
                        })
                    }
                    Err(other) => Err(other),
                };
                (outcome, referred)
            }
            _ => {
                let Some((kind, relation, modifiers)) = previous(request) else {
                    return (
                        Err(Grounding::NotUnderstood {
                            unknown_words: vec![],
                            text: format!(
                                "I understood \"{}\", but not what to do with it.",
                                request.utterance.trim()
                            ),
                        }),
                        referents.to_vec(),
                    );
                };
                let mut a = ActionMeaning {
                    action: Some(kind),
                    relation,
                    modifiers,
                    phrase: Some(crate::semantics::interpret::words_of(tree)),
                    ..ActionMeaning::default()
                };
                match referents {
                    [] => a.unresolved = true,
                    [one] => a.target = Some(Target::Thing(*one)),
                    many => a.candidates = many.to_vec(),
                }
                let sequencing =
                    correction.then_some(crate::semantics::symbols::Sequencing::Instead);
                self.command(request, world, &[a], sequencing, table)
            }
        }
    }
}
