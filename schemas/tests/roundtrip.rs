//! Every message survives encode → decode unchanged, and decode refuses damaged envelopes.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;

use schemas::codec::{ALL_KINDS, peek_kind};
use schemas::common::{
    Capability, Count, HealthQuery, Platform, Pose2, ServiceError, ServiceHealth, Twist2, Vec2,
};
use schemas::grounding::*;
use schemas::mission::*;
use schemas::operator::*;
use schemas::sim::*;
use schemas::world::*;
use schemas::{DecodeError, Message, PROTOCOL_VERSION, decode, encode};
use uuid::Uuid;

fn id(n: u128) -> Uuid {
    Uuid::from_u128(n)
}

fn object() -> WorldObject {
    let mut properties = BTreeMap::new();
    properties.insert(
        "full".to_string(),
        Belief {
            alpha: 2.0,
            beta: 1.0,
            declared: Some(Declaration {
                by: Source::Operator("op".into()),
                value: true,
                unix_ms: 5,
            }),
        },
    );
    WorldObject {
        id: id(7),
        category: Category::Object,
        object_type: "cone".into(),
        subtype: Some("traffic".into()),
        label: None,
        pose: Pose2::new(6.0, 1.5, 0.0),
        velocity: Vec2::default(),
        geometry: Geometry::Box {
            length: 0.4,
            width: 0.4,
        },
        color: Some("orange".into()),
        properties,
        source: Source::Robot("husky".into()),
        observations: 3,
        updated_unix_ms: 1_700_000_000_000,
        revision: 12,
        provenance: vec![
            Provenance {
                source: Source::Robot("husky".into()),
                act: Act::Created,
                unix_ms: 1,
            },
            Provenance {
                source: Source::Operator("op".into()),
                act: Act::Declared {
                    property: "full".into(),
                    value: true,
                },
                unix_ms: 2,
            },
            Provenance {
                source: Source::Robot("ur5".into()),
                act: Act::Measured {
                    property: "full".into(),
                    p_true: 0.2,
                },
                unix_ms: 3,
            },
        ],
    }
}

fn goal() -> Goal {
    Goal {
        object: id(7),
        phrase: "the cone".into(),
        object_type: "cone".into(),
        position: Vec2::new(6.0, 1.5),
    }
}

fn navigate() -> Action {
    Action::Navigate {
        goal: goal(),
        relation: Relation::At,
        modifiers: vec![Modifier::Covertly],
        avoid: vec![],
    }
}

fn roundtrip<M: Message + PartialEq + std::fmt::Debug>(msg: M) {
    let bytes = encode(&msg).expect("encodes");
    assert_eq!(peek_kind(&bytes), Some((PROTOCOL_VERSION, M::KIND)));
    let back: M = decode(&bytes).expect("decodes");
    assert_eq!(back, msg, "{} changed in a round trip", M::NAME);
    rejects_damage::<M>(&bytes);
}

/// Truncation anywhere, a trailing byte and a wrong version are all refused with their error.
fn rejects_damage<M: Message + std::fmt::Debug>(bytes: &[u8]) {
    for cut in 0..bytes.len() {
        let err = decode::<M>(&bytes[..cut]).expect_err("truncated input must fail");
        assert!(
            matches!(
                err,
                DecodeError::Truncated { .. } | DecodeError::Malformed { .. }
            ),
            "{}: cut at {cut} gave {err:?}",
            M::NAME
        );
    }
    let mut longer = bytes.to_vec();
    longer.push(0);
    assert_eq!(
        decode::<M>(&longer).expect_err("trailing byte must fail"),
        DecodeError::TrailingBytes {
            expected: M::NAME,
            count: 1
        }
    );
    let mut other_version = bytes.to_vec();
    other_version[0] = other_version[0].wrapping_add(1);
    assert!(matches!(
        decode::<M>(&other_version),
        Err(DecodeError::UnknownVersion { .. })
    ));
}

