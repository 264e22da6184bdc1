//! How one exchange changes an operator's dialogue context: the question the robot asked
//! (which one? did you mean …?), what was referred to ("it" next time), the last command
//! ("then the barrel"), where its mission began ("go back"), and what to keep away from
//! ("don't go near the cone"). The hub keeps a context per operator with this; the `ground`
//! command and the hand-written checks do the same, so they test what the fleet does.

use schemas::common::Vec2;
use schemas::grounding::{Candidate, DialogueContext, GroundReply, Grounding, PendingQuestion};
use schemas::mission::{Action, Goal};
use uuid::Uuid;

/// The most constraints kept for one operator: the oldest go first.
pub const MAX_AVOID: usize = 16;

/// The goal an action is about, if any.
pub fn goal_of(action: &Action) -> Option<&Goal> {
    match action {
        Action::Navigate { goal, .. }
        | Action::Follow { goal }
        | Action::Push { goal }
        | Action::Clear { goal }
        | Action::PickUp { goal }
        | Action::Place { goal }
        | Action::Inspect { goal } => Some(goal),
        _ => None,
    }
}

/// The context after `utterance` got `reply`; `robot_at` is where the addressed robot is now
/// (where a mission dispatched now begins).
pub fn advance(
    before: &DialogueContext,
    utterance: &str,
    reply: &GroundReply,
    robot_at: Option<Vec2>,
) -> DialogueContext {
    let mut next = before.clone();
    if !reply.considered.is_empty() {
        next.referents = reply
            .considered
            .iter()
            .map(|&object| Candidate {
                object,
                phrase: String::new(),
            })
            .collect();
    }
    match &reply.grounding {
        Grounding::Actions { actions, .. } => {
            next.pending = None;
            next.previous_actions = actions.clone();
            next.mission_start = robot_at.or(before.mission_start);
            // Sent there by the operator: no longer to be kept away from.
            let goals: Vec<Uuid> = actions
                .iter()
                .filter_map(goal_of)
                .map(|g| g.object)
                .collect();
            next.avoid.retain(|c| !goals.contains(&c.object));
        }
        Grounding::Negated { actions, .. } => {
            next.pending = None;
            for a in actions {
                if let Action::Navigate { goal, .. } | Action::Follow { goal } = a
                    && !goal.object.is_nil()
                    && !next.avoid.iter().any(|c| c.object == goal.object)
                {
                    next.avoid.push(Candidate {
                        object: goal.object,
                        phrase: goal.phrase.clone(),
                    });
                }
            }
            let over = next.avoid.len().saturating_sub(MAX_AVOID);
            next.avoid.drain(..over);
        }
        Grounding::Ambiguous {
            question,
            candidates,
        } => {
            // An answer that is itself ambiguous keeps the original command pending.
            let original = before
                .pending
                .as_ref()
                .filter(|p| p.corrected.is_none())
                .map_or(utterance.to_string(), |p| p.utterance.clone());
            next.pending = Some(PendingQuestion {
                utterance: original,
                question: question.clone(),
                candidates: candidates.clone(),
                corrected: None,
            });
        }
        Grounding::Confirm {
            question,
            corrected,
            ..
        } => {
            next.pending = Some(PendingQuestion {
                utterance: utterance.to_string(),
                question: question.clone(),
                candidates: vec![],
                corrected: Some(corrected.clone()),
            });
        }
        Grounding::Dismissed { .. } => next.pending = None,
        Grounding::Facts { .. }
        | Grounding::Answer { .. }
        | Grounding::NoReferent { .. }
        | Grounding::NotUnderstood { .. } => {
            // A question about a mistyped word is not left open by what came instead.
            if before
                .pending
                .as_ref()
                .is_some_and(|p| p.corrected.is_some())
            {
                next.pending = None;
            }
        }
    }
    next
}

#[cfg(test)]
mod tests {
    use super::*;
    use schemas::mission::Relation;

    fn goal(id: u128) -> Goal {
        Goal {
            object: Uuid::from_u128(id),
            phrase: format!("thing {id}"),
            object_type: "cone".into(),
            position: Vec2::new(1.0, 0.0),
        }
    }

    fn reply(grounding: Grounding, considered: &[u128]) -> GroundReply {
        GroundReply {
            grounding,
            world_revision: 1,
            considered: considered.iter().map(|&i| Uuid::from_u128(i)).collect(),
        }
    }

    #[test]
    fn a_negated_motion_is_kept_away_from_until_the_operator_sends_the_robot_there() {
        let go = |id| Action::Navigate {
            goal: goal(id),
            relation: Relation::At,
            modifiers: vec![],
            avoid: vec![],
        };
        let c = advance(
            &DialogueContext::default(),
            "don't go to the cone",
            &reply(
                Grounding::Negated {
                    actions: vec![go(1)],
                    text: String::new(),
                },
                &[1],
            ),
            None,
        );
        assert_eq!(c.avoid.len(), 1);
        assert_eq!(c.referents[0].object, Uuid::from_u128(1));
        let here = Vec2::new(3.0, 4.0);
        let c2 = advance(
            &c,
            "go to the case",
            &reply(
                Grounding::Actions {
                    actions: vec![go(2)],
                    sequencing: schemas::grounding::Sequencing::New,
                    summary: String::new(),
                },
                &[2],
            ),
            Some(here),
        );
        assert_eq!(c2.avoid.len(), 1, "still away from the cone");
        assert_eq!(c2.mission_start, Some(here));
        let c3 = advance(
            &c2,
            "go to the cone",
            &reply(
                Grounding::Actions {
                    actions: vec![go(1)],
                    sequencing: schemas::grounding::Sequencing::New,
                    summary: String::new(),
                },
                &[1],
            ),
            None,
        );
        assert!(c3.avoid.is_empty(), "sent there: the constraint is lifted");
    }

    #[test]
    fn a_question_about_a_typo_stays_open_only_for_its_answer() {
        let c = advance(
            &DialogueContext::default(),
            "go to the drom",
            &reply(
                Grounding::Confirm {
                    question: "Did you mean?".into(),
                    corrected: "go to the drum".into(),
                    corrections: vec![],
                },
                &[],
            ),
            None,
        );
        assert_eq!(
            c.pending.as_ref().and_then(|p| p.corrected.as_deref()),
            Some("go to the drum")
        );
        let c2 = advance(
            &c,
            "where is the cone",
            &reply(
                Grounding::Answer {
                    text: String::new(),
                },
                &[],
            ),
            None,
        );
        assert!(c2.pending.is_none());
    }
}
