//! Questions about the world (never executed): where a thing is, how far, how many, what
//! colour, whether a property holds, whether something is there, which one, what the robot
//! sees. The grounder answers them in words from the world model.

use super::interpret::{Interpreter, leaf_sense};
use super::reference::Ref;
use super::symbols::Relation;
use crate::parse::ParseTree;

/// What a question is about.
#[derive(Debug, Clone, PartialEq)]
pub enum Subject {
    Things {
        ids: Vec<usize>,
        class: Option<String>,
    },
    Robot,
    Speaker,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Question {
    /// "where is the cone", "where are you".
    Where(Subject),
    /// "how far away is the gas can".
    HowFar(Subject),
    /// "how many barrels do you see", "how many cones are there".
    Count {
        ids: Vec<usize>,
        class: Option<String>,
    },
    /// "what do you see".
    WhatSee,
    /// "what is to your left": what lies that way from the robot.
    WhatToward(Relation),
    /// "what color is the barrel".
    Color(Subject),
    /// "is the left barrel full", and "check whether the barrel is empty" (`check`).
    Holds {
        ids: Vec<usize>,
        class: Option<String>,
        property: String,
        negated: bool,
        check: bool,
    },
    /// "is there a crate on your right", "do you see a tank".
    Exists {
        ids: Vec<usize>,
        class: Option<String>,
    },
    /// "which barrel is closest to you": the ones it picks.
    Which {
        ids: Vec<usize>,
        class: Option<String>,
    },
}

fn is(t: &ParseTree, label: &str) -> bool {
    t.label == label
}

impl Interpreter<'_> {
    fn subject(&self, r: Ref) -> Subject {
        match r {
            Ref::Robot | Ref::RobotLocation => Subject::Robot,
            Ref::Speaker => Subject::Speaker,
            Ref::Things { ids, class, .. } => Subject::Things { ids, class },
            _ => Subject::Things {
                ids: vec![],
                class: None,
            },
        }
    }

    fn things(&self, r: Ref) -> (Vec<usize>, Option<String>) {
        match r {
            Ref::Things { ids, class, .. } => (ids, class),
            _ => (vec![], None),
        }
    }

    /// The subject of "is …" / "are …": a noun phrase, or "you".
    fn be_subject(&self, qbe: &ParseTree) -> Subject {
        match qbe.children.iter().find(|c| is(c, "NP") || is(c, "PRP")) {
            Some(np) if is(np, "NP") => self.subject(self.np(np, false)),
            Some(prp) => match leaf_sense(prp) {
                Some("me") => Subject::Speaker,
                _ => Subject::Robot,
            },
            None => Subject::Robot,
        }
    }

    /// The noun phrase made of a question's noun leaves ("how many [blue barrels] …").
    fn noun_leaves(&self, t: &ParseTree) -> (Vec<usize>, Option<String>) {
        let leaves: Vec<&ParseTree> = t
            .children
            .iter()
            .filter(|c| matches!(c.label.as_str(), "NN" | "NNS" | "JJ" | "JJS" | "JJR" | "OD"))
            .collect();
        let np = ParseTree::node(
            "NP".into(),
            leaves.into_iter().cloned().collect(),
            t.span,
            0.0,
        );
        self.things(self.np(&np, false))
    }