#[test]
fn world_messages_roundtrip() {
    roundtrip(object());
    roundtrip(WorldQuery::All);
    roundtrip(WorldQuery::ById(id(1)));
    roundtrip(WorldQuery::ByType {
        object_type: Some("cone".into()),
        subtype: None,
    });
    roundtrip(WorldQuery::InPolygon(vec![
        Vec2::new(0.0, 0.0),
        Vec2::new(1.0, 0.0),
        Vec2::new(0.0, 1.0),
    ]));
    roundtrip(WorldQuery::InRegion(id(3)));
    roundtrip(WorldQuery::ByLabel("alpha".into()));
    roundtrip(WorldQuery::Nearest {
        point: Vec2::new(1.0, -2.0),
        k: 5,
    });
    roundtrip(WorldQuery::ChangedSince(42));
    roundtrip(WorldSnapshot {
        revision: 4,
        objects: vec![object()],
    });
    roundtrip(WorldChange {
        revision: 5,
        change: ChangeKind::Inserted(object()),
    });
    roundtrip(WorldChange {
        revision: 6,
        change: ChangeKind::Modified(object()),
    });
    roundtrip(WorldChange {
        revision: 7,
        change: ChangeKind::Deleted(id(7)),
    });
    roundtrip(WorldEdit::Insert(object()));
    roundtrip(WorldEdit::Modify(object()));
    roundtrip(WorldEdit::Delete(id(7)));
    roundtrip(schemas::sim::LidarFrame {
        robot: "husky".into(),
        sim_time_ms: 100,
        robot_pose: Pose2::new(1.0, 2.0, 0.5),
        points: vec![Vec2::new(3.0, 4.0)],
    });
    roundtrip(WorldEdit::Evidence(Evidence {
        object: id(7),
        property: "full".into(),
        source: Source::Robot("ur5".into()),
        observation: Observation::Measured { p_true: 0.2 },
        unix_ms: 9,
    }));
    roundtrip(Inconsistency {
        object: id(7),
        property: "full".into(),
        declared: Declaration {
            by: Source::Operator("op".into()),
            value: true,
            unix_ms: 5,
        },
        measured_by: Source::Robot("ur5".into()),
        p_true: 0.1,
        revision: 12,
    });
    roundtrip(EditReply { revision: 9 });
}

#[test]
fn sim_messages_roundtrip() {
    roundtrip(DriveCommand {
        twist: Twist2 { v: 0.5, w: -0.1 },
    });
    roundtrip(Odometry {
        sim_time_ms: 1500,
        pose: Pose2::new(1.0, 2.0, 0.3),
        twist: Twist2 { v: 0.5, w: 0.0 },
        blocked: false,
        battery: 0.97,
    });
    roundtrip(Detections {
        robot: "husky".into(),
        sim_time_ms: 1500,
        robot_pose: Pose2::new(1.0, 2.0, 0.3),
        detections: vec![Detection {
            object_type: "cone".into(),
            subtype: None,
            color: Some("orange".into()),
            position: Vec2::new(6.0, 1.5),
            size: Some(Vec2::new(0.4, 0.4)),
            confidence: 0.9,
            is_person: false,
        }],
    });
    roundtrip(TruthQuery);
    roundtrip(ArmCommand::Push {
        target: Vec2::new(0.8, 0.1),
    });
    roundtrip(ArmCommand::Grasp {
        target: Vec2::new(0.9, 0.0),
    });
    roundtrip(ArmCommand::Lift { height: 0.3 });
    roundtrip(ArmCommand::Place {
        target: Vec2::new(1.0, 0.5),
    });
    roundtrip(ArmReply {
        outcome: ArmOutcome::TooHeavy,
        force_torque: vec![],
    });
    roundtrip(CorrectionRequest {
        robot: None,
        speaker: "op".into(),
        object: Uuid::from_u128(9),
        property: "full".into(),
        measured: true,
    });
    roundtrip(CorrectionReply { text: None });
    roundtrip(ArmReply {
        outcome: ArmOutcome::Done,
        force_torque: vec![[1.0, 0.2], [40.0, 9.5]],
    });
    roundtrip(LaserScan {
        robot: "husky".into(),
        sim_time_ms: 7,
        odom_pose: Pose2::new(1.0, 2.0, 0.5),
        angle_min: -3.1,
        angle_increment: 0.0175,
        max_range: 20.0,
        ranges: vec![1.5, f32::INFINITY, 19.9],
    });
    roundtrip(GroundTruth {
        scenario: "one-cone".into(),
        sim_time_ms: 10,
        robots: vec![TrueRobot {
            name: "husky".into(),
            platform: Platform::Husky,
            pose: Pose2::default(),
        }],
        objects: vec![TrueObject {
            id: "cone-1".into(),
            object_type: "cone".into(),
            pose: Pose2::new(6.0, 1.5, 0.0),
        }],
        people: vec![],
    });
}

