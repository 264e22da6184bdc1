//! What an utterance means, read from a learned model's groundings of its phrases: the
//! actions, targets, relations, manners, ambiguities and facts are the model's; only the
//! order of the actions ("but first", "and then") and the answer to a pending question are
//! read from the syntax, as the rule interpreter reads them.

use std::collections::BTreeSet;

use super::infer::infer_with;
use super::loglinear::{Model, preorder};
use crate::generation::proactive::LookupTable;
use crate::parse::ParseTree;
use crate::semantics::interpret::{
    ActionMeaning, FactMeaning, Interpreter, Meaning, Target, leaf_sense, words_of,
};
use crate::semantics::symbols::{ActionKind, Symbol};
use crate::semantics::world::GroundingWorld;

/// The meaning of a simplified parse tree by `model`. `context` holds the candidates of a
/// pending question, for answers like "the left one".
pub fn meaning(
    model: &Model,
    world: &GroundingWorld,
    tree: &ParseTree,
    context: Option<&[usize]>,
    table: Option<&mut LookupTable>,
) -> Meaning {
    let inference = infer_with(model, world, tree, table);
    let mut nodes = Vec::new();
    preorder(tree, &mut nodes);
    let reading = Reading {
        world,
        nodes,
        phrases: inference.phrases,
        interpreter: Interpreter { world, context },
    };
    reading.meaning(tree)
}

struct Reading<'a> {
    world: &'a GroundingWorld,
    nodes: Vec<&'a ParseTree>,
    phrases: Vec<BTreeSet<Symbol>>,
    interpreter: Interpreter<'a>,
}

