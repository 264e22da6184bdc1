//! Simulator ↔ robot agent: the simulated platform's actuation and sensors, and the
//! simulator's ground truth for evaluation. Only test and evaluation harnesses may read
//! [`GroundTruth`]; agents and the hub act on their sensors alone.

use serde::{Deserialize, Serialize};

use crate::common::{Platform, Pose2, Twist2, Vec2};

/// Velocity command for a differential-drive base. The simulator stops a base whose last
/// command is older than its command timeout.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DriveCommand {
    pub twist: Twist2,
}

/// The platform's pose estimate and velocity, as its odometry reports them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    /// Simulation time, ms since the scenario started.
    pub sim_time_ms: u64,
    pub pose: Pose2,
    pub twist: Twist2,
    /// Set when the base is pressed against an obstacle and cannot move as commanded.
    pub blocked: bool,
    pub battery: f32,
}

/// One object seen by a robot's camera: in the robot's odometry frame on `sim/camera`, in the
/// map frame (as the robot localised itself) on `detections`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    pub object_type: String,
    pub subtype: Option<String>,
    pub color: Option<String>,
    /// Estimated position (odometry or map frame, as the key says).
    pub position: Vec2,
    /// Estimated footprint (length, width), if the object has one.
    pub size: Option<Vec2>,
    pub confidence: f32,
    /// Whether this is a person (tracked apart from objects).
    pub is_person: bool,
}

/// One sweep of a robot's 360° lidar, as its cluster tracker reports it: the positions (map
/// frame) of the moving clusters it sees, with no class (paper §3.1.2: it cannot tell people
/// from other things, but it sees all around).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LidarFrame {
    pub robot: String,
    pub sim_time_ms: u64,
    /// Pose of the robot at the sweep, as the robot estimates it.
    pub robot_pose: Pose2,
    pub points: Vec<Vec2>,
}

/// One sweep of a robot's 360° planar range scanner (paper §3.1.2), as the simulator's
/// driver publishes it: ranges counter-clockwise from `angle_min` in the robot's frame, and
/// the wheel-odometry pose at the sweep. A beam with no return within `max_range` reads
/// `f32::INFINITY`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LaserScan {
    pub robot: String,
    pub sim_time_ms: u64,
    /// Wheel-odometry pose at the sweep (odometry frame).
    pub odom_pose: Pose2,
    pub angle_min: f32,
    pub angle_increment: f32,
    pub max_range: f32,
    pub ranges: Vec<f32>,
}

/// A command to a robot's arm driver (`robot/<r>/sim/arm`). Targets are in the robot's own
/// frame (metres ahead, metres to the left), as an arm controller takes them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum ArmCommand {
    /// Push the object at `target` and record the wrist force/torque.
    Push { target: Vec2 },
    /// Close the gripper on the object at `target`, with the first grasp pose (from the
    /// object's footprint) that the arm reaches without touching anything else.
    Grasp { target: Vec2 },
    /// Lift the held object `height` metres under compliance control; the reply's
    /// force/torque is the load the wrist felt.
    Lift { height: f64 },
    /// Set the held object down with its centre at `target` and open the gripper.
    Place { target: Vec2 },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ArmOutcome {
    Done,
    /// The target is beyond the arm's reach.
    OutOfReach,
    /// Nothing the arm could act on is at the target.
    NothingThere,
    /// This platform has no arm for the command.
    NoArm,
    /// No grasp pose of the object is both reachable and free of collisions.
    NoGrasp,
    /// The command needs an object in the gripper and there is none (or one already).
    GripperState,
    /// The place target is taken by another body.
    Blocked,
    /// The load is beyond what the arm may lift.
    TooHeavy,
}

/// The arm driver's answer: the outcome and, for a push or a lift, the wrist force (N) and
/// torque (N·m) at 50 Hz.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmReply {
    pub outcome: ArmOutcome,
    pub force_torque: Vec<[f32; 2]>,
}

/// Everything one camera frame of one robot saw.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Detections {
    pub robot: String,
    pub sim_time_ms: u64,
    /// Pose of the robot when the frame was taken, as the robot estimates it.
    pub robot_pose: Pose2,
    pub detections: Vec<Detection>,
}

/// Request for the simulator's ground truth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TruthQuery;

/// A robot's true state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrueRobot {
    pub name: String,
    pub platform: Platform,
    pub pose: Pose2,
}

/// An object's true state, by its scenario id.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrueObject {
    pub id: String,
    pub object_type: String,
    pub pose: Pose2,
}

/// The simulator's whole true state, for tests and evaluation only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    pub scenario: String,
    pub sim_time_ms: u64,
    pub robots: Vec<TrueRobot>,
    pub objects: Vec<TrueObject>,
    pub people: Vec<TrueObject>,
}