#[test]
fn mission_messages_roundtrip() {
    let command = RobotCommand {
        command_id: id(11),
        operator: "op".into(),
        utterance: "drive to the cone".into(),
        body: CommandBody::Execute(Mission {
            actions: vec![
                navigate(),
                Action::Report,
                Action::Follow { goal: goal() },
                Action::Push { goal: goal() },
                Action::Clear { goal: goal() },
                Action::PickUp { goal: goal() },
                Action::Place { goal: goal() },
                Action::Inspect { goal: goal() },
                Action::Wait,
                Action::Modify {
                    modifiers: vec![Modifier::Quickly],
                },
                Action::Stop,
                Action::Navigate {
                    goal: goal(),
                    relation: Relation::Near,
                    modifiers: vec![],
                    avoid: vec![goal()],
                },
                Action::Turn { degrees: -90.0 },
                Action::Move { metres: 2.5 },
            ],
        }),
    };
    roundtrip(command.clone());
    roundtrip(RobotCommand {
        body: CommandBody::Append(Mission {
            actions: vec![Action::Report],
        }),
        ..command.clone()
    });
    roundtrip(RobotCommand {
        body: CommandBody::Stop,
        ..command
    });
    for outcome in [
        AckOutcome::Accepted,
        AckOutcome::Duplicate,
        AckOutcome::Rejected {
            reason: "busy".into(),
        },
    ] {
        roundtrip(CommandAck {
            command_id: id(11),
            outcome,
        });
    }
    roundtrip(MissionEvent {
        command_id: id(11),
        robot: "husky".into(),
        seq: 2,
        status: MissionStatus::Succeeded,
        text: "I reached the cone.".into(),
    });
    roundtrip(RobotState {
        robot: "husky".into(),
        platform: Platform::HuskyUr5,
        capabilities: vec![Capability::Drive, Capability::Push],
        pose: Pose2::new(1.0, 2.0, 0.5),
        twist: Twist2::default(),
        battery: 0.5,
        mission: Some((id(11), MissionStatus::Running)),
        path: vec![Vec2::new(1.0, 1.0)],
        unix_ms: 5,
        world_revision: Some(7),
    });
}

/// The candidates of "which cone?".
fn two_cones() -> Vec<Candidate> {
    vec![
        Candidate {
            object: id(1),
            phrase: "the left cone".into(),
        },
        Candidate {
            object: id(2),
            phrase: "the right cone".into(),
        },
    ]
}

