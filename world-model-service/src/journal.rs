//! The store on disk: an embedded redb database holding every object and the revision. A
//! batch of changes is one write transaction, committed with immediate durability before the
//! store acknowledges or publishes any of it, so a `kill -9` at any moment loses nothing that
//! was acknowledged, and a restart continues the revision where it was.

use std::collections::BTreeMap;
use std::path::Path;

use redb::{Database, ReadableDatabase, ReadableTable, TableDefinition};
use schemas::world::{ChangeKind, WorldChange, WorldObject};
use uuid::Uuid;

/// Objects by id (as `u128`), postcard-encoded.
const OBJECTS: TableDefinition<u128, &[u8]> = TableDefinition::new("objects");
/// `revision`, and `format` (of this file's layout).
const META: TableDefinition<&str, u64> = TableDefinition::new("meta");
const FORMAT: u64 = 1;

#[derive(Debug, thiserror::Error)]
#[error("world-model database: {0}")]
pub struct JournalError(String);

fn fail(e: impl std::fmt::Display) -> JournalError {
    JournalError(e.to_string())
}

pub struct Journal {
    db: Database,
    path: std::path::PathBuf,
}

impl Journal {
    /// Opens (or creates) the database at `path` and reads what it holds.
    pub fn open(path: &Path) -> Result<(Journal, BTreeMap<Uuid, WorldObject>, u64), JournalError> {
        let db = Database::create(path).map_err(fail)?;
        {
            let tx = db.begin_write().map_err(fail)?;
            {
                let mut meta = tx.open_table(META).map_err(fail)?;
                let format = meta.get("format").map_err(fail)?.map(|v| v.value());
                match format {
                    None => {
                        meta.insert("format", FORMAT).map_err(fail)?;
                    }
                    Some(FORMAT) => {}
                    Some(other) => {
                        return Err(JournalError(format!(
                            "{} has layout {other}, this build reads {FORMAT}",
                            path.display()
                        )));
                    }
                }
                tx.open_table(OBJECTS).map_err(fail)?;
            }
            tx.commit().map_err(fail)?;
        }
        let tx = db.begin_read().map_err(fail)?;
        let meta = tx.open_table(META).map_err(fail)?;
        let revision = meta.get("revision").map_err(fail)?.map_or(0, |v| v.value());
        let table = tx.open_table(OBJECTS).map_err(fail)?;
        let mut objects = BTreeMap::new();
        for row in table.iter().map_err(fail)? {
            let (id, bytes) = row.map_err(fail)?;
            let object: WorldObject = postcard::from_bytes(bytes.value()).map_err(|e| {
                JournalError(format!("object {}: {e}", Uuid::from_u128(id.value())))
            })?;
            objects.insert(object.id, object);
        }
        drop(table);
        drop(meta);
        drop(tx);
        Ok((
            Journal {
                db,
                path: path.to_path_buf(),
            },
            objects,
            revision,
        ))
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes `changes` and the new `revision` in one durable transaction.
    pub fn commit(&self, changes: &[WorldChange], revision: u64) -> Result<(), JournalError> {
        let tx = self.db.begin_write().map_err(fail)?;
        {
            let mut objects = tx.open_table(OBJECTS).map_err(fail)?;
            for change in changes {
                match &change.change {
                    ChangeKind::Inserted(o) | ChangeKind::Modified(o) => {
                        let bytes = postcard::to_allocvec(o).map_err(fail)?;
                        objects
                            .insert(o.id.as_u128(), bytes.as_slice())
                            .map_err(fail)?;
                    }
                    ChangeKind::Deleted(id) => {
                        objects.remove(id.as_u128()).map_err(fail)?;
                    }
                }
            }
            let mut meta = tx.open_table(META).map_err(fail)?;
            meta.insert("revision", revision).map_err(fail)?;
        }
        tx.commit().map_err(fail)
    }
}
