//! Every Zenoh key expression of the fleet, in one place. ARCHITECTURE.md lists them as a
//! table; keep the two in step.
//!
//! All keys live under `fleet/<fleet>/` so several fleets can share a router. Names given by
//! users (fleet, robot, operator) must be single key chunks: see [`valid_name`].

use crate::behavior::Server;

/// The longest fleet, robot or operator name, in bytes. Names become key-expression chunks,
/// and Zenoh's transport cannot carry a key of tens of kilobytes: bounded where they enter.
pub const MAX_NAME_BYTES: usize = 64;

/// Why a name cannot be a fleet, robot or operator name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NameError {
    #[error("a name cannot be empty")]
    Empty,
    #[error("a name is at most {MAX_NAME_BYTES} bytes, not {0}")]
    TooLong(usize),
    #[error("a name is ASCII letters, digits, '-' and '_' only, not {0:?}")]
    Character(char),
}

/// Checks that `name` can be a fleet, robot or operator name: 1 to [`MAX_NAME_BYTES`] bytes
/// of ASCII letters, digits, `-` and `_`, so it is one key-expression chunk, prints as it
/// is (no control or direction-changing characters) and fits any key.
pub fn check_name(name: &str) -> Result<(), NameError> {
    if name.is_empty() {
        return Err(NameError::Empty);
    }
    if name.len() > MAX_NAME_BYTES {
        return Err(NameError::TooLong(name.len()));
    }
    match name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '-' | '_')))
    {
        Some(c) => Err(NameError::Character(c)),
        None => Ok(()),
    }
}

/// Whether `name` passes [`check_name`].
pub fn valid_name(name: &str) -> bool {
    check_name(name).is_ok()
}

/// Builds the keys of one fleet.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Keys {
    fleet: String,
}

impl Keys {
    /// `fleet` must satisfy [`valid_name`]; callers validate user input first.
    pub fn new(fleet: impl Into<String>) -> Self {
        Self {
            fleet: fleet.into(),
        }
    }

    pub fn fleet(&self) -> &str {
        &self.fleet
    }

    /// Everything of this fleet (for recorders).
    pub fn all(&self) -> String {
        format!("fleet/{}/**", self.fleet)
    }

    /// The verbatim `@adv/…` chunks Zenoh's advanced publishers and subscribers declare
    /// below the keys of a scope (their cache, liveliness and heartbeats), which `**` does
    /// not match: `fleet/f/robot/r/**` → `fleet/f/robot/r/**/@adv/**`.
    pub fn advanced_under(scope: &str) -> String {
        format!("{}/**/@adv/**", scope.trim_end_matches("/**"))
    }

    // Scopes, for access control: what one role may touch.

    /// Everything of robot `robot`.
    pub fn robot_scope(&self, robot: &str) -> String {
        format!("fleet/{}/robot/{robot}/**", self.fleet)
    }

    /// Everything of every robot.
    pub fn robots_scope(&self) -> String {
        format!("fleet/{}/robot/**", self.fleet)
    }

    /// The world model's keys.
    pub fn world_scope(&self) -> String {
        format!("fleet/{}/world/**", self.fleet)
    }

    /// Every operator's keys, or one's.
    pub fn operator_scope(&self, operator: &str) -> String {
        format!("fleet/{}/operator/{operator}/**", self.fleet)
    }

    /// The simulator's sensors and arms of every robot.
    pub fn sim_scope(&self) -> String {
        format!("fleet/{}/robot/*/sim/**", self.fleet)
    }

    /// Every liveliness token of the fleet.
    pub fn alive_scope(&self) -> String {
        format!("fleet/{}/alive/**", self.fleet)
    }

    // Robot agent.

    /// Robot state, published by the agent (`RobotState`).
    pub fn robot_state(&self, robot: &str) -> String {
        format!("fleet/{}/robot/{robot}/state", self.fleet)
    }

    pub fn robot_state_all(&self) -> String {
        self.robot_state("*")
    }

