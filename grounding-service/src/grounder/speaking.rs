//! What a grounder with a learned model keeps to speak: the phrase book, and a proactive
//! lookup table per robot and speaker.

use std::collections::HashMap;
use std::num::NonZeroUsize;
use std::sync::{Arc, Mutex};

use crate::generation::book::PhraseBook;
use crate::generation::describe::Describer;
use crate::model::Model;
use crate::model::proactive::LookupTable;
use crate::parse::Parser;
use crate::semantics::world::GroundingWorld;

/// Phrase groundings are kept per robot (its viewpoint) and speaker ("me").
pub(super) type TableKey = (String, String);

pub(super) struct Speaking {
    pub(super) model: Arc<Model>,
    pub(super) book: PhraseBook,
    pub(super) tables: Mutex<HashMap<TableKey, Table>>,
    pub(super) capacity: NonZeroUsize,
}

pub(super) struct Table {
    pub(super) table: LookupTable,
    /// Classes whose identifying phrases were grounded ahead, with the version stamp of
    /// what they depend on then.
    pub(super) done: HashMap<String, u64>,
}

/// Phrase groundings kept per robot and speaker.
pub const TABLE_CAPACITY: usize = 20_000;

impl Speaking {
    pub(super) fn describer<'a>(&'a self, parser: &'a Parser) -> Describer<'a> {
        Describer {
            parser,
            book: &self.book,
            model: &self.model,
        }
    }

    pub(super) fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<TableKey, Table>> {
        // A panic while grounding cannot leave a table wrong in a way that matters: a stale
        // entry is recomputed. So a poisoned lock is taken over.
        self.tables
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// The table for the world's robot and speaker, having observed the world.
    pub(super) fn table<'t>(
        &self,
        tables: &'t mut HashMap<TableKey, Table>,
        world: &GroundingWorld,
    ) -> &'t mut Table {
        let entry = tables
            .entry((world.robot.clone(), world.speaker.clone()))
            .or_insert_with(|| Table {
                table: LookupTable::new(self.capacity),
                done: HashMap::new(),
            });
        entry.table.observe(world);
        entry
    }
}
