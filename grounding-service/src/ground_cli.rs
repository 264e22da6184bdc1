//! `grounding-service ground`: ground utterances in turn against a scenario's world, sharing
//! dialogue context, one JSON object per utterance.

use std::time::Instant;

use scenario::Scenario;
use schemas::common::{Capability, Pose2};
use schemas::grounding::{
    Candidate, DeclaredFact, DialogueContext, FactSubject, GroundRequest, Grounding, RobotContext,
    Sequencing,
};
use schemas::mission::{Action, Relation};
use serde_json::{Value, json};

use crate::grounder::{Grounder, ParseGrounder};
use crate::parse::ParseTree;
use crate::scenario_world::ScenarioWorld;
use crate::semantics::interpret::{Interpreter, Meaning, Target};
use crate::semantics::symbols::{ActionKind, Symbol};
use crate::semantics::world::GroundingWorld;

#[derive(Debug, thiserror::Error)]
pub enum GroundCliError {
    #[error("no robot named {0:?} in the scenario (robots: {1})")]
    NoSuchRobot(String, String),
    #[error("the scenario has no robot")]
    NoRobot,
}

/// Grounds `utterances` in order; returns one JSON object each. The dialogue context is
/// kept as the hub keeps it ([`crate::dialogue::advance`]), and declared facts go into the
/// world as the world model weighs an operator's word.
pub fn ground_utterances(
    grounder: &ParseGrounder,
    scenario: &Scenario,
    robot: Option<&str>,
    speaker: &str,
    utterances: &[String],
) -> Result<Vec<Value>, GroundCliError> {
    let mut world = ScenarioWorld::new(scenario);
    let names: Vec<&str> = world.robots.iter().map(|r| r.0.as_str()).collect();
    let (name, pose, capabilities) = match robot {
        Some(r) => world
            .robots
            .iter()
            .find(|x| x.0 == r)
            .cloned()
            .ok_or_else(|| GroundCliError::NoSuchRobot(r.to_string(), names.join(", ")))?,
        None => world
            .robots
            .first()
            .cloned()
            .ok_or(GroundCliError::NoRobot)?,
    };
    let parsing = grounder.parser();
    let model = grounder.reader().name();
    let mut context = DialogueContext::default();
    let mut out = Vec::new();
    for utterance in utterances {
        let (name, pose, capabilities) = addressed(&world, utterance)
            .unwrap_or_else(|| (name.clone(), pose, capabilities.clone()));
        let request = GroundRequest {
            utterance: utterance.clone(),
            robot: Some(RobotContext {
                name: name.clone(),
                pose,
                capabilities: capabilities.clone(),
            }),
            context: context.clone(),
            speaker: speaker.to_string(),
        };
        let started = Instant::now();
        let reply = grounder.ground(&request, &world.snapshot);
        let elapsed_us = started.elapsed().as_micros() as u64;
        let gw = GroundingWorld::from_snapshot(&world.snapshot, pose, &name, speaker);
        let parsed = parsing.parse(utterance, &gw.names());
        let tree = parsed.trees.first().map(ParseTree::simplified);
        let mut line = json!({
            "utterance": utterance,
            "robot": name.clone(),
            "sequencing": "new",
            "actions": [],
            "facts": [],
            "ambiguity": null,
            "unknown_words": parsed.words.unknown,
            "parse": tree.as_ref().map(ParseTree::bracketed),
            "model": model,
            "elapsed_us": elapsed_us,
        });
        match &reply.grounding {
            Grounding::Actions {
                actions,
                sequencing,
                summary,
            } => {
                line["kind"] = json!("command");
                line["sequencing"] = json!(match sequencing {
                    Sequencing::New => "new",
                    Sequencing::Append => "append",
                    Sequencing::Replace => "replace",
                });
                line["actions"] = Value::Array(
                    actions
                        .iter()
                        .map(|a| action_json(&world, speaker, a))
                        .collect(),
                );
                line["text"] = json!(summary);
            }
            Grounding::Facts { facts, summary } => {
                line["kind"] = json!("fact");
                line["facts"] = facts_json(&world, &name, speaker, facts);
                line["text"] = json!(summary);
                world.declare(facts);
            }
            Grounding::Ambiguous {
                question,
                candidates,
            } => {
                line["kind"] = json!("ambiguous");
                line["ambiguity"] =
                    ambiguity_json(&world, &gw, tree.as_ref(), question, candidates);
                line["text"] = json!(question);
            }
            Grounding::Negated { actions, text } => {
                line["kind"] = json!("negated");
                line["actions"] = Value::Array(
                    actions
                        .iter()
                        .map(|a| action_json(&world, speaker, a))
                        .collect(),
                );
                line["text"] = json!(text);
            }
            Grounding::Answer { text } => {
                line["kind"] = json!("answer");
                line["text"] = json!(text);
            }
            Grounding::Confirm {
                question,
                corrected,
                corrections,
            } => {
                line["kind"] = json!("confirm");
                line["text"] = json!(question);
                line["corrected"] = json!(corrected);
                line["corrections"] = Value::Array(
                    corrections
                        .iter()
                        .map(|c| json!({"typed": c.typed, "read": c.read}))
                        .collect(),
                );
            }
            Grounding::Dismissed { text } => {
                line["kind"] = json!("dismissed");
                line["text"] = json!(text);
            }
            Grounding::NoReferent { text } => {
                line["kind"] = json!("not_understood");
                line["text"] = json!(text);
            }
            Grounding::NotUnderstood {
                unknown_words,
                text,
            } => {
                line["kind"] = json!("not_understood");
                line["unknown_words"] = json!(unknown_words);
                line["text"] = json!(text);
            }
        }
        context = crate::dialogue::advance(&context, utterance, &reply, Some(pose.position()));
        out.push(line);
    }
    Ok(out)
}

