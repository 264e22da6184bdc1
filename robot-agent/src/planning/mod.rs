//! Missions as behavior trees: the tree engine and the PA-BT planner, the facts and Lua
//! conditions a tree is made of, the blackboard it reads and writes, the action leaf, the
//! planning domain, the missions and the executor. What each module is, and the one way they
//! depend on each other, is in the crate's layout.

pub mod board;
pub mod bt;
pub mod conditions;
pub mod dispatch;
pub mod domain;
pub mod dropoff;
pub mod executor;
pub mod fact;
pub mod mission;
pub mod pabt;
pub mod tolerances;
