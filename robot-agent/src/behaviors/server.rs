//! The server side of the behavior protocol, shared by every behavior: the `goal` and
//! `cancel` queryables, and publishing feedback and results.
//!
//! A server runs one goal at a time. A new goal preempts the running one, which ends
//! `Canceled`; cancelling an unknown or finished goal is acknowledged and changes nothing.
//!
//! The protocol stays inside the agent's process: the queryables take requests of the
//! agent's own session only and the feedback and results go to its own subscribers, so
//! nothing of it is declared on the network. No link, however slow, lies between the
//! executor and its servers, and nobody outside the robot can send them goals.

use std::sync::Arc;

use fleet_net::WireError;
use fleet_net::wire::{self, Counters};
use schemas::behavior::{
    ActionFeedback, ActionGoal, ActionOutcome, ActionResult, CancelGoal, GoalAck, Server,
};
use schemas::keys::Keys;
use uuid::Uuid;
use zenoh::Session;
use zenoh::handlers::FifoChannelHandler;
use zenoh::query::{Query, Queryable};
use zenoh::sample::Locality;

/// What arrived at a server.
pub enum Incoming {
    Goal(ActionGoal),
    Cancel(Uuid),
}

pub struct ServerIo {
    session: Session,
    server: Server,
    goals: Queryable<FifoChannelHandler<Query>>,
    cancels: Queryable<FifoChannelHandler<Query>>,
    feedback_key: String,
    result_key: String,
    counters: Arc<Counters>,
}

impl ServerIo {
    pub async fn declare(
        session: &Session,
        keys: &Keys,
        robot: &str,
        server: Server,
        counters: Arc<Counters>,
    ) -> Result<Self, WireError> {
        let goal_key = keys.behavior_goal(robot, server);
        let goals = session
            .declare_queryable(&goal_key)
            .allowed_origin(Locality::SessionLocal)
            .await
            .map_err(wire::zenoh_err(&goal_key))?;
        let cancel_key = keys.behavior_cancel(robot, server);
        let cancels = session
            .declare_queryable(&cancel_key)
            .allowed_origin(Locality::SessionLocal)
            .await
            .map_err(wire::zenoh_err(&cancel_key))?;
        Ok(Self {
            session: session.clone(),
            server,
            goals,
            cancels,
            feedback_key: keys.behavior_feedback(robot, server),
            result_key: keys.behavior_result(robot, server),
            counters,
        })
    }

    /// The next goal or cancel request, with the query to answer; `None` when the session
    /// closed. Malformed requests are answered with an error and counted here.
    pub async fn next(&self) -> Option<(Incoming, Query)> {
        loop {
            tokio::select! {
                q = self.goals.recv_async() => {
                    let q = q.ok()?;
                    if let Some(goal) = wire::decode_query::<ActionGoal>(&q, &self.counters).await {
                        return Some((Incoming::Goal(goal), q));
                    }
                }
                q = self.cancels.recv_async() => {
                    let q = q.ok()?;
                    if let Some(c) = wire::decode_query::<CancelGoal>(&q, &self.counters).await {
                        return Some((Incoming::Cancel(c.goal_id), q));
                    }
                }
            }
        }
    }

    pub async fn ack(&self, query: &Query, goal_id: Uuid, rejected: Option<String>) {
        if let Err(e) = wire::reply(query, &GoalAck { goal_id, rejected }).await {
            tracing::warn!(server = self.server.name(), "goal ack: {e}");
        }
    }

    pub async fn feedback(&self, goal_id: Uuid, remaining: Option<f64>, text: String) {
        let fb = ActionFeedback {
            goal_id,
            remaining,
            text,
        };
        if let Err(e) = wire::put_local(&self.session, &self.feedback_key, &fb).await {
            tracing::debug!(server = self.server.name(), "feedback: {e}");
        }
    }

    pub async fn result(&self, goal_id: Uuid, outcome: ActionOutcome, text: String) {
        let result = ActionResult {
            goal_id,
            outcome,
            text,
        };
        if let Err(e) = wire::put_local(&self.session, &self.result_key, &result).await {
            tracing::error!(server = self.server.name(), "result lost: {e}");
        }
    }
}
