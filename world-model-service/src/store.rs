//! The object store: objects by id, one revision counter, and the query interface
//! (paper §3.1.3). Every change returns the [`WorldChange`] to publish. With a [`Journal`],
//! changes are pending until [`Store::commit`] has written them to disk; the caller
//! acknowledges and publishes only what was committed.

use std::collections::BTreeMap;
use std::path::Path;

use parry2d::math::Vector;
use rstar::{AABB, PointDistance, RTree, RTreeObject};
use schemas::common::Vec2;
use schemas::world::{
    Act, Belief, Category, ChangeKind, Declaration, Evidence, Geometry, Inconsistency, Observation,
    Provenance, Source, WorldChange, WorldEdit, WorldObject, WorldQuery,
};
use uuid::Uuid;

use crate::journal::Journal;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StoreError {
    #[error("object {0} already exists")]
    Exists(Uuid),
    #[error("no object {0}")]
    Unknown(Uuid),
    #[error("region {0} is not a polygon region")]
    NotARegion(Uuid),
    #[error("a query polygon needs at least 3 points")]
    BadPolygon,
    #[error("{0}")]
    Storage(String),
    #[error("object {0} has a position, velocity or shape that is not a finite number")]
    NotFinite(Uuid),
    #[error("query: {0} is not a finite point")]
    BadPoint(String),
    #[error("a measurement's probability must lie in [0, 1], got {0}")]
    BadProbability(f64),
}

/// How many Beta pseudo-counts one piece of evidence is worth, by source.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trust {
    pub operator: f64,
    pub robot: f64,
    pub map: f64,
}

impl Default for Trust {
    fn default() -> Self {
        // An operator's word counts for four observations. A robot's deliberate measurement
        // (one push is right about 95 % of the time, docs/reports/estimation-eval.md) counts for
        // eight: a robot that finds otherwise overturns a declaration, as in paper §5.4,
        // and a second word weighs it back.
        Self {
            operator: 4.0,
            robot: 8.0,
            map: 8.0,
        }
    }
}

impl Trust {
    fn of(&self, source: &Source) -> f64 {
        match source {
            Source::Operator(_) => self.operator,
            Source::Robot(_) => self.robot,
            Source::Map => self.map,
        }
    }
}

/// Provenance entries kept per object: the most recent.
pub const PROVENANCE_KEPT: usize = 16;

/// Whether every number that places an object is finite.
fn finite(o: &WorldObject) -> bool {
    let pose = [o.pose.x, o.pose.y, o.pose.yaw, o.velocity.x, o.velocity.y];
    let shape_ok = match &o.geometry {
        Geometry::Point => true,
        Geometry::Box { length, width } => length.is_finite() && width.is_finite(),
        Geometry::Polygon(points) => points.iter().all(|p| p.x.is_finite() && p.y.is_finite()),
    };
    pose.iter().all(|v| v.is_finite()) && shape_ok
}

/// An object's place in the spatial index.
#[derive(Debug, Clone, PartialEq)]
struct Placed {
    id: Uuid,
    at: [f64; 2],
}

impl Placed {
    fn of(o: &WorldObject) -> Self {
        Self {
            id: o.id,
            at: [o.pose.x, o.pose.y],
        }
    }
}

impl RTreeObject for Placed {
    type Envelope = AABB<[f64; 2]>;

    fn envelope(&self) -> Self::Envelope {
        AABB::from_point(self.at)
    }
}

impl PointDistance for Placed {
    fn distance_2(&self, point: &[f64; 2]) -> f64 {
        let (dx, dy) = (self.at[0] - point[0], self.at[1] - point[1]);
        dx * dx + dy * dy
    }
}

#[derive(Default)]
pub struct Store {
    objects: BTreeMap<Uuid, WorldObject>,
    /// Every object's position, for region and nearest queries.
    index: RTree<Placed>,
    revision: u64,
    journal: Option<Journal>,
    /// Changes applied in memory and not yet committed to the journal.
    pending: Vec<WorldChange>,
    inconsistencies: Vec<Inconsistency>,
    trust: Trust,
}

impl std::fmt::Debug for Store {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Store")
            .field("objects", &self.objects.len())
            .field("revision", &self.revision)
            .field("durable", &self.journal.is_some())
            .finish()
    }
}

