//! `docs/reports/experiments.md` from the runs: per experiment its transcript and each stage's
//! timings beside what the paper reports.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::time::{Duration, Instant};

use fleet_net::timing::{Stage, Timing};

use super::Run;

/// The stages of one run, each as a sentence of numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct StageTimes {
    pub grounding: String,
    pub generation: String,
    pub planning: String,
    pub execution: String,
}

/// The whole report.
pub fn markdown(runs: &[Run], speed: f64) -> String {
    let mut md = String::new();
    let when = humantime::format_rfc3339_seconds(std::time::SystemTime::now());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let profile = if cfg!(debug_assertions) {
        "debug"
    } else {
        "release"
    };
    let _ = writeln!(md, "# The paper's experiments, run\n");
    let _ = writeln!(
        md,
        "Produced by `cargo run --release -p operator-hub -- experiments --report docs/reports/experiments.md` \
         ({when}, {cores} cores, {profile} build, simulator at {speed}× real time). Each experiment \
         runs on a fresh fleet in one process (hub, world model, grounding, simulator, one agent \
         per robot, each on its own Zenoh session through the hub's router), its script played \
         line by line as `operator-hub demo --scenario FILE < SCRIPT` plays it. The acceptance \
         tests (`tests/tests/acceptance.rs`) run the same scripts across separate processes and \
         check the outcomes against the simulator's ground truth.\n"
    );
    let _ = writeln!(
        md,
        "What is timed: **grounding**, the grounding service's inference for an utterance (parse, \
         DCG/ADCG, referents), without the question's phrase search; **generation**, the \
         phrases of a disambiguation question (inverse semantics with the learned model), a \
         correction sentence, a scene description; **planning**, the robot's mission planning \
         when it takes a command (the PA-BT tree) and each path search (ARA* on the motion \
         lattice); **execution**, from the hub's dispatch of a command to the robot's final \
         report, as the operator sees it. Services report their steps as `timing` tracing \
         events (`RUST_LOG=timing=debug` shows them in any log). The paper times grounding and \
         generation only (§5.2), on its own hardware and corpus; its generation was a full \
         inverse-semantics search of 551 phrases.\n"
    );
    let _ = writeln!(
        md,
        "| experiment | paper | script | grounding | generation | planning | execution |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for run in runs {
        let t = stage_times(run);
        let _ = writeln!(
            md,
            "| [{}](#{}) | {} | {} | {} | {} | {} | {} |",
            run.experiment.title,
            run.experiment.id,
            run.experiment.section,
            if run.ok { "ok" } else { "**failed**" },
            t.grounding,
            t.generation,
            t.planning,
            t.execution
        );
    }
    for run in runs {
        let e = &run.experiment;
        let t = stage_times(run);
        let _ = writeln!(
            md,
            "\n<a id=\"{}\"></a>\n## {} ({})\n",
            e.id, e.title, e.section
        );
        let _ = writeln!(
            md,
            "Scene `scenarios/{}`, script `scenarios/{}`: {}.\n",
            e.scenario.display(),
            e.script.display(),
            if run.ok {
                "every line went as the script wants"
            } else {
                "**a line did not go as the script wants**"
            }
        );
        let _ = writeln!(md, "```text");
        for line in &run.transcript {
            let _ = writeln!(md, "[{:6.1} s] {}", since(run.started, line.at), line.text);
        }
        let _ = writeln!(md, "```\n");
        let paper = |p: &Option<String>| p.clone().unwrap_or_else(|| "not reported".into());
        let _ = writeln!(md, "| stage | this run | the paper |");
        let _ = writeln!(md, "|---|---|---|");
        for (stage, ours, theirs) in [
            ("grounding", &t.grounding, &e.paper.grounding),
            ("generation", &t.generation, &e.paper.generation),
            ("planning", &t.planning, &e.paper.planning),
            ("execution", &t.execution, &e.paper.execution),
        ] {
            let _ = writeln!(md, "| {stage} | {ours} | {} |", paper(theirs));
        }
    }
    md
}

fn since(start: Instant, at: Instant) -> f64 {
    at.saturating_duration_since(start).as_secs_f64()
}

/// Each stage's timings of a run, in words.
pub fn stage_times(run: &Run) -> StageTimes {
    let of = |stage: Stage| -> Vec<&Timing> {
        run.timings.iter().filter(|t| t.stage == stage).collect()
    };
    let questions: Vec<&Timing> = of(Stage::Generation)
        .into_iter()
        .filter(|t| t.what == "question")
        .collect();
    // A grounding's own time, without the question's phrase search made within it.
    let grounding: Vec<Duration> = of(Stage::Grounding)
        .iter()
        .map(|g| {
            let from = g.at.checked_sub(g.elapsed).unwrap_or(g.at);
            let asked: Duration = questions
                .iter()
                .filter(|q| (from..=g.at).contains(&q.at))
                .map(|q| q.elapsed)
                .sum();
            g.elapsed.saturating_sub(asked)
        })
        .collect();
    StageTimes {
        grounding: counted("utterance", "utterances", &grounding),
        generation: by_what(&of(Stage::Generation)),
        planning: by_what(&of(Stage::Planning)),
        execution: executions(run),
    }
}

