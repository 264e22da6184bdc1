//! Starting fleet services inside this process, each on its own Zenoh client session of the
//! hub's router session: the hub's own services for `serve`, and the whole fleet for `demo`.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use fleet_net::{Mode, NetArgs, Shutdown};
use grounding_service::model::ModelKind;
use grounding_service::{GroundingConfig, ParseGrounder, Reader};
use robot_agent::AgentConfig;
use scenario::Scenario;
use schemas::common::Platform;
use schemas::keys::Keys;
use schemas::world::WorldObject;
use sim_fleet::SimConfig;
use tokio::task::JoinSet;
use world_model_service::WorldModelConfig;

/// Services running in this process.
pub struct Services {
    tasks: JoinSet<(String, anyhow::Result<()>)>,
    endpoints: Vec<String>,
    keys: Keys,
    shutdown: Shutdown,
    like: NetArgs,
    /// Each running agent's own shutdown, so one robot can leave the fleet alone.
    agents: std::collections::HashMap<String, Shutdown>,
}

impl Services {
    /// `endpoints` are where the hub's router session listens.
    pub fn new(endpoints: Vec<String>, keys: Keys, shutdown: Shutdown) -> Self {
        Self {
            tasks: JoinSet::new(),
            endpoints,
            keys,
            shutdown,
            like: NetArgs::default(),
            agents: Default::default(),
        }
    }

    /// Services' sessions take `net`'s configuration file and `--cfg` settings (a login, a
    /// lease).
    pub fn configured_like(mut self, net: &NetArgs) -> Self {
        self.like = net.clone();
        self
    }

    pub fn endpoints(&self) -> &[String] {
        &self.endpoints
    }

    /// A new client session of the hub's router.
    ///
    /// Clients, not peers: a peer reaches another peer through a router only once the two have
    /// linked or the router brokers for them, and queries sent in that window go unanswered. A
    /// star of clients around the hub's router has no such window.
    pub async fn session(&self) -> anyhow::Result<zenoh::Session> {
        let config = fleet_net::client_config_like(&self.like, &self.endpoints)?;
        Ok(fleet_net::open(config).await?)
    }

    async fn spawn<F, E>(
        &mut self,
        name: String,
        start: impl FnOnce(zenoh::Session, Shutdown) -> F,
    ) -> anyhow::Result<()>
    where
        F: std::future::Future<Output = Result<(), E>> + Send + 'static,
        E: Into<anyhow::Error>,
    {
        let shutdown = self.shutdown.clone();
        self.spawn_until(name, shutdown, start).await
    }

    async fn spawn_until<F, E>(
        &mut self,
        name: String,
        shutdown: Shutdown,
        start: impl FnOnce(zenoh::Session, Shutdown) -> F,
    ) -> anyhow::Result<()>
    where
        F: std::future::Future<Output = Result<(), E>> + Send + 'static,
        E: Into<anyhow::Error>,
    {
        let session = self
            .session()
            .await
            .with_context(|| format!("session for {name}"))?;
        let fut = start(session, shutdown);
        self.tasks
            .spawn(async move { (name, fut.await.map_err(Into::into)) });
        Ok(())
    }

    /// The world model, kept in `db` across restarts if given.
    pub async fn start_world_model(
        &mut self,
        initial: Vec<WorldObject>,
        db: Option<PathBuf>,
    ) -> anyhow::Result<()> {
        let mut config = WorldModelConfig::new(self.keys.clone());
        config.initial = initial;
        config.db = db;
        self.spawn("world model".into(), |s, sd| {
            world_model_service::run(s, config, sd)
        })
        .await
    }

    pub async fn start_grounding(&mut self) -> anyhow::Result<()> {
        self.start_grounding_at(None).await
    }

    /// Grounding with the ADCG; with a site directory, its retrained model where it has one,
    /// and recording what operators' answers teach there (`grounding_service::site`).
    pub async fn start_grounding_at(&mut self, site: Option<&Path>) -> anyhow::Result<()> {
        let parser = grounding_service::parse::Parser::shipped()?;
        let grounder = match site {
            None => ParseGrounder::new(parser, Reader::shipped(ModelKind::Adcg)?),
            Some(dir) => {
                grounding_service::site::Site::open(dir)?.grounder(parser, Some(ModelKind::Adcg))?
            }
        };
        let config = GroundingConfig {
            keys: self.keys.clone(),
            grounder: Arc::new(grounder),
            world_timeout: Duration::from_secs(2),
        };
        self.spawn("grounding".into(), |s, sd| {
            grounding_service::run(s, config, sd)
        })
        .await
    }

    pub async fn start_simulator(
        &mut self,
        scenario: Scenario,
        speed: f64,
        seed: Option<u64>,
    ) -> anyhow::Result<()> {
        let mut config = SimConfig::new(scenario, self.keys.clone());
        config.speed = speed;
        if let Some(seed) = seed {
            config.seed = seed;
        }
        self.spawn("simulator".into(), |s, sd| sim_fleet::run(s, config, sd))
            .await
    }

