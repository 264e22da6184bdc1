//! Compositional interpretation of a parse tree in a world: what each noun phrase refers to,
//! what each verb phrase asks for, what each declarative states, what each question asks.
//!
//! This is the annotator of the synthetic corpus (it labels every phrase of a generated
//! instruction with its true symbols) and the reference the learned DCG/ADCG models are
//! checked against; it is deterministic and knows nothing it was not told by the words and
//! the dialogue so far. Noun phrases are read in [`super::reference`], questions in
//! [`super::question`].

use schemas::common::Vec2;

pub use super::annotate::{node_symbols, phrase_symbols};
use super::question::Question;
use super::reference::{Ref, pp_object};
use super::symbols::{ActionKind, Modifier, Relation, Sequencing};
use super::world::GroundingWorld;
use crate::parse::ParseTree;

/// What a command's target is.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    Thing(usize),
    Speaker,
    Robot,
    /// A point with no object at it: "between the barriers", where the last mission began.
    Place {
        at: Vec2,
        phrase: String,
    },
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
    /// Said of several ("push both barrels"): the action once for each of them.
    pub each: Vec<usize>,
    /// Degrees to turn (left positive) or metres to drive (forward positive).
    pub amount: Option<f64>,
    /// Places to pass first, in order ("via waypoint alpha").
    pub via: Vec<usize>,
    /// Things to keep away from on the way ("without going near the gas can").
    pub avoid: Vec<usize>,
    /// Said under "don't", "never": not to be done.
    pub negated: bool,
    /// Begins a clause set against the one before ("…, go to the case instead"), where a
    /// negation before it ends.
    pub contrast: bool,
    /// The target was "there": where the dialogue or the mission already goes.
    pub there: bool,
    /// A learned reader could not tell which of the candidates the phrase means (it read
    /// none, and several fit its descriptive words): the question says it is unsure.
    pub unsure: bool,
    /// Words of the target's phrase a learned reader has not learned to pick things out with
    /// ("closer" before any example taught it), which the question names.
    pub unlearned: Vec<String>,
}

/// A declared fact.
#[derive(Debug, Clone, PartialEq)]
pub struct FactMeaning {
    pub subject: Target,
    pub property: String,
    pub value: String,
    pub candidates: Vec<usize>,
    /// Said of more things than there are ("both cones" with one cone): how many there are,
    /// and of what; nothing is declared.
    pub missing: Option<(usize, String)>,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Meaning {
    Command {
        actions: Vec<ActionMeaning>,
        sequencing: Option<Sequencing>,
    },
    Facts(Vec<FactMeaning>),
    /// A bare reference, as an answer to a question, or to repeat the last action on.
    Answer {
        referents: Vec<usize>,
        class: Option<String>,
    },
    /// "no, the other one": the last command again, on another thing.
    Correction {
        referents: Vec<usize>,
        class: Option<String>,
    },
    /// Commands the operator negated: not to be done, and nothing else asked.
    Negated {
        actions: Vec<ActionMeaning>,
    },
    /// A question about the world.
    Question(Question),
    /// "yes", "no", to a question put to the operator.
    Yes,
    No,
}

/// What the dialogue so far lends to the next utterance.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Discourse {
    /// What the last exchange referred to: "it", "that one", "there", "the other one".
    pub referents: Vec<usize>,
    /// The last command's first action and its relation, for "then the barrel".
    pub previous: Option<(ActionKind, Option<Relation>)>,
    /// Where the robot was when its last mission began, for "go back".
    pub mission_start: Option<Vec2>,
}

pub struct Interpreter<'w> {
    pub world: &'w GroundingWorld,
    /// Candidates of a pending question, for answers like "the left one".
    pub context: Option<&'w [usize]>,
    pub discourse: Discourse,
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

/// What a sentence's clauses say, read by the rules or by a learned model: what each verb
/// phrase asks for, and what a sequencing word means ("and then", "but first", "instead").
/// How the clauses are put together is the syntax's ([`Interpreter::sentence`]).
pub trait ClauseReader {
    fn verb_phrase(&self, vp: &ParseTree) -> ActionMeaning;
    fn sequencing(&self, seq: &ParseTree) -> Option<Sequencing>;
}

impl ClauseReader for Interpreter<'_> {
    fn verb_phrase(&self, vp: &ParseTree) -> ActionMeaning {
        Interpreter::verb_phrase(self, vp)
    }

    fn sequencing(&self, seq: &ParseTree) -> Option<Sequencing> {
        leaf_sense(seq).and_then(Sequencing::from_sense)
    }
}

