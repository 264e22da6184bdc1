//! The fleet's wire protocol: pure data, no I/O.
//!
//! # Layout
//! - [`codec`]: the versioned envelope. [`encode`] and [`decode`] are the only ways a message
//!   becomes bytes and back; `decode` rejects truncated input, trailing bytes, a wrong protocol
//!   version and a payload of another message kind, each with its own [`DecodeError`].
//! - [`keys`]: every Zenoh key expression the fleet uses, built by one function each.
//! - [`common`]: geometry and platform vocabulary shared by all messages.
//! - [`world`]: the Intelligence World Model's objects, queries, edits and change feed.
//! - [`sim`]: simulator ↔ robot agent (actuation, odometry, detections) and ground truth.
//! - [`mission`]: hub ↔ robot (grounded action symbols, commands, mission events, robot state).
//! - [`grounding`]: hub ↔ grounding service (utterance + context → symbols).
//! - [`operator`]: operator ↔ hub (utterances, immediate answers, the reply stream).
//!
//! Field and variant order is the protocol: postcard encodes by position, so reordering a field
//! or a variant changes the bytes. Append new variants at the end and bump
//! [`PROTOCOL_VERSION`] for anything else; `tests/golden.rs` pins the bytes of sample messages.

pub mod behavior;
pub mod codec;
pub mod common;
pub mod grounding;
pub mod keys;
pub mod mission;
pub mod operator;
pub mod sim;
pub mod world;

pub use codec::{DecodeError, EncodeError, Message, PROTOCOL_VERSION, decode, encode};
