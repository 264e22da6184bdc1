//! Compositional interpretation of a parse tree in a world: what each noun phrase refers to,
//! what each verb phrase asks for, what each declarative states.
//!
//! This is the annotator of the synthetic corpus (it labels every phrase of a generated
//! instruction with its true symbols) and the reference the learned DCG/ADCG models are
//! checked against; it is deterministic and knows nothing it was not told by the words.

use std::collections::BTreeSet;

use super::symbols::{ActionKind, Modifier, Relation, Sequencing, Symbol};
use super::world::GroundingWorld;
use crate::parse::ParseTree;

/// What a command's target is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Target {
    Thing(usize),
    Speaker,
    Robot,
}

/// One action of a command.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ActionMeaning {
    pub action: Option<ActionKind>,
    pub target: Option<Target>,
    pub relation: Option<Relation>,
    pub modifiers: Vec<Modifier>,
    /// When the reference fits several things: all of them (the action is ambiguous).
    pub candidates: Vec<usize>,
    /// The class the reference named, for ambiguity and "I don't see a …".
    pub class: Option<String>,
    /// Set when the words named a target but nothing in the world fits.
    pub unresolved: bool,
    /// The words that named the target ("the leftmost barrel").
    pub phrase: Option<String>,
}

/// A declared fact.
#[derive(Debug, Clone, PartialEq)]
pub struct FactMeaning {
    pub subject: Target,
    pub property: String,
    pub value: String,
    pub candidates: Vec<usize>,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Meaning {
    Command {
        actions: Vec<ActionMeaning>,
        sequencing: Option<Sequencing>,
    },
    Facts(Vec<FactMeaning>),
    /// A bare reference, as an answer to a question.
    Answer {
        referents: Vec<usize>,
        class: Option<String>,
    },
}

/// What a noun phrase refers to.
#[derive(Debug, Clone, PartialEq)]
enum Ref {
    Things {
        ids: Vec<usize>,
        class: Option<String>,
    },
    /// "the left", "the right": a side, not a thing.
    Side(Relation),
    Speaker,
    Robot,
    /// "your location".
    RobotLocation,
    /// "your commander".
    Role(String),
}

pub struct Interpreter<'w> {
    pub world: &'w GroundingWorld,
    /// Candidates of a pending question, for answers like "the left one".
    pub context: Option<&'w [usize]>,
}

/// The words a phrase covers, as parsed.
pub fn words_of(t: &ParseTree) -> String {
    let words: Vec<&str> = t
        .leaves()
        .iter()
        .filter_map(|l| l.word.as_ref().map(|(w, _)| w.as_str()))
        .collect();
    words.join(" ")
}

pub fn leaf_sense(t: &ParseTree) -> Option<&str> {
    t.word.as_ref().map(|(_, s)| s.as_str())
}

fn is(t: &ParseTree, label: &str) -> bool {
    t.label == label
}

impl<'w> Interpreter<'w> {
    pub fn new(world: &'w GroundingWorld) -> Self {
        Self {
            world,
            context: None,
        }
    }

    /// The meaning of a whole (simplified) parse tree.
    pub fn meaning(&self, tree: &ParseTree) -> Meaning {
        // "husky, go to the barrel": the name addresses; the rest is the utterance.
        if let [name, rest] = tree.children.as_slice()
            && tree.label == "ROOT"
            && name.label == "NNP"
        {
            return self.meaning(rest);
        }
        match tree.label.as_str() {
            "DECL" => Meaning::Facts(self.declaration(tree)),
            "NP" | "ANSWER" => match self.np(tree, false) {
                Ref::Things { ids, class } => Meaning::Answer {
                    referents: ids,
                    class,
                },
                Ref::Side(rel) => {
                    let ids =
                        self.select(self.context.map(<[usize]>::to_vec).unwrap_or_default(), rel);
                    Meaning::Answer {
                        referents: ids,
                        class: None,
                    }
                }
                _ => Meaning::Answer {
                    referents: vec![],
                    class: None,
                },
            },
            _ => {
                let (actions, sequencing) = self.sentence(tree, &|vp| self.verb_phrase(vp));
                Meaning::Command {
                    actions,
                    sequencing,
                }
            }
        }
    }

