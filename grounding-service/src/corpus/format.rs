//! The corpus file format (documented in `docs/corpus.md`): JSON lines, one world or one
//! instruction per line.

use std::collections::BTreeMap;
use std::io::{BufRead, Write};

use schemas::common::{Pose2, Vec2};
use schemas::world::Category;
use serde::{Deserialize, Serialize};

use crate::semantics::symbols::Symbol;
use crate::semantics::world::{GroundingWorld, Thing};

/// One object of a corpus world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CorpusObject {
    pub id: String,
    #[serde(rename = "type")]
    pub class: String,
    pub x: f64,
    pub y: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub color: Option<String>,
    /// Waypoint names.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub properties: BTreeMap<String, f64>,
    /// What kind of its class it is ("wooden"), where the world model knows.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub subtype: Option<String>,
    /// Its category where the class does not say it (a person, a region): the synthetic
    /// corpus leaves it out, and a waypoint is a waypoint, anything else an object.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub category: Option<Category>,
}

/// A world: the robot at the origin facing +x, and its objects.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CorpusWorld {
    pub world: usize,
    pub objects: Vec<CorpusObject>,
    /// The robot's name ("you") [default: husky].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot: Option<String>,
    /// Who "me" is [default: operator].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speaker: Option<String>,
}

impl CorpusWorld {
    pub fn grounding_world(&self) -> GroundingWorld {
        GroundingWorld {
            viewpoint: Pose2::default(),
            things: self
                .objects
                .iter()
                .map(|o| Thing {
                    id: o.id.clone(),
                    class: o.class.clone(),
                    category: o.category.unwrap_or(if o.class == "waypoint" {
                        Category::Waypoint
                    } else {
                        Category::Object
                    }),
                    position: Vec2::new(o.x, o.y),
                    label: o.label.clone(),
                    color: o.color.clone(),
                    subtype: o.subtype.clone(),
                    properties: o.properties.clone(),
                })
                .collect(),
            speaker: self.speaker.clone().unwrap_or_else(|| "operator".into()),
            robot: self.robot.clone().unwrap_or_else(|| "husky".into()),
        }
    }

    /// Objects that are not waypoints, as the runtime table counts them.
    pub fn object_count(&self) -> usize {
        self.objects
            .iter()
            .filter(|o| o.class != "waypoint")
            .count()
    }
}

/// One annotated instruction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Example {
    pub id: usize,
    pub world: usize,
    pub text: String,
    /// The bracketed parse the annotation belongs to.
    pub parse: String,
    /// The true symbols of each phrase of the parse, in pre-order.
    pub phrases: Vec<Vec<Symbol>>,
}

#[derive(Debug, thiserror::Error)]
pub enum CorpusError {
    #[error("{file}:{line}: {message}")]
    Format {
        file: String,
        line: usize,
        message: String,
    },
    #[error("{file}: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
}

/// Reads a corpus directory's `worlds.jsonl` and `instructions.jsonl`.
pub fn read_dir(dir: &std::path::Path) -> Result<(Vec<CorpusWorld>, Vec<Example>), CorpusError> {
    let open = |name: &str| {
        std::fs::File::open(dir.join(name))
            .map(std::io::BufReader::new)
            .map_err(|source| CorpusError::Io {
                file: dir.join(name).display().to_string(),
                source,
            })
    };
    Ok((
        read_lines("worlds.jsonl", open("worlds.jsonl")?)?,
        read_lines("instructions.jsonl", open("instructions.jsonl")?)?,
    ))
}

/// The shipped corpus (for tests and benchmarks, which run from the source tree).
pub fn shipped_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/corpus")
}

/// Reads JSON lines of `T`, naming the line of any bad record.
pub fn read_lines<T: for<'de> Deserialize<'de>>(
    file: &str,
    reader: impl BufRead,
) -> Result<Vec<T>, CorpusError> {
    let mut out = Vec::new();
    for (n, line) in reader.lines().enumerate() {
        let line = line.map_err(|source| CorpusError::Io {
            file: file.into(),
            source,
        })?;
        if line.trim().is_empty() {
            continue;
        }
        let record = serde_json::from_str(&line).map_err(|e| CorpusError::Format {
            file: file.into(),
            line: n + 1,
            message: e.to_string(),
        })?;
        out.push(record);
    }
    Ok(out)
}

pub fn write_lines<T: Serialize>(
    file: &str,
    mut writer: impl Write,
    records: &[T],
) -> Result<(), CorpusError> {
    for r in records {
        let line = serde_json::to_string(r).map_err(|e| CorpusError::Format {
            file: file.into(),
            line: 0,
            message: e.to_string(),
        })?;
        writeln!(writer, "{line}").map_err(|source| CorpusError::Io {
            file: file.into(),
            source,
        })?;
    }
    Ok(())
}