impl Store {
    /// A store in memory only.
    pub fn new() -> Self {
        Self::default()
    }

    /// A store kept in the database at `path`, with what it already holds.
    pub fn open(path: &Path) -> Result<Self, StoreError> {
        let (journal, objects, revision) =
            Journal::open(path).map_err(|e| StoreError::Storage(e.to_string()))?;
        Ok(Self {
            index: RTree::bulk_load(objects.values().map(Placed::of).collect()),
            objects,
            revision,
            journal: Some(journal),
            ..Self::default()
        })
    }

    /// Writes the pending changes to disk. On failure the store goes back to what the disk
    /// holds, and none of them may be acknowledged or published.
    pub fn commit(&mut self) -> Result<(), StoreError> {
        let Some(journal) = &self.journal else {
            self.pending.clear();
            return Ok(());
        };
        if self.pending.is_empty() {
            return Ok(());
        }
        let result = journal.commit(&self.pending, self.revision);
        self.pending.clear();
        if let Err(e) = result {
            tracing::error!("{e}; reloading the world model from disk");
            self.reload()?;
            return Err(StoreError::Storage(e.to_string()));
        }
        Ok(())
    }

    fn reload(&mut self) -> Result<(), StoreError> {
        let Some(journal) = self.journal.take() else {
            return Ok(());
        };
        let path = journal.path().to_path_buf();
        let trust = self.trust;
        drop(journal);
        *self = Store::open(&path)?;
        self.trust = trust;
        Ok(())
    }

    fn record(&mut self, change: &WorldChange) {
        if self.journal.is_some() {
            self.pending.push(change.clone());
        }
    }

    pub fn revision(&self) -> u64 {
        self.revision
    }

    pub fn len(&self) -> usize {
        self.objects.len()
    }

    pub fn is_empty(&self) -> bool {
        self.objects.is_empty()
    }

    pub fn get(&self, id: Uuid) -> Option<&WorldObject> {
        self.objects.get(&id)
    }

    pub fn objects(&self) -> impl Iterator<Item = &WorldObject> {
        self.objects.values()
    }

    fn next_revision(&mut self) -> u64 {
        self.revision += 1;
        self.revision
    }

    pub fn apply(&mut self, edit: WorldEdit) -> Result<WorldChange, StoreError> {
        match edit {
            WorldEdit::Insert(o) => self.insert(o),
            WorldEdit::Modify(o) => self.modify(o),
            WorldEdit::Delete(id) => self.delete(id),
            WorldEdit::Evidence(e) => self.observe(e),
        }
    }

    /// A Bayes update of one property belief (paper Equation 5): the evidence adds pseudo-
    /// counts to the Beta distribution, as many as the source is trusted. A declaration adds
    /// them all to one side; a measurement splits them by its probability. A measurement
    /// that contradicts the last declaration is noted for [`Store::take_inconsistencies`].
    pub fn observe(&mut self, evidence: Evidence) -> Result<WorldChange, StoreError> {
        let mut object = self
            .objects
            .get(&evidence.object)
            .cloned()
            .ok_or(StoreError::Unknown(evidence.object))?;
        let weight = self.trust.of(&evidence.source);
        let belief = object
            .properties
            .entry(evidence.property.clone())
            .or_insert_with(|| Belief::new(1.0, 1.0));
        let mut contradiction = None;
        match evidence.observation {
            Observation::Declared(value) => {
                if value {
                    belief.alpha += weight;
                } else {
                    belief.beta += weight;
                }
                belief.declared = Some(Declaration {
                    by: evidence.source.clone(),
                    value,
                    unix_ms: evidence.unix_ms,
                });
            }
            Observation::Measured { p_true } => {
                if !(0.0..=1.0).contains(&p_true) {
                    return Err(StoreError::BadProbability(p_true));
                }
                belief.alpha += weight * p_true;
                belief.beta += weight * (1.0 - p_true);
                if let Some(declared) = &belief.declared
                    && (p_true > 0.5) != declared.value
                    && p_true != 0.5
                {
                    contradiction = Some(declared.clone());
                }
            }
        }
        object.updated_unix_ms = evidence.unix_ms;
        object.source = evidence.source.clone();
        let act = match evidence.observation {
            Observation::Declared(value) => Act::Declared {
                property: evidence.property.clone(),
                value,
            },
            Observation::Measured { p_true } => Act::Measured {
                property: evidence.property.clone(),
                p_true,
            },
        };
        let change = self.modify_by(object, act)?;
        if let Some(declared) = contradiction {
            self.inconsistencies.push(Inconsistency {
                object: evidence.object,
                property: evidence.property,
                declared,
                measured_by: evidence.source,
                p_true: match evidence.observation {
                    Observation::Measured { p_true } => p_true,
                    Observation::Declared(_) => 0.5,
                },
                revision: change.revision,
            });
        }
        Ok(change)
    }

