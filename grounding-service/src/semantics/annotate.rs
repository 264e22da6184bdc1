//! The annotation of the corpus: the symbols each phrase of a parse tree expresses, as the
//! compositional interpreter reads them (paper §3.2.2, the DCG's training labels).

use std::collections::BTreeSet;

use super::interpret::{ActionMeaning, Interpreter, Meaning, Target};
use super::reference::Ref;
use super::symbols::{ActionKind, Modifier, Relation, Sequencing, Symbol};
use crate::parse::ParseTree;

/// The symbols each phrase of `tree` expresses, in pre-order of the simplified tree: the
/// annotation of one corpus instruction.
pub fn phrase_symbols(interp: &Interpreter, tree: &ParseTree) -> Vec<BTreeSet<Symbol>> {
    let mut out = Vec::new();
    collect(interp, tree, &mut out);
    out
}

fn collect(interp: &Interpreter, t: &ParseTree, out: &mut Vec<BTreeSet<Symbol>>) {
    out.push(node_symbols(interp, t));
    for c in &t.children {
        let at = out.len();
        collect(interp, c, out);
        // "the backpack between the doorway and the chair": a "between" that picks a thing
        // out expresses its two landmarks, as "near the chair" expresses its one. (A
        // "between" that is a goal, "go between the cones", names a place, no thing.)
        if t.label == "NP" && c.label == "PP" && c.children.iter().any(|g| g.label == "BETWEEN") {
            out[at] = c
                .children
                .iter()
                .filter(|g| g.label == "NP")
                .flat_map(|g| node_symbols(interp, g))
                .filter(|s| matches!(s, Symbol::Object { .. }))
                .collect();
        }
    }
}

fn thing_ids(interp: &Interpreter, ids: &[usize]) -> impl Iterator<Item = Symbol> {
    ids.iter()
        .map(|&i| Symbol::Object {
            id: interp.world.things[i].id.clone(),
        })
        .collect::<Vec<_>>()
        .into_iter()
}

/// The symbols one phrase expresses on its own.
pub fn node_symbols(interp: &Interpreter, t: &ParseTree) -> BTreeSet<Symbol> {
    if let Some((_, sense)) = &t.word {
        return word_symbols(interp, &t.label, sense);
    }
    let mut s = BTreeSet::new();
    match t.label.as_str() {
        "NP" | "ANSWER" => match interp.np(t, false) {
            Ref::Things { ids, .. } => s.extend(thing_ids(interp, &ids)),
            Ref::Place { .. } => {}
            Ref::Side(rel) => {
                s.insert(Symbol::Relation { relation: rel });
            }
            Ref::Speaker => {
                s.insert(Symbol::Speaker);
            }
            Ref::Robot | Ref::RobotLocation => {
                s.insert(Symbol::Addressee);
            }
            Ref::Role(r) => {
                s.insert(Symbol::Property { name: r });
            }
        },
        "PP" => {
            let mut a = ActionMeaning::default();
            interp.prepositional_goal(t, &mut a, &mut Default::default());
            if let Some(rel) = a.relation {
                s.insert(Symbol::Relation { relation: rel });
            }
            match a.target {
                Some(Target::Thing(i)) => s.extend(thing_ids(interp, &[i])),
                Some(Target::Speaker) => {
                    s.insert(Symbol::Speaker);
                }
                _ => s.extend(thing_ids(interp, &a.candidates)),
            }
        }
        "VP" => {
            let a = interp.verb_phrase(t);
            s.extend(action_symbols(interp, &a));
        }
        // "put the case on the road": the thing acted on and where.
        "NP_PP" => {
            for c in &t.children {
                s.extend(node_symbols(interp, c));
            }
        }
        // What a predicate says: "is waypoint alpha" names the place, "is empty" the property.
        "VPZ" => {
            for c in &t.children {
                match c.label.as_str() {
                    "NP" => s.extend(node_symbols(interp, c)),
                    "ADJP" | "JJ" => {
                        for l in c.leaves() {
                            if let Some((_, p)) = &l.word {
                                s.insert(Symbol::Property { name: p.clone() });
                            }
                        }
                    }
                    _ => {}
                }
            }
        }
        "ADVP" => {
            for l in t.leaves() {
                if let Some(modifier) = l.word.as_ref().and_then(|(_, m)| Modifier::from_sense(m)) {
                    s.insert(Symbol::Modifier { modifier });
                }
            }
        }
        _ => s.extend(meaning_symbols(interp, interp.meaning(t))),
    }
    s
}

