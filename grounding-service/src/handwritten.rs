//! The hand-written test set (`data/handwritten.toml`): instructions as operators type them,
//! each with the grounding it should get, checked through the `ground` command's output.

use std::path::Path;

use serde::Deserialize;
use serde_json::Value;
use sim_fleet::Scenario;

use crate::ground_cli::ground_utterances;
use crate::grounder::{ParseGrounder, Reader};
use crate::parse::Parser;

pub const DEFAULT_SET: &str = include_str!("../data/handwritten.toml");

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    pub scenario: String,
    #[serde(default)]
    pub robot: Option<String>,
    #[serde(default = "default_speaker")]
    pub speaker: String,
    pub say: Vec<String>,
    pub expect: String,
}

fn default_speaker() -> String {
    "operator".into()
}

#[derive(Debug, Deserialize)]
struct File {
    case: Vec<Case>,
}

#[derive(Debug, thiserror::Error)]
pub enum CheckError {
    #[error("hand-written set: {0}")]
    Format(String),
    #[error(transparent)]
    Scenario(#[from] sim_fleet::ScenarioError),
    #[error(transparent)]
    Ground(#[from] crate::ground_cli::GroundCliError),
}

/// One checked case: what was said last, what was expected, what came out.
#[derive(Debug, Clone, PartialEq)]
pub struct Checked {
    pub said: String,
    pub expected: String,
    pub got: String,
}

impl Checked {
    pub fn ok(&self) -> bool {
        self.expected == self.got
    }
}

pub fn parse(text: &str) -> Result<Vec<Case>, CheckError> {
    toml::from_str::<File>(text)
        .map(|f| f.case)
        .map_err(|e| CheckError::Format(e.to_string()))
}

/// Grounds every case with `parser` and `reader` against the scenarios in `scenarios`.
pub fn check(
    parser: &Parser,
    reader: &Reader,
    cases: &[Case],
    scenarios: &Path,
) -> Result<Vec<Checked>, CheckError> {
    let grounder = ParseGrounder::new(parser.clone(), reader.clone());
    let mut out = Vec::new();
    for case in cases {
        let scenario = Scenario::load(&scenarios.join(&case.scenario))?;
        let lines = ground_utterances(
            &grounder,
            &scenario,
            case.robot.as_deref(),
            &case.speaker,
            &case.say,
        )?;
        let got = lines.last().map(render).unwrap_or_default();
        out.push(Checked {
            said: case.say.last().cloned().unwrap_or_default(),
            expected: case.expect.clone(),
            got,
        });
    }
    Ok(out)
}

/// The compact form of one `ground` output line that `expect` is written in.
pub fn render(line: &Value) -> String {
    let text = |v: &Value| v.as_str().unwrap_or_default().to_string();
    match line["kind"].as_str() {
        Some("command") => {
            let actions: Vec<String> = line["actions"]
                .as_array()
                .map(|a| {
                    a.iter()
                        .map(|x| {
                            let mut parts = vec![text(&x["action"])];
                            if !x["target"].is_null() {
                                parts.push(text(&x["target"]));
                            }
                            if !x["relation"].is_null() {
                                parts.push(text(&x["relation"]));
                            }
                            for m in x["modifiers"].as_array().into_iter().flatten() {
                                parts.push(format!("+{}", text(m)));
                            }
                            parts.join(" ")
                        })
                        .collect()
                })
                .unwrap_or_default();
            let lead = match line["sequencing"].as_str() {
                Some("append") => "append: ",
                Some("replace") => "replace: ",
                _ => "",
            };
            format!("{lead}{}", actions.join("; "))
        }
        Some("fact") => line["facts"]
            .as_array()
            .and_then(|f| f.first())
            .map(|f| {
                let value = match &f["value"] {
                    Value::Bool(b) => b.to_string(),
                    v => text(v),
                };
                format!(
                    "fact {} {} {value}",
                    text(&f["object"]),
                    text(&f["property"])
                )
            })
            .unwrap_or_default(),
        Some("ambiguous") => {
            let mut ids: Vec<String> = line["ambiguity"]["candidates"]
                .as_array()
                .into_iter()
                .flatten()
                .map(text)
                .collect();
            ids.sort();
            format!("ambiguous {}", ids.join(","))
        }
        _ if line["text"].as_str().is_some_and(|t| {
            t.starts_with("I don't see")
                || t.starts_with("I don't know a")
                || t.starts_with("I can't see")
        }) && line["unknown_words"].as_array().is_some_and(Vec::is_empty)
            && line["parse"].is_string() =>
        {
            "no_referent".into()
        }
        _ => "not_understood".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ModelKind;

    #[test]
    fn at_least_nine_in_ten_hand_written_instructions_are_grounded_right() {
        let cases = parse(DEFAULT_SET).expect("the shipped set parses");
        assert!(cases.len() >= 100, "{} cases", cases.len());
        let scenarios = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
        for reader in [
            Reader::shipped(ModelKind::Adcg).expect("model"),
            Reader::shipped(ModelKind::Dcg).expect("model"),
            Reader::Rules,
        ] {
            let checked = check(
                &Parser::shipped().expect("grammar"),
                &reader,
                &cases,
                &scenarios,
            )
            .expect("checks");
            let right = checked.iter().filter(|c| c.ok()).count();
            let wrong: Vec<String> = checked
                .iter()
                .filter(|c| !c.ok())
                .map(|c| format!("{:?}: expected {:?}, got {:?}", c.said, c.expected, c.got))
                .collect();
            assert!(
                right * 10 >= checked.len() * 9,
                "{}: {right}/{} right; wrong:\n{}",
                reader.name(),
                checked.len(),
                wrong.join("\n")
            );
        }
    }
}
