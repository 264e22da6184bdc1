//! What an utterance means, read from a learned model's groundings of its phrases: the
//! actions, targets, relations, manners, ambiguities, facts and what each sequencing word
//! means ("and then", "but first") are the model's; the syntax puts the clauses in order
//! around those words, and an answer to a pending question the model grounds to nothing
//! ("the left one") is read by the rule interpreter.
//!
//! The models were trained on the corpus grammar's phrases. A phrase the corpus grammar never
//! generates (a relative clause, a superlative after the noun, a set, a contrast "the cone,
//! not the barrel", a question, a motion by a distance, a landmark that is the robot), a
//! motion verb alone, or a verb the corpus has no action for is read by the interpreter's
//! composition instead, which reads the same words the same way. Which ones, and why, is
//! decided here, by [`rule_reason`]; every reason given is recorded for `check`'s report
//! ([`take_rule_reasons`]).

use std::cell::RefCell;
use std::collections::BTreeSet;

use super::explain::{learned, weighs_observations};
use super::infer::infer_with;
use super::loglinear::{Model, preorder};
use super::proactive::LookupTable;
use crate::lexicon::is_class_noun;
use crate::parse::ParseTree;
use crate::semantics::interpret::{
    ActionMeaning, ClauseReader, Discourse, FactMeaning, Interpreter, Meaning, Target,
    command_meaning, leaf_sense, words_of,
};
use crate::semantics::symbols::{ActionKind, Relation, Sequencing, Symbol};
use crate::semantics::world::GroundingWorld;

/// The meaning of a simplified parse tree by `model`. `context` holds the candidates of a
/// pending question, for answers like "the left one".
pub fn meaning(
    model: &Model,
    world: &GroundingWorld,
    tree: &ParseTree,
    context: Option<&[usize]>,
    discourse: &Discourse,
    table: Option<&mut LookupTable>,
) -> Meaning {
    let normal = copular_clauses_as_modifiers(unaddressed(tree));
    let tree = &normal;
    let inference = infer_with(model, world, tree, table);
    let mut nodes = Vec::new();
    preorder(tree, &mut nodes);
    let reading = Reading {
        model,
        world,
        nodes,
        phrases: inference.phrases,
        interpreter: Interpreter {
            world,
            context,
            discourse: discourse.clone(),
        },
        by_rules: RefCell::new(BTreeSet::new()),
    };
    let meaning = reading.meaning(tree);
    let reasons = reading.by_rules.into_inner();
    RULE_REASONS.with_borrow_mut(|r| r.extend(reasons));
    meaning
}

thread_local! {
    /// Why rules decided parts of the utterances read on this thread since the last
    /// [`take_rule_reasons`]: for `check`'s report, so that what the rules still decide is
    /// counted rather than guessed. Bounded: reasons are grammar labels and lexicon senses.
    static RULE_REASONS: RefCell<BTreeSet<String>> = const { RefCell::new(BTreeSet::new()) };
}

/// Why rules decided parts of the utterances this thread read since the last call (empty:
/// the model read every phrase), and a fresh record from here.
pub fn take_rule_reasons() -> BTreeSet<String> {
    RULE_REASONS.with_borrow_mut(std::mem::take)
}

/// "husky, go to the barrel": the name addresses (the grounder has checked it is this
/// robot's) and the rest is the utterance, grounded alone as the hub grounds it once it has
/// stripped the name, so that a name said first changes nothing of what the words mean.
fn unaddressed(tree: &ParseTree) -> &ParseTree {
    match tree.children.as_slice() {
        [name, rest] if tree.label == "ROOT" && name.label == "NNP" => rest,
        _ => tree,
    }
}

