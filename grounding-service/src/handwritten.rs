//! The hand-written test sets: `data/handwritten.toml` (instructions as operators type them)
//! and `data/operators.toml` (commands written as operators write them, by category, before
//! the grammar that reads them), and `data/constructs.toml` (a case or two per construct, all
//! required right), each case with the grounding it should get, checked through the `ground`
//! command's output.

use std::path::Path;

use scenario::Scenario;
use serde::Deserialize;
use serde_json::Value;

use crate::ground_cli::ground_utterances;
use crate::grounder::{ParseGrounder, Reader};
use crate::parse::Parser;

pub const DEFAULT_SET: &str = include_str!("../data/handwritten.toml");
/// The operators' test set, by category (issue 20).
pub const OPERATORS_SET: &str = include_str!("../data/operators.toml");
/// A case or two per construct grounding must understand; every one must be right.
pub const CONSTRUCTS_SET: &str = include_str!("../data/constructs.toml");

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// What the case tests ("negation", "typo", …); the set is reported by category.
    #[serde(default)]
    pub category: Option<String>,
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
    Scenario(#[from] scenario::ScenarioError),
    #[error(transparent)]
    Ground(#[from] crate::ground_cli::GroundCliError),
}

/// One checked case: what was said last, what was expected, what came out.
#[derive(Debug, Clone, PartialEq)]
pub struct Checked {
    pub category: Option<String>,
    pub said: String,
    pub expected: String,
    pub got: String,
    /// With a learned reader: why rules decided part of the case's utterances (empty: the
    /// model read every phrase). Always empty for the rules themselves.
    pub by_rules: Vec<String>,
}

impl Checked {
    pub fn ok(&self) -> bool {
        matches(&self.expected, &self.got)
    }
}

/// Whether `got` is what `expected` asks for: the same, but an answer need only contain the
/// text after "answer ~", and a place ("@x,y") be within 0.3 m.
pub fn matches(expected: &str, got: &str) -> bool {
    if let Some(text) = expected.strip_prefix("answer ~ ") {
        return got
            .strip_prefix("answer: ")
            .is_some_and(|g| g.to_lowercase().contains(&text.to_lowercase()));
    }
    let (expected, got) = (canonical_facts(expected), canonical_facts(got));
    let (e, g): (Vec<&str>, Vec<&str>) = (expected.split(' ').collect(), got.split(' ').collect());
    e.len() == g.len()
        && e.iter().zip(&g).all(|(a, b)| {
            a == b
                || match (place(a), place(b)) {
                    (Some(p), Some(q)) => (p.0 - q.0).hypot(p.1 - q.1) <= 0.3,
                    _ => false,
                }
        })
}

/// Facts as the world model keeps them: "fact x empty true" is "fact x full false".
fn canonical_facts(text: &str) -> String {
    static LEXICON: std::sync::OnceLock<crate::lexicon::Lexicon> = std::sync::OnceLock::new();
    let lexicon = LEXICON.get_or_init(crate::lexicon::Lexicon::shipped);
    text.split("; ")
        .map(|part| {
            let words: Vec<&str> = part.split(' ').collect();
            match words.as_slice() {
                ["fact", object, property, value @ ("true" | "false")] => {
                    let (p, holds) = lexicon.canonical(property, *value == "true");
                    format!("fact {object} {p} {holds}")
                }
                _ => part.to_string(),
            }
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// "@6.2,-1.2" → (6.2, -1.2); a trailing ";" of a sequence is allowed.
fn place(token: &str) -> Option<(f64, f64)> {
    let (x, y) = token
        .trim_end_matches(';')
        .strip_prefix('@')?
        .split_once(',')?;
    Some((x.parse().ok()?, y.parse().ok()?))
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
    // Counted from here, so an earlier reading in this process does not count.
    crate::model::reading::take_rule_reasons();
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
            category: case.category.clone(),
            said: case.say.last().cloned().unwrap_or_default(),
            expected: case.expect.clone(),
            got,
            by_rules: crate::model::reading::take_rule_reasons()
                .into_iter()
                .collect(),
        });
    }
    Ok(out)
}

/// One action as `expect` writes it: "navigate barrel-left behind +quickly avoid:cone-1",
/// "navigate @6.2,-1.2", "turn 180", "move -2.0".
fn render_action(x: &Value) -> String {
    let text = |v: &Value| v.as_str().unwrap_or_default().to_string();
    let action = text(&x["action"]);
    match action.as_str() {
        "turn" => return format!("turn {:.0}", x["degrees"].as_f64().unwrap_or(0.0)),
        "move" => return format!("move {:.1}", x["metres"].as_f64().unwrap_or(0.0)),
        _ => {}
    }
    let mut parts = vec![action];
    if !x["target"].is_null() {
        parts.push(text(&x["target"]));
    } else if let Some([px, py]) = x["place"].as_array().map(Vec::as_slice) {
        parts.push(format!(
            "@{:.1},{:.1}",
            px.as_f64().unwrap_or(0.0),
            py.as_f64().unwrap_or(0.0)
        ));
    }
    if !x["relation"].is_null() {
        parts.push(text(&x["relation"]));
    }
    for m in x["modifiers"].as_array().into_iter().flatten() {
        parts.push(format!("+{}", text(m)));
    }
    if let Some(avoid) = x["avoid"].as_array() {
        let mut ids: Vec<String> = avoid.iter().map(text).collect();
        ids.sort();
        parts.push(format!("avoid:{}", ids.join(",")));
    }
    parts.join(" ")
}

/// The compact form of one `ground` output line that `expect` is written in.
pub fn render(line: &Value) -> String {
    let text = |v: &Value| v.as_str().unwrap_or_default().to_string();
    match line["kind"].as_str() {
        Some("command") => {
            let actions: Vec<String> = line["actions"]
                .as_array()
                .map(|a| a.iter().map(render_action).collect())
                .unwrap_or_default();
            let lead = match line["sequencing"].as_str() {
                Some("append") => "append: ",
                Some("replace") => "replace: ",
                _ => "",
            };
            format!("{lead}{}", actions.join("; "))
        }
        Some("negated") => {
            // "refrain push barrel-a,barrel-b": what is not done, on what.
            let actions = line["actions"].as_array().cloned().unwrap_or_default();
            let Some(first) = actions.first() else {
                return "refrain".into();
            };
            let mut targets: Vec<String> = actions
                .iter()
                .filter(|a| !a["target"].is_null())
                .map(|a| text(&a["target"]))
                .collect();
            targets.sort();
            targets.dedup();
            let mut parts = vec!["refrain".to_string(), text(&first["action"])];
            if !targets.is_empty() {
                parts.push(targets.join(","));
            }
            if !first["relation"].is_null() {
                parts.push(text(&first["relation"]));
            }
            parts.join(" ")
        }
        Some("answer") => format!("answer: {}", text(&line["text"])),
        Some("confirm") => {
            let pairs: Vec<String> = line["corrections"]
                .as_array()
                .into_iter()
                .flatten()
                .map(|c| format!("{}->{}", text(&c["typed"]), text(&c["read"])))
                .collect();
            format!("confirm {}", pairs.join(","))
        }
        Some("dismissed") => "dismissed".into(),
        Some("fact") => {
            let facts: Vec<String> = line["facts"]
                .as_array()
                .into_iter()
                .flatten()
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
                .collect();
            facts.join("; ")
        }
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
                || t.starts_with("I see only")
                || t.starts_with("Which way")
                || t.starts_with("How far")
                || t.starts_with("I don't know where")
                || t.starts_with("None of those")
        }) && line["unknown_words"].as_array().is_some_and(Vec::is_empty) =>
        {
            "no_referent".into()
        }
        _ => {
            let unknown: Vec<String> = line["unknown_words"]
                .as_array()
                .into_iter()
                .flatten()
                .map(text)
                .collect();
            if unknown.is_empty() {
                "not_understood".into()
            } else {
                format!("not_understood {}", unknown.join(","))
            }
        }
    }
}