fn is(t: &ParseTree, label: &str) -> bool {
    t.label == label
}

impl<'w> Interpreter<'w> {
    pub fn new(world: &'w GroundingWorld) -> Self {
        Self {
            world,
            context: None,
            discourse: Discourse::default(),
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
            "YES" => return Meaning::Yes,
            "NO" => return Meaning::No,
            _ => {}
        }
        if tree.label == "ROOT"
            && let [no, rest] = tree.children.as_slice()
            && no.label == "NO"
        {
            return match self.meaning(rest) {
                Meaning::Answer { referents, class } => Meaning::Correction { referents, class },
                other => other,
            };
        }
        match tree.label.as_str() {
            "DECL" => Meaning::Facts(self.declaration(tree)),
            "Q" => Meaning::Question(self.question(tree)),
            // A reference, or one of a single word ("left", "the cone" printed as its noun).
            "NP" | "ANSWER" | "JJ" | "JJS" | "JJR" | "OD" | "NN" | "NNS" | "NNP" | "PRP" => {
                self.answer(tree)
            }
            _ => {
                let (actions, sequencing) = self.sentence(tree, self);
                command_meaning(actions, sequencing)
            }
        }
    }

    /// A bare noun phrase: which things it picks.
    fn answer(&self, tree: &ParseTree) -> Meaning {
        // "not the middle one, the one on the right": the second says which.
        if let [first, second] = tree.children.as_slice()
            && tree.label == "ANSWER"
            && first.label == "NP"
            && second.label == "NP"
        {
            // "not the middle one, …": the one it is not.
            let out = match first.children.as_slice() {
                [neg, rest] if neg.label == "NEG" => match self.np_in(rest, false, self.context) {
                    Ref::Things { ids, .. } => ids,
                    _ => vec![],
                },
                _ => match self.np(first, false) {
                    Ref::Things { ids, .. } => ids,
                    _ => vec![],
                },
            };
            let pool: Vec<usize> = self
                .context
                .map(<[usize]>::to_vec)
                .unwrap_or_default()
                .into_iter()
                .filter(|i| !out.contains(i))
                .collect();
            return match self.np_in(second, false, Some(&pool)) {
                Ref::Things { ids, class, .. } => Meaning::Answer {
                    referents: ids,
                    class,
                },
                _ => Meaning::Answer {
                    referents: vec![],
                    class: None,
                },
            };
        }
        // "not the left one", "not left" as an answer.
        if let [neg, rest] = tree.children.as_slice()
            && neg.label == "NEG"
        {
            let pool = self.context.map(<[usize]>::to_vec).unwrap_or_default();
            let out = match leaf_sense(rest).and_then(Relation::from_sense) {
                Some(r) if rest.is_leaf() => self.select(pool.clone(), r),
                _ => match self.np_in(rest, false, Some(&pool)) {
                    Ref::Things { ids, .. } => ids,
                    Ref::Side(side) => self.select(pool.clone(), side),
                    _ => vec![],
                },
            };
            return Meaning::Answer {
                referents: pool.into_iter().filter(|i| !out.contains(i)).collect(),
                class: None,
            };
        }
        match self.np(tree, false) {
            Ref::Things { ids, class, .. } => Meaning::Answer {
                referents: ids,
                class,
            },
            Ref::Side(rel) => {
                let ids = self.select(self.context.map(<[usize]>::to_vec).unwrap_or_default(), rel);
                Meaning::Answer {
                    referents: ids,
                    class: None,
                }
            }
            _ => Meaning::Answer {
                referents: vec![],
                class: None,
            },
        }
    }

    /// Actions of a sentence in execution order, and how the sentence relates to what came
    /// before it. Where each clause goes comes from the syntax ("… but first …", "… and then
    /// …", "before going to …", "once you reach …"); what each verb phrase asks for and what
    /// each sequencing word means come from `reader`, so a learned model can supply them.
    pub fn sentence(
        &self,
        t: &ParseTree,
        reader: &dyn ClauseReader,
    ) -> (Vec<ActionMeaning>, Option<Sequencing>) {
        self.clause(t, reader, None)
    }

