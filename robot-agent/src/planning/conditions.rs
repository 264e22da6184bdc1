//! Behavior-tree conditions as Lua expressions (mlua, Lua 5.4 built from source).
//!
//! Each condition of the domain is compiled once into a Lua function of its parameters.
//! Primitives (`distance_to`, `pose`, `belief`, …) read a [`View`] of the robot and the objects
//! its mission refers to, refreshed by the blackboard before each tick, so a condition never
//! touches the agent's state directly. The VM loads only the `math`, `string` and `table`
//! libraries, and an instruction budget stops a condition that would loop.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

use mlua::{Function, HookTriggers, Lua, LuaOptions, StdLib, Value, Variadic, VmState};
use schemas::behavior::NavMode;
use schemas::common::Pose2;
use uuid::Uuid;

use crate::planning::fact::{Arg, Fact, fact_key, format_number};
use crate::planning::tolerances::ARRIVE_AT_POINT;

/// A condition as the domain file defines it: its parameters and its Lua body (an
/// expression, or statements with a `return`).
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConditionDef {
    pub params: Vec<String>,
    pub lua: String,
}

/// What the primitives see of one object.
#[derive(Debug, Clone, Default)]
pub struct ObjectView {
    pub x: f64,
    pub y: f64,
    /// From the robot's body to the object's surface, m (robot centre minus its radius).
    pub distance: Option<f64>,
    /// How close counts as "at" it.
    pub arrive: f64,
    pub beliefs: Vec<(String, f64)>,
}

/// What conditions can read, refreshed before each tick.
#[derive(Debug, Clone, Default)]
pub struct View {
    pub pose: Option<Pose2>,
    pub speed: f64,
    pub battery: f64,
    /// The robot's footprint radius, m.
    pub radius: f64,
    pub mode: NavMode,
    pub held: Option<Uuid>,
    /// Keys of effects reported by finished actions (`reported(3)`).
    pub achieved: HashSet<String>,
    pub objects: HashMap<Uuid, ObjectView>,
    /// Where each turn or move began, by its step's key (`anchor(step)`).
    pub anchors: HashMap<String, Pose2>,
}

#[derive(Debug, thiserror::Error)]
pub enum ConditionError {
    #[error("condition {name:?}: {source}")]
    Compile {
        name: String,
        #[source]
        source: mlua::Error,
    },
    #[error("cannot start Lua: {0}")]
    Vm(#[source] mlua::Error),
}

/// Why a condition, or an expression, gave no answer. The text is what the operator's view of
/// the tree shows on the condition's node.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EvalError {
    #[error("no condition named {0:?}")]
    Unknown(String),
    #[error("{fact} gave a {found} where true or false was expected")]
    NotBoolean { fact: String, found: &'static str },
    #[error("{fact} could not be evaluated: {why}")]
    Failed { fact: String, why: String },
    /// Lua refused the expression, or could not hold an argument; its first line.
    #[error("{0}")]
    Lua(String),
}

/// Instructions a condition may run before it is stopped, in thousands.
const BUDGET_KILO_INSTRUCTIONS: u32 = 100;

/// The Lua VM with the domain's conditions compiled.
pub struct Conditions {
    lua: Lua,
    compiled: BTreeMap<String, Function>,
    view: Arc<Mutex<View>>,
    spent: Arc<AtomicU32>,
}

fn object_id(value: &Value) -> Option<Uuid> {
    match value {
        Value::String(s) => s.to_str().ok().and_then(|s| Uuid::parse_str(&s).ok()),
        _ => None,
    }
}

impl Conditions {
    pub fn new(defs: &BTreeMap<String, ConditionDef>) -> Result<Self, ConditionError> {
        let lua = Lua::new_with(
            StdLib::MATH | StdLib::STRING | StdLib::TABLE,
            LuaOptions::default(),
        )
        .map_err(ConditionError::Vm)?;
        let view = Arc::new(Mutex::new(View::default()));
        let spent = Arc::new(AtomicU32::new(0));
        let budget = spent.clone();
        lua.set_hook(
            HookTriggers::new().every_nth_instruction(1000),
            move |_, _| {
                if budget.fetch_add(1, Ordering::Relaxed) >= BUDGET_KILO_INSTRUCTIONS {
                    Err(mlua::Error::runtime(format!(
                        "ran more than {}k instructions",
                        BUDGET_KILO_INSTRUCTIONS
                    )))
                } else {
                    Ok(VmState::Continue)
                }
            },
        )
        .map_err(ConditionError::Vm)?;
        register_primitives(&lua, &view).map_err(ConditionError::Vm)?;
        let mut compiled = BTreeMap::new();
        for (name, def) in defs {
            let body = if def.lua.contains("return") {
                def.lua.clone()
            } else {
                format!("return ({})", def.lua)
            };
            let source = format!("return function({}) {body} end", def.params.join(", "));
            let function = lua
                .load(&source)
                .set_name(format!("={name}"))
                .eval::<Function>()
                .map_err(|source| ConditionError::Compile {
                    name: name.clone(),
                    source,
                })?;
            compiled.insert(name.clone(), function);
        }
        Ok(Self {
            lua,
            compiled,
            view,
            spent,
        })
    }