/// `tree` with each relative clause that only says what its noun is ("the barrel that is on
/// the left", "the drum which is full") read as what it says, put where the corpus grammar
/// puts it: a place after the noun ("the barrel on the left"), a description before it ("the
/// full drum"). The two say the same, and the model was trained on the second. A clause with
/// anything more (a negation, a superlative, a verb) is left as it is.
fn copular_clauses_as_modifiers(tree: &ParseTree) -> ParseTree {
    let children: Vec<ParseTree> = tree
        .children
        .iter()
        .map(copular_clauses_as_modifiers)
        .collect();
    let t = ParseTree {
        children,
        ..tree.clone()
    };
    let [inner, rc] = t.children.as_slice() else {
        return t;
    };
    if t.label != "NP" || inner.label != "NP" || rc.label != "RC" {
        return t;
    }
    let [wdt, vpz] = rc.children.as_slice() else {
        return t;
    };
    let [vbz, said] = vpz.children.as_slice() else {
        return t;
    };
    if wdt.label != "WDT" || vpz.label != "VPZ" || vbz.label != "VBZ" {
        return t;
    }
    match said.label.as_str() {
        "PP" => ParseTree {
            children: vec![inner.clone(), said.clone()],
            ..t.clone()
        },
        "ADJP"
            if said.children.iter().all(|c| c.label == "JJ")
                && inner.children.iter().all(ParseTree::is_leaf) =>
        {
            let Some(noun) = inner
                .children
                .iter()
                .position(|c| matches!(c.label.as_str(), "NN" | "NNS"))
            else {
                return t;
            };
            let mut np = inner.clone();
            np.children
                .splice(noun..noun, said.children.iter().cloned());
            np.span = t.span;
            np
        }
        _ => t,
    }
}

struct Reading<'a> {
    model: &'a Model,
    world: &'a GroundingWorld,
    nodes: Vec<&'a ParseTree>,
    phrases: Vec<BTreeSet<Symbol>>,
    interpreter: Interpreter<'a>,
    /// Why rules decided parts of this utterance (empty: the model read all of it).
    by_rules: RefCell<BTreeSet<String>>,
}

