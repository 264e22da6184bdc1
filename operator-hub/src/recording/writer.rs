//! Writing a recording: every message as it travelled, on a channel named after its key
//! expression, and beside it the viewer channels in Foxglove's schemas.
//!
//! Channel encodings: `fleet-postcard` (the fleet's envelope; the schema record names the
//! message type, e.g. `fleet.RobotState`, and the protocol version), `json` (the fleet's own
//! JSON views and the Foxglove channels, each with a `jsonschema` schema), `fleet-raw`
//! (anything else, no schema). The file is chunked (a chunk closed at least every second,
//! so a killed recorder leaves everything up to the last second readable), LZ4-compressed
//! and indexed.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use mcap::records::MessageHeader;
use mcap::{Compression, WriteOptions, Writer};
use schemas::PROTOCOL_VERSION;
use schemas::codec::ALL_KINDS;

use super::foxglove::Schema;

/// Message encoding of the fleet's postcard channels.
pub const POSTCARD: &str = "fleet-postcard";
/// Message encoding of payloads that are neither postcard nor JSON.
pub const RAW: &str = "fleet-raw";
/// Channel metadata marking a query's reply (recorded, never republished as a put).
pub const ZENOH_KIND: &str = "zenoh";

/// How one payload is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Encoding {
    /// The fleet envelope of this kind.
    Postcard {
        kind: u16,
    },
    Json,
    Raw,
}

/// What a payload is, from its bytes.
pub fn classify(bytes: &[u8]) -> Encoding {
    if bytes.len() >= 4 {
        let version = u16::from_le_bytes([bytes[0], bytes[1]]);
        let kind = u16::from_le_bytes([bytes[2], bytes[3]]);
        if version == PROTOCOL_VERSION && ALL_KINDS.iter().any(|(k, _)| *k == kind) {
            return Encoding::Postcard { kind };
        }
    }
    if bytes.first() == Some(&b'{') && serde_json::from_slice::<serde_json::Value>(bytes).is_ok() {
        return Encoding::Json;
    }
    Encoding::Raw
}

fn kind_name(kind: u16) -> &'static str {
    ALL_KINDS
        .iter()
        .find(|(k, _)| *k == kind)
        .map_or("Unknown", |(_, n)| n)
}

