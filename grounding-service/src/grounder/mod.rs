//! The grounding interface and the grounder the fleet uses.
//!
//! [`Grounder`] is the seam: utterance, world snapshot, addressed robot and dialogue context
//! in; grounded symbols out. [`ParseGrounder`] parses with the CKY parser and reads meaning
//! with a [`Reader`]: the learned ADCG or DCG model (paper §3.2.2), or the compositional
//! interpreter the corpus is annotated with. Everything after the meaning (questions,
//! answers, negations, replies in words) is shared.
//!
//! Nothing is acted on that was not understood: an utterance with a word the lexicon does
//! not know is refused, naming it; one with a word that looks mistyped is asked about; a
//! negated command is acknowledged and nothing moves.
//!
//! - `speaking`: the phrase book and the lookup tables a learned reader keeps.
//! - `words`: from meanings to wire goals, and the sentences of the replies.
//! - `command`: commands, negations and facts as the wire has them.
//! - `answers`: questions about the world, answered in words.
//! - `dialogue`: what the dialogue lends (pending questions, "it", constraints), and the
//!   answers to the robot's own questions.

use schemas::grounding::{Candidate, CorrectionRequest, GroundReply, GroundRequest, Grounding};
use schemas::world::WorldSnapshot;
use uuid::Uuid;

use std::collections::HashMap;
use std::num::NonZeroUsize;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::generation::book::PhraseBook;
use crate::lexicon::{Lexicon, Repair};
use crate::model::loglinear::ModelError;
use crate::model::proactive::{Deps, LookupTable, TableStats};
use crate::model::{Model, ModelKind, reading};
use crate::parse::{ParseTree, Parser};
use crate::semantics::interpret::{Discourse, Interpreter, Meaning};
use crate::semantics::world::GroundingWorld;
use crate::site::DialogueLog;

mod answers;
mod command;
mod dialogue;
mod speaking;
mod words;

use speaking::Speaking;
pub use speaking::TABLE_CAPACITY;
use words::*;

pub trait Grounder: Send + Sync {
    fn ground(&self, request: &GroundRequest, world: &WorldSnapshot) -> GroundReply;

    /// Uses idle time to ground ahead what the next request may need, for the robot and
    /// speaker of `request`, within about `budget`. Returns whether there was work to do.
    fn idle(&self, _request: &GroundRequest, _world: &WorldSnapshot, _budget: Duration) -> bool {
        false
    }

    /// Counters of the proactive lookup tables, if the grounder keeps them.
    fn table_stats(&self) -> Option<TableStats> {
        None
    }

    /// A sentence telling the speaker a declared fact was measured otherwise; `None` when
    /// this grounder does not generate language or no phrase names the object.
    fn correct(&self, _request: &CorrectionRequest, _world: &WorldSnapshot) -> Option<String> {
        None
    }
}

/// How meaning is read from a parse tree.
#[derive(Clone)]
pub enum Reader {
    /// The compositional interpreter.
    Rules,
    /// A learned DCG or ADCG model.
    Learned(Arc<Model>),
}

impl Reader {
    /// The shipped learned model of `kind`.
    pub fn shipped(kind: ModelKind) -> Result<Reader, ModelError> {
        let bytes = match kind {
            ModelKind::Adcg => crate::model::SHIPPED_ADCG,
            ModelKind::Dcg => crate::model::SHIPPED_DCG,
        };
        Ok(Reader::Learned(Arc::new(Model::from_bytes(bytes)?)))
    }

    /// "rules", "dcg" or "adcg", as the JSON output and the logs name it.
    pub fn name(&self) -> &'static str {
        match self {
            Reader::Rules => "rules",
            Reader::Learned(model) => model.kind.name(),
        }
    }

    fn meaning(
        &self,
        world: &GroundingWorld,
        tree: &ParseTree,
        context: Option<&[usize]>,
        discourse: &Discourse,
        table: Option<&mut LookupTable>,
    ) -> Meaning {
        match self {
            Reader::Rules => {
                let mut interp = Interpreter::new(world);
                interp.context = context;
                interp.discourse = discourse.clone();
                interp.meaning(tree)
            }
            Reader::Learned(model) => {
                reading::meaning(model, world, tree, context, discourse, table)
            }
        }
    }
}

/// Parses with the CKY parser and reads meaning with a [`Reader`].
pub struct ParseGrounder {
    parser: Parser,
    reader: Reader,
    /// With a learned reader: the phrase book and a lookup table per robot and speaker.
    speaking: Option<Speaking>,
    /// Where the examples operators' answers annotate are recorded, for a site that learns.
    dialogue_log: Option<Mutex<DialogueLog>>,
}

impl ParseGrounder {
    pub fn new(parser: Parser, reader: Reader) -> Self {
        let speaking = match &reader {
            Reader::Learned(model) => Some(Speaking {
                model: model.clone(),
                book: PhraseBook::shipped(&parser),
                tables: Mutex::new(HashMap::new()),
                capacity: NonZeroUsize::new(TABLE_CAPACITY).unwrap_or(NonZeroUsize::MIN),
            }),
            Reader::Rules => None,
        };
        Self {
            parser,
            reader,
            speaking,
            dialogue_log: None,
        }
    }

    /// Records what operators' answers to its questions teach into `log` (a site's
    /// `dialogue.jsonl`), for `train --with-dialogue`.
    pub fn with_dialogue_log(mut self, log: DialogueLog) -> Self {
        self.dialogue_log = Some(Mutex::new(log));
        self
    }

