//! Learning from the dialogue (issue 22): a phrase the learned model cannot read is asked
//! about; the operator's answer is recorded at the site as an annotated example; a model
//! retrained with it grounds the same phrase without a question.
//!
//! To keep the test to seconds, the retrained models learn from the first part of the shipped
//! corpus rather than all of it, once with the answers and once without: the one without
//! still asks, so what the answers added is what changed.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use grounding_service::corpus::dialogue::fold_in;
use grounding_service::corpus::format::{read_dir, shipped_dir};
use grounding_service::ground_cli::ground_utterances;
use grounding_service::model::{ModelKind, train};
use grounding_service::parse::Parser;
use grounding_service::semantics::symbols::Symbol;
use grounding_service::site::Site;
use grounding_service::{ParseGrounder, Reader};
use scenario::Scenario;
use serde_json::Value;

/// Corpus instructions the retrained models learn from beside the answer.
const CORPUS_PART: usize = 300;

fn scenario() -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/two-cones.toml");
    Scenario::load(&path).unwrap()
}

fn ground(grounder: &ParseGrounder, said: &[&str]) -> Vec<Value> {
    let said: Vec<String> = said.iter().map(|s| s.to_string()).collect();
    ground_utterances(grounder, &scenario(), None, "operator", &said).unwrap()
}

fn site_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("fleet-site-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// An ADCG trained on the corpus's first part and, if given, the site's examples.
fn retrained(parser: &Parser, site: Option<&Site>) -> Reader {
    let (mut worlds, mut examples) = read_dir(&shipped_dir()).unwrap();
    examples.truncate(CORPUS_PART);
    if let Some(site) = site {
        fold_in(&mut worlds, &mut examples, &site.examples().unwrap());
    }
    let all: Vec<_> = examples.iter().collect();
    let (model, _) = train(ModelKind::Adcg, parser, &worlds, &all, 1).unwrap();
    Reader::Learned(std::sync::Arc::new(model))
}

#[test]
fn a_phrase_asked_about_once_is_grounded_without_a_question_after_retraining() {
    let parser = Parser::shipped().unwrap();
    let dir = site_dir("closer");
    let site = Site::open(&dir).unwrap();
    // Two cones: cone-2 is the nearer (7 m), and the right one. No corpus instruction says
    // "closer", so the shipped model never learned it.
    let asking = ParseGrounder::new(parser.clone(), site.reader(ModelKind::Adcg).unwrap())
        .with_dialogue_log(site.dialogue_log().unwrap());
    let out = ground(&asking, &["go to the closer cone", "the right one"]);
    assert_eq!(out[0]["kind"], "ambiguous", "{}", out[0]);
    let question = out[0]["ambiguity"]["question"].as_str().unwrap();
    assert!(question.contains("\"closer\""), "{question}");
    assert_eq!(out[1]["kind"], "command", "{}", out[1]);
    assert_eq!(out[1]["actions"][0]["target"], "cone-2");

    // The answer is one annotated example: the command on the cone the operator chose.
    let learned = site.examples().unwrap();
    assert_eq!(learned.len(), 1);
    assert_eq!(learned[0].example.text, "go to the closer cone");
    assert_eq!(learned[0].answer, "the right one");
    let Some(Symbol::Action { target, .. }) = learned[0].example.phrases[0].first() else {
        panic!("{:?}", learned[0].example.phrases[0]);
    };
    let chosen = learned[0]
        .world
        .objects
        .iter()
        .find(|o| Some(&o.id) == target.as_ref())
        .expect("the target is in the example's world");
    assert_eq!(
        (chosen.x, chosen.y),
        (7.0, -1.2),
        "cone-2, in the robot's frame"
    );
    // "go to the cone" is ambiguous in itself: its answer is no example of what words mean.
    let answered = ground(&asking, &["go to the cone", "the left one"]);
    assert_eq!(answered[1]["actions"][0]["target"], "cone-1");
    assert_eq!(site.examples().unwrap().len(), 1);
    // A second answer to the question about "closer" adds a second example.
    ground(&asking, &["go to the closer cone", "the right one"]);
    assert_eq!(site.examples().unwrap().len(), 2);

    let without = ParseGrounder::new(parser.clone(), retrained(&parser, None));
    let still = ground(&without, &["go to the closer cone"]);
    assert_eq!(
        still[0]["kind"], "ambiguous",
        "without the answer: {}",
        still[0]
    );

    let with = ParseGrounder::new(parser.clone(), retrained(&parser, Some(&site)));
    let now = ground(&with, &["go to the closer cone"]);
    assert_eq!(now[0]["kind"], "command", "after retraining: {}", now[0]);
    assert_eq!(now[0]["actions"][0]["target"], "cone-2");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A site's file with a bad line names the line; a site with no file has no examples and
/// grounds with the shipped model.
#[test]
fn a_sites_bad_file_names_its_line() {
    let dir = site_dir("bad");
    let site = Site::open(&dir).unwrap();
    assert!(site.examples().unwrap().is_empty());
    assert!(matches!(
        site.reader(ModelKind::Adcg).unwrap(),
        Reader::Learned(_)
    ));
    std::fs::write(site.dialogue_path(), "{\"question\":\"q\"}\nnot json\n").unwrap();
    let err = site.examples().unwrap_err().to_string();
    assert!(err.contains("dialogue.jsonl:1"), "{err}");
    std::fs::write(site.model_path(ModelKind::Adcg), b"garbage").unwrap();
    let err = site
        .reader(ModelKind::Adcg)
        .err()
        .expect("a bad model file")
        .to_string();
    assert!(err.contains("adcg.model"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
