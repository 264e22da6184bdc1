//! Recording runs of the fleet in MCAP, and reading them back.
//!
//! - [`writer`]: the MCAP file: a channel per key expression with the bytes as they
//!   travelled (a schema record naming the message type and protocol version), chunked,
//!   LZ4-compressed, indexed, a chunk closed every second.
//! - [`foxglove`]: the viewer channels, in Foxglove's well-known JSON schemas.
//! - [`recorder`]: `operator-hub record` (and `demo --record`): the subscriber that writes.
//! - [`replay`]: `operator-hub replay` and `inspect`.
//!
//! Queries and their replies (commands, utterances) are not publications and are not seen by
//! a subscriber; their effects are: the hub publishes every exchange on `operator/<o>/said`
//! and the robots' words on `operator/<o>/replies`.

pub mod foxglove;
pub mod recorder;
pub mod replay;
pub mod writer;

pub use recorder::{RecordStats, record};
