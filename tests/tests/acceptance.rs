//! The paper's experiments on the distributed system (issue 12): for each, the hub
//! (`operator-hub serve`), the simulator and one `robot-agent` per robot as separate
//! processes on loopback Zenoh; the experiment's script (`scenarios/scripts/`) played line by
//! line through `operator-hub say`, as an operator would; the outcome checked against the
//! simulator's ground truth and the replies.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::{Command, Output};
use std::time::Duration;

use anyhow::Context;
use fleet_net::wire;
use fleet_tests::*;
use operator_hub::script::{self, ScriptLine};
use schemas::common::Vec2;
use schemas::keys::Keys;
use schemas::sim::{GroundTruth, TruthQuery};
use schemas::world::{WorldQuery, WorldSnapshot};

/// One experiment at a time: each runs a hub, a simulator at twice real time and agents
/// that plan in real time; two at once on a two-core machine starve each other's planners
/// (a U-turn plan that takes 40 ms alone did not finish in time), which says nothing about
/// the system under test.
static ONE_AT_A_TIME: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

/// One experiment's fleet.
struct Experiment {
    _turn: tokio::sync::MutexGuard<'static, ()>,
    _procs: Vec<Proc>,
    /// The robots' agents by name: a script's `!join` adds one, `!leave` ends one.
    agents: std::sync::Mutex<std::collections::BTreeMap<String, Proc>>,
    scenario: scenario::Scenario,
    map: String,
    fleet: String,
    hub: String,
    keys: Keys,
    session: zenoh::Session,
}

/// What one line of a script got back.
struct Said {
    text: String,
    sent_at: std::time::Instant,
    /// When `say` ended: its mission's end, or its answer's.
    done_at: std::time::Instant,
    code: Option<i32>,
    /// The JSON objects `say --json` printed.
    replies: Vec<serde_json::Value>,
}

impl Said {
    fn from(text: &str, sent_at: std::time::Instant, out: Output) -> Said {
        let replies = String::from_utf8_lossy(&out.stdout)
            .lines()
            .filter_map(|l| serde_json::from_str(l).ok())
            .collect();
        Said {
            text: text.to_string(),
            sent_at,
            done_at: std::time::Instant::now(),
            code: out.status.code(),
            replies,
        }
    }

    /// The texts of its replies, in order.
    fn words(&self) -> Vec<String> {
        self.replies
            .iter()
            .filter_map(|r| r["text"].as_str().or(r["summary"].as_str()))
            .map(str::to_string)
            .collect()
    }

    fn last_word(&self) -> String {
        self.words().pop().unwrap_or_default()
    }
}

impl std::fmt::Debug for Said {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{:?} → exit {:?}: {:?}",
            self.text,
            self.code,
            self.words()
        )
    }
}

impl Experiment {
    async fn start(
        tag: &str,
        scenario_file: &str,
        robots: &[(&str, &str)],
    ) -> anyhow::Result<Experiment> {
        let turn = ONE_AT_A_TIME.lock().await;
        let fleet = unique_fleet(tag);
        let map = scenario(scenario_file);
        let map = map.to_str().context("scenario path")?.to_string();
        let (hub, ep) = start_hub_serving(&fleet, &["--map", &map, "--no-web"])?;
        let mut procs = vec![hub];
        // The simulator, then one agent per robot, in `robots`' order.
        let mut started = start_robots(&fleet, &ep, &map, robots)?.into_iter();
        procs.extend(started.next());
        let agents = robots
            .iter()
            .map(|(name, _)| name.to_string())
            .zip(started)
            .collect();
        let session = client(&ep).await?;
        let e = Experiment {
            _turn: turn,
            _procs: procs,
            agents: std::sync::Mutex::new(agents),
            scenario: scenario::Scenario::load(std::path::Path::new(&map))?,
            map,
            keys: Keys::new(fleet.clone()),
            fleet,
            hub: ep,
            session,
        };
        for (name, _) in robots {
            e.wait_on_roster(name)?;
        }
        Ok(e)
    }