    /// Commands to a robot: queryable on the agent (`RobotCommand` → `CommandAck`).
    pub fn robot_cmd(&self, robot: &str) -> String {
        format!("fleet/{}/robot/{robot}/cmd", self.fleet)
    }

    /// Mission events, published by the agent (`MissionEvent`).
    pub fn robot_mission(&self, robot: &str) -> String {
        format!("fleet/{}/robot/{robot}/mission", self.fleet)
    }

    pub fn robot_mission_all(&self) -> String {
        self.robot_mission("*")
    }

    /// The mission's behavior tree, as JSON (`MissionTree`).
    pub fn robot_tree(&self, robot: &str) -> String {
        format!("fleet/{}/robot/{robot}/tree", self.fleet)
    }

    pub fn robot_tree_all(&self) -> String {
        self.robot_tree("*")
    }

    /// A behavior server's goal queryable (`ActionGoal` → `GoalAck`).
    pub fn behavior_goal(&self, robot: &str, server: Server) -> String {
        self.behavior(robot, server, "goal")
    }

    /// A behavior server's cancel queryable (`CancelGoal` → `GoalAck`).
    pub fn behavior_cancel(&self, robot: &str, server: Server) -> String {
        self.behavior(robot, server, "cancel")
    }

    /// A behavior server's feedback publications (`ActionFeedback`).
    pub fn behavior_feedback(&self, robot: &str, server: Server) -> String {
        self.behavior(robot, server, "feedback")
    }

    /// A behavior server's results (`ActionResult`).
    pub fn behavior_result(&self, robot: &str, server: Server) -> String {
        self.behavior(robot, server, "result")
    }

    /// Results of every behavior server of `robot`.
    pub fn behavior_result_all(&self, robot: &str) -> String {
        format!("fleet/{}/robot/{robot}/behavior/*/result", self.fleet)
    }

    /// Feedback of every behavior server of `robot`.
    pub fn behavior_feedback_all(&self, robot: &str) -> String {
        format!("fleet/{}/robot/{robot}/behavior/*/feedback", self.fleet)
    }

    fn behavior(&self, robot: &str, server: Server, what: &str) -> String {
        format!(
            "fleet/{}/robot/{robot}/behavior/{}/{what}",
            self.fleet,
            server.name()
        )
    }

    // Simulated platform.

    /// Velocity commands to the simulated base (`DriveCommand`).
    pub fn sim_cmd_vel(&self, robot: &str) -> String {
        format!("fleet/{}/robot/{robot}/sim/cmd_vel", self.fleet)
    }

    /// Odometry of the simulated base (`Odometry`).
    pub fn sim_odom(&self, robot: &str) -> String {
        format!("fleet/{}/robot/{robot}/sim/odom", self.fleet)
    }

    /// Camera detections of one robot (`Detections`).
    /// The simulator's raw camera frames, in the robot's odometry frame.
    pub fn sim_camera(&self, robot: &str) -> String {
        format!("fleet/{}/robot/{robot}/sim/camera", self.fleet)
    }

    /// The simulator's raw lidar people clusters, in the robot's odometry frame.
    pub fn sim_people(&self, robot: &str) -> String {
        format!("fleet/{}/robot/{robot}/sim/people", self.fleet)
    }

    /// A robot's arm driver, in the simulator (`ArmCommand` → `ArmReply`).
    pub fn sim_arm(&self, robot: &str) -> String {
        format!("fleet/{}/robot/{robot}/sim/arm", self.fleet)
    }

    pub fn sim_arm_all(&self) -> String {
        self.sim_arm("*")
    }

    /// The simulator's 360° range scans (`LaserScan`).
    pub fn sim_scan(&self, robot: &str) -> String {
        format!("fleet/{}/robot/{robot}/sim/scan", self.fleet)
    }

    /// The robot's localised pose (`Odometry` in the map frame), from its agent.
    pub fn robot_pose(&self, robot: &str) -> String {
        format!("fleet/{}/robot/{robot}/pose", self.fleet)
    }