impl Reading<'_> {
    /// The model's grounding of one phrase of the tree.
    fn grounding(&self, node: &ParseTree) -> Option<&BTreeSet<Symbol>> {
        let k = self.nodes.iter().position(|n| std::ptr::eq(*n, node))?;
        self.phrases.get(k)
    }

    /// The things the model grounds `node` to, of the class it names if it names one.
    fn objects(&self, node: &ParseTree) -> Vec<usize> {
        self.grounding(node)
            .into_iter()
            .flatten()
            .filter_map(|s| match s {
                Symbol::Object { id } => self.index(id),
                _ => None,
            })
            .filter(|&i| self.fits(node, i))
            .collect()
    }

    /// Whether thing `i` can be what `phrase` names. The weights decide which of a class a
    /// phrase means, never that it means a thing of another: "the bin by the door" with no
    /// bin in sight refers to nothing, not to the door its landmark phrase grounds to.
    fn fits(&self, phrase: &ParseTree, i: usize) -> bool {
        class_noun(phrase)
            .filter(|c| is_class_noun(c))
            .is_none_or(|c| self.world.things[i].class == c)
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

    fn by_rules(&self, reason: impl Into<String>) {
        self.by_rules.borrow_mut().insert(reason.into());
    }

    fn meaning(&self, tree: &ParseTree) -> Meaning {
        if let Some(answer) = self.learned_answer(tree) {
            return answer;
        }
        match tree.label.as_str() {
            "DECL" if corpus_phrase(tree) => Meaning::Facts(self.facts(tree)),
            "NP" | "ANSWER" if corpus_phrase(tree) => {
                let referents = self.objects(tree);
                if referents.is_empty() {
                    // "the left one", "the second": a choice among the question's candidates.
                    self.by_rules("an answer choosing among a question's candidates");
                    return self.interpreter.meaning(tree);
                }
                Meaning::Answer {
                    referents,
                    class: class_noun(tree),
                }
            }
            "S" | "VP" => {
                // The syntax puts the clauses in order; what each says, and what each
                // sequencing word between them means, is the model's (`ClauseReader`).
                let (actions, sequencing) = self.interpreter.sentence(tree, self);
                command_meaning(actions, sequencing)
            }
            // Questions, answers to questions, declarations and references of later rules.
            _ => {
                self.by_rules(rule_reason(tree).unwrap_or_else(|| construct(&tree.label)));
                self.interpreter.meaning(tree)
            }
        }
    }

    /// An answer to "which cone?" ("the left one", "the second", "left") as the model reads
    /// it: "one" (or the noun left out) is the candidates' class, and the things compared
    /// are the candidates, so the words mean what they mean in "the left cone" among them.
    /// `None` without a pending question, with candidates of several classes, or when the
    /// phrase so read is not one of the corpus grammar or grounds to none of them.
    fn learned_answer(&self, tree: &ParseTree) -> Option<Meaning> {
        let candidates = self.interpreter.context?;
        let class = self.world.things.get(*candidates.first()?)?.class.clone();
        if candidates
            .iter()
            .any(|&i| self.world.things[i].class != class)
        {
            return None;
        }
        let phrase = with_noun(tree, &class)?;
        if rule_reason(&phrase).is_some() {
            return None;
        }
        // The world of the question: the candidates and everything not of their class.
        let kept: Vec<usize> = (0..self.world.things.len())
            .filter(|i| candidates.contains(i) || self.world.things[*i].class != class)
            .collect();
        let among = GroundingWorld {
            things: kept.iter().map(|&i| self.world.things[i].clone()).collect(),
            ..self.world.clone()
        };
        let inference = infer_with(self.model, &among, &phrase, None);
        let referents: Vec<usize> = inference
            .phrases
            .first()?
            .iter()
            .filter_map(|s| match s {
                Symbol::Object { id } => among.things.iter().position(|t| t.id == *id),
                _ => None,
            })
            .map(|k| kept[k])
            .filter(|i| candidates.contains(i))
            .collect();
        (!referents.is_empty()).then_some(Meaning::Answer {
            referents,
            class: Some(class),
        })
    }

    fn learned_verb_phrase(&self, vp: &ParseTree) -> ActionMeaning {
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
                    a.target = target.as_deref().and_then(|t| self.target(t)).filter(|t| {
                        match (t, object) {
                            (Target::Thing(i), Some(o)) => self.fits(o, *i),
                            _ => true,
                        }
                    });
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
        self.by_rules("a verb's sense when nothing grounds");
        a.action = vp
            .leaves()
            .iter()
            .find(|l| l.label == "VB")
            .and_then(|l| leaf_sense(l))
            .and_then(ActionKind::from_sense);
        // Unless the model read no thing where things of the class are in sight that fit
        // the phrase's descriptive words: then it cannot tell which is meant, not that none
        // is there ("the closer cone" before an example taught "closer"), and asks among
        // them, naming any word of place it never learned. One is the one when the phrase
        // only describes it or says which side or distance (as when the answer to that
        // question has narrowed the world to it); not when it places it by a landmark or
        // counts ("the second cone" of one cone is no cone).
        if let Some(o) = object
            && let Some(fitting) = self.fitting_unread(o)
        {
            let by_itself = o
                .leaves()
                .iter()
                .all(|l| matches!(l.label.as_str(), "DT" | "NN" | "JJ" | "JJS" | "JJR"));
            match fitting.as_slice() {
                [one] if by_itself => {
                    a.target = Some(Target::Thing(*one));
                    return a;
                }
                [_] => {}
                _ => {
                    a.candidates = fitting;
                    a.unlearned = self.unlearned_words(o);
                    a.unsure = true;
                    return a;
                }
            }
        }
        a.unresolved = object.is_some();
        a
    }

    /// For a phrase the model grounded to no thing: the things of the class it names that
    /// fit its descriptive words, when it says more than its noun and every class it names is
    /// in sight (`None` otherwise, or when none fits: then nothing is as described).
    fn fitting_unread(&self, phrase: &ParseTree) -> Option<Vec<usize>> {
        let class = class_noun(phrase).filter(|c| is_class_noun(c))?;
        let says_more = phrase
            .leaves()
            .iter()
            .any(|l| !matches!(l.label.as_str(), "DT" | "NN" | "NNS"));
        if !says_more || !self.landmarks_in_sight(phrase) {
            return None;
        }
        self.by_rules("whether anything fits, when the model reads nothing");
        let fitting: Vec<usize> = self
            .world
            .of_class(&class)
            .into_iter()
            .filter(|&i| self.described(phrase, i))
            .collect();
        (!fitting.is_empty()).then_some(fitting)
    }

    /// Whether every class `phrase` names has something in sight ("the cone behind the
    /// truck" with no truck: nothing to be unsure about).
    fn landmarks_in_sight(&self, phrase: &ParseTree) -> bool {
        phrase
            .leaves()
            .into_iter()
            .filter(|l| matches!(l.label.as_str(), "NN" | "NNS"))
            .filter_map(|l| leaf_sense(l))
            .filter(|c| is_class_noun(c))
            .all(|c| !self.world.of_class(c).is_empty())
    }

    /// Whether thing `i` is what every descriptive word of `phrase` says (a colour, a
    /// property believed more likely than not, a kind: "the red cone", "the full barrel",
    /// "the wooden crate"); words of place and "other" describe nothing of the thing itself.
    fn described(&self, phrase: &ParseTree, i: usize) -> bool {
        let t = &self.world.things[i];
        phrase
            .leaves()
            .into_iter()
            .filter(|l| l.label == "JJ")
            .filter_map(|l| leaf_sense(l))
            .filter(|sense| Relation::from_sense(sense).is_none() && *sense != "other")
            .all(|sense| {
                t.color.as_deref() == Some(sense)
                    || t.subtype.as_deref() == Some(sense)
                    || t.properties.get(sense).is_some_and(|p| *p > 0.5)
            })
    }

    /// The words of `phrase` that say where a thing is (a side, a distance, a place by a
    /// landmark) whose sense the model has not learned to pick things out with.
    fn unlearned_words(&self, phrase: &ParseTree) -> Vec<String> {
        phrase
            .leaves()
            .into_iter()
            .filter_map(|l| l.word.as_ref())
            .filter(|(_, sense)| Relation::from_sense(sense).is_some())
            .filter(|(_, sense)| !weighs_observations(&learned(self.model, sense)))
            .map(|(word, _)| word.clone())
            .collect()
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
                    subject: self
                        .target(object)
                        .filter(|t| match (t, decl.children.first()) {
                            (Target::Thing(i), Some(subject)) => self.fits(subject, *i),
                            _ => true,
                        })?,
                    property: property.clone(),
                    value: value.clone(),
                    candidates: vec![],
                    missing: None,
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
        if candidates.is_empty() {
            // "the closer barrel is empty" before "closer" was learned: which barrel?
            candidates = self.fitting_unread(subject).unwrap_or_default();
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
                missing: None,
            })
            .collect()
    }
}