    pub(crate) fn question(&self, t: &ParseTree) -> Question {
        let labels: Vec<&str> = t.children.iter().map(|c| c.label.as_str()).collect();
        let first = labels.first().copied().unwrap_or_default();
        let child = |label: &str| t.children.iter().find(|c| is(c, label));
        // The things (and their class) the question's noun phrase names, none without one.
        let np_things = || child("NP").map_or((vec![], None), |np| self.things(self.np(np, false)));
        // The property a node's first word names ("full" of "is the barrel full").
        let property_of = |node: Option<&ParseTree>| {
            node.and_then(|a| a.leaves().first().and_then(|l| leaf_sense(l)))
                .unwrap_or_default()
                .to_string()
        };
        match first {
            "WRB" => Question::Where(child("QBE").map_or(Subject::Robot, |q| self.be_subject(q))),
            "HOWFAR" => {
                Question::HowFar(child("QBE").map_or(Subject::Robot, |q| self.be_subject(q)))
            }
            "WHATCOLOR" => {
                Question::Color(child("QBE").map_or(Subject::Robot, |q| self.be_subject(q)))
            }
            "HOWMANY" => {
                let (ids, class) = self.noun_leaves(t);
                Question::Count { ids, class }
            }
            "WP" => match child("PP") {
                Some(pp) => Question::WhatToward(self.toward(pp)),
                None => Question::WhatSee,
            },
            "VBZ" => {
                let (ids, class) = np_things();
                let property = property_of(child("ADJP"));
                Question::Holds {
                    ids,
                    class,
                    property,
                    negated: child("NEG").is_some(),
                    check: false,
                }
            }
            "THEREBE" => {
                // "any barrels on your left": those on that side, not the leftmost.
                let (np, pp) = match child("NP") {
                    Some(np)
                        if np.children.len() == 2
                            && is(&np.children[0], "NP")
                            && is(&np.children[1], "PP") =>
                    {
                        (Some(&np.children[0]), Some(&np.children[1]))
                    }
                    np => (np, child("PP")),
                };
                let (mut ids, class) =
                    np.map_or((vec![], None), |np| self.things(self.np(np, false)));
                if let Some(pp) = pp {
                    ids = self.around(ids, pp);
                }
                Question::Exists { ids, class }
            }
            "DO" => {
                let (ids, class) = np_things();
                Question::Exists { ids, class }
            }
            "WHICH" => {
                let (ids, class) = self.noun_leaves(t);
                let ids = match child("VPZ") {
                    Some(vpz) => match self.predicated(Ref::things(ids, class.clone()), vpz) {
                        Ref::Things { ids, .. } => ids,
                        _ => vec![],
                    },
                    None => ids,
                };
                Question::Which { ids, class }
            }
            "CHECKQ" => {
                let (ids, class) = np_things();
                let vpz = child("VPZ");
                let property = property_of(
                    vpz.and_then(|v| v.children.iter().find(|c| is(c, "ADJP") || is(c, "JJ"))),
                );
                Question::Holds {
                    ids,
                    class,
                    property,
                    negated: vpz.is_some_and(|v| v.children.iter().any(|c| is(c, "NEG"))),
                    check: true,
                }
            }
            _ => Question::WhatSee,
        }
    }

    /// Which way "to your left", "in front of you", "behind you" points.
    fn toward(&self, pp: &ParseTree) -> Relation {
        let prep = pp
            .children
            .iter()
            .find(|c| is(c, "IN"))
            .and_then(|c| leaf_sense(c));
        match prep.and_then(Relation::from_sense) {
            Some(Relation::InFrontOf) => Relation::InFrontOf,
            Some(Relation::Behind) => Relation::Behind,
            Some(Relation::LeftOf) => Relation::Left,
            Some(Relation::RightOf) => Relation::Right,
            _ => match pp
                .children
                .iter()
                .find(|c| is(c, "NP"))
                .map(|np| self.np(np, false))
            {
                Some(Ref::Side(side)) => side,
                _ => Relation::Near,
            },
        }
    }

    /// Those of `ids` where a phrase such as "on your right" places them, seen from the robot.
    fn around(&self, ids: Vec<usize>, pp: &ParseTree) -> Vec<usize> {
        let way = self.toward(pp);
        ids.into_iter()
            .filter(|&i| {
                let p = self.world.local(i);
                match way {
                    Relation::Left => p.y > 0.5,
                    Relation::Right => p.y < -0.5,
                    Relation::InFrontOf => p.x > 0.0,
                    Relation::Behind => p.x < 0.0,
                    _ => true,
                }
            })
            .collect()
    }
}