    /// A sentence correcting a declared fact the robot found otherwise ("The leftmost barrel
    /// is empty, not full."), as the operator's dialogue with `request`'s robot would name
    /// the thing. `None` without a learned model or when the object is unknown.
    pub fn correction(
        &self,
        request: &GroundRequest,
        snapshot: &WorldSnapshot,
        object: Uuid,
        property: &str,
        measured: bool,
    ) -> Option<String> {
        let speaking = self.speaking.as_ref()?;
        let world = world_of(&self.parser.lexicon, request, snapshot);
        let thing = world
            .things
            .iter()
            .position(|t| uuid_of_thing(t) == object)?;
        let mut tables = speaking.lock();
        let entry = speaking.table(&mut tables, &world);
        speaking.describer(&self.parser).correction(
            &world,
            Some(&mut entry.table),
            thing,
            property,
            measured,
        )
    }

    /// Keeps at most `capacity` phrase groundings per robot and speaker (least recently
    /// used go first).
    pub fn with_table_capacity(mut self, capacity: NonZeroUsize) -> Self {
        if let Some(speaking) = &mut self.speaking {
            speaking.capacity = capacity;
        }
        self
    }

    /// Drops every stored phrase grounding (the next requests start cold).
    pub fn clear_tables(&self) {
        if let Some(speaking) = &self.speaking {
            speaking.lock().clear();
        }
    }

    /// With the compositional interpreter.
    pub fn rules(parser: Parser) -> Self {
        Self::new(parser, Reader::Rules)
    }

    pub fn parser(&self) -> &Parser {
        &self.parser
    }

    pub fn reader(&self) -> &Reader {
        &self.reader
    }
}

/// What went wrong, or the grounding; with the things the exchange referred to.
type Outcome = Result<Grounding, Grounding>;

/// The world as grounding sees it from `request`'s robot. The world model keeps one of each
/// pair of opposite properties; the other is added here, so "the empty barrel" finds the
/// barrel whose "full" is unlikely.
fn world_of(
    lexicon: &Lexicon,
    request: &GroundRequest,
    snapshot: &WorldSnapshot,
) -> GroundingWorld {
    let viewpoint = request.robot.as_ref().map(|r| r.pose).unwrap_or_default();
    let robot = request.robot.as_ref().map_or("robot", |r| r.name.as_str());
    let mut world = GroundingWorld::from_snapshot(snapshot, viewpoint, robot, &request.speaker);
    for thing in &mut world.things {
        let opposites: Vec<(String, f64)> = thing
            .properties
            .iter()
            .filter_map(|(p, v)| Some((lexicon.antonym(p)?.to_string(), 1.0 - v)))
            .collect();
        for (p, v) in opposites {
            thing.properties.entry(p).or_insert(v);
        }
    }
    world
}

impl Grounder for ParseGrounder {
    fn correct(&self, request: &CorrectionRequest, world: &WorldSnapshot) -> Option<String> {
        let viewpoint = GroundRequest {
            utterance: String::new(),
            robot: request.robot.clone(),
            context: Default::default(),
            speaker: request.speaker.clone(),
        };
        self.correction(
            &viewpoint,
            world,
            request.object,
            &request.property,
            request.measured,
        )
    }

    fn ground(&self, request: &GroundRequest, snapshot: &WorldSnapshot) -> GroundReply {
        let world = world_of(&self.parser.lexicon, request, snapshot);
        let (outcome, referred) = match &self.speaking {
            Some(speaking) => {
                let mut tables = speaking.lock();
                let entry = speaking.table(&mut tables, &world);
                self.ground_in(request, &world, Some(&mut entry.table))
            }
            None => self.ground_in(request, &world, None),
        };
        let grounding = match outcome {
            Ok(g) | Err(g) => g,
        };
        GroundReply {
            grounding,
            world_revision: snapshot.revision,
            considered: referred.iter().map(|&i| uuid_of(&world, i)).collect(),
        }
    }

    /// Grounds the identifying phrases of every kind of thing the world has several of, so
    /// that the question an ambiguous command needs, and the answer to it, are ready.
    fn idle(&self, request: &GroundRequest, snapshot: &WorldSnapshot, budget: Duration) -> bool {
        let Some(speaking) = &self.speaking else {
            return false;
        };
        let started = Instant::now();
        let world = world_of(&self.parser.lexicon, request, snapshot);
        let mut tables = speaking.lock();
        let entry = speaking.table(&mut tables, &world);
        let mut classes: Vec<&str> = world.things.iter().map(|t| t.class.as_str()).collect();
        classes.sort_unstable();
        let mut worked = false;
        for class in classes
            .chunk_by(|a, b| a == b)
            .filter(|c| c.len() > 1 && c.len() <= MAX_NAMED_CANDIDATES)
            .map(|c| c[0])
        {
            if started.elapsed() >= budget {
                break;
            }
            let stamp = entry.table.stamp_of(&Deps {
                classes: world.things.iter().map(|t| t.class.clone()).collect(),
                viewpoint: true,
                everything: speaking.model.kind == ModelKind::Dcg,
                ..Deps::default()
            });
            if entry.done.get(class) == Some(&stamp) {
                continue;
            }
            let alike = world.of_class(class);
            speaking.describer(&self.parser).identify(
                &world,
                Some(&mut entry.table),
                &world.left_to_right(&alike),
            );
            entry.done.insert(class.to_string(), stamp);
            worked = true;
        }
        if worked {
            entry
                .table
                .add_idle(started.elapsed().as_micros().try_into().unwrap_or(u64::MAX));
        }
        worked
    }

