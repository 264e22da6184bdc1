//! Getting the base there: occupancy grids and distance fields, the state lattice and its
//! ARA* search, MPC tracking, the learned covert costmap, and the grid A* with pure pursuit
//! that follow-me uses. No I/O: the navigation behavior runs them. What each module is, and
//! the one way they depend on each other, is in the crate's layout.

pub mod arastar;
pub mod control;
pub mod covert;
pub mod field;
pub mod grid;
pub mod lattice;
pub mod mpc;
pub mod planner;