/// What every report says about reading it: the rules the answers follow.
const READING_NOTES: &str = "
## How the answers are judged

Each case grounds its utterances in turn against its scene's ground truth, sharing the dialogue
context the hub keeps per operator, and checks the last answer. The rules it is held to:

- **Nothing moves on a word not understood.** An utterance with a word the lexicon lacks is
  answered `not_understood` naming the words; a word that looks mistyped is asked about
  (`confirm drvie->drive`: I don't know “drvie”. Did you mean “drive to the cone”?) and runs
  only on a yes. Only words that carry no meaning (please, thanks, okay, now, just, …) may be passed over;
  chat shorthand (u, ur, thx) is read as the word it stands for (the lexicon's `shorthand` table).
- **A negation is never dropped.** \"don't go to the cone\" is acknowledged and nothing moves
  (`refrain navigate cone-1`); the cone is then kept away from in the operator's next commands
  (`avoid:cone-1`) until they send the robot there themselves. \"avoid the barrels\" alone is
  acknowledged the same way. \"not the left one\", \"except\", \"that is not\" exclude.
- **Left, right and ordinals are from the robot's viewpoint**: \"the left barrel\" is the one
  furthest to the robot's left as it stands now; \"the second cone from the left\" counts from the
  robot's left. Questions the robot asks always name the side an ordinal counts from.
- **Questions are answered, never executed** (`answer ~ …` checks the words of the answer).
";

/// The report of a checked set: accuracy by category, then every wrong case.
pub fn markdown(
    set: &str,
    checked: &[Checked],
    command: &str,
    elapsed: std::time::Duration,
) -> String {
    let right = checked.iter().filter(|c| c.ok()).count();
    let mut out = format!(
        "# Language understanding: {set}\n\nGenerated by `{command}` ({} cases in {:.1} s).\n\n\
         | category | right | of | accuracy |\n|---|---|---|---|\n",
        checked.len(),
        elapsed.as_secs_f64()
    );
    for (category, ok, total) in by_category(checked) {
        out.push_str(&format!(
            "| {category} | {ok} | {total} | {:.0} % |\n",
            100.0 * ok as f64 / total.max(1) as f64
        ));
    }
    out.push_str(&format!(
        "| **all** | **{right}** | **{}** | **{:.1} %** |\n",
        checked.len(),
        100.0 * right as f64 / checked.len().max(1) as f64
    ));
    out.push_str(READING_NOTES);
    out.push_str(&rule_share(checked));
    let wrong: Vec<&Checked> = checked.iter().filter(|c| !c.ok()).collect();
    if !wrong.is_empty() {
        out.push_str("\n## Wrong\n\n| category | said | expected | got |\n|---|---|---|---|\n");
        for c in wrong {
            out.push_str(&format!(
                "| {} | {} | `{}` | `{}` |\n",
                c.category.as_deref().unwrap_or(""),
                c.said.replace('|', "\\|"),
                c.expected,
                c.got.replace('|', "\\|")
            ));
        }
    }
    out
}

/// What the learned model read and where rules still decided, with the count of cases per
/// reason (a case may have several): empty for the rules' own run.
pub fn rule_share(checked: &[Checked]) -> String {
    let (learned, reasons) = model_share(checked);
    if reasons.is_empty() && learned == 0 {
        return String::new();
    }
    let mut out = format!(
        "\n## What the learned model reads\n\n{learned} of {} cases were read wholly by the model \
         (every phrase of every utterance grounded by its weights). In the others a rule decided \
         part of the meaning, for the reasons below (cases per reason; a case may have several):\n\n\
         | decided by a rule | cases |\n|---|---|\n",
        checked.len()
    );
    for (reason, n) in reasons {
        out.push_str(&format!("| {} | {n} |\n", reason.replace('|', "\\|")));
    }
    out
}

/// Cases read wholly by the model, and per reason a rule decided, how many cases.
pub fn model_share(checked: &[Checked]) -> (usize, Vec<(String, usize)>) {
    let mut reasons: std::collections::BTreeMap<&str, usize> = Default::default();
    for c in checked {
        for r in &c.by_rules {
            *reasons.entry(r).or_default() += 1;
        }
    }
    let mut reasons: Vec<(String, usize)> = reasons
        .into_iter()
        .map(|(r, n)| (r.to_string(), n))
        .collect();
    reasons.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
    let learned = checked.iter().filter(|c| c.by_rules.is_empty()).count();
    (learned, reasons)
}

/// Accuracy by category, in the set's order of first appearance: (category, right, total).
pub fn by_category(checked: &[Checked]) -> Vec<(String, usize, usize)> {
    let mut out: Vec<(String, usize, usize)> = Vec::new();
    for c in checked {
        let name = c.category.clone().unwrap_or_else(|| "uncategorised".into());
        let at = match out.iter().position(|(n, _, _)| *n == name) {
            Some(k) => k,
            None => {
                out.push((name, 0, 0));
                out.len() - 1
            }
        };
        out[at].2 += 1;
        if c.ok() {
            out[at].1 += 1;
        }
    }
    out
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

    /// What the rules decide is counted per case and named: a relative clause is theirs, a
    /// selector before the noun the model's, and the rules' own run counts nothing.
    #[test]
    fn what_the_rules_still_decide_is_named_per_case() {
        let cases = parse(
            "[[case]]\nscenario = \"field.toml\"\nsay = [\"go to the left barrel\"]\n\
             expect = \"navigate barrel-left\"\n\
             [[case]]\nscenario = \"field.toml\"\nsay = [\"go to the barrel that is on the left\"]\n\
             expect = \"navigate barrel-left\"\n\
             [[case]]\nscenario = \"field.toml\"\nsay = [\"go to the cone and then report\"]\n\
             expect = \"navigate cone-1; report\"\n\
             [[case]]\nscenario = \"field.toml\"\nsay = [\"go to the barrel next to the cone\"]\n\
             expect = \"navigate barrel-left\"\n\
             [[case]]\nscenario = \"field.toml\"\nsay = [\"drive to the cone in front of you\"]\n\
             expect = \"navigate cone-1\"\n\
             [[case]]\nscenario = \"field.toml\"\nsay = [\"report but first go to the cone\"]\n\
             expect = \"navigate cone-1; report\"\n\
             [[case]]\nscenario = \"three-cones.toml\"\nsay = [\"drive to the cone\", \"the second one\"]\n\
             expect = \"navigate cone-2\"\n\
             [[case]]\nscenario = \"two-cones.toml\"\nsay = [\"go to the cone that is not on the right\"]\n\
             expect = \"navigate cone-1\"\n",
        )
        .expect("parses");
        let checked = check_live(&cases);
        assert!(checked.iter().all(Checked::ok), "{checked:?}");
        let reasons: Vec<&[String]> = checked.iter().map(|c| c.by_rules.as_slice()).collect();
        assert_eq!(
            reasons,
            [
                &[][..],
                // A clause that only says where: read as "the barrel on the left".
                &[][..],
                // The syntax orders the clauses; the model reads "and then".
                &[][..],
                // A thing placed by a thing: the corpus says it, the model reads it.
                &[][..],
                // Placed by the robot: the corpus never does.
                &["the robot or the speaker as a landmark".to_string()][..],
                // "but first" as the model reads it puts the drive first.
                &[][..],
                // An answer: "one" is the candidates' class, compared among them.
                &[][..],
                // A clause with a negation is the rules'.
                &["a relative clause".to_string()][..],
            ]
        );
        let (learned, by_reason) = model_share(&checked);
        assert_eq!(learned, 6);
        assert_eq!(by_reason.len(), 2);
        let scenarios = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
        let rules = check(
            &Parser::shipped().expect("grammar"),
            &Reader::Rules,
            &cases,
            &scenarios,
        )
        .expect("checks");
        assert!(rules.iter().all(|c| c.by_rules.is_empty()), "{rules:?}");
    }

    /// `cases` checked in the shipped scenes with the model the fleet uses live.
    fn check_live(cases: &[Case]) -> Vec<Checked> {
        let scenarios = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
        check(
            &Parser::shipped().expect("grammar"),
            &Reader::shipped(ModelKind::Adcg).expect("model"),
            cases,
            &scenarios,
        )
        .expect("checks")
    }

    /// The bound docs/reports/language.md states: with the model the fleet uses, every category of
    /// the operators' set is at least 90 % right, and the set has 400 cases over 8 scenes.
    #[test]
    fn every_category_of_the_operators_set_is_nine_in_ten_right() {
        let cases = parse(OPERATORS_SET).expect("the shipped set parses");
        assert!(cases.len() >= 400, "{} cases", cases.len());
        let scenes: std::collections::HashSet<&str> =
            cases.iter().map(|c| c.scenario.as_str()).collect();
        assert!(scenes.len() >= 8, "{} scenes", scenes.len());
        let checked = check_live(&cases);
        let categories = by_category(&checked);
        assert!(categories.len() >= 12, "{categories:?}");
        let weak: Vec<String> = categories
            .iter()
            .filter(|(_, right, all)| right * 10 < all * 9)
            .map(|(name, right, all)| format!("{name}: {right}/{all}"))
            .collect();
        let wrong: Vec<String> = checked
            .iter()
            .filter(|c| !c.ok())
            .map(|c| format!("{:?}: expected {:?}, got {:?}", c.said, c.expected, c.got))
            .collect();
        assert!(weak.is_empty(), "{weak:?}; wrong:\n{}", wrong.join("\n"));
    }

    /// Each construct of issue 20's list by name, under the model the fleet uses live: one
    /// that stops working fails this test with its name.
    #[test]
    fn every_construct_is_understood_under_the_live_model() {
        let cases = parse(CONSTRUCTS_SET).expect("the shipped set parses");
        assert!(cases.len() >= 35, "{} cases", cases.len());
        let checked = check_live(&cases);
        let wrong: Vec<String> = checked
            .iter()
            .filter(|c| !c.ok())
            .map(|c| {
                format!(
                    "{}: {:?}: expected {:?}, got {:?}",
                    c.category.as_deref().unwrap_or("?"),
                    c.said,
                    c.expected,
                    c.got
                )
            })
            .collect();
        assert!(
            wrong.is_empty(),
            "constructs not understood:\n{}",
            wrong.join("\n")
        );
    }
}
