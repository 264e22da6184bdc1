//! The robot's behaviors as servers of the behavior protocol (goal, feedback, result,
//! cancel over Zenoh, in the manner of ROS actionlib): [`navigation`] drives the base with
//! [`drive`], [`description`] describes the scene in [`describe`]'s words, [`manipulation`]
//! pushes with the arm and reports what the push revealed. Each runs as its own task on its
//! own subscriptions, so it could as well run in another process.

pub mod describe;
pub mod description;
pub mod drive;
pub mod manipulation;
pub mod navigation;
pub mod server;