#[test]
fn grounding_messages_roundtrip() {
    let candidates = two_cones();
    roundtrip(GroundRequest {
        utterance: "drive to the cone".into(),
        robot: Some(RobotContext {
            name: "husky".into(),
            pose: Pose2::default(),
            capabilities: vec![Capability::Drive],
        }),
        context: DialogueContext {
            pending: Some(PendingQuestion {
                utterance: "drive to the cone".into(),
                question: "Which cone?".into(),
                candidates: candidates.clone(),
                corrected: Some("drive to the cone".into()),
            }),
            previous_actions: vec![navigate()],
            referents: candidates.clone(),
            avoid: candidates.clone(),
            mission_start: Some(Vec2::new(1.0, -2.0)),
        },
        speaker: "op".into(),
    });
    for grounding in [
        Grounding::Actions {
            actions: vec![navigate()],
            sequencing: Sequencing::Append,
            summary: "navigate to the cone".into(),
        },
        Grounding::Facts {
            facts: vec![
                DeclaredFact {
                    subject: FactSubject::Object(id(1)),
                    property: "full".into(),
                    value: "true".into(),
                },
                DeclaredFact {
                    subject: FactSubject::Robot,
                    property: "location".into(),
                    value: "alpha".into(),
                },
                DeclaredFact {
                    subject: FactSubject::Speaker,
                    property: "role".into(),
                    value: "commander".into(),
                },
            ],
            summary: "noted".into(),
        },
        Grounding::Ambiguous {
            question: "Which cone?".into(),
            candidates: candidates.clone(),
        },
        Grounding::NoReferent {
            text: "I don't see a cone.".into(),
        },
        Grounding::NotUnderstood {
            unknown_words: vec!["flarb".into()],
            text: "I don't know the word \"flarb\".".into(),
        },
        Grounding::Negated {
            actions: vec![navigate()],
            text: "OK, I won't go to the cone.".into(),
        },
        Grounding::Answer {
            text: "The cone is 3 m ahead.".into(),
        },
        Grounding::Confirm {
            question: "I don't know \"drom\". Did you mean the drum?".into(),
            corrected: "go to the drum".into(),
            corrections: vec![Correction {
                typed: "drom".into(),
                read: "drum".into(),
            }],
        },
        Grounding::Dismissed {
            text: "OK, never mind.".into(),
        },
    ] {
        roundtrip(GroundReply {
            grounding,
            world_revision: 3,
            considered: vec![id(1)],
        });
    }
}

#[test]
fn operator_messages_roundtrip() {
    let candidates = two_cones();
    roundtrip(Utterance {
        utterance_id: id(21),
        operator: "op".into(),
        robot: Some("husky".into()),
        text: "drive to the cone".into(),
    });
    for reply in [
        SayReply::Dispatched {
            command_id: id(11),
            robot: "husky".into(),
            actions: vec![navigate()],
            summary: "navigate to the cone".into(),
        },
        SayReply::Question {
            robot: "husky".into(),
            text: "Which cone?".into(),
            candidates,
        },
        SayReply::NotUnderstood {
            unknown_words: vec!["flarb".into()],
            text: "?".into(),
        },
        SayReply::Refused {
            text: "no robot".into(),
        },
        SayReply::Noted {
            text: "Noted.".into(),
        },
        SayReply::Answered {
            text: "The cone is 3 m ahead.".into(),
        },
        SayReply::Acknowledged {
            text: "OK, I won't go to the cone.".into(),
        },
    ] {
        roundtrip(reply);
    }
    roundtrip(OperatorEvent {
        command_id: id(11),
        robot: "husky".into(),
        status: MissionStatus::Running,
        text: "On my way.".into(),
    });
    roundtrip(RosterQuery);
    roundtrip(Roster {
        robots: vec![RosterEntry {
            robot: "husky".into(),
            platform: Some(Platform::Husky),
            pose: Some(Pose2::default()),
            battery: Some(1.0),
            mission: None,
            last_seen_ms: Some(120),
            world_revision: Some(3),
        }],
    });
    roundtrip(ServiceError::new("bad request"));
    roundtrip(HealthQuery);
    roundtrip(ServiceHealth {
        service: "world/world-model".into(),
        malformed: 3,
        uptime_ms: 1000,
        counters: vec![Count {
            name: "table_hits".into(),
            value: 7,
        }],
    });
}

