//! The hub at shutdown: an answer under way when the shutdown comes is given before `run`
//! returns (the hub's tasks are tracked and drained; a process exits when `run` returns, and
//! its runtime drops whatever is still running), and nothing new is taken once it has begun.
//!
//! The fleet is a loopback router with the hub on its own session, a stand-in robot (its
//! liveliness token) and a grounding stand-in that answers each request after a delay.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use fleet_net::{Shutdown, wire};
use hub_service::HubConfig;
use schemas::grounding::{GroundReply, Grounding};
use schemas::keys::Keys;
use schemas::operator::{SayReply, Utterance};
use uuid::Uuid;

const T: Duration = Duration::from_secs(10);
/// How long grounding takes to answer: long enough that the shutdown lands mid-answer.
const GROUNDING_DELAY: Duration = Duration::from_millis(800);

async fn client_of(router: &zenoh::Session) -> zenoh::Session {
    let endpoints = fleet_net::listening_endpoints(router).await;
    fleet_net::open(fleet_net::local_client_config(&endpoints).unwrap())
        .await
        .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_answer_under_way_at_shutdown_is_still_given() {
    let router = fleet_net::open(fleet_net::loopback_router_config().unwrap())
        .await
        .unwrap();
    let keys = Keys::new(format!("hub-shutdown-{}", std::process::id()));
    // Grounding: every request answered after the delay; the requests are counted.
    let grounding = client_of(&router).await;
    let asked = Arc::new(AtomicUsize::new(0));
    let answered = Arc::new(AtomicUsize::new(0));
    let queries = grounding.declare_queryable(keys.grounding()).await.unwrap();
    let (count, done) = (asked.clone(), answered.clone());
    tokio::spawn(async move {
        while let Ok(query) = queries.recv_async().await {
            count.fetch_add(1, Ordering::SeqCst);
            let done = done.clone();
            tokio::spawn(async move {
                tokio::time::sleep(GROUNDING_DELAY).await;
                let reply = GroundReply {
                    grounding: Grounding::Answer {
                        text: "I am at the cone.".into(),
                    },
                    world_revision: 0,
                    considered: Vec::new(),
                };
                done.fetch_add(1, Ordering::SeqCst);
                let _ = wire::reply(&query, &reply).await;
            });
        }
    });
    let robot = client_of(&router).await;
    let _alive = fleet_net::presence::declare(&robot, &keys, "robot", "husky", Arc::default())
        .await
        .unwrap();
    let shutdown = Shutdown::new();
    let hub = tokio::spawn(hub_service::run(
        client_of(&router).await,
        HubConfig::new(keys.clone()),
        shutdown.clone(),
    ));
    let operator = client_of(&router).await;
    let say = |text: &str| {
        let u = Utterance {
            utterance_id: Uuid::new_v4(),
            operator: "op".into(),
            robot: None,
            text: text.into(),
        };
        let (operator, key) = (operator.clone(), keys.hub_say("op"));
        async move { wire::get::<Utterance, SayReply>(&operator, &key, &u, T).await }
    };
    // Wait until the hub serves and knows the robot: an answer comes back.
    let deadline = tokio::time::Instant::now() + T;
    loop {
        match say("where are you").await {
            Ok(SayReply::Answered { .. }) => break,
            other => assert!(tokio::time::Instant::now() < deadline, "{other:?}"),
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let before = asked.load(Ordering::SeqCst);
    // An utterance whose grounding is under way when the shutdown comes.
    let under_way = tokio::spawn(say("where are you"));
    tokio::time::timeout(T, async {
        while asked.load(Ordering::SeqCst) == before {
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    })
    .await
    .expect("grounding asked");
    let answered_before = answered.load(Ordering::SeqCst);
    shutdown.trigger();
    tokio::time::timeout(T, hub)
        .await
        .unwrap()
        .unwrap()
        .unwrap();
    assert_eq!(
        answered.load(Ordering::SeqCst),
        answered_before + 1,
        "the hub stopped before grounding answered what was under way"
    );
    let reply = tokio::time::timeout(T, under_way).await.unwrap().unwrap();
    assert!(
        matches!(reply, Ok(SayReply::Answered { ref text }) if text == "I am at the cone."),
        "the answer under way at shutdown was lost: {reply:?}"
    );
    // Once the hub has stopped, nothing answers.
    let after = tokio::time::timeout(T, say("where are you")).await.unwrap();
    assert!(after.is_err(), "a stopped hub answered: {after:?}");
}
