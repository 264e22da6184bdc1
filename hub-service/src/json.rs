//! The JSON forms of the hub's replies and events: what `say --json` prints, one object a
//! line, and what the hub's text interface (`operator/<id>/say`, `operator/<id>/replies`)
//! answers, for clients that do not link this project (docs/zenoh-api.md).

use schemas::mission::{MissionStatus, RobotState};
use schemas::operator::{OperatorEvent, Roster, RosterEntry, SayReply};
use serde_json::{Value, json};

pub fn status_word(s: MissionStatus) -> &'static str {
    match s {
        MissionStatus::Running => "running",
        MissionStatus::Succeeded => "succeeded",
        MissionStatus::Failed => "failed",
        MissionStatus::Canceled => "canceled",
    }
}

/// The hub's answer to an utterance.
pub fn say_reply(reply: &SayReply) -> Value {
    match reply {
        SayReply::Dispatched {
            command_id,
            robot,
            actions,
            summary,
        } => json!({
            "type": "dispatched",
            "robot": robot,
            "command_id": command_id.to_string(),
            "summary": summary,
            "actions": serde_json::to_value(actions).unwrap_or_default(),
        }),
        SayReply::Question {
            robot,
            text,
            candidates,
        } => json!({
            "type": "question",
            "robot": robot,
            "text": text,
            "candidates": candidates
                .iter()
                .map(|c| json!({"object": c.object.to_string(), "phrase": c.phrase}))
                .collect::<Vec<_>>(),
        }),
        SayReply::NotUnderstood {
            unknown_words,
            text,
        } => json!({"type": "not_understood", "unknown_words": unknown_words, "text": text}),
        SayReply::Noted { text } => json!({"type": "noted", "text": text}),
        SayReply::Refused { text } => json!({"type": "refused", "text": text}),
        SayReply::Answered { text } => json!({"type": "answered", "text": text}),
        SayReply::Acknowledged { text } => json!({"type": "acknowledged", "text": text}),
    }
}

/// A robot's word about a command: progress, a correction, the outcome.
pub fn event(e: &OperatorEvent) -> Value {
    json!({
        "type": "event",
        "robot": e.robot,
        "command_id": e.command_id.to_string(),
        "status": status_word(e.status),
        "final": e.status.is_final(),
        "text": e.text,
    })
}

/// One exchange: who said what (to which robot, if named) and the hub's answer.
pub fn said(operator: &str, robot: Option<&str>, text: &str, reply: &SayReply) -> Value {
    json!({
        "type": "said",
        "operator": operator,
        "robot": robot,
        "text": text,
        "reply": say_reply(reply),
    })
}

/// A robot's published state.
pub fn robot_state(s: &RobotState) -> Value {
    json!({
        "type": "state",
        "robot": s.robot,
        "platform": s.platform.name(),
        "pose": {"x": s.pose.x, "y": s.pose.y, "yaw": s.pose.yaw},
        "battery": s.battery,
        "mission": s.mission.map(|(id, status)| json!({
            "command_id": id.to_string(),
            "status": status_word(status),
        })),
        "world_revision": s.world_revision,
    })
}

/// The fleet as the hub sees it.
pub fn roster(r: &Roster) -> Value {
    json!({
        "type": "roster",
        "robots": r.robots.iter().map(|e| roster_entry(&e.robot, Some(e))).collect::<Vec<_>>(),
    })
}

/// One robot of a roster; what the hub has not heard yet is `null`.
pub fn roster_entry(robot: &str, e: Option<&RosterEntry>) -> Value {
    json!({
        "robot": robot,
        "platform": e.and_then(|e| e.platform).map(|p| p.name()),
        "pose": e.and_then(|e| e.pose).map(|p| json!({"x": p.x, "y": p.y, "yaw": p.yaw})),
        "battery": e.and_then(|e| e.battery),
        "mission": e.and_then(|e| e.mission).map(|(id, status)| json!({
            "command_id": id.to_string(),
            "status": status_word(status),
        })),
        "last_seen_ms": e.and_then(|e| e.last_seen_ms),
        "world_revision": e.and_then(|e| e.world_revision),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use uuid::Uuid;

    #[test]
    fn replies_and_events_have_a_type_and_their_fields() {
        let noted = say_reply(&SayReply::Noted {
            text: "Noted: x.".into(),
        });
        assert_eq!(noted, json!({"type": "noted", "text": "Noted: x."}));
        let e = event(&OperatorEvent {
            command_id: Uuid::nil(),
            robot: "husky".into(),
            status: MissionStatus::Succeeded,
            text: "I reached the cone.".into(),
        });
        assert_eq!(e["type"], "event");
        assert_eq!(e["status"], "succeeded");
        assert_eq!(e["final"], true);
        assert_eq!(e["command_id"], Uuid::nil().to_string());
    }
}