    /// Measurements that contradicted a declaration since the last call.
    pub fn take_inconsistencies(&mut self) -> Vec<Inconsistency> {
        std::mem::take(&mut self.inconsistencies)
    }

    pub fn set_trust(&mut self, trust: Trust) {
        self.trust = trust;
    }

    pub fn insert(&mut self, mut object: WorldObject) -> Result<WorldChange, StoreError> {
        object.provenance = vec![Provenance {
            source: object.source.clone(),
            act: Act::Created,
            unix_ms: object.updated_unix_ms,
        }];
        if !finite(&object) {
            return Err(StoreError::NotFinite(object.id));
        }
        if self.objects.contains_key(&object.id) {
            return Err(StoreError::Exists(object.id));
        }
        let revision = self.next_revision();
        object.revision = revision;
        self.index.insert(Placed::of(&object));
        self.objects.insert(object.id, object.clone());
        let change = WorldChange {
            revision,
            change: ChangeKind::Inserted(object),
        };
        self.record(&change);
        Ok(change)
    }

    /// Replaces an object whole, as an edit does.
    pub fn modify(&mut self, object: WorldObject) -> Result<WorldChange, StoreError> {
        self.modify_by(object, Act::Edited)
    }

    /// Replaces an object with what a robot has seen of it.
    pub fn modify_seen(&mut self, object: WorldObject) -> Result<WorldChange, StoreError> {
        self.modify_by(object, Act::Seen)
    }

    /// Replaces an object, noting `act` by its source in its provenance (which is the
    /// store's own, whatever the new object carries).
    fn modify_by(&mut self, mut object: WorldObject, act: Act) -> Result<WorldChange, StoreError> {
        if let Some(old) = self.objects.get(&object.id) {
            let mut provenance = old.provenance.clone();
            let entry = Provenance {
                source: object.source.clone(),
                act,
                unix_ms: object.updated_unix_ms,
            };
            // Sightings by one robot in a row are one entry, kept current.
            match provenance.last_mut() {
                Some(last)
                    if last.act == Act::Seen
                        && entry.act == Act::Seen
                        && last.source == entry.source =>
                {
                    last.unix_ms = entry.unix_ms;
                }
                _ => provenance.push(entry),
            }
            let excess = provenance.len().saturating_sub(PROVENANCE_KEPT);
            provenance.drain(..excess);
            object.provenance = provenance;
        }
        if !finite(&object) {
            return Err(StoreError::NotFinite(object.id));
        }
        if !self.objects.contains_key(&object.id) {
            return Err(StoreError::Unknown(object.id));
        }
        let revision = self.next_revision();
        object.revision = revision;
        self.index.insert(Placed::of(&object));
        if let Some(old) = self.objects.insert(object.id, object.clone()) {
            self.index.remove(&Placed::of(&old));
        }
        let change = WorldChange {
            revision,
            change: ChangeKind::Modified(object),
        };
        self.record(&change);
        Ok(change)
    }

    pub fn delete(&mut self, id: Uuid) -> Result<WorldChange, StoreError> {
        let Some(old) = self.objects.remove(&id) else {
            return Err(StoreError::Unknown(id));
        };
        self.index.remove(&Placed::of(&old));
        let revision = self.next_revision();
        let change = WorldChange {
            revision,
            change: ChangeKind::Deleted(id),
        };
        self.record(&change);
        Ok(change)
    }

