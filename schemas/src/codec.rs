//! The envelope every payload travels in.
//!
//! Layout: `version: u16 LE`, `kind: u16 LE`, then the postcard encoding of the message.
//! The fixed header lets a receiver refuse a message from a newer or older fleet before it
//! tries to parse it, and refuse a message sent to the wrong key before it misreads it.

use serde::{Serialize, de::DeserializeOwned};

/// Version of the wire protocol. Bumped on any change that is not an appended enum variant.
/// 3: `ServiceHealth` carries named counters; a `Belief` its last declaration; a
/// `WorldObject` its provenance. 4: `RobotState` carries the robot's world revision.
/// 5: `Action::Navigate` carries what to keep away from; `DialogueContext` what was referred
/// to, what to avoid and where the last mission began; a pending question its corrected
/// utterance; `Grounding` and `Action` gain variants.
pub const PROTOCOL_VERSION: u16 = 5;

const HEADER_LEN: usize = 4;

/// A type that travels on the wire. `KIND` is unique across the protocol.
pub trait Message: Serialize + DeserializeOwned {
    /// Numeric tag written in the envelope header.
    const KIND: u16;
    /// Type name, used in logs, error messages and recording schemas.
    const NAME: &'static str;
}

#[derive(Debug, thiserror::Error)]
pub enum EncodeError {
    #[error("cannot encode {name}: {source}")]
    Postcard {
        name: &'static str,
        #[source]
        source: postcard::Error,
    },
}

#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum DecodeError {
    #[error("{expected}: payload truncated ({len} bytes)")]
    Truncated { expected: &'static str, len: usize },
    #[error("{expected}: protocol version {found}, this build speaks {PROTOCOL_VERSION}")]
    UnknownVersion { expected: &'static str, found: u16 },
    #[error("expected {expected} (kind {expected_kind}), got message kind {found}")]
    WrongKind {
        expected: &'static str,
        expected_kind: u16,
        found: u16,
    },
    #[error("{expected}: {count} trailing bytes after the message")]
    TrailingBytes {
        expected: &'static str,
        count: usize,
    },
    #[error("{expected}: malformed payload: {reason}")]
    Malformed {
        expected: &'static str,
        reason: String,
    },
}

/// Encodes `msg` in the versioned envelope.
pub fn encode<M: Message>(msg: &M) -> Result<Vec<u8>, EncodeError> {
    let mut out = Vec::with_capacity(64);
    out.extend_from_slice(&PROTOCOL_VERSION.to_le_bytes());
    out.extend_from_slice(&M::KIND.to_le_bytes());
    postcard::to_io(msg, &mut out).map_err(|source| EncodeError::Postcard {
        name: M::NAME,
        source,
    })?;
    Ok(out)
}

/// Decodes a message of type `M`, refusing anything but exactly one well-formed `M` in its
/// canonical encoding.
pub fn decode<M: Message>(bytes: &[u8]) -> Result<M, DecodeError> {
    let expected = M::NAME;
    if bytes.len() < HEADER_LEN {
        return Err(DecodeError::Truncated {
            expected,
            len: bytes.len(),
        });
    }
    let version = u16::from_le_bytes([bytes[0], bytes[1]]);
    if version != PROTOCOL_VERSION {
        return Err(DecodeError::UnknownVersion {
            expected,
            found: version,
        });
    }
    let kind = u16::from_le_bytes([bytes[2], bytes[3]]);
    if kind != M::KIND {
        return Err(DecodeError::WrongKind {
            expected,
            expected_kind: M::KIND,
            found: kind,
        });
    }
    let body = &bytes[HEADER_LEN..];
    match postcard::take_from_bytes::<M>(body) {
        // One message, one byte string: an overlong number (postcard's varints accept
        // `0x80 0x00` for 0) would let two payloads that differ mean the same message.
        Ok((msg, [])) => match postcard::to_allocvec(&msg) {
            Ok(again) if again == body => Ok(msg),
            _ => Err(DecodeError::Malformed {
                expected,
                reason: "not the canonical encoding (a number written too long)".into(),
            }),
        },
        Ok((_, rest)) => Err(DecodeError::TrailingBytes {
            expected,
            count: rest.len(),
        }),
        Err(postcard::Error::DeserializeUnexpectedEnd) => Err(DecodeError::Truncated {
            expected,
            len: bytes.len(),
        }),
        Err(e) => Err(DecodeError::Malformed {
            expected,
            reason: e.to_string(),
        }),
    }
}

/// Views published as JSON for people and tools outside the protocol (a mission's tree).
/// They carry no envelope: a JSON consumer needs no version header to read them.
pub trait JsonView: Serialize + DeserializeOwned {}

impl JsonView for crate::behavior::MissionTree {}

/// Encodes a JSON view.
pub fn encode_json<V: JsonView>(view: &V) -> Result<Vec<u8>, serde_json::Error> {
    serde_json::to_vec(view)
}

/// Decodes a JSON view.
pub fn decode_json<V: JsonView>(bytes: &[u8]) -> Result<V, serde_json::Error> {
    serde_json::from_slice(bytes)
}

/// Reads the message kind of an envelope without decoding it (for recorders and routers).
pub fn peek_kind(bytes: &[u8]) -> Option<(u16, u16)> {
    if bytes.len() < HEADER_LEN {
        return None;
    }
    Some((
        u16::from_le_bytes([bytes[0], bytes[1]]),
        u16::from_le_bytes([bytes[2], bytes[3]]),
    ))
}

/// Implements [`Message`] for a list of `Type = kind` pairs, keeping every kind in one place.
macro_rules! messages {
    ($($m:ident :: $ty:ident = $kind:literal),+ $(,)?) => {
        $(impl Message for $m::$ty {
            const KIND: u16 = $kind;
            const NAME: &'static str = stringify!($ty);
        })+
        /// Every `(kind, name)` pair of the protocol.
        pub const ALL_KINDS: &[(u16, &str)] = &[$(($kind, stringify!($ty))),+];
    };
}

use crate::{behavior, common, grounding, mission, operator, sim, world};

messages! {
    world::WorldObject = 1,
    world::WorldQuery = 2,
    world::WorldSnapshot = 3,
    world::WorldChange = 4,
    world::WorldEdit = 5,
    world::EditReply = 6,
    world::Inconsistency = 7,
    sim::DriveCommand = 20,
    sim::Odometry = 21,
    sim::Detections = 22,
    sim::GroundTruth = 23,
    sim::TruthQuery = 24,
    sim::LidarFrame = 25,
    sim::LaserScan = 26,
    sim::ArmCommand = 27,
    sim::ArmReply = 28,
    mission::RobotCommand = 40,
    mission::CommandAck = 41,
    mission::MissionEvent = 42,
    mission::RobotState = 43,
    behavior::ActionGoal = 44,
    behavior::GoalAck = 45,
    behavior::CancelGoal = 46,
    behavior::ActionFeedback = 47,
    behavior::ActionResult = 48,
    grounding::GroundRequest = 60,
    grounding::GroundReply = 61,
    grounding::CorrectionRequest = 62,
    grounding::CorrectionReply = 63,
    operator::Utterance = 80,
    operator::SayReply = 81,
    operator::OperatorEvent = 82,
    operator::RosterQuery = 83,
    operator::Roster = 84,
    common::ServiceError = 100,
    common::HealthQuery = 101,
    common::ServiceHealth = 102,
}