    /// One clause; `prior` is the action said just before it, which a list with the verb
    /// left out repeats ("then the barrel").
    fn clause(
        &self,
        t: &ParseTree,
        reader: &dyn ClauseReader,
        prior: Option<&ActionMeaning>,
    ) -> (Vec<ActionMeaning>, Option<Sequencing>) {
        match t.label.as_str() {
            // A verb phrase of a manner alone prints as the manner: "hurry up".
            "VP" | "ADVP" => return (vec![reader.verb_phrase(t)], None),
            "ELID" => return self.elided(t, reader, prior),
            // A list item with its verb left out, of one phrase ("then the barrel", "and then
            // to the case").
            "NP" | "PP" if prior.is_some() || self.discourse.previous.is_some() => {
                let item = ParseTree::node("ELID".into(), vec![t.clone()], t.span, t.score);
                return self.elided(&item, reader, prior);
            }
            _ => {}
        }
        let mut actions: Vec<ActionMeaning> = Vec::new();
        let mut sequencing = None;
        let mut pending: Option<Sequencing> = None;
        let mut negate = false;
        let mut subordinate: Vec<(bool, Vec<ActionMeaning>)> = Vec::new();
        for (k, c) in t.children.iter().enumerate() {
            match c.label.as_str() {
                "SEQ" => {
                    let s = reader.sequencing(c);
                    if (actions.is_empty() && k == 0) || k == t.children.len() - 1 {
                        sequencing = s;
                    } else {
                        pending = s;
                    }
                }
                "VP" | "S" | "SEQP" | "ELID" | "ADVP" | "NP" | "PP"
                    if !(matches!(c.label.as_str(), "NP" | "PP")
                        && !is(t, "SEQP")
                        && !is(t, "S")) =>
                {
                    let before = actions.last().or(prior).cloned();
                    let (mut inner, inner_seq) = self.clause(c, reader, before.as_ref());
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
                    // A clause set against the one before: "…, go to the case instead".
                    if is(c, "SEQP")
                        && (c.children.first().is_some_and(|x| is(x, "S"))
                            || inner_seq == Some(Sequencing::Instead))
                        && let Some(first) = inner.first_mut()
                    {
                        first.contrast = true;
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
                "NEGV" => negate = true,
                "SUBC" => subordinate.push(self.subordinate(c, reader)),
                _ => {}
            }
        }
        if negate {
            if actions.is_empty() {
                // "No, don't!": whatever it is doing, it stops.
                actions.push(ActionMeaning {
                    action: Some(ActionKind::Stop),
                    ..ActionMeaning::default()
                });
            } else {
                for a in actions.iter_mut() {
                    if a.contrast {
                        break;
                    }
                    a.negated = true;
                }
            }
        }
        for (first, sub) in subordinate {
            // "when you get there, report": there is where the mission goes, so after it.
            if first && sub.len() == 1 && sub[0].there {
                sequencing = sequencing.or(Some(Sequencing::Then));
                continue;
            }
            if first {
                let mut merged = sub;
                merged.append(&mut actions);
                actions = merged;
            } else {
                actions.extend(sub);
            }
        }
        (actions, sequencing)
    }

    /// "before going to bravo" (its actions after the main clause's: `false`), "once you
    /// reach the cone", "after you visit the can" (before them: `true`).
    fn subordinate(&self, t: &ParseTree, reader: &dyn ClauseReader) -> (bool, Vec<ActionMeaning>) {
        let first = t
            .children
            .iter()
            .find(|c| is(c, "SUBJ"))
            .and_then(|c| leaf_sense(c))
            != Some("before");
        let body = t
            .children
            .iter()
            .find(|c| is(c, "VP") || is(c, "CL"))
            .and_then(|c| {
                if is(c, "CL") {
                    c.children.iter().find(|x| is(x, "VP"))
                } else {
                    Some(c)
                }
            });
        let actions = body
            .map(|vp| vec![reader.verb_phrase(vp)])
            .unwrap_or_default();
        (first, actions)
    }

    /// A list item with its verb left out: the action said before it, on this target.
    fn elided(
        &self,
        t: &ParseTree,
        reader: &dyn ClauseReader,
        prior: Option<&ActionMeaning>,
    ) -> (Vec<ActionMeaning>, Option<Sequencing>) {
        let Some(np) = t.children.first() else {
            return (vec![], None);
        };
        let template = prior
            .and_then(|p| p.action.map(|a| (a, p.relation)))
            .or(self.discourse.previous);
        let mut a = ActionMeaning {
            action: template.map(|(a, _)| a),
            relation: template.and_then(|(_, r)| r),
            phrase: Some(words_of(np)),
            ..ActionMeaning::default()
        };
        // "then the right one": one of the kind just said.
        let kind = prior
            .and_then(|p| match &p.target {
                Some(Target::Thing(i)) => Some(self.world.things[*i].class.clone()),
                _ => p.each.first().map(|&i| self.world.things[i].class.clone()),
            })
            .or_else(|| {
                self.discourse
                    .referents
                    .first()
                    .map(|&i| self.world.things[i].class.clone())
            });
        let pool = kind.map(|k| self.world.of_class(&k));
        if is(np, "PP") {
            let mut m = Motion::default();
            self.prepositional_goal(np, &mut a, &mut m);
        } else {
            self.set_target(self.np_in(np, false, pool.as_deref()), &mut a);
        }
        let mut out = vec![a];
        if let Some(rest) = t.children.get(1) {
            let (more, _) = self.clause(rest, reader, out.first());
            out.extend(more);
        }
        (out, None)
    }

    pub(crate) fn verb_phrase(&self, t: &ParseTree) -> ActionMeaning {
        let mut a = ActionMeaning::default();
        let mut m = Motion::default();
        self.fill_action(t, &mut a, &mut m);
        self.settle(a, m)
    }

    /// What a verb phrase's parts come to: a turn, a drive by a distance, a return, a goal.
    fn settle(&self, mut a: ActionMeaning, m: Motion) -> ActionMeaning {
        use ActionKind::*;
        // "hurry up", "slow down": how, without a verb.
        if a.action.is_none()
            && !a.modifiers.is_empty()
            && a.target.is_none()
            && m.complement.is_none()
        {
            a.action = Some(Modify);
            return a;
        }
        // "stop following me": stop; "keep going": what it keeps doing.
        if let Some(inner) = m.complement {
            if a.action == Some(Stop) {
                return ActionMeaning {
                    action: Some(Stop),
                    ..ActionMeaning::default()
                };
            }
            return *inner;
        }
        match a.action {
            Some(Turn) => {
                let sign = if m.side == Some(Relation::Right) {
                    -1.0
                } else {
                    1.0
                };
                a.amount = match (m.degrees, m.around, m.side) {
                    (Some(d), _, _) => Some(sign * d),
                    (None, true, _) => Some(180.0),
                    (None, false, Some(_)) => Some(sign * 90.0),
                    _ => None,
                };
                a.unresolved = a.amount.is_none();
                a.target = None;
            }
            Some(Move) => {
                a.amount = Some(-m.metres.unwrap_or(1.0).abs());
                a.target = None;
            }
            Some(Navigate)
                if m.metres.is_some() || (m.forward || m.backward) && a.target.is_none() =>
            {
                let back = m.backward || m.particles.iter().any(|p| p == "back");
                match m.metres {
                    Some(d) => {
                        a.action = Some(Move);
                        a.amount = Some(if back { -d } else { d });
                    }
                    // "go forward": how far, it was not said.
                    None => {
                        a.action = Some(Move);
                        a.unresolved = true;
                    }
                }
                a.target = None;
            }
            Some(Navigate | Return)
                if a.target.is_none()
                    && a.candidates.is_empty()
                    && !a.unresolved
                    && (a.action == Some(Return) || m.particles.iter().any(|p| p == "back")) =>
            {
                a.action = Some(Return);
                match self.discourse.mission_start {
                    Some(at) => {
                        a.action = Some(Navigate);
                        a.target = Some(Target::Place {
                            at,
                            phrase: "where I started".into(),
                        });
                    }
                    None => a.unresolved = true,
                }
            }
            Some(Return) => a.action = Some(Navigate),
            Some(Navigate) if m.here && a.target.is_none() => a.target = Some(Target::Speaker),
            // "stop at the gas can", "stop between the cones": go there and stop.
            Some(Stop) if a.target.is_some() && !matches!(a.target, Some(Target::Robot)) => {
                a.action = Some(Navigate)
            }
            Some(Stop) => {
                a.target = None;
                a.unresolved = false;
                a.candidates.clear();
            }
            // "hold your position": where it is.
            Some(Wait) => {
                a.target = None;
                a.unresolved = false;
                a.candidates.clear();
            }
            _ => {}
        }
        if m.there
            && a.target.is_none()
            && a.candidates.is_empty()
            && a.action.is_some_and(|k| k.needs_target())
        {
            a.there = true;
            if let [one] = self.discourse.referents.as_slice() {
                a.target = Some(Target::Thing(*one));
            }
        }
        if a.action == Some(Navigate)
            && a.target.is_none()
            && a.candidates.is_empty()
            && a.each.is_empty()
            && !a.unresolved
            && !a.there
            && !a.modifiers.is_empty()
        {
            a.action = Some(Modify);
        }
        a
    }

    fn fill_action(&self, t: &ParseTree, a: &mut ActionMeaning, m: &mut Motion) {
        let mut verb_seen = false;
        for c in &t.children {
            match c.label.as_str() {
                "VB" => {
                    a.action = leaf_sense(c).and_then(ActionKind::from_sense);
                    verb_seen = true;
                }
                "RB" | "ADVP" => {
                    for l in c.leaves() {
                        match leaf_sense(l) {
                            Some("here") => m.here = true,
                            Some("there") => m.there = true,
                            Some(s) => a.modifiers.extend(Modifier::from_sense(s)),
                            None => {}
                        }
                    }
                }
                "PRT" => {
                    for l in c.leaves() {
                        if let Some(s) = leaf_sense(l) {
                            m.particles.push(s.to_string());
                            m.around |= s == "around";
                        }
                    }
                }
                "DIST" => {
                    let leaves = c.leaves();
                    let value = leaves
                        .iter()
                        .find(|l| is(l, "CD"))
                        .and_then(|l| leaf_sense(l))
                        .and_then(|n| n.parse::<f64>().ok());
                    let unit = leaves
                        .iter()
                        .find(|l| is(l, "UNIT"))
                        .and_then(|l| leaf_sense(l));
                    match (value, unit) {
                        (Some(d), Some("degree")) => m.degrees = Some(d),
                        (Some(d), Some("foot")) => m.metres = Some(d * 0.3048),
                        (Some(d), Some("yard")) => m.metres = Some(d * 0.9144),
                        (Some(d), _) => m.metres = Some(d),
                        (None, _) if leaves.iter().any(|l| is(l, "LITTLE")) => m.metres = Some(1.0),
                        _ => {}
                    }
                }
                "DIR" => match leaf_sense(c) {
                    Some("forward") => m.forward = true,
                    Some("backward") => m.backward = true,
                    _ => {}
                },
                "VP" if verb_seen => m.complement = Some(Box::new(self.verb_phrase(c))),
                "VP" | "NP_PP" => self.fill_action(c, a, m),
                // A noun phrase of one word prints as the word: "turn left", "follow me".
                "NP" | "NN" | "NNS" | "NNP" | "PRP" => match self.np(c, false) {
                    Ref::Side(side) if a.action == Some(ActionKind::Turn) => m.side = Some(side),
                    r => {
                        a.phrase = Some(words_of(c));
                        self.set_target(r, a);
                    }
                },
                "PP" => self.prepositional_goal(c, a, m),
                "WITHOUTP" => {
                    if let Some(vp) = c.children.iter().find(|x| is(x, "VP")) {
                        let inner = self.verb_phrase(vp);
                        a.avoid.extend(targets_of(&inner));
                    }
                }
                _ => {}
            }
        }
    }

    /// "to the cone", "behind the barrel", "to the left of the case", "via waypoint alpha",
    /// "between the barriers", "past the cone".
    pub(crate) fn prepositional_goal(&self, pp: &ParseTree, a: &mut ActionMeaning, m: &mut Motion) {
        let prep = pp
            .children
            .iter()
            .find(|c| is(c, "IN") || is(c, "BETWEEN"))
            .and_then(|c| leaf_sense(c));
        match prep {
            Some("via") => {
                if let Some(np) = pp.children.iter().find(|c| is(c, "NP")) {
                    let mut step = ActionMeaning::default();
                    self.set_target(self.np(np, false), &mut step);
                    if let Some(Target::Thing(i)) = step.target {
                        a.via.push(i);
                    } else {
                        a.unresolved = true;
                    }
                }
                return;
            }
            Some("between") => {
                if let Some(np) = pp_object(pp).as_ref() {
                    let place = self.np_place_between(np);
                    a.phrase = Some(format!("the place between {}", words_of(np)));
                    match place {
                        Some(at) => {
                            a.target = Some(Target::Place {
                                at,
                                phrase: format!("the place between {}", words_of(np)),
                            })
                        }
                        None => a.unresolved = true,
                    }
                }
                return;
            }
            _ => {}
        }
        for c in &pp.children {
            match c.label.as_str() {
                "IN" => {
                    if let Some(rel) = leaf_sense(c).and_then(Relation::from_sense) {
                        a.relation = Some(rel);
                    } else if leaf_sense(c) == Some("near") {
                        a.relation = Some(Relation::Near);
                    } else if leaf_sense(c) == Some("beyond") {
                        a.relation = Some(Relation::Behind);
                    }
                }
                "NP" | "NN" | "NNS" | "NNP" | "PRP" => {
                    // "to waypoint bravo via waypoint alpha": the goal, and a place on the way.
                    let (core, via) = split_via(c);
                    if let Some(via) = via {
                        self.prepositional_goal(via, a, m);
                    }
                    match self.np(core, false) {
                        // "turn to the left".
                        Ref::Side(side) if a.action == Some(ActionKind::Turn) => {
                            m.side = Some(side)
                        }
                        r => {
                            a.phrase = Some(words_of(core));
                            self.set_target(r, a);
                        }
                    }
                }
                "PP" => self.prepositional_goal(c, a, m),
                _ => {}
            }
        }
    }

    /// The midpoint of what a phrase names two of ("the barriers", "the cone and the case").
    fn np_place_between(&self, np: &ParseTree) -> Option<Vec2> {
        let probe = ParseTree::node(
            "NP".into(),
            vec![
                ParseTree::node(
                    "NP".into(),
                    vec![ParseTree::leaf(
                        "NN".into(),
                        "spot".into(),
                        "place".into(),
                        (0, 0),
                        0.0,
                    )],
                    (0, 0),
                    0.0,
                ),
                ParseTree::node(
                    "PP".into(),
                    vec![
                        ParseTree::leaf(
                            "BETWEEN".into(),
                            "between".into(),
                            "between".into(),
                            (0, 0),
                            0.0,
                        ),
                        np.clone(),
                    ],
                    (0, 0),
                    0.0,
                ),
            ],
            (0, 0),
            0.0,
        );
        match self.np(&probe, false) {
            Ref::Place { at, .. } => Some(at),
            _ => None,
        }
    }

    pub(crate) fn set_target(&self, r: Ref, a: &mut ActionMeaning) {
        match r {
            Ref::Things {
                ids,
                class,
                plural,
                count,
            } => {
                a.class = class;
                if count.is_some_and(|n| ids.len() < n) {
                    a.unresolved = true;
                    return;
                }
                match ids.as_slice() {
                    [] => a.unresolved = true,
                    [one] => a.target = Some(Target::Thing(*one)),
                    many if plural => a.each = many.to_vec(),
                    many => a.candidates = many.to_vec(),
                }
            }
            Ref::Speaker => a.target = Some(Target::Speaker),
            Ref::Robot => a.target = Some(Target::Robot),
            Ref::Place { at, phrase } => {
                a.phrase = Some(phrase.clone());
                a.target = Some(Target::Place { at, phrase });
            }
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
                Some("it") => self.np(subject, false),
                _ => Ref::Robot,
            }
        } else {
            self.np(subject, false)
        };
        let negated = vpz.children.iter().any(|c| is(c, "NEG"));
        let mut facts = Vec::new();
        if let Ref::Things {
            ids,
            count: Some(n),
            class,
            ..
        } = &subject
            && ids.len() < *n
        {
            return vec![FactMeaning {
                subject: Target::Robot,
                property: String::new(),
                value: String::new(),
                candidates: vec![],
                missing: Some((ids.len(), class.clone().unwrap_or_else(|| "thing".into()))),
            }];
        }
        let (targets, candidates) = match &subject {
            Ref::Things { ids, plural, .. } if *plural && !ids.is_empty() => {
                (ids.iter().map(|&i| Target::Thing(i)).collect(), vec![])
            }
            Ref::Things { ids, .. } if ids.len() == 1 => (vec![Target::Thing(ids[0])], vec![]),
            Ref::Things { ids, .. } => (vec![], ids.clone()),
            Ref::Speaker => (vec![Target::Speaker], vec![]),
            Ref::Robot | Ref::RobotLocation => (vec![Target::Robot], vec![]),
            _ => (vec![], vec![]),
        };
        let subjects: Vec<Option<Target>> = if targets.is_empty() {
            vec![None]
        } else {
            targets.into_iter().map(Some).collect()
        };
        for target in subjects {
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
                                    missing: None,
                                });
                            }
                        }
                    }
                    "NP" => match (&subject, self.np(c, false)) {
                        (Ref::RobotLocation, Ref::Things { ids, .. }) if ids.len() == 1 => facts
                            .push(FactMeaning {
                                subject: Target::Robot,
                                property: "location".into(),
                                value: self.world.things[ids[0]]
                                    .label
                                    .clone()
                                    .unwrap_or_else(|| self.world.things[ids[0]].id.clone()),
                                candidates: vec![],
                                missing: None,
                            }),
                        (_, Ref::Role(role)) => facts.push(FactMeaning {
                            subject: target.clone().unwrap_or(Target::Speaker),
                            property: "role".into(),
                            value: role,
                            candidates: candidates.clone(),
                            missing: None,
                        }),
                        _ => {}
                    },
                    _ => {}
                }
            }
            if target.is_none() && candidates.is_empty() {
                return vec![];
            }
        }
        facts
    }
}