    /// The robots on the hub's roster, as `operator-hub robots --json` lists them.
    fn roster(&self) -> Vec<String> {
        let Ok(out) = hub_cli(
            &self.fleet,
            &self.hub,
            &["robots", "--json"],
            Duration::from_secs(10),
        ) else {
            return vec![];
        };
        let roster: serde_json::Value =
            serde_json::from_slice(&out.stdout).unwrap_or(serde_json::Value::Null);
        let entries = roster["robots"].as_array().cloned().unwrap_or_default();
        entries
            .iter()
            .filter_map(|r| r["robot"].as_str().map(str::to_string))
            .collect()
    }

    fn wait_on_roster(&self, name: &str) -> anyhow::Result<()> {
        eventually(
            Duration::from_secs(30),
            &format!("{name} on the roster"),
            || self.roster().iter().any(|r| r == name).then_some(()),
        )
    }

    /// `!join NAME`: the agent of the scenario's robot `name` starts, as a process of its own,
    /// and is on the roster; then, as `demo` does, a moment for its camera's first frames.
    fn join(&self, name: &str) -> anyhow::Result<()> {
        let robot = self
            .scenario
            .robots
            .iter()
            .find(|r| r.name.get_ref() == name)
            .with_context(|| format!("{name} is not in {}", self.map))?;
        let platform = schemas::common::Platform::from(robot.platform).to_string();
        let agent = start_service(
            "robot-agent",
            &self.fleet,
            &self.hub,
            &["--name", name, "--platform", &platform],
        )?;
        self.agents.lock().unwrap().insert(name.to_string(), agent);
        self.wait_on_roster(name)?;
        std::thread::sleep(Duration::from_millis(1200));
        Ok(())
    }

    /// `!leave NAME`: the robot's agent is stopped (SIGTERM) and ends.
    fn leave(&self, name: &str) -> anyhow::Result<()> {
        let mut agent = self
            .agents
            .lock()
            .unwrap()
            .remove(name)
            .with_context(|| format!("{name} has no agent running"))?;
        agent.terminate(Duration::from_secs(10));
        Ok(())
    }

    /// Waits until the world model holds `count` objects of `object_type` (what the robots'
    /// cameras must have seen before the script can refer to them).
    async fn wait_for(&self, object_type: &str, count: usize) -> anyhow::Result<()> {
        wait_for_objects(
            &self.session,
            &self.keys,
            object_type,
            count,
            Duration::from_secs(30),
        )
        .await
    }

    fn say(&self, text: &str) -> anyhow::Result<Said> {
        let sent_at = std::time::Instant::now();
        let out = hub_cli(
            &self.fleet,
            &self.hub,
            &["say", "--json", text],
            Duration::from_secs(180),
        )?;
        Ok(Said::from(text, sent_at, out))
    }

    /// Plays `scenarios/scripts/NAME` as `operator-hub demo` would: each line after the last
    /// one's mission ended, `&` lines alongside; the exchanges in the order they were sent.
    fn play(&self, name: &str) -> anyhow::Result<Vec<Said>> {
        let path = workspace().join("scenarios/scripts").join(name);
        let text = std::fs::read_to_string(&path).with_context(|| path.display().to_string())?;
        let lines = script::parse(&text).map_err(|(n, e)| anyhow::anyhow!("{name}:{n}: {e}"))?;
        let mut said: Vec<Option<Said>> = Vec::new();
        let mut running = Vec::new();
        for line in lines {
            match line {
                ScriptLine::Say {
                    text,
                    background: false,
                } => said.push(Some(self.say(&text)?)),
                ScriptLine::Say {
                    text,
                    background: true,
                } => {
                    let mut cmd = Command::new(bin("operator-hub")?);
                    cmd.args(net_flags(&self.fleet, Some(&self.hub)))
                        .args(["say", "--json", &text])
                        .current_dir(workspace());
                    let index = said.len();
                    said.push(None);
                    running.push((
                        index,
                        text,
                        std::time::Instant::now(),
                        std::thread::spawn(move || {
                            run_bounded(cmd, Duration::from_secs(180))
                                .map(|out| (out, std::time::Instant::now()))
                        }),
                    ));
                }
                ScriptLine::Sleep(d) => std::thread::sleep(d),
                ScriptLine::Join(name) => self.join(&name)?,
                ScriptLine::Leave(name) => self.leave(&name)?,
                ScriptLine::Quit => break,
                ScriptLine::Skip => {}
            }
        }
        for (index, text, sent_at, thread) in running {
            let (out, done_at) = thread.join().map_err(|_| anyhow::anyhow!("say thread"))??;
            said[index] = Some(Said {
                done_at,
                ..Said::from(&text, sent_at, out)
            });
        }
        Ok(said.into_iter().flatten().collect())
    }

