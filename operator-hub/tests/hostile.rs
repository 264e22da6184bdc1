//! The hub against what any client on the network may send it: names and sizes bounded where
//! they enter, identity taken from the key and never from the payload, one operator unable to
//! queue work that holds up others, and a Stop that waits on nothing — not even grounding.
//!
//! The fleet here is the hub alone on a loopback router, a stand-in robot (its liveliness
//! token, a command queryable that records what it is sent) and a grounding service that takes
//! every request and never answers, as one stalled by a huge utterance would.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use fleet_net::{NetArgs, Shutdown, wire};
use operator_hub::embedded::Services;
use schemas::common::{HealthQuery, Platform, Pose2, ServiceHealth, Twist2};
use schemas::keys::{Keys, MAX_NAME_BYTES};
use schemas::mission::{AckOutcome, CommandAck, CommandBody, RobotCommand, RobotState};
use schemas::operator::{MAX_UTTERANCE_BYTES, Roster, RosterQuery, SayReply, Utterance};
use uuid::Uuid;

const T: Duration = Duration::from_secs(10);

struct Hub {
    services: Services,
    client: zenoh::Session,
    keys: Keys,
    /// What the stand-in robot was sent.
    received: Arc<Mutex<Vec<RobotCommand>>>,
    _robot: (zenoh::Session, fleet_net::presence::Presence),
}

async fn hub(tag: &str) -> Hub {
    let net = NetArgs {
        fleet: format!("hostile-{tag}-{}", std::process::id()),
        listen: vec!["tcp/127.0.0.1:0".into()],
        no_multicast_scouting: true,
        ..NetArgs::default()
    };
    let (router, mut services) = Services::start_router(&net, Shutdown::new()).await.unwrap();
    let keys = net.keys();
    // Grounding that takes each request and never answers.
    let held = router.declare_queryable(keys.grounding()).await.unwrap();
    tokio::spawn(async move {
        let mut kept = Vec::new();
        while let Ok(query) = held.recv_async().await {
            kept.push(query);
        }
    });
    services.start_hub(router);
    // The stand-in robot: on the fleet, acknowledging and recording every command.
    let robot = services.session().await.unwrap();
    let presence = fleet_net::presence::declare(
        &robot,
        &keys,
        "robot",
        "husky",
        Arc::new(wire::Counters::default()),
    )
    .await
    .unwrap();
    let commands = robot
        .declare_queryable(keys.robot_cmd("husky"))
        .await
        .unwrap();
    let received: Arc<Mutex<Vec<RobotCommand>>> = Arc::default();
    let log = received.clone();
    tokio::spawn(async move {
        while let Ok(query) = commands.recv_async().await {
            let Some(payload) = query.payload() else {
                continue;
            };
            let Ok(command) = schemas::decode::<RobotCommand>(&payload.to_bytes()) else {
                continue;
            };
            let ack = CommandAck {
                command_id: command.command_id,
                outcome: AckOutcome::Accepted,
            };
            log.lock().unwrap().push(command);
            let _ = wire::reply(&query, &ack).await;
        }
    });
    let client = services.session().await.unwrap();
    let hub = Hub {
        services,
        client,
        keys,
        received,
        _robot: (robot, presence),
    };
    hub.until("husky on the roster", |r| !r.robots.is_empty())
        .await;
    hub
}

impl Hub {
    async fn say(&self, operator: &str, text: &str) -> SayReply {
        self.say_as(operator, operator, text).await
    }

    /// An utterance on `key_operator`'s key whose payload claims to be `claimed`'s.
    async fn say_as(&self, key_operator: &str, claimed: &str, text: &str) -> SayReply {
        let u = Utterance {
            utterance_id: Uuid::new_v4(),
            operator: claimed.into(),
            robot: None,
            text: text.into(),
        };
        let key = self.keys.hub_say(key_operator);
        wire::get::<Utterance, SayReply>(&self.client, &key, &u, T)
            .await
            .unwrap()
    }

    async fn roster(&self) -> Roster {
        wire::get(&self.client, &self.keys.hub_roster(), &RosterQuery, T)
            .await
            .unwrap()
    }