/// The symbols a word expresses, by its tag and lexicon sense.
fn word_symbols(interp: &Interpreter, tag: &str, sense: &str) -> BTreeSet<Symbol> {
    let mut s = BTreeSet::new();
    let world = interp.world;
    match tag {
        "NN" | "NNS" => {
            if let Some(rel) = Relation::from_sense(sense) {
                s.insert(Symbol::Relation { relation: rel });
            } else if world.things.iter().any(|x| x.class == sense)
                || !matches!(sense, "one" | "location" | "commander")
            {
                s.insert(Symbol::ObjectType {
                    class: sense.to_string(),
                });
                s.extend(thing_ids(interp, &world.of_class(sense)));
            }
        }
        "JJ" | "JJS" | "JJR" => match Relation::from_sense(sense) {
            Some(rel) => {
                s.insert(Symbol::Relation { relation: rel });
            }
            None => {
                s.insert(Symbol::Property {
                    name: sense.to_string(),
                });
            }
        },
        "IN" => {
            if let Some(rel) = Relation::from_sense(sense) {
                s.insert(Symbol::Relation { relation: rel });
            }
        }
        "OD" => {
            if let Ok(n) = sense.parse() {
                s.insert(Symbol::Ordinal { n });
            }
        }
        "CD" => {
            if let Ok(n) = sense.parse() {
                s.insert(Symbol::Count { n });
            }
        }
        "VB" => {
            if let Some(action) = ActionKind::from_sense(sense) {
                s.insert(Symbol::ActionType { action });
            }
        }
        "RB" => {
            if let Some(modifier) = Modifier::from_sense(sense) {
                s.insert(Symbol::Modifier { modifier });
            }
        }
        "SEQ" => {
            if let Some(sequencing) = Sequencing::from_sense(sense) {
                s.insert(Symbol::Sequence { sequencing });
            }
        }
        "PRP" => {
            s.insert(if sense == "me" {
                Symbol::Speaker
            } else {
                Symbol::Addressee
            });
        }
        "PRPS" if sense == "your" => {
            s.insert(Symbol::Addressee);
        }
        "NNP" => {
            if let Some(i) = world.labelled(sense) {
                s.extend(thing_ids(interp, &[i]));
            }
        }
        _ => {}
    }
    s
}

/// The symbols of a phrase the interpreter reads as a whole meaning: a command's actions, the
/// facts a declaration states, what an answer or a correction refers to.
fn meaning_symbols(interp: &Interpreter, meaning: Meaning) -> BTreeSet<Symbol> {
    let mut s = BTreeSet::new();
    let world = interp.world;
    match meaning {
        Meaning::Command { actions, .. } => {
            for a in &actions {
                s.extend(action_symbols(interp, a));
            }
        }
        Meaning::Facts(facts) => {
            for f in facts {
                let object = match f.subject {
                    Target::Thing(i) => world.things[i].id.clone(),
                    Target::Speaker => world.speaker.clone(),
                    Target::Robot | Target::Place { .. } => world.robot.clone(),
                };
                s.insert(Symbol::Fact {
                    object,
                    property: f.property,
                    value: f.value,
                });
            }
        }
        Meaning::Answer { referents, .. } => s.extend(thing_ids(interp, &referents)),
        Meaning::Correction { referents, .. } => s.extend(thing_ids(interp, &referents)),
        Meaning::Negated { .. } | Meaning::Question(_) | Meaning::Yes | Meaning::No => {}
    }
    s
}

fn action_symbols(interp: &Interpreter, a: &ActionMeaning) -> Vec<Symbol> {
    let Some(action) = a.action else {
        return vec![];
    };
    let mut out: Vec<Symbol> = a
        .modifiers
        .iter()
        .map(|&modifier| Symbol::Modifier { modifier })
        .collect();
    if !a.candidates.is_empty() {
        out.push(Symbol::Ambiguous {
            action,
            class: a.class.clone().unwrap_or_default(),
        });
        return out;
    }
    let target = match &a.target {
        Some(Target::Thing(i)) => Some(interp.world.things[*i].id.clone()),
        Some(Target::Speaker) => Some(interp.world.speaker.clone()),
        Some(Target::Robot) => Some(interp.world.robot.clone()),
        Some(Target::Place { .. }) | None => None,
    };
    out.push(Symbol::Action {
        action,
        target,
        relation: a.relation.filter(|r| r.goal_name().is_some()),
    });
    out
}
