//! The agent's local copy of the world model: a snapshot, then the change feed applied in
//! revision order. A gap in revisions means a change was missed, and the copy resynchronises.

use std::collections::BTreeMap;

use schemas::world::{ChangeKind, WorldChange, WorldObject, WorldSnapshot};
use uuid::Uuid;

#[derive(Debug, Default, Clone)]
pub struct WorldMirror {
    objects: BTreeMap<Uuid, WorldObject>,
    revision: Option<u64>,
    /// Changes that arrived before the first snapshot.
    early: Vec<WorldChange>,
}

#[derive(Debug, PartialEq, Eq)]
pub enum Applied {
    Applied,
    /// Already contained in what we have.
    Stale,
    /// Revisions were skipped: ask for a new snapshot.
    Gap {
        have: u64,
        got: u64,
    },
    /// No snapshot yet; kept for when it arrives.
    Buffered,
}

impl WorldMirror {
    pub fn is_ready(&self) -> bool {
        self.revision.is_some()
    }

    pub fn revision(&self) -> Option<u64> {
        self.revision
    }

    pub fn get(&self, id: Uuid) -> Option<&WorldObject> {
        self.objects.get(&id)
    }

    pub fn objects(&self) -> Vec<WorldObject> {
        self.objects.values().cloned().collect()
    }

    pub fn apply_snapshot(&mut self, snapshot: WorldSnapshot) {
        self.objects = snapshot.objects.into_iter().map(|o| (o.id, o)).collect();
        self.revision = Some(snapshot.revision);
        for change in std::mem::take(&mut self.early) {
            let _ = self.apply(change);
        }
    }

    pub fn apply(&mut self, change: WorldChange) -> Applied {
        let Some(have) = self.revision else {
            self.early.push(change);
            return Applied::Buffered;
        };
        if change.revision <= have {
            return Applied::Stale;
        }
        if change.revision > have + 1 {
            return Applied::Gap {
                have,
                got: change.revision,
            };
        }
        match change.change {
            ChangeKind::Inserted(o) | ChangeKind::Modified(o) => {
                self.objects.insert(o.id, o);
            }
            ChangeKind::Deleted(id) => {
                self.objects.remove(&id);
            }
        }
        self.revision = Some(change.revision);
        Applied::Applied
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use schemas::common::Pose2;
    use schemas::world::{Category, Source};

    fn obj(n: u128) -> WorldObject {
        WorldObject::new(
            Uuid::from_u128(n),
            Category::Object,
            "cone",
            Pose2::default(),
            Source::Map,
        )
    }

    fn change(revision: u64, n: u128) -> WorldChange {
        WorldChange {
            revision,
            change: ChangeKind::Inserted(obj(n)),
        }
    }

    #[test]
    fn snapshot_then_feed_with_no_gap_and_no_duplicate() {
        let mut m = WorldMirror::default();
        assert_eq!(m.apply(change(3, 3)), Applied::Buffered);
        m.apply_snapshot(WorldSnapshot {
            revision: 2,
            objects: vec![obj(1)],
        });
        assert_eq!(m.revision(), Some(3), "the buffered change was applied");
        assert_eq!(m.apply(change(3, 3)), Applied::Stale);
        assert_eq!(m.apply(change(4, 4)), Applied::Applied);
        assert_eq!(m.apply(change(6, 6)), Applied::Gap { have: 4, got: 6 });
        assert_eq!(m.objects().len(), 3);
    }
}
