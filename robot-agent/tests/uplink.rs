//! The robot keeps working when its link to the fleet does not: the agent's calls to its own
//! behavior servers never wait for anything beyond the robot. Here the world model takes
//! every request and never answers, as one behind a dead radio link would, and the agent's
//! navigation server still takes each goal at once; and only the agent itself can send its
//! servers goals.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::{Duration, Instant};

use fleet_net::{Shutdown, WireError, wire};
use robot_agent::AgentConfig;
use schemas::behavior::{ActionGoal, BehaviorGoal, GoalAck, Server};
use schemas::common::Platform;
use schemas::keys::Keys;
use uuid::Uuid;

const T: Duration = Duration::from_secs(10);

async fn router() -> zenoh::Session {
    let config = fleet_net::loopback_router_config().unwrap();
    zenoh::open(config).await.unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_robot_s_own_servers_answer_while_the_world_model_does_not() {
    let router = tokio::time::timeout(T, router()).await.unwrap();
    let endpoints = fleet_net::listening_endpoints(&router).await;
    let keys = Keys::new(format!("uplink-{}", std::process::id()));
    // A world model that takes every query and never answers.
    let held = router.declare_queryable(keys.world_query()).await.unwrap();
    let holder = tokio::spawn(async move {
        let mut kept = Vec::new();
        while let Ok(query) = held.recv_async().await {
            kept.push(query);
        }
    });
    let session = tokio::time::timeout(
        T,
        zenoh::open(fleet_net::local_client_config(&endpoints).unwrap()),
    )
    .await
    .unwrap()
    .unwrap();
    let shutdown = Shutdown::new();
    let config = AgentConfig::new("husky", Platform::Husky, keys.clone()).unwrap();
    let agent = tokio::spawn(robot_agent::run(session.clone(), config, shutdown.clone()));

    // Goals to the navigation server, as the executor sends them, over five seconds in which
    // the robot keeps asking the world model for a snapshot and never gets one.
    let key = keys.behavior_goal("husky", Server::Navigation);
    let mut slowest = Duration::ZERO;
    let started = Instant::now();
    while started.elapsed() < Duration::from_secs(5) {
        let goal = ActionGoal {
            goal_id: Uuid::new_v4(),
            goal: BehaviorGoal::Hold,
        };
        let asked = Instant::now();
        let ack: Result<GoalAck, _> =
            wire::get_local(&session, &key, &goal, Duration::from_secs(1)).await;
        // The servers may still be starting for the first few requests.
        if ack.is_err() && started.elapsed() < Duration::from_secs(1) {
            continue;
        }
        let ack = ack.expect("the navigation server answered");
        assert_eq!(ack.goal_id, goal.goal_id);
        assert_eq!(ack.rejected, None);
        slowest = slowest.max(asked.elapsed());
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    assert!(
        slowest < Duration::from_millis(250),
        "a goal waited {slowest:?} for the navigation server"
    );
    // And nobody outside the agent's process reaches them: a goal from another session
    // finds no server.
    let goal = ActionGoal {
        goal_id: Uuid::new_v4(),
        goal: BehaviorGoal::Hold,
    };
    let outside: Result<GoalAck, _> = wire::get(&router, &key, &goal, Duration::from_secs(1)).await;
    assert!(
        matches!(outside, Err(WireError::NoReply { .. })),
        "a goal from outside the robot's agent: {outside:?}"
    );

    holder.abort();
    stop(shutdown, agent, vec![session, router]).await;
}

/// A second agent with a robot's name would run its commands too: it refuses to start,
/// saying why, and the first carries on.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_second_agent_with_the_same_name_refuses_to_start() {
    let router = tokio::time::timeout(T, router()).await.unwrap();
    let endpoints = fleet_net::listening_endpoints(&router).await;
    let keys = Keys::new(format!("twin-{}", std::process::id()));
    let open = || async {
        tokio::time::timeout(
            T,
            zenoh::open(fleet_net::local_client_config(&endpoints).unwrap()),
        )
        .await
        .unwrap()
        .unwrap()
    };
    let (first, second) = (open().await, open().await);
    let shutdown = Shutdown::new();
    let config = AgentConfig::new("husky", Platform::Husky, keys.clone()).unwrap();
    let agent = tokio::spawn(robot_agent::run(
        first.clone(),
        config.clone(),
        shutdown.clone(),
    ));
    // The first is on the fleet once its token is.
    let alive = keys.alive("robot", "husky");
    let deadline = Instant::now() + T;
    loop {
        let replies = router.liveliness().get(&alive).await.unwrap();
        if replies.recv_async().await.is_ok_and(|r| r.result().is_ok()) {
            break;
        }
        assert!(Instant::now() < deadline, "the first agent never joined");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let twin = tokio::time::timeout(
        Duration::from_secs(15),
        robot_agent::run(second.clone(), config, Shutdown::new()),
    )
    .await
    .expect("the second agent gives up within seconds");
    match twin {
        Err(e @ robot_agent::AgentError::Duplicate(_)) => {
            assert!(e.to_string().contains("already on this fleet"), "{e}")
        }
        other => panic!("the second agent: {other:?}"),
    }
    assert!(!agent.is_finished(), "the first agent carries on");
    stop(shutdown, agent, vec![first, second, router]).await;
}

/// Stops the agent, which must end cleanly, then closes the sessions.
async fn stop(
    shutdown: Shutdown,
    agent: tokio::task::JoinHandle<Result<(), robot_agent::AgentError>>,
    sessions: Vec<zenoh::Session>,
) {
    shutdown.trigger();
    tokio::time::timeout(T, agent)
        .await
        .expect("the agent stops")
        .unwrap()
        .unwrap();
    for s in sessions {
        tokio::time::timeout(T, s.close()).await.unwrap().unwrap();
    }
}