    /// Actions of a sentence in execution order, and how the sentence relates to what came
    /// before it. The order comes from the syntax ("but first", "and then"); what each verb
    /// phrase asks for comes from `verb_phrase`, so a learned model can supply it.
    pub fn sentence(
        &self,
        t: &ParseTree,
        verb_phrase: &dyn Fn(&ParseTree) -> ActionMeaning,
    ) -> (Vec<ActionMeaning>, Option<Sequencing>) {
        if is(t, "VP") {
            return (vec![verb_phrase(t)], None);
        }
        let mut actions: Vec<ActionMeaning> = Vec::new();
        let mut sequencing = None;
        let mut pending: Option<Sequencing> = None;
        for (k, c) in t.children.iter().enumerate() {
            match c.label.as_str() {
                "SEQ" => {
                    let s = leaf_sense(c).and_then(Sequencing::from_sense);
                    if (actions.is_empty() && k == 0) || k == t.children.len() - 1 {
                        sequencing = s;
                    } else {
                        pending = s;
                    }
                }
                "VP" | "S" | "SEQP" => {
                    let (inner, inner_seq) = self.sentence(c, verb_phrase);
                    let how = if is(c, "SEQP") {
                        inner_seq
                    } else {
                        pending
                            .take()
                            .or(if actions.is_empty() { None } else { inner_seq })
                    };
                    if actions.is_empty()
                        && !is(c, "SEQP")
                        && inner_seq.is_some()
                        && sequencing.is_none()
                    {
                        sequencing = inner_seq;
                    }
                    match how {
                        Some(Sequencing::First) => {
                            let mut merged = inner;
                            merged.append(&mut actions);
                            actions = merged;
                        }
                        _ => actions.extend(inner),
                    }
                }
                "CC" => pending = Some(Sequencing::Then),
                _ => {}
            }
        }
        (actions, sequencing)
    }

    fn verb_phrase(&self, t: &ParseTree) -> ActionMeaning {
        let mut a = ActionMeaning::default();
        self.fill_action(t, &mut a);
        if a.action == Some(ActionKind::Navigate)
            && a.target.is_none()
            && a.candidates.is_empty()
            && !a.unresolved
            && !a.modifiers.is_empty()
        {
            a.action = Some(ActionKind::Modify);
        }
        a
    }

    fn fill_action(&self, t: &ParseTree, a: &mut ActionMeaning) {
        for c in &t.children {
            match c.label.as_str() {
                "VB" => a.action = leaf_sense(c).and_then(ActionKind::from_sense),
                "RB" => a
                    .modifiers
                    .extend(leaf_sense(c).and_then(Modifier::from_sense)),
                "ADVP" => {
                    for l in c.leaves() {
                        a.modifiers
                            .extend(leaf_sense(l).and_then(Modifier::from_sense));
                    }
                }
                "VP" | "NP_PP" => self.fill_action(c, a),
                "NP" => {
                    a.phrase = Some(words_of(c));
                    self.set_target(self.np(c, false), a);
                }
                "PP" => self.prepositional_goal(c, a),
                _ => {}
            }
        }
    }

    /// "to the cone", "behind the barrel", "to the left of the case".
    fn prepositional_goal(&self, pp: &ParseTree, a: &mut ActionMeaning) {
        for c in &pp.children {
            match c.label.as_str() {
                "IN" => {
                    if let Some(rel) = leaf_sense(c).and_then(Relation::from_sense) {
                        a.relation = Some(rel);
                    } else if leaf_sense(c) == Some("near") {
                        a.relation = Some(Relation::Near);
                    }
                }
                "NP" => {
                    a.phrase = Some(words_of(c));
                    self.set_target(self.np(c, false), a);
                }
                "PP" => self.prepositional_goal(c, a),
                _ => {}
            }
        }
    }