/// A goal phrase with a place on the way after it ("waypoint bravo via waypoint alpha"): the
/// goal, and the "via" phrase.
fn split_via(np: &ParseTree) -> (&ParseTree, Option<&ParseTree>) {
    if let [core, pp] = np.children.as_slice()
        && core.label == "NP"
        && pp.label == "PP"
        && pp
            .children
            .iter()
            .any(|c| c.label == "IN" && leaf_sense(c) == Some("via"))
    {
        return (core, Some(pp));
    }
    (np, None)
}

/// The parts of a verb phrase that are no goal: how far, which way, round about.
#[derive(Debug, Default)]
pub(crate) struct Motion {
    metres: Option<f64>,
    degrees: Option<f64>,
    forward: bool,
    backward: bool,
    around: bool,
    here: bool,
    there: bool,
    side: Option<Relation>,
    particles: Vec<String>,
    /// The verb phrase a verb takes as its object: "stop following me".
    complement: Option<Box<ActionMeaning>>,
}

/// The things an action is on: its target, or each of several.
pub(crate) fn targets_of(a: &ActionMeaning) -> Vec<usize> {
    match &a.target {
        Some(Target::Thing(i)) => vec![*i],
        _ => {
            let mut out = a.each.clone();
            out.extend(a.candidates.iter().copied());
            out
        }
    }
}

