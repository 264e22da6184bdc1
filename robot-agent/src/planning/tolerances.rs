//! How near counts as there: the distances and angles at which a goal condition holds, and
//! the clearance kept from what the operator said to avoid. The Lua conditions of
//! `data/domain.toml` write the same figures out. The conditions, the blackboard, the action
//! leaf and the navigation behavior all read them, so they live below all of those rather
//! than with the missions.

/// Gap between the robot's body and an object's surface that counts as "at" the object, m.
pub const ARRIVE_CLEARANCE: f64 = 0.3;
/// How close the robot's centre must come to a place without a body (a waypoint), m.
pub const ARRIVE_AT_POINT: f64 = 0.4;
/// How close the robot's centre must come to a place goal (no object, just a point), m: the
/// `at_place` condition of the domain file.
pub const ARRIVE_AT_PLACE: f64 = 0.5;
/// Gap kept between the robot's body and the surface of what the operator said to stay away
/// from, m.
pub const AVOID_CLEARANCE: f64 = 2.0;
/// A turn is done within this many degrees of its heading (the `turned` condition).
pub const TURN_TOLERANCE_DEG: f64 = 5.0;
/// A straight move is done within this of its distance along its start heading, m (the
/// `moved` condition).
pub const MOVE_TOLERANCE: f64 = 0.15;