    /// The lines of every process's log that mention `needle`, for a failure's message.
    fn log_lines(&mut self, needle: &str) -> String {
        let mut out = String::new();
        let mut agents = self.agents.lock().unwrap();
        for p in self._procs.iter_mut().chain(agents.values_mut()) {
            for line in p.log().lines().filter(|l| l.contains(needle)) {
                out.push_str(&format!("{}: {line}\n", p.name));
            }
        }
        out
    }

    async fn truth(&self) -> anyhow::Result<GroundTruth> {
        Ok(wire::get(
            &self.session,
            &self.keys.sim_truth(),
            &TruthQuery,
            Duration::from_secs(5),
        )
        .await?)
    }

    /// Where `robot` truly is.
    async fn robot_at(&self, robot: &str) -> anyhow::Result<Vec2> {
        let truth = self.truth().await?;
        Ok(truth
            .robots
            .iter()
            .find(|r| r.name == robot)
            .context("robot in the truth")?
            .pose
            .position())
    }

    /// Where the object with scenario id `id` truly is.
    async fn object_at(&self, id: &str) -> anyhow::Result<Vec2> {
        let truth = self.truth().await?;
        Ok(truth
            .objects
            .iter()
            .find(|o| o.id == id)
            .context("object in the truth")?
            .pose
            .position())
    }
}

/// The simulator's ground truth four times a second while an experiment runs.
struct Trail {
    samples: std::sync::Arc<std::sync::Mutex<Vec<(std::time::Instant, GroundTruth)>>>,
    sampler: tokio::task::JoinHandle<()>,
}

impl Trail {
    fn start(e: &Experiment) -> Trail {
        let samples = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let (session, keys, into) = (e.session.clone(), e.keys.clone(), samples.clone());
        let sampler = tokio::spawn(async move {
            loop {
                if let Ok(truth) = wire::get::<_, GroundTruth>(
                    &session,
                    &keys.sim_truth(),
                    &TruthQuery,
                    Duration::from_secs(2),
                )
                .await
                {
                    into.lock()
                        .unwrap()
                        .push((std::time::Instant::now(), truth));
                }
                tokio::time::sleep(Duration::from_millis(250)).await;
            }
        });
        Trail { samples, sampler }
    }

    /// The last sample before `t`.
    fn before(&self, t: std::time::Instant) -> Option<GroundTruth> {
        self.samples
            .lock()
            .unwrap()
            .iter()
            .rfind(|(at, _)| *at < t)
            .map(|(_, truth)| truth.clone())
    }

    /// Where `robot` was in the last sample before `t`.
    fn robot_before(&self, robot: &str, t: std::time::Instant) -> Option<Vec2> {
        self.before(t).and_then(|truth| robot_in(&truth, robot))
    }

    /// Every sample between `from` and `to`, mapped by `f`.
    fn between<T>(
        &self,
        from: std::time::Instant,
        to: std::time::Instant,
        f: impl Fn(&GroundTruth) -> Option<T>,
    ) -> Vec<T> {
        self.samples
            .lock()
            .unwrap()
            .iter()
            .filter(|(at, _)| (from..to).contains(at))
            .filter_map(|(_, truth)| f(truth))
            .collect()
    }
}

impl Drop for Trail {
    fn drop(&mut self) {
        self.sampler.abort();
    }
}

fn robot_in(truth: &GroundTruth, robot: &str) -> Option<Vec2> {
    truth
        .robots
        .iter()
        .find(|r| r.name == robot)
        .map(|r| r.pose.position())
}

/// Checks a report against `truth` at the time it was made: it names each of `classes` (by
/// any of its words) that the robot's camera surely has in view and none it cannot have,
/// with the count ("two barrels") where the count is sure.
fn assert_report_matches_view(report: &str, truth: &GroundTruth, classes: &[(&str, &[&str])]) {
    for (class, words) in classes {
        let (surely, maybe) = (
            in_view(truth, "husky", class, 0.1),
            in_view(truth, "husky", class, -0.1),
        );
        let named = words.iter().any(|w| report.contains(w));
        assert!(
            surely == 0 || named,
            "{report:?} misses the {class} in view"
        );
        assert!(
            maybe > 0 || !named,
            "{report:?} names a {class} out of view"
        );
        if surely == 1 && maybe == 1 {
            assert!(
                !report.contains(&format!("{class}s")),
                "{report:?}: one {class}"
            );
        }
        if surely == 2 && maybe == 2 {
            assert!(report.contains(&format!("two {class}s")), "{report:?}: two");
        }
    }
}

