//! The fleet as the hub sees it: robots joining and leaving (liveliness), their states, a
//! returning robot's restart, and the roster queries.

use std::time::{Duration, Instant};

use fleet_net::wire;
use schemas::common::{HealthQuery, ServiceHealth};
use schemas::mission::{MissionStatus, RobotState};
use schemas::operator::{OperatorEvent, RosterQuery};
use uuid::Uuid;
use zenoh::query::Query;
use zenoh::sample::{Sample, SampleKind};

use super::Hub;
use super::state::lock;
use crate::relay::relay;
use crate::{json, text_api};

impl Hub {
    /// A robot's liveliness token appeared or went: it joined or left the fleet.
    pub(super) fn on_liveliness(&self, sample: Sample) {
        let Some(robot) = self
            .keys()
            .robot_from_alive(sample.key_expr().as_str())
            .map(str::to_string)
        else {
            return;
        };
        match sample.kind() {
            SampleKind::Put => self.joined(robot),
            SampleKind::Delete => self.left(robot),
        }
    }

    fn joined(&self, robot: String) {
        tracing::info!(%robot, "robot joined the fleet");
        let mut s = lock(&self.state);
        s.alive.entry(robot.clone()).or_default();
        s.departed.remove(&robot);
        if let Some(left) = s.left_at.remove(&robot) {
            let hub = self.clone();
            self.spawn(async move { hub.check_restart(robot, left).await });
        }
    }

    fn left(&self, robot: String) {
        tracing::info!(%robot, "robot left the fleet");
        let waiting = {
            let mut s = lock(&self.state);
            if let Some(last) = s.alive.remove(&robot).and_then(|info| info.state) {
                s.departed.insert(robot.clone(), last);
            }
            s.left_at.insert(robot.clone(), Instant::now());
            s.unfinished_on(&robot)
        };
        // Whoever waits on its missions hears of it now, not at their timeout.
        let hub = self.clone();
        self.spawn(async move {
            for (command_id, operator) in waiting {
                let event = OperatorEvent {
                    command_id,
                    robot: robot.clone(),
                    status: MissionStatus::Running,
                    text: format!(
                        "{robot} is out of contact (it left the fleet); I will pass on what it reports if it comes back."
                    ),
                };
                relay(&hub.session, hub.keys(), &operator, &event).await;
            }
        });
    }

    /// A robot's state: kept as its latest, and published as JSON for the text interface.
    pub(super) async fn on_state(&self, sample: Sample) {
        let Some(robot_state) = wire::decode_sample::<RobotState>(&sample, &self.counters) else {
            return;
        };
        // Who a state is of comes from the key it arrived on (which the router's ACL ties
        // to the robot's login), never from the payload.
        if self.keys().robot_from_key(sample.key_expr().as_str())
            != Some(robot_state.robot.as_str())
        {
            self.counters.add("forged_states", 1);
            tracing::warn!(key = %sample.key_expr(), "a robot state that names another robot is ignored");
            return;
        }
        text_api::publish(
            &self.session,
            &self.keys().robot_state_json(&robot_state.robot),
            &json::robot_state(&robot_state),
        )
        .await;
        let mut s = lock(&self.state);
        // A state published just before a robot was declared lost must not revive it.
        if let Some(info) = s.alive.get_mut(&robot_state.robot) {
            info.state = Some(robot_state);
            info.heard_at = Some(Instant::now());
        }
    }

    /// `hub/robots/json`: the roster as JSON.
    pub(super) async fn on_robots_json(&self, query: Query) {
        let roster = lock(&self.state).roster();
        text_api::reply(&query, &json::roster(&roster)).await;
    }

    /// `hub/roster`: the roster, postcard.
    pub(super) async fn on_roster(&self, query: Query) {
        if wire::decode_query::<RosterQuery>(&query, &self.counters)
            .await
            .is_none()
        {
            return;
        }
        let roster = lock(&self.state).roster();
        if let Err(e) = wire::reply(&query, &roster).await {
            tracing::warn!("roster reply: {e}");
        }
    }

    /// A robot that left and came back: if it has been up for less time than it was gone, it
    /// restarted, and its unfinished missions are lost; their operators are told they failed.
    async fn check_restart(&self, robot: String, left: Instant) {
        // A robot just back may take a moment to answer (its session is still joining).
        let mut health = None;
        for attempt in 1..=5 {
            match wire::get::<_, ServiceHealth>(
                &self.session,
                &self.keys().health("robot", &robot),
                &HealthQuery,
                Duration::from_secs(2),
            )
            .await
            {
                Ok(h) => {
                    // Up for less time than it has been gone: it started after it left.
                    health = Some((h, left.elapsed()));
                    break;
                }
                Err(e) => {
                    tracing::debug!(%robot, attempt, "no health yet from a robot that came back: {e}")
                }
            }
        }
        let restarted = match &health {
            Some((h, gone)) => Duration::from_millis(h.uptime_ms) < *gone,
            None => {
                // No health in time (a loaded host): its first state tells instead. A robot
                // that kept its mission reports it; one that restarted reports none of them.
                tracing::warn!(%robot, "no health from a robot that came back; asking its state");
                self.first_state_lacks_its_mission(&robot, Instant::now())
                    .await
            }
        };
        if !restarted {
            return;
        }
        tracing::info!(%robot, "the robot restarted while it was gone");
        let lost = lock(&self.state).lost_missions(&robot);
        for (command_id, operator) in lost {
            tracing::warn!(%robot, %command_id, "a restarted robot lost its mission");
            let text = format!("{robot} restarted and lost this mission; it did not finish.");
            let event = OperatorEvent {
                command_id,
                robot: robot.clone(),
                status: MissionStatus::Failed,
                text,
            };
            relay(&self.session, self.keys(), &operator, &event).await;
        }
    }

    /// Whether the first state `robot` publishes after `since` names none of its unfinished
    /// missions (false if it has none, or says nothing within 10 s).
    async fn first_state_lacks_its_mission(&self, robot: &str, since: Instant) -> bool {
        let deadline = Instant::now() + Duration::from_secs(10);
        while Instant::now() < deadline {
            {
                let s = lock(&self.state);
                let fresh = s
                    .alive
                    .get(robot)
                    .filter(|i| i.heard_at.is_some_and(|t| t > since))
                    .and_then(|i| i.state.as_ref());
                if let Some(st) = fresh {
                    let running = st.mission.map(|(id, _)| id);
                    let pending: Vec<Uuid> = s
                        .robot_of
                        .iter()
                        .filter(|(_, r)| r.as_str() == robot)
                        .map(|(id, _)| *id)
                        .collect();
                    return !pending.is_empty() && pending.iter().all(|id| Some(*id) != running);
                }
            }
            tokio::time::sleep(Duration::from_millis(200)).await;
        }
        false
    }
}
