//! Examples the dialogue annotates. When an operator answers the robot's question ("which
//! cone?" "the right one"), the utterance asked about, the world as the robot saw it, and
//! what each of its phrases means are an annotated instruction: the annotation is the
//! compositional reading of the utterance with the operator's choice as the referent, so the
//! operator, not the rules, says which thing was meant. `grounding-service train
//! --with-dialogue` trains on these beside the corpus; [`crate::site`] keeps them on disk.

use std::collections::BTreeSet;

use serde::{Deserialize, Serialize};

use super::format::{CorpusObject, CorpusWorld, Example};
use crate::parse::{ParseTree, Parser};
use crate::semantics::annotate::phrase_symbols;
use crate::semantics::interpret::{Interpreter, Meaning, Target, words_of};
use crate::semantics::symbols::Symbol;
use crate::semantics::world::{GroundingWorld, Thing};

/// The most things an example's world keeps: the corpus's worlds hold up to 99 objects and
/// their waypoints, and training cost grows with the things a phrase may mean. A bigger world
/// keeps what the utterance names and the things nearest the robot.
pub const MAX_THINGS: usize = 100;

/// One exchange that taught something: the question, the answer and the annotated example.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DialogueExample {
    pub question: String,
    pub answer: String,
    /// The world as the robot saw it, in its frame (the corpus's convention).
    pub world: CorpusWorld,
    /// Its `world` field is 0: the example's own world.
    pub example: Example,
}

/// The annotated example an answer makes of `utterance`: grounded in `world` from its
/// robot, the operator chose `chosen` of the question's `candidates` (world indices).
/// `None` when the utterance does not parse, is ambiguous in itself (the compositional
/// reading cannot tell the candidates apart either), the reading with that choice is not a
/// command on it, or the world has more than [`MAX_THINGS`] things the utterance needs.
pub fn from_answer(
    parser: &Parser,
    world: &GroundingWorld,
    utterance: &str,
    candidates: &[usize],
    chosen: usize,
    question: &str,
    answer: &str,
) -> Option<DialogueExample> {
    let tree = parser
        .parse(utterance, &world.names())
        .trees
        .first()
        .map(ParseTree::simplified)?;
    // "husky, go to the closer cone": the name addresses; the example is the command.
    let tree = match tree.children.as_slice() {
        [name, rest] if tree.label == "ROOT" && name.label == "NNP" => rest.clone(),
        _ => tree,
    };
    let text = words_of(&tree);
    let kept = kept_things(world, &tree, candidates)?;
    let local = local_world(world, &kept);
    let index = |i: usize| kept.iter().position(|&k| k == i);
    let chosen = index(chosen)?;
    let candidates: Vec<usize> = candidates.iter().filter_map(|&c| index(c)).collect();
    let phrases = annotate(&local, &tree, &candidates, chosen)?;
    let objects = kept
        .iter()
        .map(|&i| {
            let t = &world.things[i];
            let at = world.local(i);
            CorpusObject {
                id: t.id.clone(),
                class: t.class.clone(),
                x: at.x,
                y: at.y,
                color: t.color.clone(),
                label: t.label.clone(),
                properties: t.properties.clone(),
                subtype: t.subtype.clone(),
                category: Some(t.category),
            }
        })
        .collect();
    Some(DialogueExample {
        question: question.to_string(),
        answer: answer.to_string(),
        world: CorpusWorld {
            world: 0,
            objects,
            robot: Some(world.robot.clone()),
            speaker: Some(world.speaker.clone()),
        },
        example: Example {
            id: 0,
            world: 0,
            text,
            parse: tree.bracketed(),
            phrases,
        },
    })
}

/// `worlds` and `examples` with `learned` added: each example's world appended and the
/// example pointed at it, numbered on from the last.
#[cfg(feature = "tools")]
pub fn fold_in(
    worlds: &mut Vec<CorpusWorld>,
    examples: &mut Vec<Example>,
    learned: &[DialogueExample],
) {
    let first = examples.iter().map(|e| e.id + 1).max().unwrap_or(0);
    for (id, d) in (first..).zip(learned) {
        let world = worlds.len();
        worlds.push(CorpusWorld {
            world,
            ..d.world.clone()
        });
        examples.push(Example {
            id,
            world,
            ..d.example.clone()
        });
    }
}