    /// The view the primitives read; released before any condition runs.
    pub fn view(&self) -> MutexGuard<'_, View> {
        // A poisoned lock only means a panic elsewhere while it was held; the view is
        // plain data, still usable.
        self.view.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Evaluates `fact`: whether it holds, or why it could not be evaluated.
    pub fn eval(&self, fact: &Fact) -> Result<bool, EvalError> {
        let Some(function) = self.compiled.get(&fact.predicate) else {
            return Err(EvalError::Unknown(fact.predicate.clone()));
        };
        // Only running out of memory fails here; its whole text, as Lua gave it.
        let lua_string = |text: &str| {
            self.lua
                .create_string(text)
                .map(Value::String)
                .map_err(|e| EvalError::Lua(e.to_string()))
        };
        let mut args = Vec::with_capacity(fact.args.len());
        for a in &fact.args {
            args.push(match a {
                Arg::Object(g) => lua_string(&g.object.to_string())?,
                Arg::Number(n) => Value::Number(*n),
                Arg::Word(w) => lua_string(w)?,
                Arg::Any => Value::Nil,
            });
        }
        self.spent.store(0, Ordering::Relaxed);
        match function.call::<Value>(Variadic::from_iter(args)) {
            Ok(Value::Boolean(b)) => Ok(b),
            Ok(Value::Nil) => Ok(false),
            Ok(other) => Err(EvalError::NotBoolean {
                fact: fact.to_string(),
                found: other.type_name(),
            }),
            Err(e) => Err(EvalError::Failed {
                fact: fact.to_string(),
                why: first_line(&e),
            }),
        }
    }