    pub fn query(&self, query: &WorldQuery) -> Result<Vec<WorldObject>, StoreError> {
        let all = self.objects.values();
        Ok(match query {
            WorldQuery::All => all.cloned().collect(),
            WorldQuery::ById(id) => self.objects.get(id).cloned().into_iter().collect(),
            WorldQuery::ByType {
                object_type,
                subtype,
            } => all
                .filter(|o| object_type.as_ref().is_none_or(|t| &o.object_type == t))
                .filter(|o| {
                    subtype
                        .as_ref()
                        .is_none_or(|s| o.subtype.as_ref() == Some(s))
                })
                .cloned()
                .collect(),
            WorldQuery::InPolygon(polygon) => {
                if polygon.len() < 3 {
                    return Err(StoreError::BadPolygon);
                }
                self.inside(polygon, None)
            }
            WorldQuery::InRegion(id) => {
                let region = self.objects.get(id).ok_or(StoreError::Unknown(*id))?;
                match (&region.category, &region.geometry) {
                    (Category::Region, Geometry::Polygon(p)) if p.len() >= 3 => {
                        self.inside(p, Some(*id))
                    }
                    _ => return Err(StoreError::NotARegion(*id)),
                }
            }
            WorldQuery::ByLabel(label) => all
                .filter(|o| {
                    o.label
                        .as_ref()
                        .is_some_and(|l| l.eq_ignore_ascii_case(label))
                })
                .cloned()
                .collect(),
            WorldQuery::Nearest { point, k } => {
                if !(point.x.is_finite() && point.y.is_finite()) {
                    return Err(StoreError::BadPoint(format!("({}, {})", point.x, point.y)));
                }
                self.index
                    .nearest_neighbor_iter(&[point.x, point.y])
                    .take(*k as usize)
                    .filter_map(|p| self.objects.get(&p.id).cloned())
                    .collect()
            }
            WorldQuery::ChangedSince(revision) => {
                all.filter(|o| o.revision > *revision).cloned().collect()
            }
        })
    }