/// How many objects of `class` the robot's camera (60°, 10 m) has in view in `truth`, with
/// `margin` radians and metres taken off (negative: added to) its field of view and range.
fn in_view(truth: &GroundTruth, robot: &str, class: &str, margin: f64) -> usize {
    let Some(pose) = truth
        .robots
        .iter()
        .find(|r| r.name == robot)
        .map(|r| r.pose)
    else {
        return 0;
    };
    let things = truth.objects.iter().chain(&truth.people);
    things
        .filter(|o| o.object_type == class)
        .filter(|o| {
            let local = pose.to_local(o.pose.position());
            local.x > 0.0
                && local.y.atan2(local.x).abs() < 30f64.to_radians() - margin
                && pose.position().distance(o.pose.position()) < 10.0 - margin * 10.0
        })
        .count()
}

/// §5.2, one cone: no question; the robot ends beside the cone.
#[tokio::test(flavor = "multi_thread")]
async fn disambiguation_with_one_cone_needs_no_question() -> anyhow::Result<()> {
    let e = Experiment::start("x52-1", "one-cone.toml", &[("husky", "husky")]).await?;
    e.wait_for("cone", 1).await?;
    let said = e.play("disambiguation-1.txt")?;
    assert_eq!(said[0].code, Some(0), "{said:?}");
    assert_eq!(said[0].last_word(), "I reached the cone.", "{said:?}");
    let cone = e.object_at("cone-1").await?;
    let husky = e.robot_at("husky").await?;
    assert!(
        husky.distance(cone) < 2.0,
        "husky at {husky:?}, the cone at {cone:?}"
    );
    Ok(())
}

/// §5.2, two cones: "Did you mean the left cone or the right cone?"; "the left one" sends
/// the robot to the left cone, in truth.
#[tokio::test(flavor = "multi_thread")]
async fn disambiguation_with_two_cones_asks_and_goes_to_the_answer() -> anyhow::Result<()> {
    let e = Experiment::start("x52-2", "two-cones.toml", &[("husky", "husky")]).await?;
    e.wait_for("cone", 2).await?;
    let said = e.play("disambiguation-2.txt")?;
    assert_eq!(said[0].code, Some(3), "a question: {said:?}");
    assert_eq!(
        said[0].last_word(),
        "Did you mean the left cone or the right cone?"
    );
    assert_eq!(said[1].code, Some(0), "{said:?}");
    assert_eq!(said[1].last_word(), "I reached the left cone.");
    let (left, right) = (e.object_at("cone-1").await?, e.object_at("cone-2").await?);
    let husky = e.robot_at("husky").await?;
    assert!(
        husky.distance(left) < 2.0 && husky.distance(left) < husky.distance(right),
        "husky at {husky:?}"
    );
    Ok(())
}