/// The robot an utterance addresses by naming it first, as the hub reads it.
fn addressed(world: &ScenarioWorld, utterance: &str) -> Option<(String, Pose2, Vec<Capability>)> {
    let first = crate::tokens::tokenize(utterance)
        .into_iter()
        .next()
        .unwrap_or_default();
    world
        .robots
        .iter()
        .find(|r| r.0.eq_ignore_ascii_case(&first))
        .cloned()
}

/// Declared facts as the output's `facts`: the object by scenario id (or the robot, or the
/// speaker), and "true"/"false" as booleans.
fn facts_json(world: &ScenarioWorld, robot: &str, speaker: &str, facts: &[DeclaredFact]) -> Value {
    Value::Array(
        facts
            .iter()
            .map(|f| {
                let object = match f.subject {
                    FactSubject::Object(id) => world.id(id),
                    FactSubject::Robot => robot.to_string(),
                    FactSubject::Speaker => speaker.to_string(),
                };
                let value = match f.value.as_str() {
                    "true" => json!(true),
                    "false" => json!(false),
                    v => json!(v),
                };
                json!({"object": object, "property": f.property, "value": value})
            })
            .collect(),
    )
}

/// A question's `ambiguity`: the action and class read again from the tree, the candidates
/// by scenario id with their phrases, and the question.
fn ambiguity_json(
    world: &ScenarioWorld,
    gw: &GroundingWorld,
    tree: Option<&ParseTree>,
    question: &str,
    candidates: &[Candidate],
) -> Value {
    let class_of_candidates = candidates
        .first()
        .and_then(|c| world.snapshot.objects.iter().find(|o| o.id == c.object))
        .map(|o| o.object_type.clone())
        .unwrap_or_default();
    let (action, class) = match tree.and_then(|t| ambiguous_action(gw, t)) {
        Some((action, class)) => (json!(action), class),
        // A declaration about one of several, or an answer that still fits several.
        None => (Value::Null, class_of_candidates),
    };
    json!({
        "action": action,
        "type": class,
        "candidates": candidates.iter().map(|c| world.id(c.object)).collect::<Vec<_>>(),
        "phrases": candidates.iter().map(|c| c.phrase.clone()).collect::<Vec<_>>(),
        "question": question,
    })
}