    fn set_target(&self, r: Ref, a: &mut ActionMeaning) {
        match r {
            Ref::Things { ids, class } => {
                a.class = class;
                match ids.as_slice() {
                    [] => a.unresolved = true,
                    [one] => a.target = Some(Target::Thing(*one)),
                    many => a.candidates = many.to_vec(),
                }
            }
            Ref::Speaker => a.target = Some(Target::Speaker),
            Ref::Robot => a.target = Some(Target::Robot),
            _ => a.unresolved = true,
        }
    }

    fn declaration(&self, t: &ParseTree) -> Vec<FactMeaning> {
        let Some(subject) = t.children.first() else {
            return vec![];
        };
        let Some(vpz) = t.children.iter().find(|c| is(c, "VPZ")) else {
            return vec![];
        };
        let subject = if is(subject, "PRP") {
            match leaf_sense(subject) {
                Some("me") => Ref::Speaker,
                _ => Ref::Robot,
            }
        } else {
            self.np(subject, false)
        };
        let negated = vpz.children.iter().any(|c| is(c, "NEG"));
        let mut facts = Vec::new();
        let (target, candidates) = match &subject {
            Ref::Things { ids, .. } if ids.len() == 1 => (Some(Target::Thing(ids[0])), vec![]),
            Ref::Things { ids, .. } => (None, ids.clone()),
            Ref::Speaker => (Some(Target::Speaker), vec![]),
            Ref::Robot | Ref::RobotLocation => (Some(Target::Robot), vec![]),
            _ => (None, vec![]),
        };
        for c in &vpz.children {
            match c.label.as_str() {
                "ADJP" | "JJ" => {
                    for l in c.leaves() {
                        if let Some(p) = leaf_sense(l) {
                            facts.push(FactMeaning {
                                subject: target.clone().unwrap_or(Target::Robot),
                                property: p.to_string(),
                                value: (!negated).to_string(),
                                candidates: candidates.clone(),
                            });
                        }
                    }
                }
                "NP" => match (&subject, self.np(c, false)) {
                    (Ref::RobotLocation, Ref::Things { ids, .. }) if ids.len() == 1 => {
                        facts.push(FactMeaning {
                            subject: Target::Robot,
                            property: "location".into(),
                            value: self.world.things[ids[0]]
                                .label
                                .clone()
                                .unwrap_or_else(|| self.world.things[ids[0]].id.clone()),
                            candidates: vec![],
                        })
                    }
                    (_, Ref::Role(role)) => facts.push(FactMeaning {
                        subject: target.clone().unwrap_or(Target::Speaker),
                        property: "role".into(),
                        value: role,
                        candidates: candidates.clone(),
                    }),
                    _ => {}
                },
                _ => {}
            }
        }
        if target.is_none() && candidates.is_empty() {
            return vec![];
        }
        facts
    }

    /// What a noun phrase refers to. `from_right` counts ordinals from the right.
    fn np(&self, t: &ParseTree, from_right: bool) -> Ref {
        // A noun phrase modified by a prepositional phrase: "the barrel on the left".
        if let [inner, pp] = t.children.as_slice()
            && is(inner, "NP")
            && is(pp, "PP")
        {
            return self.modified(inner, pp, from_right);
        }
        if t.is_leaf() {
            return self.np_leaves(&[t], from_right);
        }
        let leaves: Vec<&ParseTree> = t.children.iter().flat_map(|c| c.leaves()).collect();
        self.np_leaves(&leaves, from_right)
    }