/// The language the fleet must not act on blindly, through the hub as an operator meets it:
/// a negated command is acknowledged and the robot stays where it is; a question about the
/// world is answered with nothing sent; a mistyped word is asked about, and the command runs
/// on "yes", to the other cone, keeping away from the one the operator ruled out.
#[tokio::test(flavor = "multi_thread")]
async fn a_negation_moves_nothing_a_question_is_answered_and_a_typo_is_asked_about()
-> anyhow::Result<()> {
    let e = Experiment::start("lang", "two-cones.toml", &[("husky", "husky")]).await?;
    e.wait_for("cone", 2).await?;
    let start = e.robot_at("husky").await?;
    // The script's lines one by one, to look at the robot before the command that moves it.
    let text = std::fs::read_to_string(workspace().join("scenarios/scripts/language.txt"))?;
    let lines: Vec<&str> = text
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .collect();
    assert_eq!(lines.len(), 4, "{lines:?}");
    let mut said = vec![e.say(lines[0])?, e.say(lines[1])?];
    assert_eq!(said[0].code, Some(0), "{said:?}");
    assert_eq!(said[0].replies[0]["type"], "acknowledged", "{said:?}");
    assert_eq!(said[0].last_word(), "OK, I won't go to the left cone.");
    assert_eq!(said[1].code, Some(0), "{said:?}");
    assert_eq!(said[1].replies[0]["type"], "answered", "{said:?}");
    assert!(said[1].last_word().contains("right cone"), "{said:?}");
    let moved = e.robot_at("husky").await?.distance(start);
    assert!(
        moved < 0.3,
        "moved {moved:.2} m on a negation and a question"
    );
    said.push(e.say(lines[2])?);
    said.push(e.say(lines[3])?);
    assert_eq!(said[2].code, Some(3), "{said:?}");
    assert!(said[2].last_word().contains("\"rigth\""), "{said:?}");
    assert_eq!(said[3].code, Some(0), "{said:?}");
    assert!(
        said[3]
            .words()
            .iter()
            .any(|w| w.contains("keeping away from the")),
        "{said:?}"
    );
    let (left, right) = (e.object_at("cone-1").await?, e.object_at("cone-2").await?);
    let husky = e.robot_at("husky").await?;
    assert!(
        husky.distance(right) < 2.0 && husky.distance(right) < husky.distance(left),
        "husky at {husky:?}"
    );
    Ok(())
}

/// §5.2, three cones: a question naming all three; "the right one" is the rightmost cone.
#[tokio::test(flavor = "multi_thread")]
async fn disambiguation_with_three_cones_asks_among_three() -> anyhow::Result<()> {
    let e = Experiment::start("x52-3", "three-cones.toml", &[("husky", "husky")]).await?;
    e.wait_for("cone", 3).await?;
    let said = e.play("disambiguation-3.txt")?;
    assert_eq!(said[0].code, Some(3), "a question: {said:?}");
    let question = &said[0].replies[0];
    assert_eq!(
        question["candidates"].as_array().map(Vec::len),
        Some(3),
        "{said:?}"
    );
    assert_eq!(said[1].code, Some(0), "{said:?}");
    let right = e.object_at("cone-3").await?;
    let husky = e.robot_at("husky").await?;
    for other in ["cone-1", "cone-2"] {
        let o = e.object_at(other).await?;
        assert!(
            husky.distance(right) < husky.distance(o),
            "husky at {husky:?} is nearer {other}"
        );
    }
    Ok(())
}

/// §5.4: both barrels declared full; pushing the leftmost corrects the operator before the
/// push is reported; "the full barrel" is then the other one, and its push corrects nothing.
#[tokio::test(flavor = "multi_thread")]
async fn interactive_estimation_corrects_only_the_wrong_declaration() -> anyhow::Result<()> {
    let e = Experiment::start("x54", "estimation.toml", &[("ur5", "husky-ur5")]).await?;
    e.wait_for("barrel", 2).await?;
    let said = e.play("estimation.txt")?;
    for s in &said[..2] {
        assert!(s.last_word().starts_with("Noted"), "{said:?}");
    }
    let first = said[2].words();
    let correction = first
        .iter()
        .position(|w| w == "The left barrel is empty, not full.");
    let pushed = first
        .iter()
        .position(|w| w == "I pushed the leftmost barrel.");
    assert!(correction.is_some() && correction < pushed, "{said:?}");
    assert_eq!(said[3].code, Some(0), "{said:?}");
    assert!(
        !said[3].words().iter().any(|w| w.contains(", not ")),
        "a correction for the full barrel: {said:?}"
    );
    // The beliefs the world model ends with: the left barrel empty, the right full.
    let barrels: WorldSnapshot = wire::get(
        &e.session,
        &e.keys.world_query(),
        &WorldQuery::ByType {
            object_type: Some("barrel".into()),
            subtype: None,
        },
        Duration::from_secs(5),
    )
    .await?;
    let mut by_y: Vec<_> = barrels
        .objects
        .iter()
        .map(|o| (o.pose.y, o.properties["full"].p_true()))
        .collect();
    by_y.sort_by(|a, b| b.0.total_cmp(&a.0));
    assert!(
        by_y.len() == 2 && by_y[0].1 < 0.5 && by_y[1].1 > 0.9,
        "beliefs left to right: {by_y:?}"
    );
    Ok(())
}