#[test]
fn kinds_are_unique() {
    let mut kinds: Vec<u16> = ALL_KINDS.iter().map(|(k, _)| *k).collect();
    kinds.sort_unstable();
    let before = kinds.len();
    kinds.dedup();
    assert_eq!(before, kinds.len(), "two message types share a kind");
}

#[test]
fn a_message_of_another_kind_is_refused() {
    let bytes = encode(&EditReply { revision: 1 }).expect("encodes");
    assert_eq!(
        decode::<WorldChange>(&bytes).expect_err("wrong kind"),
        DecodeError::WrongKind {
            expected: "WorldChange",
            expected_kind: WorldChange::KIND,
            found: EditReply::KIND,
        }
    );
}

#[test]
fn behavior_messages_roundtrip() {
    use schemas::behavior::*;
    for goal in [
        BehaviorGoal::Approach {
            goal: goal(),
            clearance: 0.3,
            mode: NavMode::Covert,
        },
        BehaviorGoal::DriveTo {
            goal: goal(),
            point: Vec2::new(1.0, 2.0),
            mode: NavMode::Normal,
        },
        BehaviorGoal::Follow {
            goal: goal(),
            distance: 2.0,
        },
        BehaviorGoal::Hold,
        BehaviorGoal::Describe,
        BehaviorGoal::Manipulate {
            verb: "push".into(),
            goal: Some(goal()),
        },
    ] {
        roundtrip(ActionGoal {
            goal_id: id(3),
            goal,
        });
    }
    roundtrip(GoalAck {
        goal_id: id(3),
        rejected: Some("busy".into()),
    });
    roundtrip(CancelGoal { goal_id: id(3) });
    roundtrip(ActionFeedback {
        goal_id: id(3),
        remaining: Some(2.5),
        text: "driving".into(),
    });
    roundtrip(ActionResult {
        goal_id: id(3),
        outcome: ActionOutcome::Aborted,
        text: "I am stuck.".into(),
    });
}

#[test]
fn a_mission_tree_roundtrips_as_json() {
    use schemas::behavior::*;
    let tree = MissionTree {
        robot: "husky".into(),
        commands: vec![id(1)],
        status: MissionStatus::Running,
        mode: NavMode::Normal,
        tree: TreeNode {
            kind: "sequence*".into(),
            name: "mission".into(),
            status: "running".into(),
            message: None,
            children: vec![TreeNode {
                kind: "condition".into(),
                name: "near(the cone)".into(),
                status: "failure".into(),
                message: Some("attempt to compare nil with number".into()),
                children: vec![],
            }],
        },
        expansions: vec!["near(the cone) failed: expanded with goto".into()],
        ticks: 3,
        unix_ms: 9,
    };
    let bytes = schemas::codec::encode_json(&tree).expect("encodes");
    let text = String::from_utf8(bytes.clone()).expect("utf-8");
    assert!(text.contains("\"kind\":\"condition\""), "{text}");
    assert_eq!(
        schemas::codec::decode_json::<MissionTree>(&bytes).expect("decodes"),
        tree
    );
}

/// Found by the `decode` fuzz target: postcard's varints also read `0x80 0x00` as 0, so an
/// empty polygon had two encodings. Only the canonical one decodes.
#[test]
fn an_overlong_number_is_refused() {
    let [v0, v1] = schemas::PROTOCOL_VERSION.to_le_bytes();
    let canonical = [v0, v1, 2, 0, 3, 0];
    assert_eq!(
        decode::<WorldQuery>(&canonical).unwrap(),
        WorldQuery::InPolygon(vec![])
    );
    let overlong = [v0, v1, 2, 0, 3, 0x80, 0];
    let err = decode::<WorldQuery>(&overlong).unwrap_err();
    assert!(err.to_string().contains("canonical"), "{err}");
}