/// A sentence's actions as a meaning: negated altogether, or a command whose constraints
/// ("stay away from the cone", a negated "go to the cone" before "go to the case instead")
/// are kept on its navigations.
pub fn command_meaning(actions: Vec<ActionMeaning>, sequencing: Option<Sequencing>) -> Meaning {
    // Nothing to do but what not to do: "don't go to the cone", "avoid the barrels".
    if !actions.is_empty()
        && actions
            .iter()
            .all(|a| a.negated || a.action == Some(ActionKind::Avoid))
    {
        return Meaning::Negated { actions };
    }
    Meaning::Command {
        actions: settle_negations(actions),
        sequencing,
    }
}

/// A negated motion towards something, with a command after it ("don't go to the cone, go
/// to the case instead"), or a constraint beside one ("but stay away from the cone"): the
/// negated one is not done, and its target, like the constraint's, is kept away from.
fn settle_negations(actions: Vec<ActionMeaning>) -> Vec<ActionMeaning> {
    let avoid: Vec<usize> = actions
        .iter()
        .filter(|a| {
            (a.negated && a.action.is_some_and(ActionKind::moves))
                || a.action == Some(ActionKind::Avoid)
        })
        .flat_map(targets_of)
        .collect();
    let mut out: Vec<ActionMeaning> = actions
        .into_iter()
        .filter(|a| !a.negated && a.action != Some(ActionKind::Avoid))
        .collect();
    // On every action that takes the robot somewhere; one that cannot keep away on its way
    // is refused by the grounder, never sent without its constraint.
    for a in &mut out {
        if a.action.is_some_and(ActionKind::moves) {
            for &i in &avoid {
                if !a.avoid.contains(&i) {
                    a.avoid.push(i);
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parse::Parser;
    use crate::semantics::annotate::phrase_symbols;
    use crate::semantics::symbols::Symbol;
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
            subtype: None,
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
                            Some(Target::Place { phrase, .. }) => Some(phrase.clone()),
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