    async fn until(&self, what: &str, ok: impl Fn(&Roster) -> bool) -> Roster {
        let deadline = Instant::now() + T;
        loop {
            let roster = self.roster().await;
            if ok(&roster) {
                return roster;
            }
            assert!(Instant::now() < deadline, "{what}: {roster:?}");
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }

    /// One of the hub's counters, from its health.
    async fn counter(&self, name: &str) -> u64 {
        let health: ServiceHealth = wire::get(
            &self.client,
            &self.keys.health("hub", "hub"),
            &HealthQuery,
            T,
        )
        .await
        .unwrap();
        health
            .counters
            .iter()
            .find(|c| c.name == name)
            .map_or(0, |c| c.value)
    }

    fn stops(&self) -> usize {
        let received = self.received.lock().unwrap();
        received
            .iter()
            .filter(|c| c.body == CommandBody::Stop)
            .count()
    }
}

fn refused(reply: &SayReply) -> &str {
    match reply {
        SayReply::Refused { text } => text,
        other => panic!("not refused: {other:?}"),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stop_reaches_the_robot_while_grounding_is_stalled_and_the_queue_full() {
    let hub = hub("stop").await;
    // One operator fills their share of the hub with commands grounding never answers.
    let mut waiting = tokio::task::JoinSet::new();
    for _ in 0..hub_service::MAX_IN_FLIGHT_PER_OPERATOR {
        let (client, key) = (hub.client.clone(), hub.keys.hub_say("mallory"));
        waiting.spawn(async move {
            let u = Utterance {
                utterance_id: Uuid::new_v4(),
                operator: "mallory".into(),
                robot: None,
                text: "drive to the cone".into(),
            };
            wire::get::<Utterance, SayReply>(&client, &key, &u, T).await
        });
    }
    tokio::time::sleep(Duration::from_millis(300)).await;
    // The next is refused at once, saying why.
    let started = Instant::now();
    let text = refused(&hub.say("mallory", "drive to the barrel").await).to_string();
    assert!(text.contains("still being answered"), "{text}");
    assert!(started.elapsed() < Duration::from_secs(1));
    // A Stop, from that operator or any other, goes straight to the robot.
    for (operator, said) in [
        ("mallory", "Stop!"),
        ("alice", "husky, stop"),
        ("bob", "halt"),
    ] {
        let started = Instant::now();
        match hub.say(operator, said).await {
            SayReply::Dispatched { robot, summary, .. } => {
                assert_eq!((robot.as_str(), summary.as_str()), ("husky", "stop"))
            }
            other => panic!("{said:?}: {other:?}"),
        }
        assert!(
            started.elapsed() < Duration::from_secs(1),
            "{said:?} took {:?}",
            started.elapsed()
        );
    }
    assert_eq!(hub.stops(), 3);
    // What waited on grounding is answered when its time is up, and sent nothing.
    while let Some(done) = waiting.join_next().await {
        let reply = done.unwrap().unwrap();
        assert!(
            refused(&reply).contains("Grounding is unavailable"),
            "{reply:?}"
        );
    }
    assert_eq!(hub.received.lock().unwrap().len(), 3);
    hub.services.stop(Duration::from_secs(2)).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn names_and_sizes_are_bounded_where_they_enter() {
    let hub = hub("bounds").await;
    // A 70 kB operator name, which as a key chunk would break Zenoh's transport.
    let long = "o".repeat(70_000);
    let text = refused(&hub.say_as("alice", &long, "husky, stop").await).to_string();
    assert!(
        text.contains(&format!("at most {MAX_NAME_BYTES} bytes")),
        "{text}"
    );
    assert!(
        text.len() < 400,
        "the refusal does not echo the name: {}",
        text.len()
    );
    for name in ["nul\0", "rtl\u{202e}x", "*"] {
        refused(&hub.say_as("alice", name, "husky, stop").await);
    }
    // A 10 MB utterance is refused before any work, at once.
    let started = Instant::now();
    let huge = "a".repeat(10_000_000);
    let text = refused(&hub.say("alice", &huge).await).to_string();
    assert!(
        text.contains(&format!("at most {MAX_UTTERANCE_BYTES} bytes")),
        "{text}"
    );
    assert!(started.elapsed() < Duration::from_secs(2));
    // Through the text interface too, and a wildcard in its key speaks for nobody.
    let replies = hub
        .client
        .get(format!("fleet/{}/operator/*/say", hub.keys.fleet()))
        .payload("husky, stop")
        .timeout(T)
        .await
        .unwrap();
    let mut answered = 0;
    while let Ok(reply) = replies.recv_async().await {
        assert!(reply.result().is_err(), "a wildcard operator was answered");
        answered += 1;
    }
    assert_eq!(answered, 1);
    assert_eq!(hub.stops(), 0, "nothing refused reached the robot");
    // And the hub still serves.
    assert!(matches!(
        hub.say("alice", "husky, stop").await,
        SayReply::Dispatched { .. }
    ));
    hub.services.stop(Duration::from_secs(2)).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_utterance_speaks_only_for_the_operator_of_its_key() {
    let hub = hub("speaker").await;
    // On alice's key (which the router's ACL gives alice's login alone), claiming to be bob.
    let text = refused(&hub.say_as("alice", "bob", "husky, stop").await).to_string();
    assert!(
        text.contains("\"bob\"") && text.contains("\"alice\""),
        "{text}"
    );
    // A wildcard key names no operator, and its answer goes to nobody's keys.
    let replies = hub
        .client
        .get(hub.keys.hub_say_all())
        .payload(
            schemas::codec::encode(&Utterance {
                utterance_id: Uuid::new_v4(),
                operator: "alice".into(),
                robot: None,
                text: "husky, stop".into(),
            })
            .unwrap(),
        )
        .timeout(T)
        .await
        .unwrap();
    let mut answered = 0;
    while let Ok(reply) = replies.recv_async().await {
        let bytes = reply.result().unwrap().payload().to_bytes();
        let reply: SayReply = schemas::codec::decode(&bytes).unwrap();
        refused(&reply);
        answered += 1;
    }
    assert_eq!(answered, 1);
    assert_eq!(hub.stops(), 0, "no forged stop reached the robot");
    assert!(matches!(
        hub.say("bob", "husky, stop").await,
        SayReply::Dispatched { .. }
    ));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_state_is_believed_only_on_its_robot_s_own_key() {
    let hub = hub("state").await;
    let state = |x: f64| RobotState {
        robot: "husky".into(),
        platform: Platform::Husky,
        capabilities: vec![],
        pose: Pose2 {
            x,
            y: 0.0,
            yaw: 0.0,
        },
        twist: Twist2::default(),
        battery: 1.0,
        mission: None,
        path: vec![],
        unix_ms: 0,
        world_revision: None,
    };
    let put = |key: String, x: f64| {
        let client = hub.client.clone();
        async move {
            client
                .put(key, schemas::encode(&state(x)).unwrap())
                .await
                .unwrap()
        }
    };
    // Husky's state, forged on another key, then the real one.
    put(hub.keys.robot_state("ghost"), 99.0).await;
    put(hub.keys.robot_state("husky"), 1.5).await;
    let roster = hub
        .until("husky's own state", |r| {
            r.robots.iter().any(|e| e.pose.is_some_and(|p| p.x == 1.5))
        })
        .await;
    // Forged again after the real one: counted as forged, never believed.
    put(hub.keys.robot_state("ghost"), 99.0).await;
    let deadline = Instant::now() + T;
    while hub.counter("forged_states").await < 2 {
        assert!(
            Instant::now() < deadline,
            "the forged states were not refused"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let roster_after = hub.roster().await;
    for r in [&roster, &roster_after] {
        assert!(
            r.robots.iter().all(|e| e.pose.is_none_or(|p| p.x != 99.0)),
            "a forged state was believed: {r:?}"
        );
    }
    hub.services.stop(Duration::from_secs(2)).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn say_tells_at_once_that_the_hub_is_gone_and_never_claims_success() {
    let hub = hub("gone").await;
    let options = operator_hub::console::SayOptions {
        operator: "alice".into(),
        robot: None,
        json: false,
        answer_timeout: T,
        mission_timeout: Duration::from_secs(60),
        hub_grace: Duration::from_secs(2),
    };
    let (client, keys) = (hub.client.clone(), hub.keys.clone());
    let said = tokio::spawn(async move {
        let mut out: Vec<u8> = Vec::new();
        let outcome =
            operator_hub::console::say(&client, &keys, &options, "husky, stop", &mut out).await;
        (outcome.unwrap(), String::from_utf8(out).unwrap())
    });
    // The command is on the robot; then the hub (and its router) go.
    let deadline = Instant::now() + T;
    while hub.stops() == 0 {
        assert!(
            Instant::now() < deadline,
            "the stop never reached the robot"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let gone = Instant::now();
    hub.services.stop(Duration::from_secs(2)).await;
    let (outcome, out) = tokio::time::timeout(T, said).await.unwrap().unwrap();
    assert_eq!(outcome, operator_hub::console::Outcome::HubLost, "{out}");
    assert_eq!(outcome.exit_code(), 4);
    assert!(out.contains("the hub is gone"), "{out}");
    assert!(
        gone.elapsed() < Duration::from_secs(6),
        "gave up after {:?}",
        gone.elapsed()
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_operator_whose_command_another_replaced_is_told_by_whom() {
    let hub = hub("replaced").await;
    let events = hub
        .client
        .declare_subscriber(hub.keys.operator_events("alice"))
        .await
        .unwrap();
    let SayReply::Dispatched { command_id, .. } = hub.say("alice", "husky, stop").await else {
        panic!("alice's stop was not sent");
    };
    // bob's own earlier commands are his business; alice's is replaced by bob's.
    assert!(matches!(
        hub.say("bob", "husky, halt").await,
        SayReply::Dispatched { .. }
    ));
    let sample = tokio::time::timeout(T, events.recv_async())
        .await
        .expect("alice hears of it")
        .unwrap();
    let event: schemas::operator::OperatorEvent =
        schemas::decode(&sample.payload().to_bytes()).unwrap();
    assert_eq!(event.command_id, command_id);
    assert_eq!(event.text, "bob stopped husky; your command ends here.");
    // The operator who replaced their own command is told nothing.
    assert!(matches!(
        hub.say("alice", "husky, stop").await,
        SayReply::Dispatched { .. }
    ));
    let more = tokio::time::timeout(Duration::from_millis(500), events.recv_async()).await;
    assert!(more.is_err(), "alice was told of her own command: {more:?}");
    hub.services.stop(Duration::from_secs(2)).await;
}