/// §5.5: RoMan clears the debris; in truth it lies outside the passage, set down.
#[tokio::test(flavor = "multi_thread")]
async fn clearing_a_passage_moves_the_debris_out_of_it() -> anyhow::Result<()> {
    let e = Experiment::start("x55", "passage.toml", &[("roman", "roman")]).await?;
    e.wait_for("barrier", 2).await?;
    e.wait_for("debris", 1).await?;
    let said = e.play("passage.txt")?;
    assert_eq!(said[0].code, Some(0), "{said:?}");
    assert_eq!(said[0].last_word(), "I cleared the debris.");
    let debris = e.object_at("debris-1").await?;
    let in_passage = (4.9..=7.1).contains(&debris.x) && (6.2..=9.8).contains(&debris.y);
    assert!(
        !in_passage,
        "the debris is still in the passage at {debris:?}"
    );
    let roman = e.robot_at("roman").await?;
    assert!(
        debris.distance(roman) > 0.6,
        "the debris was not set down: {debris:?}, roman {roman:?}"
    );
    Ok(())
}

/// §3.2.2: "and then", "instead" while it runs, "but first", and "after that" while it runs;
/// each change lands on the running plan, and the robot ends at the barrel.
#[tokio::test(flavor = "multi_thread")]
async fn sequencing_and_changing_a_running_mission() -> anyhow::Result<()> {
    let e = Experiment::start("x322", "sequencing.toml", &[("husky", "husky")]).await?;
    for object_type in ["pelican-case", "gas-can", "barrel"] {
        e.wait_for(object_type, 1).await?;
    }
    let said = e.play("sequencing.txt")?;
    // The first mission is replaced by the second.
    assert_eq!(
        said[0].last_word(),
        "Dropping my previous mission for a new one.",
        "{said:?}"
    );
    assert_eq!(said[1].last_word(), "I reached waypoint bravo.", "{said:?}");
    // "But first" orders the two goals; "after that" appends the barrel to them.
    let third = said[2].words();
    let gas_can = third.iter().position(|w| w == "I reached the gas can.");
    let case = third.iter().position(|w| w == "I reached the case.");
    assert!(gas_can.is_some() && gas_can < case, "{said:?}");
    assert_eq!(
        said[3].words()[0],
        "after that, navigate to the barrel",
        "{said:?}"
    );
    let mut e = e;
    assert_eq!(
        said[3].last_word(),
        "I reached the barrel.",
        "{said:?}\n{}",
        e.log_lines("barrel")
    );
    let barrel = e.object_at("barrel-1").await?;
    let husky = e.robot_at("husky").await?;
    assert!(
        husky.distance(barrel) < 2.0,
        "husky at {husky:?}, the barrel at {barrel:?}"
    );
    Ok(())
}

/// §5.6: behind the barrel on the left, a report of what is in view; then on the way to
/// waypoint alpha "go covertly": the same goal, and from then on the robot keeps to the
/// road's edge where the shortest way cuts across the grass.
#[tokio::test(flavor = "multi_thread")]
async fn reconnaissance_goes_covertly_to_the_same_goal_along_the_road() -> anyhow::Result<()> {
    let e = Experiment::start("x56", "reconnaissance.toml", &[("husky", "husky")]).await?;
    e.wait_for("barrel", 1).await?;
    let roads: Vec<Vec<Vec2>> = e
        .scenario
        .map_knowledge()
        .into_iter()
        .filter(|o| o.object_type == "road")
        .filter_map(|o| match o.geometry {
            schemas::world::Geometry::Polygon(p) => Some(p),
            _ => None,
        })
        .collect();
    let trail = Trail::start(&e);
    let said = tokio::task::block_in_place(|| e.play("reconnaissance.txt"))?;
    assert_eq!(
        said[0].last_word(),
        "I am behind the barrel on the left.",
        "{said:?}"
    );
    let barrel = e.object_at("barrel-1").await?;
    let start = Vec2::new(0.0, 0.0);
    let behind = trail
        .robot_before("husky", said[1].sent_at)
        .context("a pose before the report")?;
    assert!(
        behind.distance(start) > barrel.distance(start) && behind.distance(barrel) < 2.0,
        "husky at {behind:?} is not behind the barrel at {barrel:?}"
    );
    // The report names what is surely in the camera's view (the crate, when it ends up facing
    // it), and nothing that is not.
    assert_eq!(said[1].code, Some(0), "the report: {said:?}");
    let report = said[1].last_word();
    let view = trail.before(said[1].done_at).context("a truth")?;
    assert_report_matches_view(
        &report,
        &view,
        &[
            ("barrel", &["barrel"]),
            ("cone", &["cone"]),
            ("crate", &["crate"]),
        ],
    );
    assert_eq!(
        said[3].last_word(),
        "I will carry on covertly, to the same goal.",
        "{said:?}"
    );
    assert_eq!(said[2].last_word(), "I reached waypoint alpha.", "{said:?}");
    let alpha = Vec2::new(30.0, 25.0);
    let husky = e.robot_at("husky").await?;
    assert!(husky.distance(alpha) < 1.5, "husky at {husky:?}");
    // A few seconds after the switch the robot is at the road's edge, and stays there.
    let settled = said[3].sent_at + Duration::from_secs(5);
    let off_road: Vec<(Vec2, f64)> = trail
        .between(settled, said[2].done_at, |t| robot_in(t, "husky"))
        .into_iter()
        .filter(|p| p.distance(alpha) > 3.0)
        .map(|p| (p, road_edge_distance(&roads, p)))
        .filter(|(_, d)| *d > 2.0)
        .collect();
    assert!(
        off_road.is_empty(),
        "covertly, the robot left the road's edge: {off_road:?}"
    );
    Ok(())
}