    fn table_stats(&self) -> Option<TableStats> {
        let speaking = self.speaking.as_ref()?;
        let tables = speaking.lock();
        Some(tables.values().fold(TableStats::default(), |a, t| {
            let s = t.table.stats();
            TableStats {
                hits: a.hits + s.hits,
                misses: a.misses + s.misses,
                invalidations: a.invalidations + s.invalidations,
                evictions: a.evictions + s.evictions,
                size: a.size + s.size,
                capacity: a.capacity + s.capacity,
                idle_us: a.idle_us + s.idle_us,
            }
        }))
    }
}

impl ParseGrounder {
    /// Phrases naming each of `ordered` (left to right) alone: by inverse semantics with the
    /// learned model, else by position.
    fn candidates(
        &self,
        world: &GroundingWorld,
        ordered: &[usize],
        word: &str,
        table: Option<&mut LookupTable>,
    ) -> Vec<Candidate> {
        fleet_net::timing::timed(fleet_net::timing::Stage::Generation, "question", || {
            self.candidate_phrases(world, ordered, word, table)
        })
    }

    fn candidate_phrases(
        &self,
        world: &GroundingWorld,
        ordered: &[usize],
        word: &str,
        table: Option<&mut LookupTable>,
    ) -> Vec<Candidate> {
        let mut out = describe(world, ordered, word);
        if ordered.len() > MAX_NAMED_CANDIDATES {
            return out;
        }
        if let Some(speaking) = &self.speaking {
            let found = speaking
                .describer(&self.parser)
                .identify(world, table, ordered);
            // Only if every candidate has its own phrase: a question mixing styles reads badly.
            if found.phrases.iter().all(Option::is_some) {
                for (c, p) in out.iter_mut().zip(found.phrases.into_iter().flatten()) {
                    c.phrase = p.text;
                }
            }
        }
        out
    }

    /// How the robot names thing `i` so that it is told from the others of its kind.
    fn name_of(&self, world: &GroundingWorld, i: usize, table: Option<&mut LookupTable>) -> String {
        let class = &world.things[i].class;
        let word = self.noun(class);
        if let (Some(label), "waypoint") = (&world.things[i].label, class.as_str()) {
            return format!("waypoint {label}");
        }
        let alike = world.of_class(class);
        if alike.len() < 2 {
            return format!("the {word}");
        }
        let ordered = world.left_to_right(&alike);
        self.candidates(world, &ordered, &word, table)
            .into_iter()
            .find(|c| c.object == uuid_of(world, i))
            .map_or_else(|| format!("the {word}"), |c| c.phrase)
    }

    /// "Your location is waypoint zulu": a name for the place where the robot is (paper
    /// §5.3), which the world cannot know yet. The unknown words right after "waypoint" are
    /// read as the name of a waypoint at the robot's position; only a declaration of the
    /// robot's location is taken that way ("drive to waypoint zulu" stays not understood).
    fn naming(
        &self,
        request: &GroundRequest,
        world: &GroundingWorld,
        unknown: &[String],
        table: Option<&mut LookupTable>,
    ) -> Option<(Outcome, Vec<usize>)> {
        let tokens = crate::tokens::tokenize(&request.utterance);
        let after = tokens.iter().position(|t| {
            self.parser
                .lexicon
                .lookup(std::slice::from_ref(t))
                .any(|e| e.sense == "waypoint")
        })? + 1;
        let name: Vec<&String> = tokens[after..]
            .iter()
            .take_while(|t| unknown.contains(t))
            .collect();
        if name.is_empty() || unknown.iter().any(|u| !name.contains(&u)) {
            return None;
        }
        let name = name
            .iter()
            .map(|w| w.as_str())
            .collect::<Vec<_>>()
            .join(" ");
        let mut named = world.clone();
        named.things.push(crate::semantics::world::Thing {
            id: format!("waypoint {name}"),
            class: "waypoint".into(),
            category: schemas::world::Category::Waypoint,
            position: world.viewpoint.position(),
            label: Some(name.clone()),
            color: None,
            subtype: None,
            properties: Default::default(),
        });
        let (outcome, referred) = self.ground_in(request, &named, table);
        let names_here = matches!(&outcome, Ok(Grounding::Facts { facts, .. })
        if !facts.is_empty() && facts.iter().all(|f| {
            f.subject == schemas::grounding::FactSubject::Robot && f.property == "location" && f.value == name
        }));
        names_here.then_some((outcome, referred))
    }

    /// The grounding of `request` in `world`, and the things it referred to (for "it" in the
    /// operator's next utterance).
    /// An utterance's grounding; one the speaker corrected mid-sentence ("go to the cone, no
    /// wait, the barrel") that does not read as it stands is read as corrected.
    fn ground_in(
        &self,
        request: &GroundRequest,
        world: &GroundingWorld,
        mut table: Option<&mut LookupTable>,
    ) -> (Outcome, Vec<usize>) {
        let not_understood =
            |o: &(Outcome, Vec<usize>)| matches!(o.0, Err(Grounding::NotUnderstood { .. }));
        let repair = self.parser.lexicon.split_repair(&request.utterance);
        let corrected = |ground: &mut dyn FnMut(&GroundRequest) -> (Outcome, Vec<usize>)| {
            let utterance = self.self_repaired(repair?, &world.names())?;
            let outcome = ground(&GroundRequest {
                utterance,
                ..request.clone()
            });
            (!not_understood(&outcome)).then_some(outcome)
        };
        if repair.is_some_and(|r| r.only_a_marker)
            && let Some(outcome) =
                corrected(&mut |r| self.ground_in(r, world, table.as_deref_mut()))
        {
            return outcome;
        }
        let first = self.ground_reading(request, world, table.as_deref_mut());
        if !not_understood(&first) || repair.is_some_and(|r| r.only_a_marker) {
            return first;
        }
        corrected(&mut |r| self.ground_in(r, world, table.as_deref_mut())).unwrap_or(first)
    }