    fn inside(&self, polygon: &[Vec2], except: Option<Uuid>) -> Vec<WorldObject> {
        let poly: Vec<Vector> = polygon
            .iter()
            .map(|p| Vector::new(p.x as f32, p.y as f32))
            .collect();
        // The polygon's bounding box from the index, then the exact test.
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in polygon {
            lo = [lo[0].min(p.x), lo[1].min(p.y)];
            hi = [hi[0].max(p.x), hi[1].max(p.y)];
        }
        let mut ids: Vec<Uuid> = self
            .index
            .locate_in_envelope(&AABB::from_corners(lo, hi))
            .map(|p| p.id)
            .filter(|id| Some(*id) != except)
            .collect();
        ids.sort_unstable();
        ids.into_iter()
            .filter_map(|id| self.objects.get(&id))
            .filter(|o| {
                parry2d::utils::point_in_poly2d(
                    Vector::new(o.pose.x as f32, o.pose.y as f32),
                    &poly,
                )
            })
            .cloned()
            .collect()
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use schemas::common::Pose2;
    use schemas::world::Source;

    pub(crate) fn object(t: &str, x: f64, y: f64) -> WorldObject {
        WorldObject::new(
            Uuid::new_v4(),
            Category::Object,
            t,
            Pose2::new(x, y, 0.0),
            Source::Map,
        )
    }

    #[test]
    fn revisions_grow_with_every_change() {
        let mut s = Store::new();
        let a = object("cone", 1.0, 0.0);
        assert_eq!(s.insert(a.clone()).expect("new").revision, 1);
        assert_eq!(s.insert(a.clone()), Err(StoreError::Exists(a.id)));
        let mut moved = a.clone();
        moved.pose.x = 2.0;
        assert_eq!(s.modify(moved).expect("known").revision, 2);
        assert_eq!(s.delete(a.id).expect("known").revision, 3);
        assert_eq!(s.delete(a.id), Err(StoreError::Unknown(a.id)));
        assert_eq!(s.revision(), 3);
    }

    #[test]
    fn queries_by_type_id_label_and_region() {
        let mut s = Store::new();
        let cone = object("cone", 1.0, 1.0);
        let barrel = object("barrel", 5.0, 5.0);
        let mut road = object("road", 0.0, 0.0);
        road.category = Category::Region;
        road.label = Some("Road-1".into());
        road.geometry = Geometry::Polygon(vec![
            Vec2::new(-1.0, -1.0),
            Vec2::new(3.0, -1.0),
            Vec2::new(3.0, 3.0),
            Vec2::new(-1.0, 3.0),
        ]);
        for o in [&cone, &barrel, &road] {
            s.insert(o.clone()).expect("new");
        }
        let ids = |v: Vec<WorldObject>| v.into_iter().map(|o| o.id).collect::<Vec<_>>();
        assert_eq!(
            ids(s.query(&WorldQuery::ById(cone.id)).expect("ok")),
            vec![cone.id]
        );
        let by_type = WorldQuery::ByType {
            object_type: Some("barrel".into()),
            subtype: None,
        };
        assert_eq!(ids(s.query(&by_type).expect("ok")), vec![barrel.id]);
        assert_eq!(
            ids(s.query(&WorldQuery::ByLabel("road-1".into())).expect("ok")),
            vec![road.id]
        );
        assert_eq!(
            ids(s.query(&WorldQuery::InRegion(road.id)).expect("ok")),
            vec![cone.id]
        );
        assert_eq!(
            s.query(&WorldQuery::InRegion(cone.id)),
            Err(StoreError::NotARegion(cone.id))
        );
        assert_eq!(s.query(&WorldQuery::All).expect("ok").len(), 3);
        assert_eq!(
            s.query(&WorldQuery::InPolygon(vec![])),
            Err(StoreError::BadPolygon)
        );
    }

    fn temp_db() -> std::path::PathBuf {
        std::env::temp_dir().join(format!("world-{}.redb", Uuid::new_v4()))
    }

    #[test]
    fn a_durable_store_keeps_what_was_committed_and_continues_its_revision() {
        let path = temp_db();
        let cone = object("cone", 1.0, 0.0);
        let barrel = object("barrel", 2.0, 0.0);
        {
            let mut s = Store::open(&path).expect("opens");
            s.insert(cone.clone()).expect("new");
            s.insert(barrel.clone()).expect("new");
            let mut moved = cone.clone();
            moved.pose.x = 4.0;
            s.modify(moved).expect("known");
            s.commit().expect("commits");
            // Applied but never committed: as if the process died here.
            s.delete(barrel.id).expect("known");
        }
        let mut s = Store::open(&path).expect("reopens");
        assert_eq!(s.revision(), 3);
        assert_eq!(s.len(), 2);
        assert_eq!(s.get(cone.id).map(|o| o.pose.x), Some(4.0));
        assert!(
            s.get(barrel.id).is_some(),
            "the uncommitted delete is not there"
        );
        assert_eq!(s.delete(barrel.id).expect("known").revision, 4);
        s.commit().expect("commits");
        drop(s);
        let s = Store::open(&path).expect("reopens");
        assert_eq!((s.revision(), s.len()), (4, 1));
        drop(s);
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn a_file_that_is_not_a_world_model_is_refused() {
        let path = temp_db();
        std::fs::write(&path, b"not a database").expect("writes");
        assert!(matches!(Store::open(&path), Err(StoreError::Storage(_))));
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn nearest_and_changed_since() {
        let mut s = Store::new();
        let near = object("cone", 1.0, 0.0);
        let mid = object("cone", 3.0, 0.0);
        let far = object("barrel", 9.0, 0.0);
        for o in [&far, &near, &mid] {
            s.insert(o.clone()).expect("new");
        }
        let ids = |v: Vec<WorldObject>| v.into_iter().map(|o| o.id).collect::<Vec<_>>();
        let nearest = |k| WorldQuery::Nearest {
            point: Vec2::new(0.0, 0.0),
            k,
        };
        assert_eq!(ids(s.query(&nearest(2)).expect("ok")), [near.id, mid.id]);
        assert_eq!(s.query(&nearest(10)).expect("ok").len(), 3);
        assert!(s.query(&nearest(0)).expect("ok").is_empty());
        let mut moved = far.clone();
        moved.pose.x = 8.0;
        s.modify(moved).expect("known");
        assert_eq!(
            ids(s.query(&WorldQuery::ChangedSince(3)).expect("ok")),
            [far.id]
        );
        assert!(matches!(
            s.query(&WorldQuery::Nearest {
                point: Vec2::new(f64::NAN, 0.0),
                k: 1
            }),
            Err(StoreError::BadPoint(_))
        ));
    }

    #[test]
    fn numbers_that_are_not_finite_are_refused_and_change_nothing() {
        let mut s = Store::new();
        let mut bad = object("cone", f64::NAN, 0.0);
        assert_eq!(s.insert(bad.clone()), Err(StoreError::NotFinite(bad.id)));
        bad.pose.x = 1.0;
        bad.geometry = Geometry::Box {
            length: f64::INFINITY,
            width: 1.0,
        };
        assert_eq!(s.insert(bad.clone()), Err(StoreError::NotFinite(bad.id)));
        let good = object("cone", 1.0, 0.0);
        s.insert(good.clone()).expect("new");
        let mut moved = good.clone();
        moved.velocity.x = f64::NEG_INFINITY;
        assert_eq!(s.modify(moved), Err(StoreError::NotFinite(good.id)));
        let kept = s.get(good.id).expect("there");
        assert_eq!((s.revision(), kept.revision, kept.velocity.x), (1, 1, 0.0));
    }

    #[test]
    fn evidence_updates_beliefs_as_computed_by_hand_and_contradictions_are_noted() {
        let mut s = Store::new();
        let barrel = object("barrel", 5.0, 0.0);
        s.insert(barrel.clone()).expect("new");
        let evidence = |source: Source, observation| Evidence {
            object: barrel.id,
            property: "full".into(),
            source,
            observation,
            unix_ms: 10,
        };
        let operator = Source::Operator("alice".into());
        let robot = Source::Robot("ur5".into());
        s.observe(evidence(operator.clone(), Observation::Declared(true)))
            .expect("known");
        let belief = |s: &Store| s.get(barrel.id).expect("there").properties["full"].clone();
        // Beta(1, 1) + 4 (operator trust) on "full": Beta(5, 1).
        assert_eq!((belief(&s).alpha, belief(&s).beta), (5.0, 1.0));
        assert!((belief(&s).p_true() - 5.0 / 6.0).abs() < 1e-12);
        assert!(s.take_inconsistencies().is_empty());
        // A measurement agreeing with it: + 8 (robot trust) x (0.9, 0.1).
        s.observe(evidence(
            robot.clone(),
            Observation::Measured { p_true: 0.9 },
        ))
        .expect("known");
        assert!((belief(&s).alpha - 12.2).abs() < 1e-12);
        assert!((belief(&s).beta - 1.8).abs() < 1e-12);
        assert!(s.take_inconsistencies().is_empty());
        // One contradicting it: + 8 x (0.1, 0.9), and noted.
        let change = s
            .observe(evidence(
                robot.clone(),
                Observation::Measured { p_true: 0.1 },
            ))
            .expect("known");
        assert!((belief(&s).alpha - 13.0).abs() < 1e-12);
        assert!((belief(&s).beta - 9.0).abs() < 1e-12);
        assert!((belief(&s).variance() - 13.0 * 9.0 / (22.0 * 22.0 * 23.0)).abs() < 1e-12);
        let noted = s.take_inconsistencies();
        assert_eq!(noted.len(), 1);
        assert_eq!(noted[0].declared.by, operator);
        assert!(noted[0].declared.value);
        assert_eq!(
            (noted[0].measured_by.clone(), noted[0].p_true),
            (robot.clone(), 0.1)
        );
        assert_eq!(noted[0].revision, change.revision);
        // Bad evidence changes nothing.
        let before = s.revision();
        assert_eq!(
            s.observe(evidence(
                robot.clone(),
                Observation::Measured { p_true: 1.5 }
            )),
            Err(StoreError::BadProbability(1.5))
        );
        let mut stranger = evidence(robot, Observation::Declared(false));
        stranger.object = Uuid::new_v4();
        assert!(matches!(s.observe(stranger), Err(StoreError::Unknown(_))));
        assert_eq!(s.revision(), before);
    }

    #[test]
    fn the_spatial_index_answers_as_a_scan_would_after_many_changes() {
        let mut s = Store::new();
        // A small linear congruential generator: reproducible without a dependency.
        let mut seed: u64 = 7;
        let mut next = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut ids = Vec::new();
        for _ in 0..600 {
            let r = next();
            if r < 0.5 || ids.is_empty() {
                let o = object("cone", next() * 100.0 - 50.0, next() * 100.0 - 50.0);
                ids.push(o.id);
                s.insert(o).expect("new");
            } else if r < 0.8 {
                let id = ids[(next() * ids.len() as f64) as usize];
                let mut o = s.get(id).expect("known").clone();
                o.pose.x = next() * 100.0 - 50.0;
                s.modify(o).expect("known");
            } else {
                let id = ids.swap_remove((next() * ids.len() as f64) as usize);
                s.delete(id).expect("known");
            }
        }
        let square = vec![
            Vec2::new(-20.0, -20.0),
            Vec2::new(15.0, -20.0),
            Vec2::new(15.0, 10.0),
            Vec2::new(-20.0, 10.0),
        ];
        let mut scanned: Vec<Uuid> = s
            .objects()
            .filter(|o| (-20.0..=15.0).contains(&o.pose.x) && (-20.0..=10.0).contains(&o.pose.y))
            .map(|o| o.id)
            .collect();
        scanned.sort();
        let found: Vec<Uuid> = s
            .query(&WorldQuery::InPolygon(square))
            .expect("ok")
            .into_iter()
            .map(|o| o.id)
            .collect();
        assert_eq!(found, scanned);
        let point = Vec2::new(3.0, -4.0);
        let mut by_distance: Vec<(f64, Uuid)> = s
            .objects()
            .map(|o| (o.pose.position().distance(point), o.id))
            .collect();
        by_distance.sort_by(|a, b| a.0.total_cmp(&b.0));
        let nearest: Vec<Uuid> = s
            .query(&WorldQuery::Nearest { point, k: 5 })
            .expect("ok")
            .into_iter()
            .map(|o| o.id)
            .collect();
        assert_eq!(
            nearest,
            by_distance[..5]
                .iter()
                .map(|(_, id)| *id)
                .collect::<Vec<_>>()
        );
    }

    #[test]
    fn provenance_says_who_saw_and_said_what_and_when() {
        let mut s = Store::new();
        let mut barrel = object("barrel", 1.0, 0.0);
        barrel.source = Source::Robot("husky".into());
        barrel.updated_unix_ms = 10;
        s.insert(barrel.clone()).expect("new");
        for t in [20, 30, 40] {
            let mut seen = s.get(barrel.id).expect("there").clone();
            seen.updated_unix_ms = t;
            s.modify_seen(seen).expect("known");
        }
        s.observe(Evidence {
            object: barrel.id,
            property: "full".into(),
            source: Source::Operator("alice".into()),
            observation: Observation::Declared(true),
            unix_ms: 50,
        })
        .expect("known");
        let mut tampered = s.get(barrel.id).expect("there").clone();
        tampered.provenance.clear();
        tampered.source = Source::Operator("bob".into());
        tampered.updated_unix_ms = 60;
        s.modify(tampered).expect("known");
        let p = &s.get(barrel.id).expect("there").provenance;
        let husky = Source::Robot("husky".into());
        assert_eq!(
            p.iter()
                .map(|e| (&e.source, &e.act, e.unix_ms))
                .collect::<Vec<_>>(),
            [
                (&husky, &Act::Created, 10),
                (&husky, &Act::Seen, 40),
                (
                    &Source::Operator("alice".into()),
                    &Act::Declared {
                        property: "full".into(),
                        value: true
                    },
                    50
                ),
                (&Source::Operator("bob".into()), &Act::Edited, 60),
            ]
        );
        for t in 0..40 {
            let mut o = s.get(barrel.id).expect("there").clone();
            o.updated_unix_ms = 100 + t;
            s.modify(o).expect("known");
        }
        assert_eq!(
            s.get(barrel.id).expect("there").provenance.len(),
            PROVENANCE_KEPT
        );
    }
}