/// §5.3, the operator study's seven commands in order, each checked in the simulator's truth:
/// the nearest barrel; behind the left one; a report naming what is in view; the place named
/// waypoint alpha in the world model; the doorway; following the teammate nine metres down
/// the avenue at a safe distance; and back to the waypoint the operator named.
#[tokio::test(flavor = "multi_thread")]
async fn the_operator_studys_seven_commands() -> anyhow::Result<()> {
    let e = Experiment::start("x53", "study.toml", &[("husky", "husky")]).await?;
    e.wait_for("barrel", 2).await?;
    let trail = Trail::start(&e);
    let said = tokio::task::block_in_place(|| e.play("study.txt"))?;
    assert_eq!(said.len(), 7, "{said:?}");
    let at = |i: usize| {
        trail
            .robot_before("husky", said[i].done_at + Duration::from_millis(300))
            .context("a pose")
    };
    let (near, left) = (
        e.object_at("barrel-1").await?,
        e.object_at("barrel-2").await?,
    );
    // 1. The nearest barrel.
    assert_eq!(
        said[0].last_word(),
        "I reached the nearest barrel.",
        "{said:?}"
    );
    let p = at(0)?;
    assert!(
        p.distance(near) < 2.0 && p.distance(near) < p.distance(left),
        "{p:?}"
    );
    // 2. Behind the left barrel: past it, seen from where the robot was.
    assert_eq!(
        said[1].last_word(),
        "I am behind the left barrel.",
        "{said:?}"
    );
    let behind = at(1)?;
    assert!(
        behind.distance(p) > left.distance(p) && behind.distance(left) < 2.0,
        "husky at {behind:?} is not behind the barrel at {left:?} (seen from {p:?})"
    );
    // 3. The report names each class the camera surely has in view, and none it cannot.
    assert_eq!(said[2].code, Some(0), "{said:?}");
    let report = said[2].last_word();
    let view = trail.before(said[2].done_at).context("a truth")?;
    assert_report_matches_view(
        &report,
        &view,
        &[
            ("barrel", &["barrel"]),
            ("cone", &["cone"]),
            ("person", &["person", "people"]),
        ],
    );
    // 4. The place is named: waypoint alpha is where the robot truly is.
    assert!(
        said[3]
            .last_word()
            .contains("Waypoint alpha is where husky is"),
        "{said:?}"
    );
    let alpha: WorldSnapshot = wire::get(
        &e.session,
        &e.keys.world_query(),
        &WorldQuery::ByLabel("alpha".into()),
        Duration::from_secs(5),
    )
    .await?;
    let alpha = alpha
        .objects
        .first()
        .context("waypoint alpha")?
        .pose
        .position();
    assert!(
        alpha.distance(behind) < 1.0,
        "alpha at {alpha:?}, husky at {behind:?}"
    );
    // 5. The nearest doorway, in the building's face.
    assert_eq!(
        said[4].last_word(),
        "I reached the nearest doorway.",
        "{said:?}"
    );
    let door = at(4)?;
    assert!(
        door.distance(Vec2::new(20.0, 4.0)) < 1.5,
        "husky at {door:?}"
    );
    // 6. Following: never nearer than a safe distance, stopped near where the teammate stopped.
    assert_eq!(said[5].last_word(), "I stopped following you.", "{said:?}");
    let gaps = trail.between(said[5].sent_at, said[5].done_at, |t| {
        Some(robot_in(t, "husky")?.distance(t.people.first()?.pose.position()))
    });
    let closest = gaps.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(closest > 1.0, "came within {closest:.2} m of the teammate");
    let stopped = at(5)?;
    let teammate = Vec2::new(32.0, 1.0);
    let person = trail
        .before(said[5].done_at)
        .and_then(|t| t.people.first().map(|p| p.pose.position()))
        .context("the teammate")?;
    assert!(
        person.distance(teammate) < 0.1,
        "the teammate at {person:?}"
    );
    assert!(
        (1.0..=3.5).contains(&stopped.distance(person)) && stopped.x > door.x + 4.0,
        "husky stopped at {stopped:?}, the teammate at {person:?}"
    );
    // 7. Back to the waypoint the operator named.
    assert_eq!(said[6].last_word(), "I reached waypoint alpha.", "{said:?}");
    let end = e.robot_at("husky").await?;
    assert!(
        end.distance(alpha) < 1.5,
        "husky at {end:?}, alpha at {alpha:?}"
    );
    Ok(())
}