/// Which of the world's things the example keeps, in world order: all of them when they are
/// few; else the candidates, every thing of a class the utterance names and every thing it
/// names by label, then the nearest others, up to [`MAX_THINGS`].
fn kept_things(
    world: &GroundingWorld,
    tree: &ParseTree,
    candidates: &[usize],
) -> Option<Vec<usize>> {
    let n = world.things.len();
    if n <= MAX_THINGS {
        return Some((0..n).collect());
    }
    let senses: BTreeSet<&str> = tree
        .leaves()
        .into_iter()
        .filter_map(|l| l.word.as_ref())
        .flat_map(|(word, sense)| [word.as_str(), sense.as_str()])
        .collect();
    let named = |i: usize| {
        let t = &world.things[i];
        senses.contains(t.class.as_str())
            || t.label
                .as_deref()
                .is_some_and(|l| senses.contains(l.to_lowercase().as_str()))
    };
    let mut kept: Vec<usize> = (0..n)
        .filter(|&i| candidates.contains(&i) || named(i))
        .collect();
    if kept.len() > MAX_THINGS {
        return None;
    }
    let others: Vec<usize> = (0..n).filter(|i| !kept.contains(i)).collect();
    let room = MAX_THINGS - kept.len();
    kept.extend(world.near_to_far(&others).into_iter().take(room));
    kept.sort_unstable();
    Some(kept)
}

/// `world`'s `kept` things, seen from its robot as the robot at the origin facing +x.
fn local_world(world: &GroundingWorld, kept: &[usize]) -> GroundingWorld {
    GroundingWorld {
        viewpoint: Default::default(),
        things: kept
            .iter()
            .map(|&i| Thing {
                position: world.local(i),
                ..world.things[i].clone()
            })
            .collect(),
        speaker: world.speaker.clone(),
        robot: world.robot.clone(),
    }
}

