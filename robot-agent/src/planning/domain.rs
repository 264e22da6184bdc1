//! The agent's planning domain: the condition and action definitions of `data/domain.toml`,
//! and the [`AgentDomain`] the PA-BT planner expands with, whose templates become action
//! leaves ([`crate::planning::dispatch`]).
//!
//! A platform's domain holds only the templates of the capabilities it has; the full library
//! is kept to explain, in words, why a goal is out of reach ("clearing needs an arm that can
//! grasp, and a husky has none").

use std::collections::BTreeMap;
use std::path::Path;

use schemas::common::{Capability, Platform, Vec2};
use schemas::mission::Goal;
use serde::Deserialize;
use uuid::Uuid;

use crate::planning::board::Board;
use crate::planning::bt::Behavior;
use crate::planning::conditions::ConditionDef;
use crate::planning::dispatch::{Dispatch, GoalSpec};
use crate::planning::fact::{Arg, Fact};
use crate::planning::pabt::{Domain, Template};
use crate::planning::tolerances::ARRIVE_CLEARANCE;

/// The domain shipped with the agent.
pub const SHIPPED: &str = include_str!("../../data/domain.toml");

#[derive(Debug, thiserror::Error)]
pub enum DomainError {
    #[error("cannot read the domain file {path}: {source}")]
    Read {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("domain file: {0}")]
    Toml(#[from] toml::de::Error),
    #[error("domain file, action {action:?}, field {field}: {problem}")]
    Action {
        action: String,
        field: &'static str,
        problem: String,
    },
    #[error("domain file, condition {condition:?}: {problem}")]
    Condition { condition: String, problem: String },
}

/// A pattern in a template: `near(object)`.
#[derive(Debug, Clone, PartialEq)]
struct Pattern {
    predicate: String,
    params: Vec<String>,
}

/// How an action is carried out: which behavior goal it sends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BehaviorKind {
    Approach,
    DriveTo,
    Follow,
    Hold,
    Describe,
    Manipulate,
    /// Set the held object down at the action's point (its first two numbers).
    Place,
    /// Turn on the spot: the action's numbers are its step and the degrees to the left.
    Turn,
    /// Drive straight: the action's numbers are its step and the metres ahead.
    Move,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct ActionFile {
    name: String,
    #[serde(default)]
    params: Vec<String>,
    capability: String,
    behavior: BehaviorKind,
    #[serde(default)]
    clearance: Option<f64>,
    #[serde(default)]
    distance: Option<f64>,
    #[serde(default)]
    verb: Option<String>,
    #[serde(default)]
    speaks: bool,
    achieves: Vec<String>,
    #[serde(default)]
    requires: Vec<String>,
    #[serde(default)]
    undoes: Vec<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DomainFile {
    conditions: BTreeMap<String, ConditionDef>,
    actions: Vec<ActionFile>,
}

/// An action template of the domain file, with its parameters unbound.
#[derive(Debug, Clone)]
pub struct ActionDef {
    pub name: String,
    params: Vec<String>,
    pub capability: Capability,
    pub behavior: BehaviorKind,
    pub clearance: Option<f64>,
    pub distance: Option<f64>,
    pub verb: Option<String>,
    pub speaks: bool,
    achieves: Vec<Pattern>,
    requires: Vec<Pattern>,
    undoes: Vec<Pattern>,
}

impl ActionDef {
    /// The goal this action sends, with its parameters bound to `args`.
    pub fn goal_spec(&self, args: &[Arg]) -> GoalSpec {
        let object = args.iter().find_map(|a| match a {
            Arg::Object(g) => Some(g.clone()),
            _ => None,
        });
        let numbers: Vec<f64> = args
            .iter()
            .filter_map(|a| match a {
                Arg::Number(n) => Some(*n),
                _ => None,
            })
            .collect();
        let no_object = || GoalSpec::Invalid(format!("{} needs an object argument", self.name));
        match self.behavior {
            BehaviorKind::Approach => {
                let clearance = self.clearance.unwrap_or(ARRIVE_CLEARANCE);
                match object {
                    Some(goal) => GoalSpec::Approach { goal, clearance },
                    None => no_object(),
                }
            }
            BehaviorKind::DriveTo => match (object, numbers.as_slice()) {
                (Some(goal), [x, y]) => GoalSpec::DriveTo {
                    goal,
                    point: Vec2::new(*x, *y),
                },
                // A bare point: where the robot sets down what it carries.
                (None, [x, y]) => GoalSpec::DriveTo {
                    goal: Goal {
                        object: Uuid::nil(),
                        phrase: "the drop-off".into(),
                        object_type: "waypoint".into(),
                        position: Vec2::new(*x, *y),
                    },
                    point: Vec2::new(*x, *y),
                },
                _ => GoalSpec::Invalid(format!(
                    "{} needs an object and the point's x and y",
                    self.name
                )),
            },
            BehaviorKind::Follow => {
                let distance = self.distance.unwrap_or(2.0);
                match object {
                    Some(goal) => GoalSpec::Follow { goal, distance },
                    None => no_object(),
                }
            }
            BehaviorKind::Hold => GoalSpec::Hold,
            BehaviorKind::Describe => GoalSpec::Describe,
            BehaviorKind::Manipulate => GoalSpec::Manipulate {
                verb: self.verb.clone().unwrap_or_default(),
                goal: object,
            },
            BehaviorKind::Place => match (object, numbers.as_slice()) {
                (Some(goal), [x, y, ..]) => GoalSpec::Place {
                    goal,
                    at: Vec2::new(*x, *y),
                },
                _ => GoalSpec::Invalid(format!(
                    "{} needs an object and the place's x and y",
                    self.name
                )),
            },
            BehaviorKind::Turn => match numbers.as_slice() {
                [step, degrees] => GoalSpec::Turn {
                    step: *step,
                    degrees: *degrees,
                },
                _ => GoalSpec::Invalid(format!("{} needs a step and the degrees", self.name)),
            },
            BehaviorKind::Move => match numbers.as_slice() {
                [step, metres] => GoalSpec::Move {
                    step: *step,
                    metres: *metres,
                },
                _ => GoalSpec::Invalid(format!("{} needs a step and the metres", self.name)),
            },
        }
    }
}

/// The whole library of the domain file.
#[derive(Debug, Clone)]
pub struct Library {
    pub conditions: BTreeMap<String, ConditionDef>,
    pub actions: Vec<ActionDef>,
}

fn capability(name: &str) -> Option<Capability> {
    Some(match name {
        "drive" => Capability::Drive,
        "camera" => Capability::Camera,
        "grasp" => Capability::Grasp,
        "place" => Capability::Place,
        "push" => Capability::Push,
        "force_torque" => Capability::ForceTorque,
        "lift" => Capability::Lift,
        _ => return None,
    })
}

/// What a capability is, in words: "a camera", "an arm that can grasp".
pub fn capability_words(c: Capability) -> &'static str {
    match c {
        Capability::Drive => "wheels",
        Capability::Camera => "a camera",
        Capability::Grasp => "an arm that can grasp",
        Capability::Place => "an arm that can pick things up and set them down",
        Capability::Push => "an arm to push with",
        Capability::ForceTorque => "a force/torque sensor",
        Capability::Lift => "an arm that can lift and carry",
    }
}

fn parse_pattern(text: &str) -> Option<Pattern> {
    let text = text.trim();
    let open = text.find('(')?;
    let inner = text.strip_suffix(')')?.get(open + 1..)?;
    let predicate = text[..open].trim();
    if predicate.is_empty() {
        return None;
    }
    let params = inner
        .split(',')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .map(String::from)
        .collect();
    Some(Pattern {
        predicate: predicate.into(),
        params,
    })
}

impl Library {
    pub fn shipped() -> Result<Self, DomainError> {
        Self::parse(SHIPPED)
    }

