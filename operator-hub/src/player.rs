//! A fleet in this process and a command script played through it, line by line: what
//! `demo` and `experiments` share. [`Fleet`] starts the services of a scenario and lets
//! robots join and leave; [`Player`] carries out script lines ([`crate::script`]) as an
//! operator would, through [`console::say`].

use std::time::Duration;

use anyhow::bail;
use fleet_net::{NetArgs, Shutdown};
use scenario::Scenario;
use schemas::common::Platform;
use schemas::keys::Keys;
use schemas::operator::{Roster, RosterQuery};

use crate::console::{self, Outcome, SayOptions};
use crate::embedded::Services;
use crate::script::{self, ScriptLine};
use crate::transcript::Out;
use crate::web::WebArgs;

/// How long robots get to come up on the hub's roster.
const ROSTER_WAIT: Duration = Duration::from_secs(20);
/// A few camera frames, so the world model holds what a robot sees before it is spoken to.
const FIRST_FRAMES: Duration = Duration::from_millis(1200);

/// The services of one scenario in this process, on loopback Zenoh.
pub struct Fleet {
    pub services: Services,
    /// The operator's session.
    pub session: zenoh::Session,
    pub keys: Keys,
    /// Each robot of the scenario: name, platform, whether it joins later.
    pub robots: Vec<(String, Platform, bool)>,
    /// Where the web console listens, if it runs.
    pub console: Option<std::net::SocketAddr>,
}

impl Fleet {
    /// Starts the hub (as the router), world model, grounding, the web console (unless
    /// `web.no_web`), the simulator and the agents of the robots that do not join later.
    pub async fn start(
        net: &NetArgs,
        scenario: &Scenario,
        speed: f64,
        seed: Option<u64>,
        web: &WebArgs,
        shutdown: Shutdown,
    ) -> anyhow::Result<Fleet> {
        let mut net = net.clone();
        // Everything is in this process: no need to look for anyone on the LAN.
        net.no_multicast_scouting = true;
        let (router, mut services) = Services::start_router(&net, shutdown).await?;
        let robots: Vec<(String, Platform, bool)> = scenario
            .robots
            .iter()
            .map(|r| (r.name.get_ref().clone(), r.platform.into(), r.joins_later))
            .collect();
        services
            .start_world_model(scenario.map_knowledge(), None)
            .await?;
        services.start_grounding().await?;
        services.start_hub(router);
        let console = services.start_console(web).await?;
        services
            .start_simulator(scenario.clone(), speed, seed)
            .await?;
        for (name, platform, _) in robots.iter().filter(|r| !r.2) {
            services.start_agent(name, *platform).await?;
        }
        let session = services.session().await?;
        Ok(Fleet {
            services,
            session,
            keys: net.keys(),
            robots,
            console,
        })
    }

    /// Waits until the hub has every robot that starts with the fleet, and a few camera
    /// frames more, so the world model holds what they see before the first command.
    pub async fn ready(&self) -> anyhow::Result<()> {
        let expected = self.robots.iter().filter(|r| !r.2).count();
        if let Err(ready) = self.roster_until(|on| on.len() >= expected).await {
            bail!(
                "only {} of {expected} robots came up within {ROSTER_WAIT:?}",
                ready.len()
            );
        }
        tokio::time::sleep(FIRST_FRAMES).await;
        Ok(())
    }

    /// Polls the roster until `done` holds for it, for up to [`ROSTER_WAIT`]; the roster
    /// seen last, as an error if it never did.
    async fn roster_until(&self, done: impl Fn(&[String]) -> bool) -> Result<(), Vec<String>> {
        let deadline = tokio::time::Instant::now() + ROSTER_WAIT;
        loop {
            let on = self.on_roster().await;
            if done(&on) {
                return Ok(());
            }
            if tokio::time::Instant::now() > deadline {
                return Err(on);
            }
            tokio::time::sleep(Duration::from_millis(200)).await;
        }
    }

    /// The robots the hub has on its roster with a state.
    async fn on_roster(&self) -> Vec<String> {
        let roster: Option<Roster> = fleet_net::wire::get(
            &self.session,
            &self.keys.hub_roster(),
            &RosterQuery,
            Duration::from_secs(1),
        )
        .await
        .ok();
        roster
            .map(|r| r.robots)
            .unwrap_or_default()
            .into_iter()
            .filter(|e| e.platform.is_some())
            .map(|e| e.robot)
            .collect()
    }