    /// Runs a Lua expression against the current view (for tests and the operator's tools).
    pub fn eval_expression(&self, expression: &str) -> Result<Value, EvalError> {
        self.spent.store(0, Ordering::Relaxed);
        self.lua
            .load(format!("return ({expression})"))
            .set_name("=expression")
            .eval::<Value>()
            .map_err(|e| EvalError::Lua(first_line(&e)))
    }
}

fn first_line(e: &mlua::Error) -> String {
    let text = e.to_string();
    text.lines().next().unwrap_or_default().to_string()
}

/// The primitives conditions call, over the `View` the blackboard fills before each tick.
fn register_primitives(lua: &Lua, view: &Arc<Mutex<View>>) -> mlua::Result<()> {
    register_robot_primitives(lua, view)?;
    register_object_primitives(lua, view)
}

/// What the robot knows of itself: pose, speed, radius, battery, mode, its mission's
/// anchors, what it holds and which facts it achieved.
fn register_robot_primitives(lua: &Lua, view: &Arc<Mutex<View>>) -> mlua::Result<()> {
    let globals = lua.globals();
    let v = view.clone();
    globals.set(
        "pose",
        lua.create_function(move |_, ()| {
            let pose = v.lock().ok().and_then(|v| v.pose);
            Ok(match pose {
                Some(p) => Variadic::from_iter([p.x, p.y, p.yaw]),
                None => Variadic::new(),
            })
        })?,
    )?;
    let v = view.clone();
    globals.set(
        "speed",
        lua.create_function(move |_, ()| Ok(v.lock().map_or(0.0, |v| v.speed)))?,
    )?;
    let v = view.clone();
    globals.set(
        "radius",
        lua.create_function(move |_, ()| Ok(v.lock().map_or(0.0, |v| v.radius)))?,
    )?;
    let v = view.clone();
    globals.set(
        "battery",
        lua.create_function(move |_, ()| Ok(v.lock().map_or(0.0, |v| v.battery)))?,
    )?;
    let v = view.clone();
    globals.set(
        "mode",
        lua.create_function(move |_, ()| {
            Ok(match v.lock().map(|v| v.mode).unwrap_or_default() {
                NavMode::Normal => "normal",
                NavMode::Covert => "covert",
                NavMode::Slow => "slow",
                NavMode::Fast => "fast",
            })
        })?,
    )?;
    let v = view.clone();
    globals.set(
        "anchor",
        lua.create_function(move |_, step: Value| {
            let key = match step {
                Value::Integer(i) => i.to_string(),
                Value::Number(n) => format_number(n),
                _ => return Ok(Variadic::new()),
            };
            let pose = v.lock().ok().and_then(|v| v.anchors.get(&key).copied());
            Ok(match pose {
                Some(p) => Variadic::from_iter([p.x, p.y, p.yaw]),
                None => Variadic::new(),
            })
        })?,
    )?;
    let v = view.clone();
    globals.set(
        "distance_to_point",
        lua.create_function(move |_, (x, y): (f64, f64)| {
            Ok(v.lock()
                .ok()
                .and_then(|v| v.pose)
                .map(|p| (p.x - x).hypot(p.y - y)))
        })?,
    )?;
    let v = view.clone();
    globals.set(
        "held",
        lua.create_function(move |_, ()| {
            Ok(v.lock().ok().and_then(|v| v.held).map(|id| id.to_string()))
        })?,
    )?;
    let v = view.clone();
    globals.set(
        "achieved",
        lua.create_function(move |_, (predicate, args): (String, Variadic<Value>)| {
            let mut parts = Vec::with_capacity(args.len());
            for a in args.iter() {
                parts.push(match a {
                    Value::Integer(i) => i.to_string(),
                    Value::Number(n) => format_number(*n),
                    Value::String(s) => s.to_str().map(|s| s.to_string()).unwrap_or_default(),
                    Value::Boolean(b) => b.to_string(),
                    _ => "_".into(),
                });
            }
            let key = fact_key(&predicate, parts.into_iter());
            Ok(v.lock().is_ok_and(|v| v.achieved.contains(&key)))
        })?,
    )?;
    Ok(())
}

/// What the robot knows of an object (by id): distance, position, how near counts as
/// arrived, whether it is known, and its beliefs.
fn register_object_primitives(lua: &Lua, view: &Arc<Mutex<View>>) -> mlua::Result<()> {
    let globals = lua.globals();
    let v = view.clone();
    globals.set(
        "distance_to",
        lua.create_function(move |_, id: Value| {
            let Some(id) = object_id(&id) else {
                return Ok(None);
            };
            Ok(v.lock()
                .ok()
                .and_then(|v| v.objects.get(&id).and_then(|o| o.distance)))
        })?,
    )?;
    let v = view.clone();
    globals.set(
        "position",
        lua.create_function(move |_, id: Value| {
            let Some(id) = object_id(&id) else {
                return Ok((None, None));
            };
            let at = v
                .lock()
                .ok()
                .and_then(|v| v.objects.get(&id).map(|o| (o.x, o.y)));
            Ok((at.map(|a| a.0), at.map(|a| a.1)))
        })?,
    )?;
    let v = view.clone();
    globals.set(
        "arrive_radius",
        lua.create_function(move |_, id: Value| {
            let arrive = object_id(&id).and_then(|id| {
                v.lock()
                    .ok()
                    .and_then(|v| v.objects.get(&id).map(|o| o.arrive))
            });
            Ok(arrive.unwrap_or(ARRIVE_AT_POINT))
        })?,
    )?;
    let v = view.clone();
    globals.set(
        "known",
        lua.create_function(move |_, id: Value| {
            Ok(
                object_id(&id)
                    .is_some_and(|id| v.lock().is_ok_and(|v| v.objects.contains_key(&id))),
            )
        })?,
    )?;
    let v = view.clone();
    globals.set(
        "belief",
        lua.create_function(move |_, (id, property): (Value, String)| {
            let Some(id) = object_id(&id) else {
                return Ok(None);
            };
            Ok(v.lock().ok().and_then(|v| {
                v.objects.get(&id).and_then(|o| {
                    o.beliefs
                        .iter()
                        .find(|(name, _)| *name == property)
                        .map(|(_, p)| *p)
                })
            }))
        })?,
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::domain::Library;
    use schemas::common::Vec2;
    use schemas::mission::Goal;

    fn goal(id: Uuid) -> Arg {
        Arg::Object(Goal {
            object: id,
            phrase: "the barrel".into(),
            object_type: "barrel".into(),
            position: Vec2::new(3.0, 0.0),
        })
    }

    #[test]
    fn shipped_conditions_read_the_view() {
        let lib = Library::shipped().expect("loads");
        let c = Conditions::new(&lib.conditions).expect("compiles");
        let id = Uuid::new_v4();
        let near = Fact::new("near", vec![goal(id)]);
        assert_eq!(c.eval(&near), Ok(false), "an unknown object is not near");
        {
            let mut v = c.view();
            v.pose = Some(Pose2::new(0.0, 0.0, 0.0));
            v.objects.insert(
                id,
                ObjectView {
                    x: 1.0,
                    y: 0.0,
                    distance: Some(0.2),
                    arrive: 0.75,
                    beliefs: vec![("full".into(), 0.8)],
                },
            );
        }
        assert_eq!(c.eval(&near), Ok(true));
        let reported = Fact::new("reported", vec![Arg::Number(2.0)]);
        assert_eq!(c.eval(&reported), Ok(false));
        c.view().achieved.insert(reported.key());
        assert_eq!(c.eval(&reported), Ok(true), "Lua's 2 matches Rust's 2.0");
        assert_eq!(c.eval(&Fact::new("hand_empty", vec![])), Ok(true));
        let belief = c
            .eval_expression(&format!("belief('{id}', 'full') > 0.5"))
            .expect("runs");
        assert_eq!(belief, Value::Boolean(true));
    }

    #[test]
    fn a_condition_that_errors_fails_with_a_clear_message() {
        let mut defs = BTreeMap::new();
        defs.insert(
            "heavy".to_string(),
            ConditionDef {
                params: vec!["object".into()],
                lua: "belief(object, 'heavy') > 0.5".into(),
            },
        );
        defs.insert(
            "spin".to_string(),
            ConditionDef {
                params: vec![],
                lua: "while true do end return true".into(),
            },
        );
        let c = Conditions::new(&defs).expect("compiles");
        let err = c
            .eval(&Fact::new("heavy", vec![goal(Uuid::new_v4())]))
            .expect_err("nil > number")
            .to_string();
        assert!(
            err.starts_with("heavy(the barrel) could not be evaluated") && err.contains("nil"),
            "{err}"
        );
        let err = c
            .eval(&Fact::new("spin", vec![]))
            .expect_err("stopped")
            .to_string();
        assert!(err.contains("instructions"), "{err}");
        let err = c
            .eval(&Fact::new("nothing", vec![]))
            .expect_err("unknown")
            .to_string();
        assert!(err.contains("no condition named"), "{err}");
    }

    #[test]
    fn a_condition_that_does_not_compile_is_named() {
        let mut defs = BTreeMap::new();
        defs.insert(
            "broken".to_string(),
            ConditionDef {
                params: vec![],
                lua: "distance_to(".into(),
            },
        );
        let err = Conditions::new(&defs).err().expect("refused").to_string();
        assert!(err.starts_with("condition \"broken\""), "{err}");
    }
}