/// Each phrase's symbols with the operator's choice as the referent. The reading is the
/// compositional one in the world where the other candidates are not (as the answer's own
/// grounding reads the command); a word's own phrase keeps what it means in the whole world
/// ("cone" is every cone). `None` unless that reading is a command on the chosen thing.
fn annotate(
    world: &GroundingWorld,
    tree: &ParseTree,
    candidates: &[usize],
    chosen: usize,
) -> Option<Vec<Vec<Symbol>>> {
    let mut narrowed = world.clone();
    let dropped: BTreeSet<&str> = candidates
        .iter()
        .filter(|&&c| c != chosen)
        .map(|&c| world.things[c].id.as_str())
        .collect();
    narrowed.things.retain(|t| !dropped.contains(t.id.as_str()));
    let chosen_id = world.things[chosen].id.as_str();
    let on_chosen = match Interpreter::new(&narrowed).meaning(tree) {
        Meaning::Command { actions, .. } => actions.iter().any(
            |a| matches!(a.target, Some(Target::Thing(i)) if narrowed.things[i].id == chosen_id),
        ),
        _ => false,
    };
    if !on_chosen {
        return None;
    }
    let whole = phrase_symbols(&Interpreter::new(world), tree);
    // "go to the cone" with two cones is ambiguous in itself: which one the operator then
    // chose says nothing of what the words mean, and taught as their meaning it would teach
    // the model to stop asking. Only an utterance that says which one, in words the model
    // could not read ("the closer cone"), makes an example.
    if whole
        .first()
        .is_some_and(|root| root.iter().any(|s| matches!(s, Symbol::Ambiguous { .. })))
    {
        return None;
    }
    let narrow = phrase_symbols(&Interpreter::new(&narrowed), tree);
    let mut nodes = Vec::new();
    crate::model::loglinear::preorder(tree, &mut nodes);
    Some(
        nodes
            .iter()
            .zip(whole.into_iter().zip(narrow))
            .map(|(node, (whole, narrow))| {
                let symbols = if node.is_leaf() { whole } else { narrow };
                symbols.into_iter().collect()
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::semantics::symbols::ActionKind;
    use schemas::common::{Pose2, Vec2};
    use schemas::world::Category;

    fn cone(id: &str, x: f64, y: f64) -> Thing {
        Thing {
            id: id.into(),
            class: "cone".into(),
            category: Category::Object,
            position: Vec2::new(x, y),
            label: None,
            color: None,
            subtype: None,
            properties: Default::default(),
        }
    }

    fn world(viewpoint: Pose2, things: Vec<Thing>) -> GroundingWorld {
        GroundingWorld {
            viewpoint,
            things,
            speaker: "operator".into(),
            robot: "husky".into(),
        }
    }

    /// The operator's choice is the annotation, even where the rules read the words as
    /// another thing; the world is stored in the robot's frame; the noun keeps every cone.
    #[test]
    fn an_answer_annotates_the_command_with_the_operators_choice() {
        let parser = Parser::shipped().expect("grammar");
        // The robot at (10, 0) facing +y: the cone at (10, 3) is 3 m ahead, the one at
        // (7, 6) 6 m ahead and 3 m to its left.
        let viewpoint = Pose2 {
            x: 10.0,
            y: 0.0,
            yaw: std::f64::consts::FRAC_PI_2,
        };
        let w = world(
            viewpoint,
            vec![cone("near", 10.0, 3.0), cone("far", 7.0, 6.0)],
        );
        for (chosen, id) in [(0, "near"), (1, "far")] {
            let ex = from_answer(
                &parser,
                &w,
                "husky, go to the closer cone",
                &[0, 1],
                chosen,
                "Did you mean the left cone or the right cone?",
                "that one",
            )
            .expect("an example");
            assert_eq!(ex.example.text, "go to the closer cone");
            let root = &ex.example.phrases[0];
            assert_eq!(
                root,
                &vec![Symbol::Action {
                    action: ActionKind::Navigate,
                    target: Some(id.into()),
                    relation: None,
                }],
                "chosen {id}"
            );
            let noun = ex.example.phrases.last().expect("phrases");
            assert!(noun.contains(&Symbol::Object { id: "near".into() }));
            assert!(noun.contains(&Symbol::Object { id: "far".into() }));
            let far = &ex.world.objects[1];
            assert!(
                (far.x - 6.0).abs() < 1e-9 && (far.y - 3.0).abs() < 1e-9,
                "{far:?}"
            );
        }
    }

    /// "go to the cone" with two cones is ambiguous in itself: its answer teaches nothing.
    #[test]
    fn an_answer_to_an_ambiguous_utterance_makes_no_example() {
        let parser = Parser::shipped().expect("grammar");
        let w = world(
            Pose2::default(),
            vec![cone("a", 6.0, 2.0), cone("b", 6.0, -2.0)],
        );
        assert!(from_answer(&parser, &w, "go to the cone", &[0, 1], 0, "which?", "left").is_none());
        assert!(
            from_answer(
                &parser,
                &w,
                "go to the left cone",
                &[0, 1],
                0,
                "which?",
                "left"
            )
            .is_some()
        );
    }

    /// A big world keeps the candidates, what the utterance names, and the nearest others.
    #[test]
    fn a_big_world_is_cut_to_what_the_command_needs() {
        let parser = Parser::shipped().expect("grammar");
        let mut things = vec![cone("a", 50.0, 1.0), cone("b", 60.0, -1.0)];
        for k in 0..300 {
            things.push(Thing {
                class: "barrel".into(),
                ..cone(&format!("barrel-{k}"), 2.0 + k as f64, 5.0)
            });
        }
        let w = world(Pose2::default(), things);
        let ex = from_answer(
            &parser,
            &w,
            "go to the closer cone",
            &[0, 1],
            1,
            "which?",
            "the right one",
        )
        .expect("an example");
        let ids: Vec<&str> = ex.world.objects.iter().map(|o| o.id.as_str()).collect();
        assert_eq!(ids.len(), MAX_THINGS);
        assert!(ids.contains(&"a") && ids.contains(&"b"));
        assert!(ids.contains(&"barrel-0") && !ids.contains(&"barrel-299"));
        assert_eq!(
            ex.example.phrases[0],
            vec![Symbol::Action {
                action: ActionKind::Navigate,
                target: Some("b".into()),
                relation: None,
            }]
        );
    }
}
