//! The Intelligence World Model (paper §3.1.3): the fleet's one store of objects, regions,
//! waypoints and people, with their semantic property beliefs.
//!
//! # Layout
//! - [`store`]: [`store::Store`], objects by id with one growing revision; insert, modify,
//!   delete; queries by id, type/sub-type, label, polygon or region (parry2d), the k
//!   nearest to a point, changed since a revision; numbers that are not finite refused;
//!   property beliefs (Beta) updated by declared and measured evidence, weighed by trust in
//!   the source, with measurements contradicting a declaration noted as inconsistencies.
//! - [`journal`]: the store on disk (redb): changes committed before they are acknowledged
//!   or published; the revision continues across restarts.
//! - [`track`]: Kalman filters on position and velocity, optimal assignment (Kuhn–Munkres).
//! - [`ingest`]: fusing all robots' detections into tracked objects; people's tracks dropped
//!   when unseen.
//! - [`robot_edits`]: what a robot may change (where it set an object down, what it
//!   measured), always as the robot its key names.
//! - [`service`]: [`service::run`], the store over Zenoh: `world/query`, `world/edit` (the
//!   hub's) and `world/edit/robot/<r>` queryables, the `world/changes` feed, and the
//!   detections and lidar subscribers.
//!
//! A late joiner queries `All` (a snapshot at revision R) and then applies changes with
//! revision > R from the feed.

pub mod ingest;
pub mod journal;
pub mod robot_edits;
pub mod service;
pub mod store;
pub mod track;

pub use service::{WorldModelConfig, run};