    pub fn load(path: &Path) -> Result<Self, DomainError> {
        let text = std::fs::read_to_string(path).map_err(|source| DomainError::Read {
            path: path.display().to_string(),
            source,
        })?;
        Self::parse(&text)
    }

    pub fn parse(text: &str) -> Result<Self, DomainError> {
        let file: DomainFile = toml::from_str(text)?;
        let mut actions = Vec::new();
        for a in file.actions {
            let err = |field: &'static str, problem: String| DomainError::Action {
                action: a.name.clone(),
                field,
                problem,
            };
            let capability = capability(&a.capability).ok_or_else(|| {
                err(
                    "capability",
                    format!(
                        "unknown capability {:?} (drive, camera, push, force_torque, grasp, lift, place)",
                        a.capability
                    ),
                )
            })?;
            let patterns = |field: &'static str,
                            list: &[String],
                            wildcard: bool|
             -> Result<Vec<Pattern>, DomainError> {
                list.iter()
                    .map(|text| {
                        let p = parse_pattern(text).ok_or_else(|| {
                            err(field, format!("{text:?} is not `name(params…)`"))
                        })?;
                        let def = file.conditions.get(&p.predicate).ok_or_else(|| {
                            err(field, format!("no condition named {:?}", p.predicate))
                        })?;
                        if def.params.len() != p.params.len() {
                            return Err(err(
                                field,
                                format!(
                                    "{} takes {} arguments, {text:?} gives {}",
                                    p.predicate,
                                    def.params.len(),
                                    p.params.len()
                                ),
                            ));
                        }
                        for param in &p.params {
                            if !(a.params.contains(param) || (wildcard && param == "_")) {
                                return Err(err(
                                    field,
                                    format!(
                                        "{param:?} in {text:?} is not a parameter of the action"
                                    ),
                                ));
                            }
                        }
                        Ok(p)
                    })
                    .collect()
            };
            let achieves = patterns("achieves", &a.achieves, false)?;
            if achieves.is_empty() {
                return Err(err("achieves", "an action must achieve something".into()));
            }
            for param in &a.params {
                if !achieves.iter().any(|p| p.params.contains(param)) {
                    return Err(err(
                        "params",
                        format!("{param:?} is bound by none of the conditions it achieves"),
                    ));
                }
            }
            let requires = patterns("requires", &a.requires, false)?;
            let undoes = patterns("undoes", &a.undoes, true)?;
            if a.behavior == BehaviorKind::Manipulate && a.verb.is_none() {
                return Err(err("verb", "a manipulate action needs a verb".into()));
            }
            actions.push(ActionDef {
                name: a.name,
                params: a.params,
                capability,
                behavior: a.behavior,
                clearance: a.clearance,
                distance: a.distance,
                verb: a.verb,
                speaks: a.speaks,
                achieves,
                requires,
                undoes,
            });
        }
        for (name, def) in &file.conditions {
            if def.lua.trim().is_empty() {
                return Err(DomainError::Condition {
                    condition: name.clone(),
                    problem: "empty lua".into(),
                });
            }
        }
        Ok(Self {
            conditions: file.conditions,
            actions,
        })
    }