impl ClauseReader for Reading<'_> {
    fn verb_phrase(&self, vp: &ParseTree) -> ActionMeaning {
        match rule_reason(vp) {
            None => self.learned_verb_phrase(vp),
            Some(reason) => {
                self.by_rules(reason);
                self.interpreter.verb_phrase(vp)
            }
        }
    }

    /// What the model grounds a sequencing word to; a word it grounds to no sequencing is
    /// read by the rules (the order of the actions is never left to chance).
    fn sequencing(&self, seq: &ParseTree) -> Option<Sequencing> {
        let learned = self
            .grounding(seq)
            .into_iter()
            .flatten()
            .find_map(|s| match s {
                Symbol::Sequence { sequencing } => Some(*sequencing),
                _ => None,
            });
        learned.or_else(|| {
            self.by_rules("what a sequencing word means");
            ClauseReader::sequencing(&self.interpreter, seq)
        })
    }
}

/// `answer` with its noun the class `class`: "one" becomes it, and an answer with no noun
/// ("the second", "left") gets it last. `None` for an answer that names a class itself or
/// is not a reference.
fn with_noun(answer: &ParseTree, class: &str) -> Option<ParseTree> {
    let noun = |at: (usize, usize)| {
        ParseTree::leaf(
            "NN".into(),
            class.replace('-', " "),
            class.to_string(),
            at,
            0.0,
        )
    };
    let is_noun = |t: &ParseTree| matches!(t.label.as_str(), "NN" | "NNS");
    match answer.label.as_str() {
        "JJ" | "JJS" | "OD" => Some(ParseTree::node(
            "NP".into(),
            vec![answer.clone(), noun((answer.span.1, answer.span.1))],
            answer.span,
            answer.score,
        )),
        "NP" | "ANSWER" if answer.children.iter().all(ParseTree::is_leaf) => {
            let mut np = answer.clone();
            np.label = "NP".into();
            match np.children.iter_mut().find(|c| is_noun(c)) {
                Some(one) if leaf_sense(one) == Some("one") => *one = noun(one.span),
                Some(_) => return None,
                None => np.children.push(noun((answer.span.1, answer.span.1))),
            }
            Some(np)
        }
        _ => None,
    }
}