/// The action and class of an ambiguous reference, read again from the tree.
fn ambiguous_action(world: &GroundingWorld, tree: &ParseTree) -> Option<(String, String)> {
    let Meaning::Command { actions, .. } = Interpreter::new(world).meaning(tree) else {
        return None;
    };
    let name = |a: ActionKind| Some(serde_json::to_value(a).ok()?.as_str()?.to_string());
    if let Some(a) = actions.iter().find(|a| !a.candidates.is_empty()) {
        return Some((name(a.action?)?, a.class.clone().unwrap_or_default()));
    }
    // The rules read it as one thing, a learned reader could not ("the closer cone" before
    // it learned "closer"): the action is the verb's.
    let a = actions.first()?;
    let Some(Target::Thing(i)) = a.target else {
        return None;
    };
    Some((name(a.action?)?, world.things[i].class.clone()))
}

fn action_json(world: &ScenarioWorld, speaker: &str, a: &Action) -> Value {
    let target = |g: &schemas::mission::Goal| {
        // The speaker is the person they are ("follow me": the commander).
        let id = world.id(g.object);
        if g.phrase == "you" && id == g.object.to_string() {
            speaker.to_string()
        } else {
            id
        }
    };
    let relation = |r: &Relation| match r {
        Relation::At => Value::Null,
        Relation::Behind => json!("behind"),
        Relation::InFrontOf => json!("in_front_of"),
        Relation::LeftOf => json!("left_of"),
        Relation::RightOf => json!("right_of"),
        Relation::Near => json!("near"),
    };
    let (action, goal, rel, modifiers): (&str, Option<&schemas::mission::Goal>, Value, Vec<&str>) =
        match a {
            Action::Navigate {
                goal,
                relation: r,
                modifiers,
                ..
            } => (
                "navigate",
                Some(goal),
                relation(r),
                modifiers.iter().map(|m| m.word()).collect(),
            ),
            Action::Follow { goal } => ("follow", Some(goal), Value::Null, vec![]),
            Action::Report => ("report", None, Value::Null, vec![]),
            Action::Push { goal } => ("push", Some(goal), Value::Null, vec![]),
            Action::Clear { goal } => ("clear", Some(goal), Value::Null, vec![]),
            Action::PickUp { goal } => ("pick_up", Some(goal), Value::Null, vec![]),
            Action::Place { goal } => ("place", Some(goal), Value::Null, vec![]),
            Action::Inspect { goal } => ("inspect", Some(goal), Value::Null, vec![]),
            Action::Wait => ("wait", None, Value::Null, vec![]),
            Action::Modify { modifiers } => (
                "modify",
                None,
                Value::Null,
                modifiers.iter().map(|m| m.word()).collect(),
            ),
            Action::Stop => ("stop", None, Value::Null, vec![]),
            Action::Turn { degrees } => return json!({"action": "turn", "degrees": degrees}),
            Action::Move { metres } => return json!({"action": "move", "metres": metres}),
        };
    let mut line = json!({"action": action, "target": goal.map(target), "relation": rel, "modifiers": modifiers});
    if let Some(g) = goal.filter(|g| g.object.is_nil()) {
        // A place: where it is.
        line["target"] = Value::Null;
        line["place"] = json!([g.position.x, g.position.y]);
        line["phrase"] = json!(g.phrase);
    }
    if let Action::Navigate { avoid, .. } = a
        && !avoid.is_empty()
    {
        line["avoid"] = Value::Array(avoid.iter().map(|g| json!(target(g))).collect());
    }
    line
}

