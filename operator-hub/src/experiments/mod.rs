//! `operator-hub experiments`: the paper's experiments (issue 12) played one after another,
//! each on a fresh fleet in this process, as `demo` plays a script; what each said, how long
//! each stage took (the services' [`fleet_net::timing`] events) and, with `--report`,
//! `docs/reports/experiments.md` with the paper's numbers beside them ([`report`]).
//!
//! The list is data: `scenarios/experiments.toml` names each experiment's scene and script
//! and what the paper reports for it.

pub mod report;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::Context;
use fleet_net::timing::{Collector, Timing};
use fleet_net::{NetArgs, Shutdown};
use scenario::Scenario;
use schemas::world::{WorldQuery, WorldSnapshot};
use serde::Deserialize;

use crate::console::SayOptions;
use crate::player::{Fleet, Flow, Player};
use crate::transcript::{Line, Out};
use crate::web::WebArgs;

/// The experiments file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentList {
    #[serde(rename = "experiment")]
    pub experiments: Vec<Experiment>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Experiment {
    pub id: String,
    pub title: String,
    /// Where in the paper.
    pub section: String,
    /// Scene and script, relative to the experiments file.
    pub scenario: PathBuf,
    pub script: PathBuf,
    /// What the paper reports, per stage, in its words.
    #[serde(default)]
    pub paper: PaperTimes,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperTimes {
    pub grounding: Option<String>,
    pub generation: Option<String>,
    pub planning: Option<String>,
    pub execution: Option<String>,
}

impl ExperimentList {
    /// Reads the list; a bad file names its line and field.
    pub fn load(path: &Path) -> anyhow::Result<ExperimentList> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
    }
}

/// What `experiments` runs.
pub struct ExperimentsOptions {
    pub net: NetArgs,
    pub list: PathBuf,
    /// Only these ids (all when empty).
    pub only: Vec<String>,
    /// Simulated seconds per wall-clock second.
    pub speed: f64,
    pub say: SayOptions,
    pub report: Option<PathBuf>,
    /// Where this process's stage timings arrive.
    pub timings: Collector,
}

/// One experiment as it ran.
pub struct Run {
    pub experiment: Experiment,
    /// The transcript, as `demo` prints it, each line with when it came.
    pub transcript: Vec<Line>,
    /// When the script's first line was played.
    pub started: Instant,
    pub timings: Vec<Timing>,
    /// Whether every line went as a script wants.
    pub ok: bool,
}

/// Runs the selected experiments in order; writes the report if asked. Exit code 0 when
/// every script went as it should.
pub async fn run(options: ExperimentsOptions) -> anyhow::Result<i32> {
    let list = ExperimentList::load(&options.list)?;
    let base = options.list.parent().unwrap_or(Path::new("."));
    let unknown: Vec<&String> = options
        .only
        .iter()
        .filter(|id| !list.experiments.iter().any(|e| &e.id == *id))
        .collect();
    if !unknown.is_empty() {
        let ids: Vec<&str> = list.experiments.iter().map(|e| e.id.as_str()).collect();
        anyhow::bail!(
            "no experiment {unknown:?} in {} (there are: {})",
            options.list.display(),
            ids.join(", ")
        );
    }
    let mut runs = Vec::new();
    for experiment in list.experiments {
        if !options.only.is_empty() && !options.only.contains(&experiment.id) {
            continue;
        }
        println!(
            "== {} ({}): {}",
            experiment.id, experiment.section, experiment.title
        );
        let run = run_one(&options, base, experiment).await?;
        for line in &run.transcript {
            println!("{}", line.text);
        }
        println!("{}\n", if run.ok { "ok" } else { "FAILED" });
        runs.push(run);
    }
    if let Some(path) = &options.report {
        let text = report::markdown(&runs, options.speed);
        std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
        println!("Wrote {}.", path.display());
    }
    Ok(if runs.iter().all(|r| r.ok) { 0 } else { 1 })
}

async fn run_one(
    options: &ExperimentsOptions,
    base: &Path,
    experiment: Experiment,
) -> anyhow::Result<Run> {
    let scenario = Scenario::load(&base.join(&experiment.scenario))?;
    let script_path = base.join(&experiment.script);
    let script = std::fs::read_to_string(&script_path)
        .with_context(|| format!("reading {}", script_path.display()))?;
    // A fleet of its own on a free port, so nothing of the last experiment (or of a hub
    // running on this machine) is heard.
    let mut net = options.net.clone();
    net.fleet = format!("experiment-{}-{}", experiment.id, std::process::id());
    net.listen = vec!["tcp/127.0.0.1:0".into()];
    let web = WebArgs {
        web: None,
        no_web: true,
        users: None,
        allow_origin: Vec::new(),
    };
    let shutdown = Shutdown::new();
    let mut fleet = Fleet::start(&net, &scenario, options.speed, None, &web, shutdown).await?;
    fleet.ready().await?;
    settle(&fleet).await;
    options.timings.drain();
    let mut out = Out::capture();
    let mut player = Player::new(options.say.clone(), true);
    let started = Instant::now();
    for line in script.lines() {
        if player.play(&mut fleet, line, &mut out).await == Flow::Quit {
            break;
        }
    }
    let ok = player.finish(&mut out).await;
    let timings = options.timings.drain();
    fleet.stop(Duration::from_secs(3)).await;
    Ok(Run {
        experiment,
        transcript: out.lines(),
        started,
        timings,
        ok,
    })
}

/// Waits (up to 10 s) until the world model stops learning new objects from the robots'
/// cameras: the scene is seen before it is spoken of.
async fn settle(fleet: &Fleet) {
    let deadline = Instant::now() + Duration::from_secs(10);
    let (mut last, mut same) = (0, 0);
    while Instant::now() < deadline && same < 3 {
        let count = fleet_net::wire::get::<_, WorldSnapshot>(
            &fleet.session,
            &fleet.keys.world_query(),
            &WorldQuery::All,
            Duration::from_secs(2),
        )
        .await
        .map_or(0, |w| w.objects.len());
        same = if count == last { same + 1 } else { 0 };
        last = count;
        tokio::time::sleep(Duration::from_millis(400)).await;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_list_names_files_that_exist() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
        let list = ExperimentList::load(&dir.join("experiments.toml")).expect("list");
        assert!(list.experiments.len() >= 9);
        for e in &list.experiments {
            Scenario::load(&dir.join(&e.scenario)).expect("scenario");
            let script = std::fs::read_to_string(dir.join(&e.script)).expect("script");
            crate::script::parse(&script).expect("script parses");
        }
    }

    #[test]
    fn a_bad_list_names_the_line() {
        let dir = std::env::temp_dir().join(format!("experiments-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("bad.toml");
        std::fs::write(&path, "[[experiment]]\nid = \"x\"\ntitel = \"typo\"\n").expect("write");
        let e = ExperimentList::load(&path)
            .expect_err("unknown field")
            .to_string();
        assert!(e.contains("line 3") && e.contains("titel"), "{e}");
    }
}