    /// Starts robot `name`'s agent: it joins the fleet. Refused while it runs already.
    pub async fn start_agent(&mut self, name: &str, platform: Platform) -> anyhow::Result<()> {
        if self.agents.get(name).is_some_and(|s| !s.is_triggered()) {
            anyhow::bail!("{name} is in the fleet already");
        }
        let config = AgentConfig::new(name, platform, self.keys.clone())?;
        let own = self.shutdown.child();
        self.agents.insert(name.to_string(), own.clone());
        self.spawn_until(format!("agent {name}"), own, |s, sd| {
            robot_agent::run(s, config, sd)
        })
        .await
    }

    /// Shuts robot `name`'s agent down: it ends its mission, telling its operator, and
    /// leaves the fleet. Refused for a robot whose agent does not run here.
    pub fn stop_agent(&mut self, name: &str) -> anyhow::Result<()> {
        match self.agents.remove(name) {
            Some(own) if !own.is_triggered() => {
                own.trigger();
                Ok(())
            }
            _ => anyhow::bail!("{name} is not in the fleet"),
        }
    }

    /// Waits until any service stops; returns its name and result.
    pub async fn next_exit(&mut self) -> Option<(String, anyhow::Result<()>)> {
        match self.tasks.join_next().await? {
            Ok(done) => Some(done),
            Err(e) => Some(("a service".into(), Err(anyhow::anyhow!("crashed: {e}")))),
        }
    }

    /// Stops every service and waits for them, up to `grace`.
    pub async fn stop(mut self, grace: Duration) {
        self.shutdown.trigger();
        let drain = async {
            while let Some(done) = self.tasks.join_next().await {
                if let Ok((name, Err(e))) = done {
                    tracing::warn!("{name} stopped with an error: {e:#}");
                }
            }
        };
        if tokio::time::timeout(grace, drain).await.is_err() {
            self.tasks.abort_all();
        }
    }
}

impl Services {
    /// Opens the hub's session and an empty service set joined to it. As a router (the
    /// default) the hub listens on `net`'s endpoints (default `tcp/127.0.0.1:7447`) and the
    /// in-process services join it there; as a peer or client of other routers (`--mode`,
    /// `--connect`), they join those routers too.
    pub async fn start_router(
        net: &NetArgs,
        shutdown: Shutdown,
    ) -> anyhow::Result<(zenoh::Session, Services)> {
        let mut net = net.clone();
        let mode = net.mode.unwrap_or(Mode::Router);
        // A configuration file's own listeners (say, `router-config`'s) stand as they are.
        if mode == Mode::Router && net.listen.is_empty() && net.config.is_none() {
            net.listen
                .push(fleet_net::args::DEFAULT_HUB_ENDPOINT.to_string());
        }
        let hub = fleet_net::open(net.to_config(Mode::Router)?)
            .await
            .with_context(|| {
                format!(
                    "cannot start the hub on {} (is another hub running? try --listen tcp/127.0.0.1:0)",
                    net.listen.join(", ")
                )
            })?;
        let endpoints: Vec<String> = if mode == Mode::Router {
            fleet_net::listening_endpoints(&hub)
                .await
                .into_iter()
                .filter(|e| e.starts_with("tcp/"))
                .collect()
        } else if net.connect.is_empty() {
            vec![fleet_net::args::DEFAULT_HUB_ENDPOINT.to_string()]
        } else {
            net.connect.clone()
        };
        if endpoints.is_empty() {
            anyhow::bail!("the hub is not listening on any TCP endpoint");
        }
        let services = Services::new(endpoints, net.keys(), shutdown).configured_like(&net);
        Ok((hub, services))
    }

    /// Runs the hub itself on `session` (the router session the others joined).
    /// The web console, if `args` wants one; returns where it listens.
    pub async fn start_console(
        &mut self,
        args: &crate::web::WebArgs,
    ) -> anyhow::Result<Option<std::net::SocketAddr>> {
        if args.no_web {
            return Ok(None);
        }
        let users = match &args.users {
            Some(path) => Some(crate::web::users::Users::load(path)?),
            None => None,
        };
        // A fleet whose processes log in has routers that judge each identity: operators
        // then speak through sessions of their own.
        let authenticates = self
            .like
            .cfg
            .iter()
            .any(|c| c.starts_with("transport/auth/usrpwd/user"));
        let operator_sessions = authenticates.then(|| crate::web::OperatorSessions {
            like: self.like.clone(),
            endpoints: self.endpoints.clone(),
        });
        let bound = crate::web::bind(args).await?;
        let addr = bound.addr;
        let shared = self
            .session()
            .await
            .context("session for the web console")?;
        let feed = self
            .session()
            .await
            .context("session for the web console")?;
        let console = crate::web::Console::new(
            shared,
            self.keys.clone(),
            users,
            operator_sessions,
            self.shutdown.clone(),
        )
        .allow_origins(&args.allow_origin);
        self.tasks.spawn(async move {
            (
                "web console".to_string(),
                crate::web::serve(bound, console, feed).await,
            )
        });
        Ok(Some(addr))
    }

    pub fn start_hub(&mut self, session: zenoh::Session) {
        let config = hub_service::HubConfig::new(self.keys.clone());
        let shutdown = self.shutdown.clone();
        self.tasks.spawn(async move {
            (
                "hub".to_string(),
                hub_service::run(session, config, shutdown)
                    .await
                    .map_err(Into::into),
            )
        });
    }
}
