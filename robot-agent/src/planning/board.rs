//! The mission blackboard: what the agent knows when it ticks a tree (pose, the world
//! mirror, effects achieved, the navigation mode), what the tree asks of the behaviors, and
//! the Lua conditions evaluated against it.

use std::collections::{HashMap, HashSet};
use std::sync::Arc;
use std::time::Instant;

use schemas::behavior::{ActionGoal, ActionOutcome, NavMode, Server};
use schemas::common::Pose2;
use schemas::mission::Goal;
use schemas::world::Geometry;
use uuid::Uuid;

use crate::navigation::grid::distance_to_object;
use crate::planning::bt::Blackboard;
use crate::planning::conditions::{Conditions, EvalError, ObjectView};
use crate::planning::fact::{Arg, Fact, format_number};
use crate::planning::tolerances::{ARRIVE_AT_POINT, ARRIVE_CLEARANCE};
use fleet_net::mirror::WorldMirror;

/// A request to a behavior server, sent by the agent after the tick.
#[derive(Debug, Clone, PartialEq)]
pub enum Request {
    Send(ActionGoal),
    Cancel { server: Server, goal_id: Uuid },
}

/// What is known of a goal sent to a behavior server.
#[derive(Debug, Clone, PartialEq)]
pub enum GoalState {
    Sent {
        at: Instant,
    },
    /// Acknowledged, or heard from (feedback implies the server took it).
    Accepted,
    Rejected(String),
    Done {
        outcome: ActionOutcome,
        text: String,
    },
}

pub struct Board {
    pub now: Instant,
    pub pose: Option<Pose2>,
    pub speed: f64,
    pub battery: f32,
    /// The newest copy of the world model when the tick began (never waited for).
    pub world: Arc<WorldMirror>,
    pub mode: NavMode,
    /// The robot's footprint radius, m.
    pub radius: f64,
    pub outbox: Vec<Request>,
    pub goals: HashMap<Uuid, GoalState>,
    /// Sentences for the operator, produced during the tick.
    pub said: Vec<String>,
    conditions: Conditions,
    /// Objects the mission's conditions refer to, kept in the conditions' view.
    watched: HashMap<Uuid, Goal>,
    achieved: Vec<Fact>,
    /// What to keep away from while achieving a fact, by the fact's key.
    avoid: HashMap<String, Vec<Goal>>,
    /// Where the robot was when each turn or move began, by its step.
    anchors: HashMap<String, Pose2>,
}

impl Board {
    pub fn new(radius: f64, conditions: Conditions) -> Self {
        Self {
            now: Instant::now(),
            pose: None,
            speed: 0.0,
            battery: 1.0,
            world: Arc::default(),
            mode: NavMode::Normal,
            radius,
            outbox: Vec::new(),
            goals: HashMap::new(),
            said: Vec::new(),
            conditions,
            watched: HashMap::new(),
            achieved: Vec::new(),
            avoid: HashMap::new(),
            anchors: HashMap::new(),
        }
    }

    /// Brings the conditions' view up to date; called before every tick.
    pub fn begin_tick(&mut self, now: Instant) {
        self.now = now;
        let objects: Vec<(Uuid, ObjectView)> = self
            .watched
            .values()
            .map(|g| (g.object, self.object_view(g)))
            .collect();
        let mut view = self.conditions.view();
        view.pose = self.pose;
        view.speed = self.speed;
        view.battery = f64::from(self.battery);
        view.mode = self.mode;
        view.radius = self.radius;
        view.objects = objects.into_iter().collect();
    }

    /// Forgets the effects of an earlier mission.
    pub fn reset_mission(&mut self) {
        self.achieved.retain(|f| f.predicate == "holding");
        self.watched.clear();
        self.goals.clear();
        self.said.clear();
        self.avoid.clear();
        self.anchors.clear();
        self.conditions.view().anchors.clear();
        self.sync_achieved();
    }

