//! The `annotate` command: a person annotates instructions people wrote, phrase by phrase.
//!
//! Each written instruction names a corpus world (`worlds.jsonl`). The tool shows the world as
//! the robot sees it, parses the instruction, and proposes what each phrase grounds to as the
//! compositional interpreter reads it; the person accepts, or corrects a phrase's things or an
//! action's target, until the annotation is what the writer meant. Each finished instruction is
//! appended at once to the output, a corpus `instructions.jsonl` whose lines also say which
//! phrases were corrected and who wrote the instruction, so a session can stop at any point
//! and resume where it stopped. Nothing typed can end the session but `q` or the end of input;
//! a line that is not understood is answered with what is expected.

use std::collections::BTreeSet;
use std::io::{BufRead, Write};

use serde::{Deserialize, Serialize};

use crate::corpus::format::{CorpusWorld, Example};
use crate::lexicon::is_class_noun;
use crate::parse::{ParseTree, Parser};
use crate::semantics::annotate::phrase_symbols;
use crate::semantics::interpret::{Interpreter, words_of};
use crate::semantics::symbols::Symbol;
use crate::semantics::world::GroundingWorld;

/// One instruction as a person wrote it for a world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Written {
    pub world: usize,
    pub text: String,
    /// Who wrote it (initials, a pseudonym): the report splits by writer.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub writer: Option<String>,
}

/// An instruction annotated by a person: a corpus example, the phrases (pre-order indices)
/// whose proposed grounding they corrected, and who wrote it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Annotated {
    #[serde(flatten)]
    pub example: Example,
    pub corrected: Vec<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub writer: Option<String>,
}

/// What a session did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Session {
    /// Annotated and written out.
    pub annotated: usize,
    /// Of those, how many had a phrase corrected.
    pub with_corrections: usize,
    /// Skipped by the person, or not parsed.
    pub skipped: usize,
    /// Already in the output from an earlier session.
    pub already: usize,
}