    /// The utterance as the speaker corrected it: after the repair marker a whole command
    /// replaces what came before ("go to the cone, sorry, push the barrel"); a reference
    /// replaces the last thing named before it ("go behind the cone, I mean the barrel" →
    /// "go behind the barrel"). `None` when there is no repair, or what came before holds a
    /// word not understood (nothing of it is set aside).
    fn self_repaired(&self, repair: Repair<'_>, names: &[&str]) -> Option<String> {
        let Repair { before, after, .. } = repair;
        let after_parsed = self.parser.parse(after, names);
        let Some(after_tree) = after_parsed.trees.first().map(ParseTree::simplified) else {
            // Nothing reads: grounding the words as said names what was not understood.
            return Some(after.to_string());
        };
        if !is_reference(&after_tree.label) {
            return Some(after.to_string());
        }
        let before_parsed = self.parser.parse(before, names);
        if !before_parsed.words.unknown.is_empty() || !before_parsed.words.asked.is_empty() {
            return None;
        }
        let tree = before_parsed.trees.first()?.simplified();
        let (start, end) = last_noun_phrase(&tree)?;
        let mut words = before_parsed.words.words;
        words.splice(start..end, crate::tokens::tokenize(after));
        Some(words.join(" "))
    }

    fn ground_reading(
        &self,
        request: &GroundRequest,
        world: &GroundingWorld,
        mut table: Option<&mut LookupTable>,
    ) -> (Outcome, Vec<usize>) {
        let names = world.names();
        let parsed = self.parser.parse(&request.utterance, &names);
        // A question of whether a word was meant is answered before anything else.
        if let Some(answered) = self.confirmation(request, world, &parsed, table.as_deref_mut()) {
            return answered;
        }
        let unknown = parsed.words.unknown.clone();
        // "ur5, drive to the cone": an unknown word said first, as a name is, and no English
        // word ("nah, forget it"), is taken as addressing a robot this fleet does not have.
        if let Some(name) = leading_name(&request.utterance)
            && unknown.contains(&name)
            && !crate::lexicon::is_english_word(&name)
        {
            return (Err(no_such_robot(request, &name, true)), vec![]);
        }
        if !unknown.is_empty()
            && let Some(outcome) = self.naming(request, world, &unknown, table.as_deref_mut())
        {
            return outcome;
        }
        if parsed.too_long {
            return (
                Err(Grounding::NotUnderstood {
                    unknown_words: vec![],
                    text: format!(
                        "That is too long for me: say it in at most {} words.",
                        crate::parse::MAX_WORDS
                    ),
                }),
                vec![],
            );
        }
        if !unknown.is_empty() {
            // With a word not understood at all, a word that only looked mistyped is not
            // worth a question of its own: both are named back, in the order said.
            let mut named = unknown;
            named.extend(parsed.words.asked.iter().map(|(typed, _)| typed.clone()));
            let said = crate::tokens::tokenize(&request.utterance);
            named.sort_by_key(|w| said.iter().position(|s| s == w).unwrap_or(usize::MAX));
            named.dedup();
            return (Err(not_understood(&request.utterance, named)), vec![]);
        }
        if !parsed.words.asked.is_empty() {
            return (self.ask_about_typing(request, world, &parsed), vec![]);
        }
        if parsed.trees.is_empty() {
            return (Err(not_understood(&request.utterance, vec![])), vec![]);
        }
        // The best parse; a word with several senses ("box": a box or a crate) is read in the
        // sense the world has something for, so a parse of the same shape that differs only
        // in senses is tried when the best one finds nothing. A parse of another shape is
        // another reading of the sentence, and is not.
        let best_shape = parsed.trees[0].simplified().bracketed();
        let mut first: Option<(Outcome, Vec<usize>)> = None;
        for tree in parsed
            .trees
            .iter()
            .map(ParseTree::simplified)
            .filter(|t| t.bracketed() == best_shape)
        {
            let outcome = self.ground_tree(request, world, &tree, table.as_deref_mut());
            let failed = matches!(
                &outcome.0,
                Err(Grounding::NoReferent { .. } | Grounding::NotUnderstood { .. })
            );
            if !failed {
                return outcome;
            }
            first.get_or_insert(outcome);
        }
        first.unwrap_or_else(|| (Err(not_understood(&request.utterance, vec![])), vec![]))
    }