/// Labels of the grammar the models were trained on (as simplified trees show them).
const CORPUS_LABELS: &[&str] = &[
    "ROOT", "S", "SEQP", "VP", "NP_PP", "ADVP", "PRT", "PP", "NP", "DECL", "VPZ", "ADJP", "ANSWER",
    "NNP", "SEQ", "CC", "PRP", "VB", "RP", "RB", "TO", "IN", "DT", "PRPS", "CD", "OD", "JJ", "JJS",
    "JJR", "NN", "NNS", "VBZ", "VBP", "NEG", "BETWEEN",
];

/// Whether a phrase is one the models were trained on.
pub fn corpus_phrase(t: &ParseTree) -> bool {
    rule_reason(t).is_none()
}

/// Why the rules read a phrase rather than the model: the construct the corpus grammar never
/// generates, in a few words (docs/reports/language.md lists them with their counts), or `None` for a
/// phrase of the corpus grammar: its labels only, and no word read with a sense the corpus
/// never had ("it", "other", "turn", a place or a thing in general).
pub fn rule_reason(t: &ParseTree) -> Option<String> {
    if !CORPUS_LABELS.contains(&t.label.as_str()) {
        return Some(construct(&t.label));
    }
    let shape: Vec<&str> = t.children.iter().map(|c| c.label.as_str()).collect();
    // A verb taking a verb phrase ("stop following me").
    if t.label == "VP" && shape.as_slice() == ["VB", "VP"] {
        return Some("a verb taking a verb phrase".into());
    }
    // A motion verb alone ("move", "go"): the corpus always says where or how, and what the
    // bare verb means (nothing alone; "don't move" is a stop) is the interpreter's reading.
    if t.label == "VP"
        && let [verb] = t.children.as_slice()
        && verb.label == "VB"
        && leaf_sense(verb).and_then(ActionKind::from_sense) == Some(ActionKind::Navigate)
    {
        return Some("a motion verb alone".into());
    }
    // "the cone, not the barrel": the corpus never contrasts two noun phrases.
    if t.label == "NP" && shape.contains(&"NEG") {
        return Some("a contrast of two noun phrases".into());
    }
    // "drive between the cone and the case": a place between two things, which no corpus
    // action targets (its actions go to things).
    if t.label == "VP"
        && t.children
            .iter()
            .any(|c| c.label == "PP" && c.children.iter().any(|g| g.label == "BETWEEN"))
    {
        return Some("a place between two things".into());
    }
    // A noun placed by a landmark the corpus never uses: the robot or the speaker ("the cone
    // in front of you", "the box between you and the crate"), or a thing of the noun's own
    // class ("the cone between the left cone and the right cone"); the generator's landmarks
    // are always things of another class.
    if t.label == "NP"
        && let [head, pp] = t.children.as_slice()
        && pp.label == "PP"
    {
        let landmarks = || pp.children.iter().filter(|c| c.label == "NP");
        // "me to the bike": a person or the robot placed by a landmark (the corpus never
        // says it; the interpreter reads it as naming nothing rather than drop the place).
        if head.leaves().iter().any(|w| w.label == "PRP") {
            return Some("the robot or the speaker placed by a landmark".into());
        }
        if landmarks().any(|l| l.leaves().iter().any(|w| w.label == "PRP")) {
            return Some("the robot or the speaker as a landmark".into());
        }
        if landmarks().any(|l| class_noun(l).is_some() && class_noun(l) == class_noun(head)) {
            return Some("a landmark of the noun's own class".into());
        }
    }
    if let Some(sense) = leaf_sense(t) {
        let later = match t.label.as_str() {
            "VB" => ActionKind::from_sense(sense).is_none_or(|a| {
                matches!(
                    a,
                    ActionKind::Turn | ActionKind::Move | ActionKind::Return | ActionKind::Avoid
                )
            }),
            "PRP" => sense == "it",
            "JJ" => matches!(
                sense,
                "other" | "wooden" | "metal" | "plastic" | "cardboard" | "construction" | "traffic"
            ),
            "NN" => matches!(sense, "thing" | "place" | "part" | "mission" | "one"),
            // Where the speaker is, where the dialogue went.
            "RB" => matches!(sense, "here" | "there"),
            "IN" => matches!(sense, "beyond" | "via" | "with"),
            "CC" => sense != "and",
            "RP" => sense != "up",
            // Sets ("the two barrels", "the gray barrels") are read as each of them.
            "NNS" | "CD" => true,
            _ => false,
        };
        return later.then(|| format!("{} \"{sense}\"", word_class(&t.label)));
    }
    t.children.iter().find_map(rule_reason)
}