    fn np_leaves(&self, leaves: &[&ParseTree], from_right: bool) -> Ref {
        let sense_of = |tag: &str| {
            leaves
                .iter()
                .filter(|l| is(l, tag))
                .filter_map(|l| leaf_sense(l))
                .collect::<Vec<_>>()
        };
        if let Some(p) = sense_of("PRP").first() {
            return if *p == "me" { Ref::Speaker } else { Ref::Robot };
        }
        if let Some(name) = sense_of("NNP").first() {
            if name.eq_ignore_ascii_case(&self.world.robot) {
                return Ref::Robot;
            }
            let ids: Vec<usize> = self.world.labelled(name).into_iter().collect();
            return Ref::Things { ids, class: None };
        }
        let nouns = sense_of("NN")
            .into_iter()
            .chain(sense_of("NNS"))
            .collect::<Vec<_>>();
        let your = !sense_of("PRPS").is_empty();
        if your && nouns.contains(&"location") {
            return Ref::RobotLocation;
        }
        if nouns.contains(&"commander") {
            return Ref::Role("commander".into());
        }
        let class = nouns
            .iter()
            .find(|n| !matches!(**n, "one" | "left" | "right" | "middle" | "location"))
            .map(|s| s.to_string());
        if class.is_none()
            && let Some(side) = nouns.iter().find_map(|n| Relation::from_sense(n))
            && leaves
                .iter()
                .all(|l| matches!(l.label.as_str(), "DT" | "NN"))
        {
            return Ref::Side(side);
        }
        let mut ids: Vec<usize> = match &class {
            Some(c) => self.world.of_class(c),
            None => self.context.map(<[usize]>::to_vec).unwrap_or_default(),
        };
        // Properties and colours filter; spatial words, ordinals and counts select.
        for l in leaves.iter().filter(|l| is(l, "JJ")) {
            let Some(sense) = leaf_sense(l) else { continue };
            if Relation::from_sense(sense).is_none() {
                ids.retain(|&i| {
                    let t = &self.world.things[i];
                    t.color.as_deref() == Some(sense)
                        || t.properties.get(sense).is_some_and(|p| *p > 0.5)
                });
            }
        }
        for l in leaves.iter() {
            let Some(sense) = leaf_sense(l) else { continue };
            match l.label.as_str() {
                "JJ" | "JJS" | "JJR" => {
                    if let Some(rel) = Relation::from_sense(sense) {
                        ids = self.select(ids, rel);
                    }
                }
                "NN" if class.is_some() => {
                    if let Some(rel) = Relation::from_sense(sense) {
                        ids = self.select(ids, rel);
                    }
                }
                "OD" => {
                    let mut ordered = self.world.left_to_right(&ids);
                    if from_right {
                        ordered.reverse();
                    }
                    ids = match sense {
                        "last" => ordered.last().copied().into_iter().collect(),
                        n => n
                            .parse::<usize>()
                            .ok()
                            .and_then(|n| ordered.get(n.saturating_sub(1)).copied())
                            .into_iter()
                            .collect(),
                    };
                }
                "CD" => {
                    if let Ok(n) = sense.parse::<usize>() {
                        ids = self.world.near_to_far(&ids).into_iter().take(n).collect();
                    }
                }
                _ => {}
            }
        }
        Ref::Things { ids, class }
    }

    fn modified(&self, inner: &ParseTree, pp: &ParseTree, from_right: bool) -> Ref {
        let prep = pp
            .children
            .iter()
            .find(|c| is(c, "IN"))
            .and_then(|c| leaf_sense(c));
        let Some(object) = pp.children.iter().find(|c| is(c, "NP")) else {
            return self.np(inner, from_right);
        };
        let landmark = self.np(object, false);
        match (prep, landmark) {
            (Some("from"), Ref::Side(side)) => self.np(inner, side == Relation::Right),
            (Some("on") | Some("in") | Some("at"), Ref::Side(side)) => {
                match self.np(inner, from_right) {
                    Ref::Things { ids, class } => Ref::Things {
                        ids: self.select(ids, side),
                        class,
                    },
                    other => other,
                }
            }
            (Some(rel), Ref::Things { ids: marks, .. }) if marks.len() == 1 => {
                match self.np(inner, from_right) {
                    Ref::Things { ids, class } => {
                        let relation = Relation::from_sense(rel).unwrap_or(Relation::Near);
                        Ref::Things {
                            ids: self.relative_to(ids, relation, marks[0]),
                            class,
                        }
                    }
                    other => other,
                }
            }
            _ => self.np(inner, from_right),
        }
    }