    /// One parse tree's grounding.
    fn ground_tree(
        &self,
        request: &GroundRequest,
        world: &GroundingWorld,
        tree: &ParseTree,
        mut table: Option<&mut LookupTable>,
    ) -> (Outcome, Vec<usize>) {
        if let Some(refused) = addressed_elsewhere(request, tree) {
            return (Err(refused), vec![]);
        }
        let pending = dialogue::pending_candidates(request, world);
        let discourse = dialogue::discourse(request, world);
        let meaning = self.reader.meaning(
            world,
            tree,
            pending.as_deref(),
            &discourse,
            table.as_deref_mut(),
        );
        match meaning {
            Meaning::Command {
                actions,
                sequencing,
            } => self.command(request, world, &actions, sequencing, table),
            Meaning::Facts(facts) => self.facts_grounding(world, &facts, table),
            Meaning::Negated { actions } => self.negated(request, world, &actions, table),
            Meaning::Question(q) => self.answer(request, world, &q, table),
            Meaning::Answer { referents, .. } => self.reply_to_question(
                request,
                world,
                tree,
                &referents,
                pending.as_deref(),
                false,
                table,
            ),
            Meaning::Correction { referents, .. } => self.reply_to_question(
                request,
                world,
                tree,
                &referents,
                pending.as_deref(),
                true,
                table,
            ),
            Meaning::Yes | Meaning::No => (
                Err(Grounding::NotUnderstood {
                    unknown_words: vec![],
                    text: "I have not asked anything to answer yes or no to.".into(),
                }),
                vec![],
            ),
        }
    }

    fn noun(&self, class: &str) -> String {
        self.parser
            .lexicon
            .word_for(class, "NN")
            .unwrap_or_else(|| class.replace('-', " "))
    }

    /// "I don't see a police truck." (a thing, with no class).
    fn unseen(&self, class: Option<&str>) -> String {
        let word = self.noun(class.unwrap_or("thing"));
        format!("I don't see {} {word}.", words::article(&word))
    }
}

/// A parse tree's bracketed labels and words, without the words' senses.
/// "ur5, drive to the cone" said to husky: a name said first that is not the robot this
/// request is for is never taken as addressing it, so another robot's command (or a slip,
/// "alpha, report") moves nothing. The hub strips the name of a robot it addresses.
fn addressed_elsewhere(request: &GroundRequest, tree: &ParseTree) -> Option<Grounding> {
    let [name, _] = tree.children.as_slice() else {
        return None;
    };
    if tree.label != "ROOT" || name.label != "NNP" {
        return None;
    }
    let said = name.word.as_ref().map(|(words, _)| words.as_str())?;
    let robot = request.robot.as_ref().map(|r| r.name.as_str());
    if robot.is_some_and(|r| r.eq_ignore_ascii_case(said)) {
        return None;
    }
    Some(no_such_robot(request, said, false))
}

/// Whether a tree's label is that of a reference alone ("the barrel", "the left one").
fn is_reference(label: &str) -> bool {
    matches!(
        label,
        "NP" | "ANSWER" | "NN" | "NNS" | "NNP" | "JJ" | "JJS" | "JJR" | "OD" | "PRP"
    )
}

/// The span of the last noun phrase of `tree`, the innermost of those that end last ("the
/// barrel" of "the cone near the barrel").
fn last_noun_phrase(tree: &ParseTree) -> Option<(usize, usize)> {
    let mut best: Option<(usize, usize)> = None;
    let mut stack = vec![tree];
    while let Some(t) = stack.pop() {
        if t.label == "NP" {
            let (start, end) = t.span;
            let better = best.is_none_or(|(bs, be)| end > be || (end == be && start > bs));
            if better {
                best = Some((start, end));
            }
        }
        stack.extend(t.children.iter());
    }
    best
}

/// The first word of `utterance` when a comma or colon follows it, as after a name.
fn leading_name(utterance: &str) -> Option<String> {
    let trimmed = utterance.trim_start();
    let end = trimmed.find([',', ':'])?;
    let first = &trimmed[..end];
    (!first.is_empty() && !first.contains(char::is_whitespace)).then(|| first.to_lowercase())
}

/// "I don't know a robot called ur5": `name` is named back as a word not understood when it
/// is one (rather than a waypoint's name said first).
fn no_such_robot(request: &GroundRequest, name: &str, unknown: bool) -> Grounding {
    Grounding::NotUnderstood {
        unknown_words: if unknown {
            vec![name.to_string()]
        } else {
            vec![]
        },
        text: match request.robot.as_ref() {
            Some(r) => format!(
                "I don't know a robot called {name}; I am {}. Nothing was sent.",
                r.name
            ),
            None => format!("I don't know a robot called {name}. Nothing was sent."),
        },
    }
}

/// Why the speaker is not one thing of the world, in the words said back to them.
#[derive(Debug, thiserror::Error)]
enum SpeakerUnseen {
    #[error("I can't see you: I don't know where you are.")]
    NoPerson,
    #[error("I see {0} people and don't know which of them you are.")]
    SeveralPeople(usize),
}