    /// Camera frames in the map frame, as the robot's agent localised them.
    pub fn detections(&self, robot: &str) -> String {
        format!("fleet/{}/robot/{robot}/detections", self.fleet)
    }

    pub fn detections_all(&self) -> String {
        self.detections("*")
    }

    /// Lidar sweeps of one robot (`LidarFrame`).
    pub fn lidar(&self, robot: &str) -> String {
        format!("fleet/{}/robot/{robot}/lidar", self.fleet)
    }

    pub fn lidar_all(&self) -> String {
        self.lidar("*")
    }

    /// The simulator's ground truth, queryable, for tests and evaluation only
    /// (`TruthQuery` → `GroundTruth`).
    pub fn sim_truth(&self) -> String {
        format!("fleet/{}/sim/truth", self.fleet)
    }

    // World model.

    /// Queries (`WorldQuery` → `WorldSnapshot`).
    pub fn world_query(&self) -> String {
        format!("fleet/{}/world/query", self.fleet)
    }

    /// Edits by id (`WorldEdit` → `EditReply`): the hub's (operators' declarations, named
    /// places); the router's ACL gives it to the hub's login alone.
    pub fn world_edit(&self) -> String {
        format!("fleet/{}/world/edit", self.fleet)
    }

    /// One robot's edits (`WorldEdit` → `EditReply`): where it set an object down and what
    /// its pushes measured, nothing else, always as that robot (the key's, never the
    /// payload's).
    pub fn world_edit_by(&self, robot: &str) -> String {
        format!("fleet/{}/world/edit/robot/{robot}", self.fleet)
    }

    pub fn world_edit_by_all(&self) -> String {
        self.world_edit_by("*")
    }

