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
    fleet: String,
    hub: String,
    keys: Keys,
    session: zenoh::Session,
}

/// What one line of a script got back.
struct Said {
    text: String,
    sent_at: std::time::Instant,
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
        procs.extend(start_robots(&fleet, &ep, &map, robots)?);
        let session = client(&ep).await?;
        let e = Experiment {
            _turn: turn,
            _procs: procs,
            keys: Keys::new(fleet.clone()),
            fleet,
            hub: ep,
            session,
        };
        for (name, _) in robots {
            eventually(
                Duration::from_secs(30),
                &format!("{name} on the roster"),
                || {
                    let out = hub_cli(
                        &e.fleet,
                        &e.hub,
                        &["robots", "--json"],
                        Duration::from_secs(10),
                    )
                    .ok()?;
                    String::from_utf8_lossy(&out.stdout)
                        .contains(&format!("\"robot\":\"{name}\""))
                        .then_some(())
                },
            )?;
        }
        Ok(e)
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
                        std::thread::spawn(move || run_bounded(cmd, Duration::from_secs(180))),
                    ));
                }
                ScriptLine::Sleep(d) => std::thread::sleep(d),
                ScriptLine::Quit => break,
                ScriptLine::Skip => {}
            }
        }
        for (index, text, sent_at, thread) in running {
            let out = thread.join().map_err(|_| anyhow::anyhow!("say thread"))??;
            said[index] = Some(Said::from(&text, sent_at, out));
        }
        Ok(said.into_iter().flatten().collect())
    }

    /// The lines of every process's log that mention `needle`, for a failure's message.
    fn log_lines(&mut self, needle: &str) -> String {
        let mut out = String::new();
        for p in &mut self._procs {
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
    let roads: Vec<Vec<Vec2>> = sim_fleet::Scenario::load(&scenario("reconnaissance.toml"))?
        .map_knowledge()
        .into_iter()
        .filter(|o| o.object_type == "road")
        .filter_map(|o| match o.geometry {
            schemas::world::Geometry::Polygon(p) => Some(p),
            _ => None,
        })
        .collect();
    // Where the robot truly is, four times a second, while the script plays.
    let trail = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let sampler = {
        let (session, keys, trail) = (e.session.clone(), e.keys.clone(), trail.clone());
        tokio::spawn(async move {
            loop {
                if let Ok(truth) = wire::get::<_, GroundTruth>(
                    &session,
                    &keys.sim_truth(),
                    &TruthQuery,
                    Duration::from_secs(2),
                )
                .await
                    && let Some(r) = truth.robots.first()
                {
                    trail
                        .lock()
                        .unwrap()
                        .push((std::time::Instant::now(), r.pose.position()));
                }
                tokio::time::sleep(Duration::from_millis(250)).await;
            }
        })
    };
    let said = tokio::task::block_in_place(|| e.play("reconnaissance.txt"))?;
    sampler.abort();
    assert_eq!(
        said[0].last_word(),
        "I am behind the barrel on the left.",
        "{said:?}"
    );
    let barrel = e.object_at("barrel-1").await?;
    let start = Vec2::new(0.0, 0.0);
    let behind = trail
        .lock()
        .unwrap()
        .iter()
        .rfind(|(t, _)| *t < said[1].sent_at)
        .map(|(_, p)| *p)
        .context("a pose before the report")?;
    assert!(
        behind.distance(start) > barrel.distance(start) && behind.distance(barrel) < 2.0,
        "husky at {behind:?} is not behind the barrel at {barrel:?}"
    );
    // What it reports depends on where it ends up facing; that it reports is the point.
    assert_eq!(said[1].code, Some(0), "the report: {said:?}");
    assert!(
        said[1].last_word().starts_with("I "),
        "the report: {said:?}"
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
        .lock()
        .unwrap()
        .iter()
        .filter(|(t, p)| *t > settled && p.distance(alpha) > 3.0)
        .map(|(_, p)| (*p, road_edge_distance(&roads, *p)))
        .filter(|(_, d)| *d > 2.0)
        .collect();
    assert!(
        off_road.is_empty(),
        "covertly, the robot left the road's edge: {off_road:?}"
    );
    Ok(())
}