    /// Chooses among `ids` by an ordering word, from the robot's viewpoint.
    pub fn select(&self, ids: Vec<usize>, rel: Relation) -> Vec<usize> {
        if ids.len() <= 1 {
            return ids;
        }
        let lr = self.world.left_to_right(&ids);
        let nf = self.world.near_to_far(&ids);
        let one = |i: Option<&usize>| i.copied().into_iter().collect::<Vec<_>>();
        match rel {
            Relation::Left | Relation::Leftmost => one(lr.first()),
            Relation::Right | Relation::Rightmost => one(lr.last()),
            Relation::Middle if lr.len() % 2 == 1 => one(lr.get(lr.len() / 2)),
            Relation::Near | Relation::Nearest => one(nf.first()),
            Relation::Far | Relation::Farthest => one(nf.last()),
            _ => ids,
        }
    }

    /// Those of `ids` in `rel` to the landmark, nearest to it first; the best one.
    fn relative_to(&self, ids: Vec<usize>, rel: Relation, landmark: usize) -> Vec<usize> {
        let w = self.world;
        let lm = w.local(landmark);
        let lm_pos = w.things[landmark].position;
        let mut fits: Vec<usize> = ids
            .into_iter()
            .filter(|&i| i != landmark)
            .filter(|&i| {
                let p = w.local(i);
                match rel {
                    Relation::Behind => p.x > lm.x,
                    Relation::InFrontOf => p.x < lm.x,
                    Relation::LeftOf => p.y > lm.y,
                    Relation::RightOf => p.y < lm.y,
                    _ => true,
                }
            })
            .collect();
        fits.sort_by(|&a, &b| {
            w.things[a]
                .position
                .distance(lm_pos)
                .total_cmp(&w.things[b].position.distance(lm_pos))
        });
        fits.truncate(1);
        fits
    }
}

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
        collect(interp, c, out);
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
    let mut s = BTreeSet::new();
    let world = interp.world;
    if let Some((_, sense)) = &t.word {
        match t.label.as_str() {
            "NN" | "NNS" => {
                if let Some(rel) = Relation::from_sense(sense) {
                    s.insert(Symbol::Relation { relation: rel });
                } else if world.things.iter().any(|x| &x.class == sense)
                    || !matches!(sense.as_str(), "one" | "location" | "commander")
                {
                    s.insert(Symbol::ObjectType {
                        class: sense.clone(),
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
                        name: sense.clone(),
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
        return s;
    }
    match t.label.as_str() {
        "NP" | "ANSWER" => match interp.np(t, false) {
            Ref::Things { ids, .. } => s.extend(thing_ids(interp, &ids)),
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
            interp.prepositional_goal(t, &mut a);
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
        _ => match interp.meaning(t) {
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
                        Target::Robot => world.robot.clone(),
                    };
                    s.insert(Symbol::Fact {
                        object,
                        property: f.property,
                        value: f.value,
                    });
                }
            }
            Meaning::Answer { referents, .. } => s.extend(thing_ids(interp, &referents)),
        },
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
        None => None,
    };
    out.push(Symbol::Action {
        action,
        target,
        relation: a.relation.filter(|r| r.goal_name().is_some()),
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parse::Parser;
    use crate::semantics::world::Thing;
    use schemas::common::{Pose2, Vec2};
    use schemas::world::Category;

    fn thing(id: &str, class: &str, x: f64, y: f64) -> Thing {
        Thing {
            id: id.into(),
            class: class.into(),
            category: if class == "waypoint" {
                Category::Waypoint
            } else {
                Category::Object
            },
            position: Vec2::new(x, y),
            label: (class == "waypoint").then(|| id.to_string()),
            color: None,
            properties: Default::default(),
        }
    }

    fn world() -> GroundingWorld {
        GroundingWorld {
            viewpoint: Pose2::default(),
            things: vec![
                thing("barrel-1", "barrel", 6.0, 2.0),
                thing("barrel-2", "barrel", 6.5, 0.0),
                thing("barrel-3", "barrel", 6.0, -2.0),
                thing("cone-1", "cone", 4.0, 1.0),
                thing("cone-2", "cone", 9.0, -1.0),
                thing("case-1", "pelican-case", 8.0, 3.0),
                thing("case-2", "pelican-case", 8.0, -3.0),
                thing("gascan-1", "gas-can", 3.0, -1.0),
                thing("alpha", "waypoint", 10.0, -3.0),
                thing("bravo", "waypoint", 20.0, 0.0),
            ],
            speaker: "operator".into(),
            robot: "husky".into(),
        }
    }

    fn meaning_in(w: &GroundingWorld, text: &str, context: Option<&[usize]>) -> Meaning {
        let parser = Parser::shipped().expect("grammar");
        let parsed = parser.parse(text, &w.names());
        let tree = parsed
            .trees
            .first()
            .unwrap_or_else(|| panic!("no parse of {text:?}"));
        let mut interp = Interpreter::new(w);
        interp.context = context;
        interp.meaning(&tree.simplified())
    }

    /// `(action, target id, relation)` of an action.
    type Step = (ActionKind, Option<String>, Option<Relation>);

    /// The steps of a command and its sequencing.
    fn actions(text: &str) -> (Vec<Step>, Option<Sequencing>) {
        let w = world();
        match meaning_in(&w, text, None) {
            Meaning::Command {
                actions,
                sequencing,
            } => (
                actions
                    .iter()
                    .map(|a| {
                        let target = match &a.target {
                            Some(Target::Thing(i)) => Some(w.things[*i].id.clone()),
                            Some(Target::Speaker) => Some("operator".into()),
                            Some(Target::Robot) => Some("husky".into()),
                            None => None,
                        };
                        (a.action.expect("an action"), target, a.relation)
                    })
                    .collect(),
                sequencing,
            ),
            other => panic!("{text:?} is not a command: {other:?}"),
        }
    }

    fn one(text: &str) -> Step {
        let (a, _) = actions(text);
        assert_eq!(a.len(), 1, "{text:?}: {a:?}");
        a[0].clone()
    }

    use ActionKind::*;

    #[test]
    fn references_by_ordering_from_the_robot() {
        assert_eq!(
            one("drive to the leftmost barrel"),
            (Navigate, Some("barrel-1".into()), None)
        );
        assert_eq!(
            one("go to the rightmost barrel"),
            (Navigate, Some("barrel-3".into()), None)
        );
        assert_eq!(
            one("go to the middle barrel"),
            (Navigate, Some("barrel-2".into()), None)
        );
        assert_eq!(
            one("drive to the nearest barrel"),
            (Navigate, Some("barrel-1".into()), None)
        );
        assert_eq!(
            one("drive to the barrel on the right"),
            (Navigate, Some("barrel-3".into()), None)
        );
        assert_eq!(
            one("drive to the second barrel from the left"),
            (Navigate, Some("barrel-2".into()), None)
        );
        assert_eq!(
            one("drive to the first barrel from the right"),
            (Navigate, Some("barrel-3".into()), None)
        );
        assert_eq!(
            one("go to the far cone"),
            (Navigate, Some("cone-2".into()), None)
        );
        assert_eq!(
            one("go to the cone near the gas can"),
            (Navigate, Some("cone-1".into()), None)
        );
        assert_eq!(
            one("go to waypoint alpha"),
            (Navigate, Some("alpha".into()), None)
        );
    }

    #[test]
    fn relations_verbs_and_modifiers() {
        assert_eq!(
            one("go behind the barrel on the left"),
            (Navigate, Some("barrel-1".into()), Some(Relation::Behind))
        );
        assert_eq!(
            one("move to the left of the gascan"),
            (Navigate, Some("gascan-1".into()), Some(Relation::LeftOf))
        );
        assert_eq!(one("follow me"), (Follow, Some("operator".into()), None));
        assert_eq!(one("report"), (Report, None, None));
        assert_eq!(
            one("push the leftmost barrel"),
            (Push, Some("barrel-1".into()), None)
        );
        assert_eq!(
            one("pick up the gas can"),
            (PickUp, Some("gascan-1".into()), None)
        );
        assert_eq!(one("go covertly"), (Modify, None, None));
        let w = world();
        let Meaning::Command { actions, .. } =
            meaning_in(&w, "drive quickly to the leftmost barrel", None)
        else {
            panic!()
        };
        assert_eq!(actions[0].modifiers, [Modifier::Quickly]);
    }

    #[test]
    fn sequencing_in_and_across_utterances() {
        let (a, s) = actions("navigate to the pelican case on the right and then report");
        assert_eq!(
            a,
            [
                (Navigate, Some("case-2".into()), None),
                (Report, None, None)
            ]
        );
        assert_eq!(s, None);
        let (a, _) = actions("go to the left case but first go to the gascan");
        assert_eq!(
            a,
            [
                (Navigate, Some("gascan-1".into()), None),
                (Navigate, Some("case-1".into()), None)
            ]
        );
        let (a, s) = actions("instead navigate to waypoint bravo");
        assert_eq!(
            (a, s),
            (
                vec![(Navigate, Some("bravo".into()), None)],
                Some(Sequencing::Instead)
            )
        );
        let (_, s) = actions("after that navigate to the gas can");
        assert_eq!(s, Some(Sequencing::Then));
    }

    #[test]
    fn ambiguity_and_answers() {
        let w = world();
        let Meaning::Command { actions, .. } = meaning_in(&w, "drive to the cone", None) else {
            panic!()
        };
        assert_eq!(actions[0].candidates, [3, 4]);
        assert_eq!(actions[0].class.as_deref(), Some("cone"));
        let cones = [3usize, 4];
        assert_eq!(
            meaning_in(&w, "the far cone", Some(&cones)),
            Meaning::Answer {
                referents: vec![4],
                class: Some("cone".into())
            }
        );
        assert_eq!(
            meaning_in(&w, "the left one", Some(&cones)),
            Meaning::Answer {
                referents: vec![3],
                class: None
            }
        );
    }

    #[test]
    fn declaratives_become_facts() {
        let w = world();
        let facts = |text: &str| match meaning_in(&w, text, None) {
            Meaning::Facts(f) => f
                .into_iter()
                .map(|f| (f.subject, f.property, f.value))
                .collect::<Vec<_>>(),
            other => panic!("{text:?}: {other:?}"),
        };
        assert_eq!(
            facts("the leftmost barrel is full"),
            [(Target::Thing(0), "full".into(), "true".into())]
        );
        assert_eq!(
            facts("the barrel on the right is not dangerous"),
            [(Target::Thing(2), "dangerous".into(), "false".into())]
        );
        assert_eq!(
            facts("your location is waypoint alpha"),
            [(Target::Robot, "location".into(), "alpha".into())]
        );
        assert_eq!(
            facts("I am your commander"),
            [(Target::Speaker, "role".into(), "commander".into())]
        );
    }

    #[test]
    fn every_phrase_gets_its_symbols() {
        let w = world();
        let parser = Parser::shipped().expect("grammar");
        let tree = parser
            .parse("drive to the leftmost barrel", &w.names())
            .trees[0]
            .simplified();
        let interp = Interpreter::new(&w);
        let symbols = phrase_symbols(&interp, &tree);
        // VP, VB, PP, TO, NP, DT, JJS, NN in pre-order.
        assert_eq!(symbols.len(), 8);
        let action = Symbol::Action {
            action: Navigate,
            target: Some("barrel-1".into()),
            relation: None,
        };
        assert!(symbols[0].contains(&action), "{:?}", symbols[0]);
        assert!(symbols[1].contains(&Symbol::ActionType { action: Navigate }));
        assert!(
            symbols[4].contains(&Symbol::Object {
                id: "barrel-1".into()
            }) && symbols[4].len() == 1
        );
        assert!(symbols[6].contains(&Symbol::Relation {
            relation: Relation::Leftmost
        }));
        assert_eq!(
            symbols[7].len(),
            4,
            "the noun: the class and all three barrels: {:?}",
            symbols[7]
        );
    }
}