/// A phrase label of the grammar (`data/grammar.cfg`) in words, for the report.
fn construct(label: &str) -> String {
    let name = match label {
        "RC" => "a relative clause",
        "Q" => "a question",
        "SUPP" => "a superlative after the noun",
        "PART" => "a partitive (\"one of the barrels\")",
        "QP" => "a quantity (\"all\", \"both\", \"any\")",
        "ADVP" => "an adverb said alone (\"faster\")",
        "DIST" => "a distance",
        "DIR" => "a direction",
        "EXCEPTP" => "an exception (\"except\")",
        "WITHOUTP" => "\"without\"",
        "YES" | "NO" | "NEITHER" => "a yes or no to a question",
        "JJ" => "an adjective said alone",
        other => return format!("a {other} phrase"),
    };
    name.to_string()
}

/// A part-of-speech label in words, for the report.
fn word_class(label: &str) -> &str {
    match label {
        "PRP" => "the pronoun",
        "CD" => "the number",
        "NNS" => "the plural",
        "IN" => "the preposition",
        "NN" => "the noun",
        "VB" => "the verb",
        "RP" => "the particle",
        "RB" => "the adverb",
        "JJ" => "the adjective",
        "CC" => "the conjunction",
        other => other,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parse::Parser;

    fn read_as(said: &str) -> String {
        let parser = Parser::shipped().expect("grammar");
        let tree = parser.parse(said, &[]).trees[0].simplified();
        copular_clauses_as_modifiers(&tree).bracketed()
    }

    fn parsed(said: &str) -> String {
        let parser = Parser::shipped().expect("grammar");
        parser.parse(said, &[]).trees[0].simplified().bracketed()
    }

    /// A clause that only says where or what its noun is reads as the corpus says it; one
    /// with a negation or a superlative is left alone.
    #[test]
    fn a_relative_clause_that_only_describes_reads_as_a_modifier() {
        assert_eq!(
            read_as("go to the barrel that is on the left"),
            parsed("go to the barrel on the left")
        );
        assert_eq!(
            read_as("go to the drum which is full"),
            parsed("go to the full drum")
        );
        for kept in [
            "go to the barrel that is not on the left",
            "go to the cone that is closest to you",
        ] {
            assert_eq!(read_as(kept), parsed(kept), "{kept}");
        }
    }
}