    /// `!join NAME`: starts the agent of the scenario's robot `name` and waits until the hub
    /// has it, and for its first camera frames; whether it joined (what went wrong is said).
    pub async fn join(&mut self, name: &str, out: &mut Out) -> bool {
        let Some((_, platform, _)) = self.robots.iter().find(|r| r.0 == name) else {
            let known: Vec<&str> = self.robots.iter().map(|r| r.0.as_str()).collect();
            out.line(format!(
                "hub: the scenario has no robot {name:?} (robots: {}).",
                known.join(", ")
            ));
            return false;
        };
        if let Err(e) = self.services.start_agent(name, *platform).await {
            out.line(format!("hub: {e:#}"));
            return false;
        }
        if self
            .roster_until(|on| on.iter().any(|r| r == name))
            .await
            .is_err()
        {
            out.line(format!(
                "hub: {name} did not join the fleet within {ROSTER_WAIT:?}."
            ));
            return false;
        }
        out.line(format!("hub: {name} joined the fleet."));
        tokio::time::sleep(FIRST_FRAMES).await;
        true
    }

    /// `!leave NAME`: shuts the robot's agent down; it ends its mission and leaves.
    pub fn leave(&mut self, name: &str, out: &mut Out) -> bool {
        match self.services.stop_agent(name) {
            Ok(()) => {
                out.line(format!(
                    "hub: {name} is shutting down and leaving the fleet."
                ));
                true
            }
            Err(e) => {
                out.line(format!("hub: {e}"));
                false
            }
        }
    }

    pub async fn stop(self, grace: Duration) {
        let _ = self.session.close().await;
        self.services.stop(grace).await;
    }
}

/// What to do after a line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    Continue,
    Quit,
}

/// Plays script lines; remembers whether each went as a script wants.
pub struct Player {
    options: SayOptions,
    /// Print each line before its replies (piped input; a prompt shows typed lines itself).
    echo: bool,
    running: Vec<tokio::task::JoinHandle<anyhow::Result<Outcome>>>,
    all_ok: bool,
    /// Exchanges so far: each one's words are marked with its number.
    exchanges: usize,
}

impl Player {
    pub fn new(options: SayOptions, echo: bool) -> Player {
        Player {
            options,
            echo,
            running: Vec::new(),
            all_ok: true,
            exchanges: 0,
        }
    }

    /// Carries out one line of a script.
    pub async fn play(&mut self, fleet: &mut Fleet, line: &str, out: &mut Out) -> Flow {
        let (text, background) = match script::parse_line(line) {
            Ok(ScriptLine::Skip) => return Flow::Continue,
            Ok(ScriptLine::Quit) => return Flow::Quit,
            Ok(ScriptLine::Sleep(d)) => {
                tokio::time::sleep(d).await;
                return Flow::Continue;
            }
            Ok(ScriptLine::Join(name)) => {
                self.echo(out, format!("!join {name}"));
                self.all_ok &= fleet.join(&name, out).await;
                return Flow::Continue;
            }
            Ok(ScriptLine::Leave(name)) => {
                self.echo(out, format!("!leave {name}"));
                self.all_ok &= fleet.leave(&name, out);
                return Flow::Continue;
            }
            Ok(ScriptLine::Say { text, background }) => (text, background),
            Err(e) => {
                out.line(format!("hub: {e}"));
                self.all_ok = false;
                return Flow::Continue;
            }
        };
        self.echo(out, format!("{text}{}", if background { " &" } else { "" }));
        let (session, keys, options) = (
            fleet.session.clone(),
            fleet.keys.clone(),
            self.options.clone(),
        );
        let mut to = out.for_exchange(self.exchanges);
        self.exchanges += 1;
        let said = async move { console::say(&session, &keys, &options, &text, &mut to).await };
        if background {
            // Runs beside the next lines; its replies come as they come.
            self.running.push(tokio::spawn(said));
        } else {
            let outcome = said.await;
            self.all_ok &= outcome_ok(outcome, out);
        }
        Flow::Continue
    }

    fn echo(&self, out: &mut Out, line: String) {
        if self.echo {
            out.line(format!("> {line}"));
        }
    }

    /// Waits for the lines still running; whether every line went as a script wants.
    pub async fn finish(mut self, out: &mut Out) -> bool {
        for task in std::mem::take(&mut self.running) {
            let outcome = match task.await {
                Ok(outcome) => outcome,
                Err(e) => Err(anyhow::anyhow!("{e}")),
            };
            self.all_ok &= outcome_ok(outcome, out);
        }
        self.all_ok
    }
}

/// Whether an exchange of a script went as a script wants (a question is fine: the next line
/// answers it; so is a mission a later line replaced or stopped); what went wrong is said.
fn outcome_ok(outcome: anyhow::Result<Outcome>, out: &mut Out) -> bool {
    match outcome {
        Ok(Outcome::Succeeded | Outcome::Asked | Outcome::Canceled) => true,
        Ok(_) => false,
        Err(e) => {
            out.line(format!("hub: {e:#}"));
            false
        }
    }
}