    /// The templates of `def` that achieve `fact`, bound to its arguments.
    fn bind(def: &ActionDef, fact: &Fact) -> Option<Bound> {
        for pattern in &def.achieves {
            if pattern.predicate != fact.predicate || pattern.params.len() != fact.args.len() {
                continue;
            }
            let mut binding: BTreeMap<&str, Arg> = BTreeMap::new();
            let consistent = pattern.params.iter().zip(&fact.args).all(|(p, arg)| {
                match binding.get(p.as_str()) {
                    Some(bound) => bound == arg,
                    None => {
                        binding.insert(p, arg.clone());
                        true
                    }
                }
            });
            if !consistent {
                continue;
            }
            let instantiate = |p: &Pattern| Fact {
                predicate: p.predicate.clone(),
                args: p
                    .params
                    .iter()
                    .map(|name| binding.get(name.as_str()).cloned().unwrap_or(Arg::Any))
                    .collect(),
            };
            let args = def
                .params
                .iter()
                .map(|p| binding.get(p.as_str()).cloned().unwrap_or(Arg::Any))
                .collect();
            return Some(Bound {
                template: Template {
                    name: def.name.clone(),
                    pre: def.requires.iter().map(instantiate).collect(),
                    add: def.achieves.iter().map(instantiate).collect(),
                    del: def.undoes.iter().map(instantiate).collect(),
                },
                args,
            });
        }
        None
    }
}

struct Bound {
    template: Template<Fact>,
    args: Vec<Arg>,
}

/// Why a goal cannot be planned on this platform.
#[derive(Debug, Clone, PartialEq)]
pub struct Missing {
    pub capability: Capability,
    /// The action that would have needed it.
    pub action: String,
}

/// One platform's planning domain.
#[derive(Debug, Clone)]
pub struct AgentDomain {
    library: Library,
    platform: Platform,
    capabilities: Vec<Capability>,
}

impl AgentDomain {
    pub fn new(library: Library, platform: Platform) -> Self {
        Self {
            capabilities: platform.capabilities().to_vec(),
            library,
            platform,
        }
    }

    pub fn library(&self) -> &Library {
        &self.library
    }

    pub fn platform(&self) -> Platform {
        self.platform
    }

    fn available(&self) -> impl Iterator<Item = &ActionDef> {
        self.library
            .actions
            .iter()
            .filter(|a| self.capabilities.contains(&a.capability))
    }