    /// The robot a `world/edit/robot/<robot>` key edits for, if it names one.
    pub fn robot_from_world_edit<'k>(&self, key: &'k str) -> Option<&'k str> {
        key.strip_prefix(&format!("fleet/{}/world/edit/robot/", self.fleet))
            .filter(|r| valid_name(r))
    }

    /// The change feed (`WorldChange`).
    pub fn world_changes(&self) -> String {
        format!("fleet/{}/world/changes", self.fleet)
    }

    /// Measurements contradicting declared facts (`Inconsistency`).
    pub fn world_inconsistencies(&self) -> String {
        format!("fleet/{}/world/inconsistencies", self.fleet)
    }

    // Grounding.

    /// Grounding requests (`GroundRequest` → `GroundReply`).
    pub fn grounding(&self) -> String {
        format!("fleet/{}/grounding/ground", self.fleet)
    }

    /// Correction sentences for measurements that contradict a declaration
    /// (`CorrectionRequest` → `CorrectionReply`).
    pub fn grounding_correct(&self) -> String {
        format!("fleet/{}/grounding/correct", self.fleet)
    }

    // Hub and operators.

    /// One operator's utterances to the hub (`Utterance` → `SayReply`). The operator is
    /// the last chunk: the router's ACL lets each operator login query its own key only, and
    /// the hub believes the key, never the payload's `operator`.
    pub fn hub_say(&self, operator: &str) -> String {
        format!("fleet/{}/hub/say/{operator}", self.fleet)
    }

    /// Every operator's `hub/say` key: the hub's queryable.
    pub fn hub_say_all(&self) -> String {
        self.hub_say("*")
    }

    /// The operator a `hub/say/<operator>` key speaks for, if it names one.
    pub fn operator_from_say_key<'k>(&self, key: &'k str) -> Option<&'k str> {
        key.strip_prefix(&format!("fleet/{}/hub/say/", self.fleet))
            .filter(|o| valid_name(o))
    }

    /// The hub's roster (`RosterQuery` → `Roster`).
    pub fn hub_roster(&self) -> String {
        format!("fleet/{}/hub/roster", self.fleet)
    }

    /// Replies for one operator (`OperatorEvent`).
    pub fn operator_events(&self, operator: &str) -> String {
        format!("fleet/{}/operator/{operator}/events", self.fleet)
    }

    /// The hub's text interface for any Zenoh client: a plain UTF-8 utterance in (the
    /// selector may name the robot: `?robot=husky`), a JSON reply out.
    pub fn operator_say_text(&self, operator: &str) -> String {
        format!("fleet/{}/operator/{operator}/say", self.fleet)
    }

    pub fn operator_say_text_all(&self) -> String {
        self.operator_say_text("*")
    }

    /// The operator from a key under `fleet/<f>/operator/<o>/…`.
    pub fn operator_from_key<'k>(&self, key: &'k str) -> Option<&'k str> {
        key.strip_prefix(&format!("fleet/{}/operator/", self.fleet))?
            .split('/')
            .next()
            .filter(|o| valid_name(o))
    }

    /// What the robots say about an operator's commands, as JSON, one object a sample.
    pub fn operator_replies(&self, operator: &str) -> String {
        format!("fleet/{}/operator/{operator}/replies", self.fleet)
    }

    pub fn operator_replies_all(&self) -> String {
        self.operator_replies("*")
    }

    /// Every exchange of an operator with the hub, as JSON: what was said and the hub's
    /// answer, so other operators (the web console) see each other's commands.
    pub fn operator_said(&self, operator: &str) -> String {
        format!("fleet/{}/operator/{operator}/said", self.fleet)
    }

    pub fn operator_said_all(&self) -> String {
        self.operator_said("*")
    }

    /// A robot's state as JSON, republished by the hub.
    pub fn robot_state_json(&self, robot: &str) -> String {
        format!("fleet/{}/robot/{robot}/state/json", self.fleet)
    }

    /// The roster as JSON (any payload → the roster).
    pub fn hub_robots_json(&self) -> String {
        format!("fleet/{}/hub/robots", self.fleet)
    }

    // Health.

    /// Health counters of one service, queryable (`HealthQuery` → `ServiceHealth`); `role`
    /// and `name` as in [`Keys::alive`].
    pub fn health(&self, role: &str, name: &str) -> String {
        format!("fleet/{}/health/{role}/{name}", self.fleet)
    }

    // Liveliness.

    /// Liveliness token of a process: `role` is `robot`, `hub`, `sim`, `world` or `grounding`.
    pub fn alive(&self, role: &str, name: &str) -> String {
        format!("fleet/{}/alive/{role}/{name}", self.fleet)
    }

    pub fn alive_robots(&self) -> String {
        self.alive("robot", "*")
    }

    /// The robot name in a liveliness key of [`Keys::alive_robots`].
    pub fn robot_from_alive<'k>(&self, key: &'k str) -> Option<&'k str> {
        let prefix = format!("fleet/{}/alive/robot/", self.fleet);
        key.strip_prefix(prefix.as_str()).filter(|n| valid_name(n))
    }

    /// The robot name in any `fleet/<fleet>/robot/<name>/...` key.
    pub fn robot_from_key<'k>(&self, key: &'k str) -> Option<&'k str> {
        let prefix = format!("fleet/{}/robot/", self.fleet);
        key.strip_prefix(prefix.as_str())?
            .split('/')
            .next()
            .filter(|r| valid_name(r))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_follow_the_documented_layout() {
        let k = Keys::new("f1");
        assert_eq!(k.robot_state("husky"), "fleet/f1/robot/husky/state");
        assert_eq!(k.robot_cmd("husky"), "fleet/f1/robot/husky/cmd");
        assert_eq!(k.sim_cmd_vel("husky"), "fleet/f1/robot/husky/sim/cmd_vel");
        assert_eq!(k.world_changes(), "fleet/f1/world/changes");
        assert_eq!(k.world_inconsistencies(), "fleet/f1/world/inconsistencies");
        assert_eq!(k.operator_say_text("ana"), "fleet/f1/operator/ana/say");
        assert_eq!(k.robot_scope("husky"), "fleet/f1/robot/husky/**");
        assert_eq!(
            Keys::advanced_under(&k.robot_scope("husky")),
            "fleet/f1/robot/husky/**/@adv/**"
        );
        assert_eq!(
            k.operator_from_key("fleet/f1/operator/ana/say"),
            Some("ana")
        );
        assert_eq!(k.operator_from_key("fleet/f2/operator/ana/say"), None);
        // A wildcard or a name that cannot be one names nobody.
        assert_eq!(k.operator_from_key("fleet/f1/operator/*/say"), None);
        assert_eq!(k.operator_from_key("fleet/f1/operator/**"), None);
        let long = format!("fleet/f1/operator/{}/say", "a".repeat(MAX_NAME_BYTES + 1));
        assert_eq!(k.operator_from_key(&long), None);
        assert_eq!(k.robot_from_key("fleet/f1/robot/*/state"), None);
        assert_eq!(k.world_edit_by("husky"), "fleet/f1/world/edit/robot/husky");
        assert_eq!(
            k.robot_from_world_edit("fleet/f1/world/edit/robot/husky"),
            Some("husky")
        );
        assert_eq!(k.robot_from_world_edit("fleet/f1/world/edit/robot/*"), None);
        assert_eq!(k.robot_from_world_edit("fleet/f1/world/edit"), None);
        assert_eq!(k.hub_say("ana"), "fleet/f1/hub/say/ana");
        assert_eq!(k.hub_say_all(), "fleet/f1/hub/say/*");
        assert_eq!(k.operator_from_say_key("fleet/f1/hub/say/ana"), Some("ana"));
        assert_eq!(k.operator_from_say_key("fleet/f1/hub/say/*"), None);
        assert_eq!(k.operator_from_say_key("fleet/f1/hub/say/ana/x"), None);
        assert_eq!(k.operator_from_say_key("fleet/f2/hub/say/ana"), None);
        assert_eq!(k.operator_replies("ana"), "fleet/f1/operator/ana/replies");
        assert_eq!(k.operator_said("ana"), "fleet/f1/operator/ana/said");
        assert_eq!(k.operator_said_all(), "fleet/f1/operator/*/said");
        assert_eq!(k.robots_scope(), "fleet/f1/robot/**");
        assert_eq!(k.robot_tree_all(), "fleet/f1/robot/*/tree");
        assert_eq!(
            k.robot_state_json("husky"),
            "fleet/f1/robot/husky/state/json"
        );
        assert_eq!(k.lidar("husky"), "fleet/f1/robot/husky/lidar");
        assert_eq!(k.alive("robot", "husky"), "fleet/f1/alive/robot/husky");
        assert_eq!(k.all(), "fleet/f1/**");
        assert_eq!(
            k.health("world", "world-model"),
            "fleet/f1/health/world/world-model"
        );
    }

    #[test]
    fn names_are_parsed_back_from_keys() {
        let k = Keys::new("f1");
        assert_eq!(
            k.robot_from_alive("fleet/f1/alive/robot/roman"),
            Some("roman")
        );
        assert_eq!(k.robot_from_alive("fleet/f2/alive/robot/roman"), None);
        assert_eq!(
            k.robot_from_key("fleet/f1/robot/husky/mission"),
            Some("husky")
        );
    }

    #[test]
    fn names_with_key_syntax_are_invalid() {
        assert!(valid_name("husky-ur5"));
        assert!(valid_name("Op_2"));
        assert!(!valid_name(""));
        assert!(!valid_name("a/b"));
        assert!(!valid_name("a*"));
        assert!(!valid_name("two words"));
        assert!(valid_name(&"x".repeat(MAX_NAME_BYTES)));
        assert_eq!(
            check_name(&"x".repeat(MAX_NAME_BYTES + 1)),
            Err(NameError::TooLong(MAX_NAME_BYTES + 1))
        );
        assert_eq!(
            check_name(&"x".repeat(70_000)),
            Err(NameError::TooLong(70_000))
        );
        for bad in ["nul\0", "rtl\u{202e}", "é", "a.b", "tab\t"] {
            assert!(
                matches!(check_name(bad), Err(NameError::Character(_))),
                "{bad:?}"
            );
        }
    }
}
