//! A site's own learning, in one directory: the examples its operators' answers annotated
//! (`dialogue.jsonl`, one [`DialogueExample`] per line) and the models retrained with them
//! (`adcg.model`, `dcg.model`, written by `grounding-service train --with-dialogue DIR --out
//! DIR`). A grounder serving the site records into the first and reads the second when it is
//! there, the shipped model when not.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::corpus::dialogue::DialogueExample;
use crate::corpus::format::CorpusError;
use crate::corpus::format::read_lines;
use crate::grounder::Reader;
use crate::model::loglinear::ModelError;
use crate::model::{Model, ModelKind};

/// The file of examples in a site directory.
pub const DIALOGUE_FILE: &str = "dialogue.jsonl";
/// The most examples a site's file takes; past it nothing more is recorded (and a warning
/// says so once). Each is a line of at most a hundred things, so the file stays under a few
/// hundred megabytes whatever the operators say.
pub const MAX_EXAMPLES: usize = 20_000;

#[derive(Debug, thiserror::Error)]
pub enum SiteError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: {source}")]
    Model {
        path: String,
        #[source]
        source: ModelError,
    },
    #[error(transparent)]
    Corpus(#[from] CorpusError),
}

/// A site directory.
#[derive(Debug, Clone)]
pub struct Site {
    dir: PathBuf,
}

impl Site {
    /// The site kept in `dir` (created if missing).
    pub fn open(dir: &Path) -> Result<Site, SiteError> {
        std::fs::create_dir_all(dir).map_err(|source| SiteError::Io {
            path: dir.display().to_string(),
            source,
        })?;
        Ok(Site {
            dir: dir.to_path_buf(),
        })
    }

    pub fn dialogue_path(&self) -> PathBuf {
        self.dir.join(DIALOGUE_FILE)
    }

    pub fn model_path(&self, kind: ModelKind) -> PathBuf {
        self.dir.join(format!("{}.model", kind.name()))
    }

    /// The site's model of `kind` if it has been retrained here, else the shipped one.
    pub fn reader(&self, kind: ModelKind) -> Result<Reader, SiteError> {
        let path = self.model_path(kind);
        let bytes = match std::fs::read(&path) {
            Ok(bytes) => bytes,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Reader::shipped(kind).map_err(|source| SiteError::Model {
                    path: "the shipped model".into(),
                    source,
                });
            }
            Err(source) => {
                return Err(SiteError::Io {
                    path: path.display().to_string(),
                    source,
                });
            }
        };
        let model = Model::from_bytes(&bytes).map_err(|source| SiteError::Model {
            path: path.display().to_string(),
            source,
        })?;
        Ok(Reader::Learned(std::sync::Arc::new(model)))
    }

    /// The examples recorded here (none when nothing has been).
    pub fn examples(&self) -> Result<Vec<DialogueExample>, SiteError> {
        let path = self.dialogue_path();
        match std::fs::File::open(&path) {
            Ok(file) => Ok(read_lines(
                &path.display().to_string(),
                std::io::BufReader::new(file),
            )?),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Vec::new()),
            Err(source) => Err(SiteError::Io {
                path: path.display().to_string(),
                source,
            }),
        }
    }

    /// A grounder for this site: `kind`'s model as retrained here (the shipped one if not;
    /// `None`: the rules), recording what operators' answers teach into the site.
    pub fn grounder(
        &self,
        parser: crate::parse::Parser,
        kind: Option<ModelKind>,
    ) -> Result<crate::ParseGrounder, SiteError> {
        let reader = match kind {
            Some(kind) => self.reader(kind)?,
            None => Reader::Rules,
        };
        let log = self.dialogue_log()?;
        tracing::info!(site = %self.dir.display(), examples = log.recorded(), "learning from the dialogue");
        Ok(crate::ParseGrounder::new(parser, reader).with_dialogue_log(log))
    }

    /// A log that appends to this site's examples.
    pub fn dialogue_log(&self) -> Result<DialogueLog, SiteError> {
        let recorded = self.examples()?.len();
        Ok(DialogueLog {
            path: self.dialogue_path(),
            recorded,
            warned_full: false,
        })
    }
}

/// Appends examples to a site's file, one line each, flushed as it goes: an example is
/// rare (one per answered question) and should survive the process.
#[derive(Debug)]
pub struct DialogueLog {
    path: PathBuf,
    recorded: usize,
    warned_full: bool,
}

impl DialogueLog {
    /// Examples in the file.
    pub fn recorded(&self) -> usize {
        self.recorded
    }

    /// Appends `example`; `Ok(false)` when the file is full.
    pub fn append(&mut self, example: &DialogueExample) -> Result<bool, SiteError> {
        if self.recorded >= MAX_EXAMPLES {
            if !self.warned_full {
                tracing::warn!(
                    path = %self.path.display(),
                    "the site's dialogue examples are full ({MAX_EXAMPLES}): no more are recorded"
                );
                self.warned_full = true;
            }
            return Ok(false);
        }
        let io = |source| SiteError::Io {
            path: self.path.display().to_string(),
            source,
        };
        let line = serde_json::to_string(example).map_err(|e| io(e.into()))?;
        let mut file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&self.path)
            .map_err(io)?;
        writeln!(file, "{line}").map_err(io)?;
        self.recorded += 1;
        Ok(true)
    }
}