impl Reading<'_> {
    /// The model's grounding of one phrase of the tree.
    fn grounding(&self, node: &ParseTree) -> Option<&BTreeSet<Symbol>> {
        let k = self.nodes.iter().position(|n| std::ptr::eq(*n, node))?;
        self.phrases.get(k)
    }

    fn objects(&self, node: &ParseTree) -> Vec<usize> {
        self.grounding(node)
            .into_iter()
            .flatten()
            .filter_map(|s| match s {
                Symbol::Object { id } => self.index(id),
                _ => None,
            })
            .collect()
    }

    fn index(&self, id: &str) -> Option<usize> {
        self.world.things.iter().position(|t| t.id == id)
    }

    fn target(&self, id: &str) -> Option<Target> {
        if id == self.world.speaker {
            Some(Target::Speaker)
        } else if id == self.world.robot {
            Some(Target::Robot)
        } else {
            self.index(id).map(Target::Thing)
        }
    }

    fn meaning(&self, tree: &ParseTree) -> Meaning {
        // "husky, go to the barrel": the name addresses; the rest is the utterance.
        if let [name, rest] = tree.children.as_slice()
            && tree.label == "ROOT"
            && name.label == "NNP"
        {
            return self.meaning(rest);
        }
        match tree.label.as_str() {
            "DECL" => Meaning::Facts(self.facts(tree)),
            "NP" | "ANSWER" => {
                let referents = self.objects(tree);
                if referents.is_empty() {
                    // "the left one", "the second": a choice among the question's candidates.
                    return self.interpreter.meaning(tree);
                }
                Meaning::Answer {
                    referents,
                    class: class_noun(tree),
                }
            }
            _ => {
                let (actions, sequencing) =
                    self.interpreter.sentence(tree, &|vp| self.verb_phrase(vp));
                Meaning::Command {
                    actions,
                    sequencing,
                }
            }
        }
    }

    fn verb_phrase(&self, vp: &ParseTree) -> ActionMeaning {
        let empty = BTreeSet::new();
        let grounding = self.grounding(vp).unwrap_or(&empty);
        let object = object_phrase(vp);
        let mut a = ActionMeaning {
            modifiers: grounding
                .iter()
                .filter_map(|s| match s {
                    Symbol::Modifier { modifier } => Some(*modifier),
                    _ => None,
                })
                .collect(),
            class: object.and_then(class_noun),
            phrase: object.map(words_of),
            ..ActionMeaning::default()
        };
        for s in grounding {
            match s {
                Symbol::Action {
                    action,
                    target,
                    relation,
                } => {
                    a.action = Some(*action);
                    a.relation = *relation;
                    a.target = target.as_deref().and_then(|t| self.target(t));
                    a.unresolved = target.is_some() && a.target.is_none();
                    return a;
                }
                Symbol::Ambiguous { action, class } => {
                    a.action = Some(*action);
                    a.class = Some(class.clone());
                    let mut candidates: Vec<usize> = object
                        .map(|o| self.objects(o))
                        .unwrap_or_default()
                        .into_iter()
                        .filter(|&i| self.world.things[i].class == *class)
                        .collect();
                    if candidates.len() < 2 {
                        candidates = self.world.of_class(class);
                    }
                    a.candidates = candidates;
                    return a;
                }
                _ => {}
            }
        }
        // No grounded action: what the verb asks for, with a target nothing fits.
        a.action = vp
            .leaves()
            .iter()
            .find(|l| l.label == "VB")
            .and_then(|l| leaf_sense(l))
            .and_then(ActionKind::from_sense);
        a.unresolved = object.is_some();
        a
    }

    fn facts(&self, decl: &ParseTree) -> Vec<FactMeaning> {
        let facts: Vec<FactMeaning> = self
            .grounding(decl)
            .into_iter()
            .flatten()
            .filter_map(|s| match s {
                Symbol::Fact {
                    object,
                    property,
                    value,
                } => Some(FactMeaning {
                    subject: self.target(object)?,
                    property: property.clone(),
                    value: value.clone(),
                    candidates: vec![],
                }),
                _ => None,
            })
            .collect();
        // Stated of one thing, once per property: the facts. Stated of several things, or both
        // ways: the subject fits several, and it is a question of which.
        let things: BTreeSet<usize> = facts
            .iter()
            .filter_map(|f| match f.subject {
                Target::Thing(i) => Some(i),
                _ => None,
            })
            .collect();
        let claims: BTreeSet<(&str, String)> = facts
            .iter()
            .map(|f| (f.property.as_str(), format!("{:?}", f.subject)))
            .collect();
        if !facts.is_empty() && things.len() <= 1 && claims.len() == facts.len() {
            return facts;
        }
        let Some(subject) = decl.children.first() else {
            return vec![];
        };
        let mut candidates = self.objects(subject);
        if candidates.len() < 2 {
            candidates = things.into_iter().collect();
        }
        if candidates.len() < 2 {
            return vec![];
        }
        let negated = decl.leaves().iter().any(|l| l.label == "NEG");
        decl.children
            .iter()
            .filter(|c| c.label == "VPZ")
            .flat_map(|c| c.leaves())
            .filter(|l| l.label == "JJ")
            .filter_map(|l| leaf_sense(l))
            .map(|property| FactMeaning {
                subject: Target::Robot,
                property: property.to_string(),
                value: (!negated).to_string(),
                candidates: candidates.clone(),
            })
            .collect()
    }
}

/// The noun phrase a verb phrase acts on or goes to.
fn object_phrase(vp: &ParseTree) -> Option<&ParseTree> {
    vp.children.iter().find_map(|c| match c.label.as_str() {
        "NP" => Some(c),
        "PP" | "NP_PP" | "VP" => object_phrase(c),
        _ => None,
    })
}

/// The class a noun phrase names.
fn class_noun(np: &ParseTree) -> Option<String> {
    np.leaves()
        .iter()
        .filter(|l| matches!(l.label.as_str(), "NN" | "NNS"))
        .filter_map(|l| leaf_sense(l))
        .find(|n| !matches!(*n, "one" | "left" | "right" | "middle" | "location"))
        .map(str::to_string)
}