/// What can go wrong recording or replaying.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("{path}: {source}")]
    File {
        path: String,
        source: std::io::Error,
    },
    #[error("the recording: {0}")]
    Mcap(#[from] mcap::McapError),
    #[error(transparent)]
    Wire(#[from] fleet_net::WireError),
    #[error(transparent)]
    Encode(#[from] schemas::EncodeError),
    #[error("--speed must be above 0, not {0}")]
    Speed(f64),
}

/// An open recording.
pub struct RecordingWriter {
    writer: Writer<BufWriter<File>>,
    channels: HashMap<(String, Encoding, bool), u16>,
    schemas: HashMap<Encoding, u16>,
    viewer_schemas: HashMap<Schema, u16>,
    sequence: u32,
    pub messages: u64,
    pub bytes: u64,
}

impl RecordingWriter {
    pub fn create(path: &Path) -> Result<RecordingWriter, RecordError> {
        let file = File::create(path).map_err(|source| RecordError::File {
            path: path.display().to_string(),
            source,
        })?;
        let writer = WriteOptions::new()
            .compression(Some(Compression::Lz4))
            .chunk_size(Some(1 << 20))
            .profile("")
            .library(format!("operator-hub {}", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))?;
        Ok(RecordingWriter {
            writer,
            channels: HashMap::new(),
            schemas: HashMap::new(),
            viewer_schemas: HashMap::new(),
            sequence: 0,
            messages: 0,
            bytes: 0,
        })
    }

    fn schema_for(&mut self, encoding: Encoding) -> Result<u16, RecordError> {
        if let Some(id) = self.schemas.get(&encoding) {
            return Ok(*id);
        }
        let id = match encoding {
            Encoding::Postcard { kind } => {
                let description = format!(
                    "postcard in the fleet envelope: u16 LE protocol version {PROTOCOL_VERSION}, u16 LE kind {kind}, then the postcard encoding of schemas::{} (see the schemas crate)",
                    kind_name(kind)
                );
                self.writer.add_schema(
                    &format!("fleet.{}", kind_name(kind)),
                    POSTCARD,
                    description.as_bytes(),
                )?
            }
            // The fleet's JSON views: objects, described where their keys are documented
            // (docs/zenoh-api.md).
            Encoding::Json => self.writer.add_schema(
                "fleet.JsonView",
                "jsonschema",
                br#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"fleet.JsonView","description":"A JSON view the fleet publishes (docs/zenoh-api.md)","type":"object"}"#,
            )?,
            Encoding::Raw => 0,
        };
        self.schemas.insert(encoding, id);
        Ok(id)
    }

    fn channel_for(
        &mut self,
        topic: &str,
        encoding: Encoding,
        reply: bool,
    ) -> Result<u16, RecordError> {
        let key = (topic.to_string(), encoding, reply);
        if let Some(id) = self.channels.get(&key) {
            return Ok(*id);
        }
        let schema = self.schema_for(encoding)?;
        let mut metadata = BTreeMap::new();
        metadata.insert(
            ZENOH_KIND.to_string(),
            if reply { "reply" } else { "put" }.to_string(),
        );
        let message_encoding = match encoding {
            Encoding::Postcard { kind } => {
                metadata.insert("kind".to_string(), kind.to_string());
                metadata.insert("protocol_version".to_string(), PROTOCOL_VERSION.to_string());
                POSTCARD
            }
            Encoding::Json => "json",
            Encoding::Raw => RAW,
        };
        let id = self
            .writer
            .add_channel(schema, topic, message_encoding, &metadata)?;
        self.channels.insert(key, id);
        Ok(id)
    }

    fn write(&mut self, channel_id: u16, log_time: u64, data: &[u8]) -> Result<(), RecordError> {
        self.sequence = self.sequence.wrapping_add(1);
        let header = MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time,
            publish_time: log_time,
        };
        self.writer.write_to_known_channel(&header, data)?;
        self.messages += 1;
        self.bytes += data.len() as u64;
        Ok(())
    }

    /// A publication on `key`, as it travelled.
    pub fn fleet_message(
        &mut self,
        key: &str,
        log_time: u64,
        data: &[u8],
    ) -> Result<(), RecordError> {
        let id = self.channel_for(key, classify(data), false)?;
        self.write(id, log_time, data)
    }

    /// A query's reply from `key` (the world at the recording's start).
    pub fn fleet_reply(
        &mut self,
        key: &str,
        log_time: u64,
        data: &[u8],
    ) -> Result<(), RecordError> {
        let id = self.channel_for(key, classify(data), true)?;
        self.write(id, log_time, data)
    }

    /// A message for viewers in one of Foxglove's schemas.
    pub fn viewer_message(
        &mut self,
        topic: &str,
        schema: Schema,
        log_time: u64,
        message: &serde_json::Value,
    ) -> Result<(), RecordError> {
        let schema_id = match self.viewer_schemas.get(&schema) {
            Some(id) => *id,
            None => {
                let id = self.writer.add_schema(
                    schema.name(),
                    "jsonschema",
                    schema.json_schema().as_bytes(),
                )?;
                self.viewer_schemas.insert(schema, id);
                id
            }
        };
        let key = (format!("viewer:{topic}"), Encoding::Json, false);
        let channel_id = match self.channels.get(&key) {
            Some(id) => *id,
            None => {
                let id = self
                    .writer
                    .add_channel(schema_id, topic, "json", &BTreeMap::new())?;
                self.channels.insert(key, id);
                id
            }
        };
        self.write(channel_id, log_time, message.to_string().as_bytes())
    }

    /// Closes the current chunk and writes it out: everything so far survives a crash.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        Ok(self.writer.flush()?)
    }

    /// Writes the summary and the indexes.
    pub fn finish(mut self) -> Result<(), RecordError> {
        self.writer.finish()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use schemas::codec::encode;
    use schemas::operator::RosterQuery;

    #[test]
    fn payloads_are_told_apart_by_their_bytes() {
        let bytes = encode(&RosterQuery).unwrap();
        assert!(matches!(classify(&bytes), Encoding::Postcard { .. }));
        assert_eq!(classify(br#"{"type":"state"}"#), Encoding::Json);
        assert_eq!(classify(b"drive to the cone"), Encoding::Raw);
        assert_eq!(classify(b"{not json"), Encoding::Raw);
        // An envelope of another protocol version is not read as ours.
        let mut old = bytes.clone();
        old[0] = old[0].wrapping_add(1);
        assert_eq!(classify(&old), Encoding::Raw);
    }
}