/// What the learned model grounds each phrase of `utterance` to, in pre-order, one line each
/// ("NP the left barrel: object barrel-left"): for seeing why a command was read as it was.
/// Empty with the rules reader or when the utterance does not parse.
pub fn explain(
    grounder: &ParseGrounder,
    scenario: &Scenario,
    robot: Option<&str>,
    speaker: &str,
    utterance: &str,
) -> Vec<String> {
    let crate::grounder::Reader::Learned(model) = grounder.reader() else {
        return Vec::new();
    };
    let world = ScenarioWorld::new(scenario);
    let Some((name, pose, _)) = robot
        .map_or(world.robots.first(), |r| {
            world.robots.iter().find(|x| x.0 == r)
        })
        .cloned()
    else {
        return Vec::new();
    };
    let gw = GroundingWorld::from_snapshot(&world.snapshot, pose, &name, speaker);
    let Some(tree) = grounder
        .parser()
        .parse(utterance, &gw.names())
        .trees
        .first()
        .map(ParseTree::simplified)
    else {
        return Vec::new();
    };
    let inference = crate::model::infer(model, &gw, &tree);
    // Things by their scenario ids, not the snapshot's uuids.
    let ids: Vec<(String, String)> = world
        .snapshot
        .objects
        .iter()
        .map(|o| (o.id.to_string(), world.id(o.id)))
        .collect();
    let readable = |s: &Symbol| {
        let mut text = format!("{s:?}");
        for (uuid, id) in &ids {
            text = text.replace(uuid, id);
        }
        text
    };
    let mut nodes = Vec::new();
    crate::model::loglinear::preorder(&tree, &mut nodes);
    nodes
        .iter()
        .zip(&inference.phrases)
        .map(|(node, symbols)| {
            let symbols: Vec<String> = symbols.iter().map(readable).collect();
            format!(
                "{} {}: {}",
                node.label,
                crate::semantics::interpret::words_of(node),
                symbols.join(", ")
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parse::Parser;

    fn scenario(name: &str) -> Scenario {
        let path = format!("{}/../scenarios/{name}", env!("CARGO_MANIFEST_DIR"));
        Scenario::load(std::path::Path::new(&path)).expect("shipped scenario")
    }

    fn run(name: &str, utterances: &[&str]) -> Vec<Value> {
        let utterances: Vec<String> = utterances.iter().map(|s| s.to_string()).collect();
        ground_utterances(
            &ParseGrounder::new(
                Parser::shipped().expect("grammar"),
                crate::grounder::Reader::shipped(crate::model::ModelKind::Adcg).expect("model"),
            ),
            &scenario(name),
            None,
            "commander",
            &utterances,
        )
        .expect("grounds")
    }

    #[test]
    fn the_documented_output_shape() {
        let out = run(
            "field.toml",
            &[
                "drive to the leftmost barrel",
                "the barrel on the left is full",
                "your location is waypoint alpha",
                "follow me",
                "flarb",
            ],
        );
        assert_eq!(out[0]["kind"], "command");
        assert_eq!(out[0]["sequencing"], "new");
        assert_eq!(
            out[0]["actions"][0],
            json!({"action": "navigate", "target": "barrel-left", "relation": null, "modifiers": []}),
            "{}",
            out[0]
        );
        assert!(
            out[0]["parse"]
                .as_str()
                .is_some_and(|p| p.starts_with("(VP (VB drive)"))
        );
        assert_eq!(out[0]["model"], "adcg");
        assert_eq!(out[1]["kind"], "fact");
        assert_eq!(
            out[1]["facts"][0],
            json!({"object": "barrel-left", "property": "full", "value": true})
        );
        assert_eq!(
            out[2]["facts"][0],
            json!({"object": "husky", "property": "location", "value": "alpha"})
        );
        assert_eq!(out[3]["actions"][0]["action"], "follow");
        assert_eq!(out[3]["actions"][0]["target"], "commander");
        assert_eq!(out[4]["kind"], "not_understood");
        assert_eq!(out[4]["unknown_words"], json!(["flarb"]));
    }

    #[test]
    fn a_question_and_its_answer_share_context() {
        let out = run("two-cones.toml", &["drive to the cone", "the far cone"]);
        assert_eq!(out[0]["kind"], "ambiguous");
        assert_eq!(out[0]["ambiguity"]["type"], "cone");
        assert_eq!(out[0]["ambiguity"]["action"], "navigate");
        let mut candidates: Vec<&str> = out[0]["ambiguity"]["candidates"]
            .as_array()
            .expect("list")
            .iter()
            .filter_map(Value::as_str)
            .collect();
        candidates.sort();
        assert_eq!(candidates, ["cone-1", "cone-2"]);
        assert_eq!(out[1]["kind"], "command");
        assert_eq!(
            out[1]["actions"][0]["target"], "cone-1",
            "cone-1 at x 8.5 is the farther: {}",
            out[1]
        );
    }
}
