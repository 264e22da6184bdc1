//! Field order is protocol: these bytes may only change together with `PROTOCOL_VERSION`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use schemas::common::{Pose2, Twist2};
use schemas::encode;
use schemas::mission::{AckOutcome, CommandAck, MissionEvent, MissionStatus};
use schemas::sim::{DriveCommand, Odometry};
use uuid::Uuid;

#[test]
fn drive_command_bytes() {
    let bytes = encode(&DriveCommand {
        twist: Twist2 { v: 1.0, w: -0.5 },
    })
    .expect("encodes");
    let mut expected = vec![5, 0, 20, 0];
    expected.extend_from_slice(&1.0f64.to_le_bytes());
    expected.extend_from_slice(&(-0.5f64).to_le_bytes());
    assert_eq!(bytes, expected);
}

#[test]
fn odometry_bytes() {
    let bytes = encode(&Odometry {
        sim_time_ms: 300,
        pose: Pose2::new(0.0, 0.0, 0.0),
        twist: Twist2::default(),
        blocked: true,
        battery: 1.0,
    })
    .expect("encodes");
    let mut expected = vec![5, 0, 21, 0, 0xac, 0x02];
    expected.extend_from_slice(&[0; 40]);
    expected.push(1);
    expected.extend_from_slice(&1.0f32.to_le_bytes());
    assert_eq!(bytes, expected);
}

#[test]
fn mission_event_and_ack_bytes() {
    let id = Uuid::from_u128(0x0102_0304_0506_0708_090a_0b0c_0d0e_0f10);
    let ack = encode(&CommandAck {
        command_id: id,
        outcome: AckOutcome::Duplicate,
    })
    .expect("encodes");
    let mut expected = vec![5, 0, 41, 0, 16];
    expected.extend(1..=16u8);
    expected.push(1);
    assert_eq!(ack, expected);

    let event = encode(&MissionEvent {
        command_id: id,
        robot: "h".into(),
        seq: 1,
        status: MissionStatus::Failed,
        text: "no".into(),
    })
    .expect("encodes");
    let mut expected = vec![5, 0, 42, 0, 16];
    expected.extend(1..=16u8);
    expected.extend_from_slice(&[1, b'h', 1, 2, 2, b'n', b'o']);
    assert_eq!(event, expected);
}

#[test]
fn service_health_bytes() {
    let bytes = encode(&schemas::common::ServiceHealth {
        service: "g".into(),
        malformed: 1,
        uptime_ms: 300,
        counters: vec![schemas::common::Count {
            name: "h".into(),
            value: 3,
        }],
    })
    .expect("encodes");
    assert_eq!(bytes, [5, 0, 102, 0, 1, b'g', 1, 0xac, 0x02, 1, 1, b'h', 3]);
}

#[test]
fn behavior_goal_ack_and_result_bytes() {
    use schemas::behavior::{ActionOutcome, ActionResult, CancelGoal, GoalAck};
    let id = Uuid::from_u128(0x0102_0304_0506_0708_090a_0b0c_0d0e_0f10);
    let mut expected = vec![5, 0, 45, 0, 16];
    expected.extend(1..=16u8);
    expected.extend_from_slice(&[1, 1, b'x']);
    let ack = encode(&GoalAck {
        goal_id: id,
        rejected: Some("x".into()),
    })
    .expect("encodes");
    assert_eq!(ack, expected);

    let mut expected = vec![5, 0, 46, 0, 16];
    expected.extend(1..=16u8);
    assert_eq!(
        encode(&CancelGoal { goal_id: id }).expect("encodes"),
        expected
    );

    let mut expected = vec![5, 0, 48, 0, 16];
    expected.extend(1..=16u8);
    expected.extend_from_slice(&[2, 2, b'o', b'k']);
    let result = encode(&ActionResult {
        goal_id: id,
        outcome: ActionOutcome::Canceled,
        text: "ok".into(),
    })
    .expect("encodes");
    assert_eq!(result, expected);
}

#[test]
fn arm_grasp_lift_place_and_correction_bytes() {
    use schemas::common::Vec2;
    use schemas::grounding::{CorrectionReply, CorrectionRequest};
    use schemas::sim::{ArmCommand, ArmOutcome, ArmReply};
    let mut expected = vec![5, 0, 27, 0, 1];
    expected.extend_from_slice(&0.5f64.to_le_bytes());
    expected.extend_from_slice(&(-0.25f64).to_le_bytes());
    let grasp = ArmCommand::Grasp {
        target: Vec2::new(0.5, -0.25),
    };
    assert_eq!(encode(&grasp).expect("encodes"), expected);

    let mut expected = vec![5, 0, 27, 0, 2];
    expected.extend_from_slice(&0.3f64.to_le_bytes());
    assert_eq!(
        encode(&ArmCommand::Lift { height: 0.3 }).expect("encodes"),
        expected
    );

    let reply = ArmReply {
        outcome: ArmOutcome::NoGrasp,
        force_torque: vec![],
    };
    assert_eq!(encode(&reply).expect("encodes"), vec![5, 0, 28, 0, 4, 0]);

    let id = Uuid::from_u128(0x0102_0304_0506_0708_090a_0b0c_0d0e_0f10);
    let mut expected = vec![5, 0, 62, 0, 0, 2, b'o', b'p', 16];
    expected.extend(1..=16u8);
    expected.extend_from_slice(&[4, b'f', b'u', b'l', b'l', 0]);
    let request = CorrectionRequest {
        robot: None,
        speaker: "op".into(),
        object: id,
        property: "full".into(),
        measured: false,
    };
    assert_eq!(encode(&request).expect("encodes"), expected);
    assert_eq!(
        encode(&CorrectionReply {
            text: Some("x".into())
        })
        .expect("encodes"),
        vec![5, 0, 63, 0, 1, 1, b'x']
    );
}

#[test]
fn turn_and_move_commands_and_an_acknowledgement_bytes() {
    use schemas::mission::{Action, CommandBody, Mission, RobotCommand};
    use schemas::operator::SayReply;
    let id = Uuid::from_u128(0x0102_0304_0506_0708_090a_0b0c_0d0e_0f10);
    let command = encode(&RobotCommand {
        command_id: id,
        operator: "o".into(),
        utterance: "u".into(),
        body: CommandBody::Execute(Mission {
            actions: vec![
                Action::Turn { degrees: 90.0 },
                Action::Move { metres: -2.0 },
            ],
        }),
    })
    .expect("encodes");
    let mut expected = vec![5, 0, 40, 0, 16];
    expected.extend(1..=16u8);
    expected.extend_from_slice(&[1, b'o', 1, b'u', 0, 2, 11]);
    expected.extend_from_slice(&90.0f64.to_le_bytes());
    expected.push(12);
    expected.extend_from_slice(&(-2.0f64).to_le_bytes());
    assert_eq!(command, expected);
    assert_eq!(
        encode(&SayReply::Acknowledged { text: "ok".into() }).expect("encodes"),
        vec![5, 0, 81, 0, 6, 2, b'o', b'k']
    );
    assert_eq!(
        encode(&SayReply::Answered { text: "ok".into() }).expect("encodes"),
        vec![5, 0, 81, 0, 5, 2, b'o', b'k']
    );
}
