//! The world as grounding sees it: things with a class, a position and properties, seen from
//! the addressed robot. Built from a world-model snapshot (ids are uuids) or from a scenario
//! (ids are the scenario's ids).

use std::collections::BTreeMap;

use schemas::common::{Pose2, Vec2};
use schemas::world::{Category, WorldSnapshot};

#[derive(Debug, Clone, PartialEq)]
pub struct Thing {
    pub id: String,
    pub class: String,
    pub category: Category,
    pub position: Vec2,
    /// A name people use for it: waypoint and region names, robot names.
    pub label: Option<String>,
    pub color: Option<String>,
    /// What kind of its class it is, as the world model has it ("wooden", "traffic").
    pub subtype: Option<String>,
    /// Probability that each boolean property holds.
    pub properties: BTreeMap<String, f64>,
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct GroundingWorld {
    /// The addressed robot's pose: left, right and near are from here.
    pub viewpoint: Pose2,
    pub things: Vec<Thing>,
    /// Id "me" refers to.
    pub speaker: String,
    /// Id "you" and "your" refer to.
    pub robot: String,
}

impl GroundingWorld {
    pub fn from_snapshot(
        snapshot: &WorldSnapshot,
        viewpoint: Pose2,
        robot: &str,
        speaker: &str,
    ) -> Self {
        let things = snapshot
            .objects
            .iter()
            .map(|o| Thing {
                id: o.id.to_string(),
                class: o.object_type.clone(),
                category: o.category,
                position: o.pose.position(),
                label: o.label.clone(),
                color: o.color.clone(),
                subtype: o.subtype.clone(),
                properties: o
                    .properties
                    .iter()
                    .map(|(k, b)| (k.clone(), b.p_true()))
                    .collect(),
            })
            .collect();
        Self {
            viewpoint,
            things,
            speaker: speaker.into(),
            robot: robot.into(),
        }
    }

    /// Position in the robot's frame (x ahead, y left).
    pub fn local(&self, i: usize) -> Vec2 {
        self.viewpoint.to_local(self.things[i].position)
    }

    pub fn distance(&self, i: usize) -> f64 {
        self.viewpoint.position().distance(self.things[i].position)
    }

    /// Things of `class` that can be referred to (not regions unless the class is a region's).
    pub fn of_class(&self, class: &str) -> Vec<usize> {
        (0..self.things.len())
            .filter(|&i| self.things[i].class == class)
            .collect()
    }

    /// The thing labelled `label` (case-insensitive).
    pub fn labelled(&self, label: &str) -> Option<usize> {
        self.things.iter().position(|t| {
            t.label
                .as_ref()
                .is_some_and(|l| l.eq_ignore_ascii_case(label))
        })
    }

    /// `ids` ordered from the robot's left to its right.
    pub fn left_to_right(&self, ids: &[usize]) -> Vec<usize> {
        let mut v = ids.to_vec();
        v.sort_by(|&a, &b| self.local(b).y.total_cmp(&self.local(a).y).then(a.cmp(&b)));
        v
    }

    /// `ids` ordered nearest first.
    pub fn near_to_far(&self, ids: &[usize]) -> Vec<usize> {
        let mut v = ids.to_vec();
        v.sort_by(|&a, &b| {
            self.distance(a)
                .total_cmp(&self.distance(b))
                .then(a.cmp(&b))
        });
        v
    }

    /// Labels to add to the lexicon as names.
    pub fn names(&self) -> Vec<&str> {
        let mut names: Vec<&str> = self
            .things
            .iter()
            .filter_map(|t| t.label.as_deref())
            .collect();
        names.push(&self.robot);
        names
    }
}