#[derive(Debug, thiserror::Error)]
pub enum AnnotateError {
    #[error(
        "instruction {index} ({text:?}) names world {world}, which the worlds file does not have"
    )]
    NoSuchWorld {
        index: usize,
        text: String,
        world: usize,
    },
    #[error("annotation I/O: {0}")]
    Io(#[from] std::io::Error),
    #[error("writing an annotation: {0}")]
    Json(#[from] serde_json::Error),
}

/// One line the person typed, read.
#[derive(Debug, PartialEq)]
enum Reply {
    Accept,
    Skip,
    Quit,
    /// Phrase `k` grounds to these things (none: an empty list).
    Things(usize, Vec<String>),
    /// The actions of phrase `k` are on this thing.
    Target(usize, String),
}

const HELP: &str = "Enter accepts; `K ID…` sets phrase K's things (`K -` none); `K target ID` \
sets the target of phrase K's action; `s` skips this instruction; `q` stops (what is done is kept).";

/// What is wrong with a line the person typed, said back to them.
#[derive(Debug, thiserror::Error, PartialEq)]
enum ReplyError {
    #[error("{0:?} is not a phrase number. {HELP}")]
    NotAPhrase(String),
    #[error("What does phrase {0} ground to? {HELP}")]
    NoGrounding(usize),
    #[error("This world has no thing {0:?}.")]
    NoSuchThing(String),
    #[error("That phrase has no action to set the target of.")]
    NoAction,
}

fn read_reply(line: &str) -> Result<Reply, ReplyError> {
    let words: Vec<&str> = line.split_whitespace().collect();
    match words.as_slice() {
        [] | ["y"] => Ok(Reply::Accept),
        ["s"] => Ok(Reply::Skip),
        ["q"] => Ok(Reply::Quit),
        [k, rest @ ..] => {
            let k: usize = k
                .parse()
                .map_err(|_| ReplyError::NotAPhrase((*k).to_string()))?;
            match rest {
                [] => Err(ReplyError::NoGrounding(k)),
                ["-"] => Ok(Reply::Things(k, vec![])),
                ["target", id] => Ok(Reply::Target(k, (*id).to_string())),
                ids => Ok(Reply::Things(
                    k,
                    ids.iter().map(|s| s.to_string()).collect(),
                )),
            }
        }
    }
}

/// Annotates `written` in turn, reading the person's replies from `input` and prompting on
/// `prompt`; each finished annotation goes to `out` as one JSON line. Instructions whose world
/// and text are in `done` are passed over.
pub fn run(
    parser: &Parser,
    worlds: &[CorpusWorld],
    written: &[Written],
    done: &[Annotated],
    input: &mut impl BufRead,
    prompt: &mut impl Write,
    out: &mut impl Write,
) -> Result<Session, AnnotateError> {
    let seen: BTreeSet<(usize, &str)> = done
        .iter()
        .map(|a| (a.example.world, a.example.text.as_str()))
        .collect();
    let mut next_id = done.iter().map(|a| a.example.id + 1).max().unwrap_or(0);
    let mut session = Session::default();
    for (index, w) in written.iter().enumerate() {
        let Some(cw) = worlds.iter().find(|cw| cw.world == w.world) else {
            return Err(AnnotateError::NoSuchWorld {
                index,
                text: w.text.clone(),
                world: w.world,
            });
        };
        if seen.contains(&(w.world, w.text.as_str())) {
            session.already += 1;
            continue;
        }
        let world = cw.grounding_world();
        writeln!(
            prompt,
            "\n[{}/{}] world {}{}: \"{}\"",
            index + 1,
            written.len(),
            w.world,
            w.writer
                .as_deref()
                .map(|x| format!(", written by {x}"))
                .unwrap_or_default(),
            w.text
        )?;
        show_world(&world, prompt)?;
        let Some(tree) = best_parse(parser, &world, &w.text) else {
            writeln!(
                prompt,
                "The grammar does not parse this: skipped (say it as the grammar reads, or extend the grammar)."
            )?;
            session.skipped += 1;
            continue;
        };
        match annotate_one(&world, &tree, input, prompt)? {
            Outcome::Quit => break,
            Outcome::Skip => session.skipped += 1,
            Outcome::Done { phrases, corrected } => {
                session.annotated += 1;
                if !corrected.is_empty() {
                    session.with_corrections += 1;
                }
                let annotated = Annotated {
                    example: Example {
                        id: next_id,
                        world: w.world,
                        text: w.text.clone(),
                        parse: tree.bracketed(),
                        phrases,
                    },
                    corrected: corrected.into_iter().collect(),
                    writer: w.writer.clone(),
                };
                next_id += 1;
                writeln!(out, "{}", serde_json::to_string(&annotated)?)?;
                out.flush()?;
            }
        }
    }
    Ok(session)
}

/// The best parse, read in the senses the world has things for: of the parses of the best
/// one's shape, the first whose every class noun names something there ("bike": a bicycle
/// where there is one), as the grounder reads it.
fn best_parse(parser: &Parser, world: &GroundingWorld, text: &str) -> Option<ParseTree> {
    let trees: Vec<ParseTree> = parser
        .parse(text, &world.names())
        .trees
        .iter()
        .map(ParseTree::simplified)
        .collect();
    let shape = trees.first()?.bracketed();
    let in_world = |t: &ParseTree| {
        t.leaves()
            .iter()
            .filter(|l| matches!(l.label.as_str(), "NN" | "NNS"))
            .filter_map(|l| l.word.as_ref().map(|(_, sense)| sense.as_str()))
            .filter(|sense| is_class_noun(sense))
            .all(|sense| world.things.iter().any(|t| t.class == sense))
    };
    let first = trees.first().cloned();
    trees
        .into_iter()
        .filter(|t| t.bracketed() == shape)
        .find(in_world)
        .or(first)
}

enum Outcome {
    Done {
        phrases: Vec<Vec<Symbol>>,
        corrected: BTreeSet<usize>,
    },
    Skip,
    Quit,
}

/// The world as a table: each thing's id, class, colour, and where it is from the robot.
fn show_world(world: &GroundingWorld, prompt: &mut impl Write) -> std::io::Result<()> {
    writeln!(
        prompt,
        "  The robot is at the origin facing +x; left is +y."
    )?;
    for (i, t) in world.things.iter().enumerate() {
        let at = world.local(i);
        let side = match at.y {
            y if y > 0.1 => format!("{y:.1} m left"),
            y if y < -0.1 => format!("{:.1} m right", -y),
            _ => "straight ahead".into(),
        };
        writeln!(
            prompt,
            "  {:<14} {:<14} {:<8} {:>5.1} m ahead, {side}, {:.1} m away",
            t.id,
            t.class,
            t.color.as_deref().unwrap_or(""),
            at.x,
            world.distance(i)
        )?;
    }
    Ok(())
}

fn show_phrases(
    nodes: &[&ParseTree],
    phrases: &[BTreeSet<Symbol>],
    prompt: &mut impl Write,
) -> std::io::Result<()> {
    for (k, (node, symbols)) in nodes.iter().zip(phrases).enumerate() {
        let shown: Vec<String> = symbols.iter().map(symbol_text).collect();
        writeln!(
            prompt,
            "  {k:>2} {:<6} {:<40} {}",
            node.label,
            format!("\"{}\"", words_of(node)),
            shown.join(", ")
        )?;
    }
    Ok(())
}

fn symbol_text(s: &Symbol) -> String {
    match s {
        Symbol::Object { id } => id.clone(),
        Symbol::Action {
            action,
            target,
            relation,
        } => format!(
            "{action:?}{}{}",
            relation.map(|r| format!(" {r:?}")).unwrap_or_default(),
            target
                .as_deref()
                .map(|t| format!(" → {t}"))
                .unwrap_or_default()
        ),
        Symbol::Ambiguous { action, class } => format!("{action:?} → which {class}?"),
        other => format!("{other:?}"),
    }
}

/// One instruction: the proposal, then the person's corrections until they accept.
fn annotate_one(
    world: &GroundingWorld,
    tree: &ParseTree,
    input: &mut impl BufRead,
    prompt: &mut impl Write,
) -> Result<Outcome, AnnotateError> {
    let mut phrases = phrase_symbols(&Interpreter::new(world), tree);
    let mut nodes = Vec::new();
    crate::model::loglinear::preorder(tree, &mut nodes);
    let mut corrected = BTreeSet::new();
    writeln!(prompt, "  Parse: {}", tree.bracketed())?;
    loop {
        show_phrases(&nodes, &phrases, prompt)?;
        write!(prompt, "Accept? {HELP}\n> ")?;
        prompt.flush()?;
        let mut line = String::new();
        if input.read_line(&mut line)? == 0 {
            return Ok(Outcome::Quit);
        }
        let reply = match read_reply(&line) {
            Ok(reply) => reply,
            Err(message) => {
                writeln!(prompt, "{message}")?;
                continue;
            }
        };
        let (k, change) = match reply {
            Reply::Accept => {
                return Ok(Outcome::Done {
                    phrases: phrases
                        .into_iter()
                        .map(|s| s.into_iter().collect())
                        .collect(),
                    corrected,
                });
            }
            Reply::Skip => return Ok(Outcome::Skip),
            Reply::Quit => return Ok(Outcome::Quit),
            Reply::Things(k, ids) => (k, Change::Things(ids)),
            Reply::Target(k, id) => (k, Change::Target(id)),
        };
        let Some(symbols) = phrases.get_mut(k) else {
            writeln!(
                prompt,
                "There is no phrase {k}: they are 0 to {}.",
                nodes.len().saturating_sub(1)
            )?;
            continue;
        };
        if let Err(message) = change.apply(world, symbols) {
            writeln!(prompt, "{message}")?;
            continue;
        }
        corrected.insert(k);
    }
}

enum Change {
    Things(Vec<String>),
    Target(String),
}

impl Change {
    fn apply(
        &self,
        world: &GroundingWorld,
        symbols: &mut BTreeSet<Symbol>,
    ) -> Result<(), ReplyError> {
        let known = |id: &str| {
            if world.things.iter().any(|t| t.id == id) {
                Ok(())
            } else {
                Err(ReplyError::NoSuchThing(id.to_string()))
            }
        };
        match self {
            Change::Things(ids) => {
                for id in ids {
                    known(id)?;
                }
                symbols.retain(|s| !matches!(s, Symbol::Object { .. }));
                symbols.extend(ids.iter().map(|id| Symbol::Object { id: id.clone() }));
            }
            Change::Target(id) => {
                known(id)?;
                let actions: Vec<Symbol> = symbols
                    .iter()
                    .filter_map(|s| match s {
                        Symbol::Action {
                            action, relation, ..
                        } => Some(Symbol::Action {
                            action: *action,
                            target: Some(id.clone()),
                            relation: *relation,
                        }),
                        Symbol::Ambiguous { action, .. } => Some(Symbol::Action {
                            action: *action,
                            target: Some(id.clone()),
                            relation: None,
                        }),
                        _ => None,
                    })
                    .collect();
                if actions.is_empty() {
                    return Err(ReplyError::NoAction);
                }
                symbols.retain(|s| !matches!(s, Symbol::Action { .. } | Symbol::Ambiguous { .. }));
                symbols.extend(actions);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::corpus::format::CorpusObject;
    use crate::semantics::symbols::ActionKind;

    fn cone(id: &str, x: f64, y: f64) -> CorpusObject {
        CorpusObject {
            id: id.into(),
            class: "cone".into(),
            x,
            y,
            color: None,
            label: None,
            properties: Default::default(),
            subtype: None,
            category: None,
        }
    }

    fn worlds() -> Vec<CorpusWorld> {
        vec![CorpusWorld {
            world: 7,
            objects: vec![cone("cone-1", 6.0, 2.0), cone("cone-2", 6.0, -2.0)],
            robot: None,
            speaker: None,
        }]
    }

    fn written(text: &str) -> Written {
        Written {
            world: 7,
            text: text.into(),
            writer: Some("a".into()),
        }
    }

    fn session(
        said: &[Written],
        done: &[Annotated],
        typed: &str,
    ) -> (Session, Vec<Annotated>, String) {
        let parser = Parser::shipped().expect("grammar");
        let mut prompt = Vec::new();
        let mut out = Vec::new();
        let session = run(
            &parser,
            &worlds(),
            said,
            done,
            &mut typed.as_bytes(),
            &mut prompt,
            &mut out,
        )
        .expect("annotates");
        let lines = String::from_utf8(out).expect("utf-8");
        let annotated = lines
            .lines()
            .map(|l| serde_json::from_str(l).expect("an annotation line"))
            .collect();
        (
            session,
            annotated,
            String::from_utf8(prompt).expect("utf-8"),
        )
    }

    /// Accepted as proposed, nothing is marked corrected; a corrected target and phrase are
    /// what the output says, and which phrases were corrected is recorded.
    #[test]
    fn a_person_accepts_or_corrects_each_phrase_and_the_file_says_which() {
        let said = [written("go to the left cone"), written("go to the cone")];
        // The first as proposed; the second ("which cone?") corrected to the right cone:
        // a bad line, a phrase that is not there, and a thing that is not there first.
        let typed = "\nbanana\n9 cone-2\n0 target cone-9\n0 target cone-2\n4 cone-2\n\n";
        let (s, annotated, prompt) = session(&said, &[], typed);
        assert_eq!(
            s,
            Session {
                annotated: 2,
                with_corrections: 1,
                skipped: 0,
                already: 0
            }
        );
        assert_eq!(annotated[0].corrected, Vec::<usize>::new());
        assert_eq!(
            annotated[0].example.phrases[0],
            vec![Symbol::Action {
                action: ActionKind::Navigate,
                target: Some("cone-1".into()),
                relation: None
            }]
        );
        assert_eq!(annotated[1].corrected, vec![0, 4]);
        assert_eq!(
            annotated[1].example.phrases[0],
            vec![Symbol::Action {
                action: ActionKind::Navigate,
                target: Some("cone-2".into()),
                relation: None
            }]
        );
        let np = &annotated[1].example.phrases[4];
        assert!(
            np.contains(&Symbol::Object {
                id: "cone-2".into()
            }),
            "{np:?}"
        );
        assert!(
            !np.contains(&Symbol::Object {
                id: "cone-1".into()
            }),
            "{np:?}"
        );
        assert_eq!(annotated[1].writer.as_deref(), Some("a"));
        for message in [
            "\"banana\" is not a phrase number",
            "There is no phrase 9",
            "This world has no thing \"cone-9\"",
        ] {
            assert!(prompt.contains(message), "{message} in {prompt}");
        }
    }

    /// What an earlier session annotated is passed over; `q` stops with what is done kept;
    /// `s` skips; an instruction naming a world that is not there is an error naming it.
    #[test]
    fn a_session_resumes_skips_and_stops() {
        let said = [
            written("go to the left cone"),
            written("go to the right cone"),
            written("go to the cone"),
        ];
        let (_, first, _) = session(&said[..1], &[], "\n");
        let (s, rest, _) = session(&said, &first, "s\nq\n");
        assert_eq!(
            s,
            Session {
                annotated: 0,
                with_corrections: 0,
                skipped: 1,
                already: 1
            }
        );
        assert!(rest.is_empty());
        let (_, more, _) = session(&said, &first, "\n");
        assert_eq!(more.len(), 1);
        assert_eq!(more[0].example.id, first[0].example.id + 1, "ids go on");
        let parser = Parser::shipped().expect("grammar");
        let bad = Written {
            world: 99,
            ..written("go to the cone")
        };
        let err = run(
            &parser,
            &worlds(),
            &[bad],
            &[],
            &mut "".as_bytes(),
            &mut Vec::new(),
            &mut Vec::new(),
        )
        .expect_err("no world 99");
        assert!(err.to_string().contains("world 99"), "{err}");
    }
}