    /// Keeps away from `avoid` while achieving `fact` (a navigation's goal condition).
    pub fn keep_away(&mut self, fact: &Fact, avoid: &[Goal]) {
        if !avoid.is_empty() {
            self.avoid
                .entry(fact.key())
                .or_default()
                .extend(avoid.iter().cloned());
        }
    }

    /// What an action achieving `facts` keeps away from, each object once.
    pub fn avoid_for(&self, facts: &[Fact]) -> Vec<Goal> {
        let mut out: Vec<Goal> = Vec::new();
        for g in facts
            .iter()
            .filter_map(|f| self.avoid.get(&f.key()))
            .flatten()
        {
            let seen = out.iter().any(|o| {
                if g.object.is_nil() {
                    o.object.is_nil() && o.position == g.position
                } else {
                    o.object == g.object
                }
            });
            if !seen {
                out.push(g.clone());
            }
        }
        out
    }

    /// Where the robot was when the turn or move of `step` began: fixed the first time it is
    /// asked for, from the pose then (`None` while the pose is unknown). A goal sent again
    /// for the same step, or a condition checked later, measures from the same place.
    pub fn anchor(&mut self, step: f64) -> Option<Pose2> {
        let key = format_number(step);
        if let Some(p) = self.anchors.get(&key) {
            return Some(*p);
        }
        let pose = self.pose?;
        self.anchors.insert(key.clone(), pose);
        self.conditions.view().anchors.insert(key, pose);
        Some(pose)
    }

    fn object_view(&self, goal: &Goal) -> ObjectView {
        let object = self.world.get(goal.object);
        let (x, y) = object.map_or((goal.position.x, goal.position.y), |o| (o.pose.x, o.pose.y));
        let distance = self.pose.map(|p| match object {
            Some(o) => distance_to_object(o, p.position()),
            None => goal.position.distance(p.position()),
        });
        let arrive = match object.map(|o| &o.geometry) {
            Some(Geometry::Box { .. }) | Some(Geometry::Polygon(_)) => {
                self.radius + ARRIVE_CLEARANCE
            }
            _ => ARRIVE_AT_POINT,
        };
        let beliefs = object.map_or_else(Vec::new, |o| {
            o.properties
                .iter()
                .map(|(name, b)| (name.clone(), b.p_true()))
                .collect()
        });
        ObjectView {
            x,
            y,
            distance,
            arrive,
            beliefs,
        }
    }

    /// Records effects of a finished action: what it made true and what it undid.
    pub fn apply_effects(&mut self, adds: &[Fact], dels: &[Fact]) {
        self.achieved.retain(|f| !dels.iter().any(|d| d.covers(f)));
        for a in adds {
            if !self.achieved.contains(a) {
                self.achieved.push(a.clone());
            }
        }
        self.sync_achieved();
    }

    /// The object in the gripper: the one a `holding` effect names.
    pub fn held(&self) -> Option<Uuid> {
        self.achieved
            .iter()
            .filter(|f| f.predicate == "holding")
            .find_map(|f| f.objects().next().map(|g| g.object))
    }

    fn sync_achieved(&mut self) {
        let keys: HashSet<String> = self.achieved.iter().map(Fact::key).collect();
        let held = self.held();
        let mut view = self.conditions.view();
        view.achieved = keys;
        view.held = held;
    }

    fn watch(&mut self, fact: &Fact) {
        let new: Vec<Goal> = fact
            .args
            .iter()
            .filter_map(|a| match a {
                // A place has no object to watch: its conditions use its point.
                Arg::Object(g) if !g.object.is_nil() && !self.watched.contains_key(&g.object) => {
                    Some(g.clone())
                }
                _ => None,
            })
            .collect();
        for g in new {
            let view = self.object_view(&g);
            self.conditions.view().objects.insert(g.object, view);
            self.watched.insert(g.object, g);
        }
    }

    pub fn conditions(&self) -> &Conditions {
        &self.conditions
    }
}

impl Blackboard for Board {
    type Cond = Fact;
    type Error = EvalError;

    fn check(&mut self, cond: &Fact) -> Result<bool, EvalError> {
        self.watch(cond);
        self.conditions.eval(cond)
    }
}