/// "3 paths: mean 12 ms, max 31 ms; 1 mission: 0.20 ms", kinds in order of first use.
fn by_what(timings: &[&Timing]) -> String {
    let mut kinds: Vec<&str> = Vec::new();
    let mut of: BTreeMap<&str, Vec<Duration>> = BTreeMap::new();
    for t in timings {
        if !kinds.contains(&t.what.as_str()) {
            kinds.push(&t.what);
        }
        of.entry(&t.what).or_default().push(t.elapsed);
    }
    if kinds.is_empty() {
        return "—".into();
    }
    kinds
        .iter()
        .map(|k| {
            let plural = match *k {
                "mission" => "missions".to_string(),
                "path" => "paths".to_string(),
                "question" => "questions".to_string(),
                "correction" => "corrections".to_string(),
                other => format!("{other}s"),
            };
            counted(k, &plural, &of[k])
        })
        .collect::<Vec<_>>()
        .join("; ")
}

fn counted(one: &str, many: &str, times: &[Duration]) -> String {
    match times {
        [] => "—".into(),
        [only] => format!("1 {one}: {}", human(*only)),
        _ => {
            let total: Duration = times.iter().sum();
            let mean = total / times.len() as u32;
            let max = times.iter().max().copied().unwrap_or_default();
            format!(
                "{} {many}: mean {}, max {}",
                times.len(),
                human(mean),
                human(max)
            )
        }
    }
}

/// From each command's dispatch ("husky (understood): …") to its robot's final word
/// ("husky: … [succeeded]"), within each exchange, in the order they ended.
fn executions(run: &Run) -> String {
    let mut open: BTreeMap<usize, (Instant, &str)> = BTreeMap::new();
    let mut done = Vec::new();
    for line in &run.transcript {
        let Some(exchange) = line.exchange else {
            continue;
        };
        if let Some((_, summary)) = line.text.split_once(" (understood): ") {
            open.insert(exchange, (line.at, summary));
            continue;
        }
        let Some((_, status)) = line
            .text
            .strip_suffix(']')
            .and_then(|r| r.rsplit_once(" ["))
        else {
            continue;
        };
        if let Some((sent, summary)) = open.remove(&exchange) {
            done.push(format!(
                "{summary}: {} ({status})",
                human(line.at.saturating_duration_since(sent))
            ));
        }
    }
    if done.is_empty() {
        "—".into()
    } else {
        done.join("; ")
    }
}

/// A duration as people read it: "40 µs", "0.35 ms", "2.50 ms", "12 ms", "3.2 s".
pub fn human(d: Duration) -> String {
    let ms = d.as_secs_f64() * 1000.0;
    if ms < 0.1 {
        format!("{:.0} µs", ms * 1000.0)
    } else if ms < 10.0 {
        format!("{ms:.2} ms")
    } else if ms < 1000.0 {
        format!("{ms:.0} ms")
    } else {
        format!("{:.1} s", ms / 1000.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiments::{Experiment, PaperTimes};

    fn run(transcript: &[(u64, Option<usize>, &str)], timings: Vec<Timing>) -> Run {
        let start = Instant::now();
        Run {
            experiment: Experiment {
                id: "x".into(),
                title: "X".into(),
                section: "§0".into(),
                scenario: "one-cone.toml".into(),
                script: "scripts/x.txt".into(),
                paper: PaperTimes::default(),
            },
            transcript: transcript
                .iter()
                .map(|(ms, exchange, text)| crate::transcript::Line {
                    at: start + Duration::from_millis(*ms),
                    exchange: *exchange,
                    text: text.to_string(),
                })
                .collect(),
            started: start,
            timings,
            ok: true,
        }
    }

    fn timing(stage: Stage, what: &str, at: Instant, ms: u64) -> Timing {
        Timing {
            stage,
            what: what.into(),
            elapsed: Duration::from_millis(ms),
            at,
        }
    }

    #[test]
    fn stages_are_summed_up_per_kind_and_grounding_leaves_out_the_question() {
        let t0 = Instant::now() + Duration::from_secs(1);
        let r = run(
            &[
                (0, None, "> husky, go to waypoint alpha &"),
                (
                    100,
                    Some(0),
                    "husky (understood): navigate to waypoint alpha",
                ),
                (
                    100,
                    Some(0),
                    "husky: On it: I will navigate to waypoint alpha.",
                ),
                (150, Some(1), "husky (understood): carry on covertly"),
                (
                    1150,
                    Some(1),
                    "husky: I will carry on covertly. [succeeded]",
                ),
                (
                    6100,
                    Some(0),
                    "husky: I reached waypoint alpha. [succeeded]",
                ),
            ],
            vec![
                timing(Stage::Generation, "question", t0, 30),
                timing(
                    Stage::Grounding,
                    "drive to the cone",
                    t0 + Duration::from_millis(1),
                    40,
                ),
                timing(Stage::Planning, "path", t0, 10),
                timing(Stage::Planning, "path", t0, 30),
                timing(Stage::Planning, "mission", t0, 1),
            ],
        );
        let t = stage_times(&r);
        assert_eq!(t.grounding, "1 utterance: 10 ms");
        assert_eq!(t.generation, "1 question: 30 ms");
        assert_eq!(
            t.planning,
            "2 paths: mean 20 ms, max 30 ms; 1 mission: 1.00 ms"
        );
        assert_eq!(
            t.execution,
            "carry on covertly: 1.0 s (succeeded); navigate to waypoint alpha: 6.0 s (succeeded)"
        );
    }
}