/// The thing that is the speaker: the one named after them, or else the only person in the
/// world model (an operator in the field who says "follow me" is the person the robot sees).
fn speaker_thing(world: &GroundingWorld) -> Result<usize, SpeakerUnseen> {
    if let Some(i) = world
        .things
        .iter()
        .position(|t| t.label.as_deref() == Some(world.speaker.as_str()))
    {
        return Ok(i);
    }
    let people: Vec<usize> = world
        .things
        .iter()
        .enumerate()
        .filter(|(_, t)| t.category == schemas::world::Category::Person)
        .map(|(i, _)| i)
        .collect();
    match people.as_slice() {
        [one] => Ok(*one),
        [] => Err(SpeakerUnseen::NoPerson),
        many => Err(SpeakerUnseen::SeveralPeople(many.len())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use schemas::common::Pose2;
    use schemas::grounding::{DeclaredFact, FactSubject, Sequencing as WireSequencing};
    use schemas::grounding::{DialogueContext, PendingQuestion, RobotContext};
    use schemas::mission::Action;
    use schemas::mission::Relation as WireRelation;
    use schemas::world::{Category, Source, WorldObject};

    fn obj(t: &str, cat: Category, label: Option<&str>, x: f64, y: f64) -> WorldObject {
        let mut o = WorldObject::new(Uuid::new_v4(), cat, t, Pose2::new(x, y, 0.0), Source::Map);
        o.label = label.map(str::to_string);
        o
    }

    fn world(objects: Vec<WorldObject>) -> WorldSnapshot {
        WorldSnapshot {
            revision: 5,
            objects,
        }
    }

    fn request(text: &str) -> GroundRequest {
        GroundRequest {
            utterance: text.into(),
            robot: Some(RobotContext {
                name: "husky".into(),
                pose: Pose2::default(),
                capabilities: vec![],
            }),
            context: DialogueContext::default(),
            speaker: "operator".into(),
        }
    }

    fn grounders() -> Vec<ParseGrounder> {
        let parser = Parser::shipped().expect("grammar");
        vec![
            ParseGrounder::rules(parser.clone()),
            ParseGrounder::new(
                parser.clone(),
                Reader::shipped(ModelKind::Adcg).expect("model"),
            ),
            ParseGrounder::new(parser, Reader::shipped(ModelKind::Dcg).expect("model")),
        ]
    }

    fn goal_of(g: &Grounding) -> Uuid {
        match g {
            Grounding::Actions { actions, .. } => match &actions[0] {
                Action::Navigate { goal, .. } => goal.object,
                other => panic!("not a navigation: {other:?}"),
            },
            other => panic!("not actions: {other:?}"),
        }
    }

    #[test]
    fn one_cone_is_a_navigation_goal() {
        let cone = obj("cone", Category::Object, None, 6.0, 1.5);
        let w = world(vec![
            cone.clone(),
            obj("barrel", Category::Object, None, 3.0, 0.0),
        ]);
        for text in [
            "drive to the cone",
            "Go to the CONE.",
            "navigate to the traffic cone",
            "please go ot teh cone",
        ] {
            for g in grounders() {
                assert_eq!(
                    goal_of(&g.ground(&request(text), &w).grounding),
                    cone.id,
                    "{text} ({})",
                    g.reader().name()
                );
            }
        }
    }

    #[test]
    fn a_command_addressed_to_another_name_moves_nothing() {
        let cone = obj("cone", Category::Object, None, 6.0, 1.5);
        let alpha = obj("waypoint", Category::Waypoint, Some("alpha"), 9.0, 0.0);
        let w = world(vec![cone.clone(), alpha]);
        for g in grounders() {
            for text in [
                "ur5, drive to the cone",
                "alpha, go to the cone",
                "Frobnicate: report",
            ] {
                match g.ground(&request(text), &w).grounding {
                    Grounding::NotUnderstood { text: said, .. } => {
                        assert!(said.contains("I am husky"), "{text}: {said}")
                    }
                    other => panic!("{text} ({}): {other:?}", g.reader().name()),
                }
            }
            let mut to_roman = request("roman, drive to the cone");
            to_roman.robot.as_mut().expect("a robot").name = "roman".into();
            assert_eq!(goal_of(&g.ground(&to_roman, &w).grounding), cone.id);
            // Words said first with a comma that are no name are read as ever.
            assert_eq!(
                goal_of(&g.ground(&request("okay, drive to the cone"), &w).grounding),
                cone.id
            );
        }
    }

    #[test]
    fn a_property_and_its_opposite_pick_out_the_same_barrels() {
        use schemas::world::Belief;
        let mut full = obj("barrel", Category::Object, None, 6.0, 2.0);
        full.properties.insert("full".into(), Belief::new(9.0, 1.0));
        let mut empty = obj("barrel", Category::Object, None, 6.0, -2.0);
        empty
            .properties
            .insert("full".into(), Belief::new(1.0, 9.0));
        let w = world(vec![full.clone(), empty.clone()]);
        for g in grounders() {
            for (text, want) in [
                ("push the full barrel", full.id),
                ("push the empty barrel", empty.id),
            ] {
                let grounding = g.ground(&request(text), &w).grounding;
                let Grounding::Actions { actions, .. } = grounding else {
                    panic!("{text} ({}): {grounding:?}", g.reader().name())
                };
                assert!(
                    matches!(&actions[..], [Action::Push { goal }] if goal.object == want),
                    "{text} ({}): {actions:?}",
                    g.reader().name()
                );
            }
        }
    }

    #[test]
    fn hundreds_of_look_alikes_get_a_question_within_budget_and_the_answer_resolves() {
        // 200 cones and 200 barrels in a grid ahead: naming each cone alone would take
        // seconds; the question asks for more instead, at once. The cones stand in ten
        // columns of twenty.
        let mut objects = Vec::new();
        for i in 0..400 {
            let class = if i % 2 == 0 { "cone" } else { "barrel" };
            let (x, y) = (
                4.0 + f64::from(i / 20) * 3.0,
                f64::from(i % 20) * 3.0 - 30.0,
            );
            objects.push(obj(class, Category::Object, None, x, y));
        }
        let w = world(objects);
        for g in grounders() {
            let started = std::time::Instant::now();
            let Grounding::Ambiguous {
                question,
                candidates,
            } = g.ground(&request("drive to the cone"), &w).grounding
            else {
                panic!("should ask")
            };
            assert!(
                started.elapsed() < std::time::Duration::from_secs(2),
                "{}: {:?}",
                g.reader().name(),
                started.elapsed()
            );
            assert!(question.starts_with("I see 200 cones."), "{question}");
            assert_eq!(candidates.len(), 200);
            let mut answer = request("the leftmost one");
            answer.context.pending = Some(PendingQuestion {
                utterance: "drive to the cone".into(),
                question,
                candidates: candidates.clone(),
                corrected: None,
            });
            match g.ground(&answer, &w).grounding {
                // The rules pick one of the twenty level leftmost cones.
                Grounding::Actions { .. } if g.reader().name() == "rules" => {}
                // Twenty cones stand level at the left edge of the grid, so the learned
                // reading of the answer asks again, among them only.
                Grounding::Ambiguous {
                    candidates: narrowed,
                    ..
                } => {
                    assert_eq!(narrowed.len(), 20, "{}", g.reader().name());
                    for c in &narrowed {
                        let o = w.objects.iter().find(|o| o.id == c.object).expect("a cone");
                        assert_eq!(
                            o.pose.y,
                            24.0,
                            "{}: not at the left edge",
                            g.reader().name()
                        );
                    }
                }
                other => panic!("{}: {other:?}", g.reader().name()),
            }
        }
        assert_eq!(ordinal_word(21), "21st");
        assert_eq!(ordinal_word(112), "112th");
        assert_eq!(ordinal_word(43), "43rd");
    }

    #[test]
    fn two_cones_ask_and_the_answer_resolves() {
        let left = obj("cone", Category::Object, None, 6.0, 2.0);
        let right = obj("cone", Category::Object, None, 6.0, -2.0);
        let w = world(vec![right.clone(), left.clone()]);
        for g in grounders() {
            let Grounding::Ambiguous {
                question,
                candidates,
            } = g.ground(&request("drive to the cone"), &w).grounding
            else {
                panic!("should ask")
            };
            assert_eq!(question, "Did you mean the left cone or the right cone?");
            let mut answer = request("the right one");
            answer.context.pending = Some(PendingQuestion {
                utterance: "drive to the cone".into(),
                question,
                candidates,
                corrected: None,
            });
            assert_eq!(goal_of(&g.ground(&answer, &w).grounding), right.id);
            answer.utterance = "the left cone".into();
            assert_eq!(goal_of(&g.ground(&answer, &w).grounding), left.id);
            assert_eq!(
                goal_of(&g.ground(&request("drive to the left cone"), &w).grounding),
                left.id
            );
        }
    }

    /// A learned model that reads no thing where several fit the words it can check asks,
    /// naming a word of place it never learned; where none is as described it says what it
    /// looked for; a landmark not in sight is not a reason to ask. (The rules ask which cone
    /// when the landmark is missing: their own way, not tested here.)
    #[test]
    fn what_the_learned_model_cannot_read_is_asked_about_not_denied() {
        let mut far = obj("cone", Category::Object, None, 9.0, 2.0);
        far.color = Some("orange".into());
        let mut near = obj("cone", Category::Object, None, 5.0, -1.0);
        near.color = Some("orange".into());
        let w = world(vec![far.clone(), near.clone()]);
        let learned = &grounders()[1];
        let Grounding::Ambiguous {
            question,
            candidates,
        } = learned
            .ground(&request("go to the closer cone"), &w)
            .grounding
        else {
            panic!("should ask")
        };
        assert!(
            question.starts_with("I have not learned what \"closer\" means yet. Did you mean"),
            "{question}"
        );
        assert_eq!(candidates.len(), 2);
        // Answered, it goes where the operator said.
        let mut answer = request("the right one");
        answer.context.pending = Some(PendingQuestion {
            utterance: "go to the closer cone".into(),
            question,
            candidates,
            corrected: None,
        });
        assert_eq!(goal_of(&learned.ground(&answer, &w).grounding), near.id);
        // A declaration about it is asked about the same way.
        for g in &grounders()[1..] {
            let got = g.ground(&request("the closer cone is full"), &w).grounding;
            assert!(
                matches!(&got, Grounding::Ambiguous { candidates, .. } if candidates.len() == 2),
                "{}: {got:?}",
                g.reader().name()
            );
        }
        for (said, text) in [
            ("go to the red cone", "I don't see the red cone."),
            (
                "go to the cone behind the truck",
                "I don't see the cone behind the truck.",
            ),
            ("go to the truck", "I don't see a police truck."),
        ] {
            for g in &grounders()[1..] {
                let got = g.ground(&request(said), &w).grounding;
                let (Grounding::NoReferent { text: t } | Grounding::NotUnderstood { text: t, .. }) =
                    &got
                else {
                    panic!("{said}: {got:?}")
                };
                assert_eq!(t, text, "{said} by {}", g.reader().name());
            }
        }
        // The rules read "closer" themselves; one cone is the one.
        let rules = &grounders()[0];
        assert_eq!(
            goal_of(
                &rules
                    .ground(&request("go to the closer cone"), &w)
                    .grounding
            ),
            near.id
        );
        let one = world(vec![far.clone()]);
        for g in grounders() {
            assert_eq!(
                goal_of(&g.ground(&request("go to the closer cone"), &one).grounding),
                far.id,
                "{}",
                g.reader().name()
            );
            // Counted, it is not: the second cone of one cone is none.
            let got = g.ground(&request("go to the second cone"), &one).grounding;
            assert!(
                !matches!(got, Grounding::Actions { .. }),
                "{}: {got:?}",
                g.reader().name()
            );
        }
    }

    /// "get me to the cone": a place said of the speaker or the robot is never dropped to
    /// leave "go to me"; no reader acts on it.
    #[test]
    fn a_place_said_of_a_person_is_not_dropped() {
        let w = world(vec![
            obj("cone", Category::Object, None, 6.0, 1.0),
            obj("person", Category::Person, Some("operator"), 2.0, 3.0),
        ]);
        for said in [
            "get me to the cone",
            "follow me to the cone",
            "go to you near the cone",
        ] {
            for g in grounders() {
                let got = g.ground(&request(said), &w).grounding;
                assert!(
                    !matches!(got, Grounding::Actions { .. }),
                    "{said} by {}: {got:?}",
                    g.reader().name()
                );
            }
        }
    }

    #[test]
    fn sequencing_facts_and_relations_reach_the_wire() {
        let case = obj("pelican-case", Category::Object, None, 8.0, -3.0);
        let barrel = obj("barrel", Category::Object, None, 6.0, 2.0);
        let bravo = obj("waypoint", Category::Waypoint, Some("bravo"), 20.0, 0.0);
        let w = world(vec![case.clone(), barrel.clone(), bravo.clone()]);
        for g in grounders() {
            match g
                .ground(
                    &request("navigate to the pelican case on the right and then report"),
                    &w,
                )
                .grounding
            {
                Grounding::Actions {
                    actions,
                    sequencing,
                    ..
                } => {
                    assert_eq!(sequencing, WireSequencing::New);
                    assert!(
                        matches!(&actions[..], [Action::Navigate { goal, .. }, Action::Report] if goal.object == case.id)
                    );
                }
                other => panic!("{other:?}"),
            }
            match g
                .ground(&request("instead navigate to waypoint bravo"), &w)
                .grounding
            {
                Grounding::Actions { sequencing, .. } => {
                    assert_eq!(sequencing, WireSequencing::Replace)
                }
                other => panic!("{other:?}"),
            }
            match g
                .ground(&request("after that go behind the barrel"), &w)
                .grounding
            {
                Grounding::Actions {
                    actions,
                    sequencing,
                    ..
                } => {
                    assert_eq!(sequencing, WireSequencing::Append);
                    assert!(matches!(
                        &actions[..],
                        [Action::Navigate {
                            relation: WireRelation::Behind,
                            ..
                        }]
                    ));
                }
                other => panic!("{other:?}"),
            }
            match g.ground(&request("the barrel is empty"), &w).grounding {
                Grounding::Facts { facts, .. } => assert_eq!(
                    facts,
                    // Kept as the world model keeps it: "empty" is "full" not holding.
                    [DeclaredFact {
                        subject: FactSubject::Object(barrel.id),
                        property: "full".into(),
                        value: "false".into()
                    }]
                ),
                other => panic!("{other:?}"),
            }
        }
    }

    #[test]
    fn a_new_waypoint_name_is_taken_only_as_the_robots_location() {
        for g in grounders() {
            let w = world(vec![]);
            match g
                .ground(&request("your location is waypoint zulu"), &w)
                .grounding
            {
                Grounding::Facts { facts, .. } => assert_eq!(
                    facts,
                    [DeclaredFact {
                        subject: FactSubject::Robot,
                        property: "location".into(),
                        value: "zulu".into()
                    }]
                ),
                other => panic!("{other:?}"),
            }
            for not_a_naming in [
                "drive to waypoint zulu",
                "the barrel is waypoint zulu flarb",
            ] {
                let grounding = g.ground(&request(not_a_naming), &w).grounding;
                assert!(
                    matches!(
                        grounding,
                        Grounding::NotUnderstood { .. } | Grounding::NoReferent { .. }
                    ),
                    "{not_a_naming}: {grounding:?}"
                );
            }
        }
    }

    #[test]
    fn unknown_words_and_missing_objects_are_explained() {
        for g in grounders() {
            let w = world(vec![]);
            match g.ground(&request("flarb to the zorp"), &w).grounding {
                Grounding::NotUnderstood {
                    unknown_words,
                    text,
                } => {
                    assert_eq!(unknown_words, ["flarb", "zorp"]);
                    assert!(text.contains("\"flarb\""), "{text}");
                }
                other => panic!("{other:?}"),
            }
            match g.ground(&request("drive to the barrel"), &w).grounding {
                Grounding::NoReferent { text } => assert_eq!(text, "I don't see a barrel."),
                other => panic!("{other:?}"),
            }
            match g.ground(&request("follow me"), &w).grounding {
                Grounding::NoReferent { text } => assert!(text.contains("where you are"), "{text}"),
                other => panic!("{other:?}"),
            }
            for bad in ["", "   ", &"x".repeat(10_000), "the the the"] {
                let _ = g.ground(&request(bad), &w);
            }
        }
    }

    /// The words said when the speaker is no one thing in sight, exactly: no person, or
    /// several and none named after the speaker.
    #[test]
    fn an_unseen_speaker_is_told_why() {
        let nobody = world(vec![obj("cone", Category::Object, None, 4.0, 0.0)]);
        let two = world(vec![
            obj("person", Category::Person, None, 3.0, 1.0),
            obj("person", Category::Person, None, 3.0, -1.0),
        ]);
        for g in grounders() {
            for (w, want) in [
                (&nobody, "I can't see you: I don't know where you are."),
                (&two, "I see 2 people and don't know which of them you are."),
            ] {
                match g.ground(&request("come to me"), w).grounding {
                    Grounding::NoReferent { text } => assert_eq!(text, want),
                    other => panic!("{} : {other:?}", g.reader().name()),
                }
            }
        }
    }
}
