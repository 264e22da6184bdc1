//! An in-process fleet for integration tests: every service on its own Zenoh session in
//! this process, the way `operator-hub demo` runs them, and a client session to talk to it.

// Test harness: a failed step is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Duration;

use fleet_net::{NetArgs, Shutdown, wire};
use operator_hub::console::{self, Outcome, SayOptions};
use operator_hub::embedded::Services;
use scenario::Scenario;
use schemas::common::{HealthQuery, ServiceHealth};
use schemas::keys::Keys;
use schemas::operator::{Roster, RosterQuery};
use schemas::world::{WorldQuery, WorldSnapshot};

/// Deadline of one request.
pub const T: Duration = Duration::from_secs(5);

/// Fleets running at once in one test binary. Each runs a simulator at 3× real time and an
/// agent per robot; on a 2-core machine more at once starve each other, and robots that
/// cannot keep up report being stuck.
static RUNNING: tokio::sync::Semaphore = tokio::sync::Semaphore::const_new(2);

/// A whole fleet in this process, and a client session on it.
pub struct Fleet {
    pub services: Services,
    pub session: zenoh::Session,
    pub keys: Keys,
    _turn: tokio::sync::SemaphorePermit<'static>,
}

/// Starts hub, world model, grounding, simulator (3× real time) and one agent per robot of
/// `scenario`, and waits until every robot is on the roster.
pub async fn fleet(tag: &str, scenario: &str) -> Fleet {
    // `RUST_LOG=info cargo test …` shows every service's log of a failing run.
    if std::env::var_os("RUST_LOG").is_some() {
        fleet_net::logging::init();
    }
    let turn = tokio::time::timeout(Duration::from_secs(600), RUNNING.acquire())
        .await
        .expect("a turn to run a fleet")
        .expect("the semaphore is never closed");
    let net = NetArgs {
        fleet: crate::unique_fleet(tag),
        listen: vec!["tcp/127.0.0.1:0".into()],
        no_multicast_scouting: true,
        ..NetArgs::default()
    };
    let scenario = Scenario::load(&crate::scenario(scenario)).unwrap();
    let (router, mut services) = Services::start_router(&net, Shutdown::new()).await.unwrap();
    services
        .start_world_model(scenario.map_knowledge(), None)
        .await
        .unwrap();
    services.start_grounding().await.unwrap();
    services.start_hub(router);
    services
        .start_simulator(scenario.clone(), 3.0, None)
        .await
        .unwrap();
    for r in &scenario.robots {
        services
            .start_agent(r.name.get_ref(), r.platform.into())
            .await
            .unwrap();
    }
    let session = services.session().await.unwrap();
    let keys = net.keys();
    let expected = scenario.robots.len();
    tokio::time::timeout(Duration::from_secs(20), async {
        loop {
            let roster: Option<Roster> = wire::get(&session, &keys.hub_roster(), &RosterQuery, T)
                .await
                .ok();
            if roster.is_some_and(|r| {
                r.robots.iter().filter(|e| e.platform.is_some()).count() == expected
            }) {
                break;
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    })
    .await
    .expect("the fleet came up");
    Fleet {
        services,
        session,
        keys,
        _turn: turn,
    }
}

impl Fleet {
    /// Waits until the world model holds `count` objects of `class`.
    pub async fn wait_for(&self, class: &str, count: usize) {
        tokio::time::timeout(Duration::from_secs(20), async {
            loop {
                let q = WorldQuery::ByType {
                    object_type: Some(class.into()),
                    subtype: None,
                };
                let w: Option<WorldSnapshot> =
                    wire::get(&self.session, &self.keys.world_query(), &q, T)
                        .await
                        .ok();
                if w.is_some_and(|w| w.objects.len() >= count) {
                    break;
                }
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
        })
        .await
        .expect("the world model perceived it");
    }

    /// An endpoint of the fleet's router session, for clients in other processes.
    pub fn endpoint(&self) -> String {
        self.services
            .endpoints()
            .first()
            .cloned()
            .unwrap_or_default()
    }

    /// Says `text` as operator `tester` and waits for the final word.
    pub async fn say(&self, text: &str, json: bool) -> (Outcome, String) {
        say(&self.session, &self.keys, text, json).await
    }

    pub async fn health(&self, role: &str, name: &str) -> ServiceHealth {
        wire::get(
            &self.session,
            &self.keys.health(role, name),
            &HealthQuery,
            T,
        )
        .await
        .unwrap()
    }

    /// Closes the client session and stops every service.
    pub async fn stop(self) {
        let _ = self.session.close().await;
        tokio::time::timeout(
            Duration::from_secs(10),
            self.services.stop(Duration::from_secs(3)),
        )
        .await
        .expect("services stop on shutdown");
    }
}

/// Says `text` as operator `tester` on any session, waiting for the final word.
pub async fn say(
    session: &zenoh::Session,
    keys: &Keys,
    text: &str,
    json: bool,
) -> (Outcome, String) {
    let options = SayOptions {
        operator: "tester".into(),
        robot: None,
        json,
        answer_timeout: T,
        mission_timeout: Duration::from_secs(60),
        hub_grace: operator_hub::console::HUB_GRACE,
    };
    let mut out = Vec::new();
    let outcome = tokio::time::timeout(
        Duration::from_secs(90),
        console::say(session, keys, &options, text, &mut out),
    )
    .await
    .expect("the exchange ended")
    .expect("the hub answered");
    (outcome, String::from_utf8(out).unwrap())
}