/// Experiment 7, the fleet together: husky and ur5 are commanded by name at once, each
/// through its own `say` process; ur5's agent is stopped in the middle of its push and
/// leaves the fleet, telling its operator; roman, switched off until then, joins and clears
/// the debris; husky's drive carries on through both.
#[tokio::test(flavor = "multi_thread")]
async fn the_fleet_together_with_one_joining_late_and_one_leaving() -> anyhow::Result<()> {
    let e = Experiment::start(
        "x7",
        "fleet.toml",
        &[("husky", "husky"), ("ur5", "husky-ur5")],
    )
    .await?;
    assert!(
        !e.roster().contains(&"roman".to_string()),
        "roman is switched off at the start"
    );
    e.wait_for("cone", 1).await?;
    e.wait_for("barrel", 1).await?;
    let said = tokio::task::block_in_place(|| e.play("fleet.txt"))?;
    assert_eq!(said.len(), 3, "{said:?}");
    let (husky, ur5, roman) = (&said[0], &said[1], &said[2]);
    // ur5 left mid-mission: its operator heard its agent end the push, and the push was not
    // done; it is off the roster, and a command to it is refused at once.
    assert_eq!(
        ur5.last_word(),
        "The robot agent is shutting down.",
        "{said:?}"
    );
    assert_eq!(ur5.code, Some(1), "{said:?}");
    assert!(
        !ur5.words().iter().any(|w| w.starts_with("I pushed")),
        "{said:?}"
    );
    assert!(!e.roster().contains(&"ur5".to_string()));
    let refused = e.say("ur5, report")?;
    assert!(
        refused.last_word().contains("ur5 is out of contact"),
        "{refused:?}"
    );
    // roman joined after the start and did its task.
    assert_eq!(roman.code, Some(0), "{said:?}");
    assert_eq!(roman.last_word(), "I cleared the debris.", "{said:?}");
    let debris = e.object_at("debris-1").await?;
    let in_passage = (5.0..=7.0).contains(&debris.x) && (8.2..=11.8).contains(&debris.y);
    assert!(
        !in_passage,
        "the debris is still in the passage at {debris:?}"
    );
    // husky was driving while ur5 left, and reached its cone.
    assert!(husky.done_at > ur5.done_at, "{said:?}");
    assert_eq!(husky.code, Some(0), "{said:?}");
    assert_eq!(husky.last_word(), "I reached the cone.", "{said:?}");
    let cone = e.object_at("cone-1").await?;
    let at = e.robot_at("husky").await?;
    assert!(
        at.distance(cone) < 2.0,
        "husky at {at:?}, the cone at {cone:?}"
    );
    Ok(())
}