    /// Whether this platform has an action that makes `fact` true; if not, the capability
    /// that is missing. A fact nothing in the library achieves may already hold, and so may
    /// an action's preconditions (an empty gripper), so neither is refused here: the planner
    /// finds out when it ticks.
    pub fn feasible(&self, fact: &Fact) -> Result<(), Missing> {
        let mut missing = None;
        for def in &self.library.actions {
            if Library::bind(def, fact).is_none() {
                continue;
            }
            if self.capabilities.contains(&def.capability) {
                return Ok(());
            }
            missing.get_or_insert(Missing {
                capability: def.capability,
                action: def.name.clone(),
            });
        }
        missing.map_or(Ok(()), Err)
    }

    fn action(&self, name: &str) -> Option<&ActionDef> {
        self.library.actions.iter().find(|a| a.name == name)
    }
}

impl Domain<Board> for AgentDomain {
    fn achievers(&self, cond: &Fact) -> Vec<Template<Fact>> {
        self.available()
            .filter_map(|a| Library::bind(a, cond).map(|b| b.template))
            .collect()
    }

    fn behavior(&self, template: &Template<Fact>) -> Box<dyn Behavior<Board>> {
        let def = self.action(&template.name);
        let args = def
            .and_then(|d| {
                template
                    .add
                    .iter()
                    .find_map(|f| Library::bind(d, f).map(|b| b.args))
            })
            .unwrap_or_default();
        let spec = def.map_or(GoalSpec::Hold, |d| d.goal_spec(&args));
        Box::new(Dispatch::new(
            template.name.clone(),
            spec,
            template.add.clone(),
            template.del.clone(),
            def.is_some_and(|d| d.speaks),
        ))
    }

    fn undoes(&self, del: &Fact, cond: &Fact) -> bool {
        del.covers(cond)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn object(phrase: &str) -> Arg {
        Arg::Object(Goal {
            object: Uuid::new_v4(),
            phrase: phrase.into(),
            object_type: "barrel".into(),
            position: Vec2::new(3.0, 0.0),
        })
    }

    #[test]
    fn the_shipped_domain_loads() {
        let lib = Library::shipped().expect("loads");
        assert!(lib.actions.len() >= 10);
        assert!(lib.conditions.contains_key("near"));
    }

    #[test]
    fn a_template_binds_its_parameters_from_the_fact_it_achieves() {
        let domain = AgentDomain::new(Library::shipped().expect("loads"), Platform::HuskyUr5);
        let barrel = object("the barrel");
        let pushed = Fact::new("pushed", vec![barrel.clone()]);
        let ts = domain.achievers(&pushed);
        assert_eq!(ts.len(), 1);
        assert_eq!(ts[0].name, "push");
        assert_eq!(
            ts[0].pre,
            [
                Fact::new("in_reach", vec![barrel.clone()]),
                Fact::new("hand_empty", vec![])
            ]
        );
        assert_eq!(pushed.to_string(), "pushed(the barrel)");
        // `undoes` patterns cover any argument.
        let approach = &domain.achievers(&Fact::new("near", vec![barrel.clone()]))[0];
        assert!(domain.undoes(&approach.del[0], &Fact::new("in_reach", vec![barrel])));
    }

    #[test]
    fn a_platform_without_the_capability_is_told_which_one_is_missing() {
        let lib = Library::shipped().expect("loads");
        let debris = object("the debris");
        let n = Arg::Number;
        let cleared = Fact::new("cleared", vec![debris, n(4.0), n(6.5), n(5.0), n(7.3)]);
        let husky = AgentDomain::new(lib.clone(), Platform::Husky);
        assert!(husky.achievers(&cleared).is_empty());
        let missing = husky.feasible(&cleared).expect_err("a husky cannot clear");
        assert_eq!(missing.capability, Capability::Place);
        let roman = AgentDomain::new(lib, Platform::Roman);
        assert_eq!(roman.feasible(&cleared), Ok(()));
    }

    #[test]
    fn bad_domain_files_name_the_action_and_field() {
        let bad = SHIPPED.replace(
            "requires = [\"in_reach(object)\", \"hand_empty()\"]",
            "requires = [\"in_reach(thing)\", \"hand_empty()\"]",
        );
        let err = Library::parse(&bad).expect_err("refused").to_string();
        assert!(
            err.contains("action \"push\", field requires") && err.contains("thing"),
            "{err}"
        );
        let err =
            Library::parse(&SHIPPED.replace("capability = \"camera\"", "capability = \"eyes\""))
                .expect_err("refused")
                .to_string();
        assert!(
            err.contains("field capability") && err.contains("eyes"),
            "{err}"
        );
    }
}
