//! Robots' mission events, relayed to the operator whose command they report on (once each,
//! and only from the robot the command went to), and the world model's inconsistencies,
//! told to the operators who declared what was measured otherwise.

use fleet_net::wire;
use schemas::mission::MissionEvent;
use schemas::operator::OperatorEvent;
use schemas::world::{Inconsistency, WorldQuery, WorldSnapshot};
use uuid::Uuid;
use zenoh::sample::Sample;

use super::Hub;
use super::state::lock;
use crate::corrections::{Contradiction, Telling};
use crate::relay::relay;

impl Hub {
    pub(super) async fn on_mission_event(&self, sample: Sample) {
        let Some(event) = wire::decode_sample::<MissionEvent>(&sample, &self.counters) else {
            return;
        };
        let from = self.keys().robot_from_key(sample.key_expr().as_str());
        let (operator, pushed, robot_context) = {
            let mut s = lock(&self.state);
            // Only the robot a command went to speaks for it, on its own key; a forged
            // event neither reaches the operator nor takes the real one's number.
            let sent_to = s.robot_of.get(&event.command_id);
            if from != Some(event.robot.as_str()) || sent_to.is_some_and(|r| *r != event.robot) {
                self.counters.add("forged_events", 1);
                tracing::warn!(key = %sample.key_expr(), "a mission event not from the robot the command went to is ignored");
                return;
            }
            if !s.delivered.first_time(&event) {
                self.counters.add("duplicate_events", 1);
                return;
            }
            let operator = s.commands.get(&event.command_id).cloned();
            let pushed = if event.status.is_final() {
                let pushed = s.pushes.get(&event.command_id).cloned().unwrap_or_default();
                s.finish(event.command_id);
                pushed
            } else {
                Vec::new()
            };
            (operator, pushed, s.robot_context(&event.robot))
        };
        let Some(operator) = operator else { return };
        let relayed = OperatorEvent {
            command_id: event.command_id,
            robot: event.robot,
            status: event.status,
            text: event.text,
        };
        if pushed.is_empty() {
            relay(&self.session, self.keys(), &operator, &relayed).await;
            return;
        }
        // What the pushes measured is in the world model before the robot reports; any
        // correction goes first.
        let hub = self.clone();
        self.spawn(async move {
            let timeout = hub.config.grounding_timeout;
            let mut found = Vec::new();
            for object in pushed {
                let query = WorldQuery::ById(object);
                let snapshot = wire::get::<_, WorldSnapshot>(
                    &hub.session,
                    &hub.keys().world_query(),
                    &query,
                    timeout,
                )
                .await;
                if let Ok(snapshot) = snapshot {
                    found.extend(snapshot.objects.iter().flat_map(Contradiction::in_object));
                }
            }
            let how = Telling {
                session: &hub.session,
                keys: hub.keys(),
                timeout,
                robot: robot_context,
                also: Some(operator.clone()),
                command_id: relayed.command_id,
            };
            hub.corrections.tell(&how, found).await;
            relay(&hub.session, hub.keys(), &operator, &relayed).await;
        });
    }

    /// The world model found a declaration a measurement contradicts: a push command that
    /// measured it has its operator told in that exchange; the declarer is told regardless.
    pub(super) fn on_inconsistency(&self, sample: Sample) {
        let Some(found) = wire::decode_sample::<Inconsistency>(&sample, &self.counters) else {
            return;
        };
        let found = Contradiction::from_inconsistency(&found);
        let (robot_context, command) = {
            let s = lock(&self.state);
            let command = s
                .pushes
                .iter()
                .find(|(_, objects)| objects.contains(&found.object))
                .and_then(|(id, _)| Some((*id, s.commands.get(id)?.clone())));
            let robot = found.robot.as_ref().and_then(|r| s.robot_context(r));
            (robot, command)
        };
        let (command_id, also) = command.map_or((Uuid::nil(), None), |(id, op)| (id, Some(op)));
        let hub = self.clone();
        self.spawn(async move {
            let how = Telling {
                session: &hub.session,
                keys: hub.keys(),
                timeout: hub.config.grounding_timeout,
                robot: robot_context,
                also,
                command_id,
            };
            hub.corrections.tell(&how, vec![found]).await;
        });
    }
}
