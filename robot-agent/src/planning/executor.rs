//! The mission executor (paper §3.3.2): takes commands, ticks the planner's tree, and says
//! what happened as mission events, one numbered stream per command.
//!
//! "instead …" (`Execute`) halts the running mission and starts the new one; "after that …"
//! (`Append`) adds its goals to the running tree; "stop" halts now; "go covertly" (an
//! `Execute` of only `Modify` actions) changes the navigation mode and keeps the goals. The
//! executor does no I/O: the agent sends the events and the blackboard's requests.

use std::collections::HashMap;

use schemas::behavior::{MissionTree, NavMode};
use schemas::mission::{
    AckOutcome, Action, CommandBody, Mission as MissionMsg, MissionEvent, MissionStatus,
};
use uuid::Uuid;

use crate::planning::board::Board;
use crate::planning::domain::AgentDomain;
use crate::planning::mission::{MissionError, MissionGoal, action_words, goals_for, mode_of};
use crate::planning::pabt::{Outcome, Planner};

struct GoalEntry {
    command: Uuid,
    done_words: Option<String>,
}

struct Running {
    planner: Planner<crate::planning::board::Board>,
    goals: Vec<GoalEntry>,
    /// Commands served, oldest first.
    commands: Vec<Uuid>,
    /// Goals whose completion has been told.
    told: usize,
}

impl Running {
    fn last_goal_of(&self, command: Uuid) -> Option<usize> {
        self.goals.iter().rposition(|g| g.command == command)
    }
}

/// Runs one mission at a time.
pub struct Executor {
    robot: String,
    running: Option<Running>,
    seqs: HashMap<Uuid, u32>,
    next_step: u32,
    /// The mission being executed or last finished, for the robot's state.
    pub last: Option<(Uuid, MissionStatus)>,
    /// The tree of the mission that just ended, until the agent publishes it.
    ended: Option<MissionTree>,
}

impl Executor {
    pub fn new(robot: impl Into<String>) -> Self {
        Self {
            robot: robot.into(),
            running: None,
            seqs: HashMap::new(),
            next_step: 0,
            last: None,
            ended: None,
        }
    }

    pub fn is_running(&self) -> bool {
        self.running.is_some()
    }

    fn event(&mut self, command: Uuid, status: MissionStatus, text: String) -> MissionEvent {
        let seq = self.seqs.entry(command).or_insert(0);
        let event = MissionEvent {
            command_id: command,
            robot: self.robot.clone(),
            seq: *seq,
            status,
            text,
        };
        *seq += 1;
        if status.is_final() {
            self.seqs.remove(&command);
        }
        if status.is_final() || self.last.is_none_or(|(id, _)| id != command) {
            self.last = Some((command, status));
        }
        event
    }

    /// Takes a command; returns the acknowledgement and the events it causes. The time it
    /// takes is mission planning's (a command is planned into a tree as it is taken).
    pub fn command(
        &mut self,
        board: &mut Board,
        domain: &AgentDomain,
        command_id: Uuid,
        body: CommandBody,
    ) -> (AckOutcome, Vec<MissionEvent>) {
        fleet_net::timing::timed(fleet_net::timing::Stage::Planning, "mission", || {
            self.take(board, domain, command_id, body)
        })
    }

    fn take(
        &mut self,
        board: &mut Board,
        domain: &AgentDomain,
        command_id: Uuid,
        body: CommandBody,
    ) -> (AckOutcome, Vec<MissionEvent>) {
        match body {
            CommandBody::Stop => {
                let mut events = self.halt(board, "Stopped.");
                events.push(self.event(command_id, MissionStatus::Succeeded, "Stopped.".into()));
                (AckOutcome::Accepted, events)
            }
            CommandBody::Execute(m) if only_modifies(&m) => {
                let mode = mode_of(&m.actions).unwrap_or(NavMode::Normal);
                board.mode = mode;
                let text = if self.running.is_some() {
                    format!("I will carry on {}, to the same goal.", mode.word())
                } else {
                    format!("I will move {} from now on.", mode.word())
                };
                let event = self.event(command_id, MissionStatus::Succeeded, text);
                (AckOutcome::Accepted, vec![event])
            }
            CommandBody::Execute(m) => match self.goals(&m, domain, board) {
                Err(e) => (
                    AckOutcome::Rejected {
                        reason: e.to_string(),
                    },
                    vec![],
                ),
                Ok(goals) => {
                    let mut events =
                        self.halt(board, "Dropping my previous mission for a new one.");
                    board.reset_mission();
                    board.mode = mode_of(&m.actions).unwrap_or(NavMode::Normal);
                    keep_away(board, &goals);
                    events.extend(self.start(command_id, &m, goals));
                    (AckOutcome::Accepted, events)
                }
            },
            CommandBody::Append(m) => match self.goals(&m, domain, board) {
                Err(e) => (
                    AckOutcome::Rejected {
                        reason: e.to_string(),
                    },
                    vec![],
                ),
                Ok(goals) => {
                    let Some(running) = self.running.as_mut() else {
                        board.reset_mission();
                        keep_away(board, &goals);
                        let events = self.start(command_id, &m, goals);
                        return (AckOutcome::Accepted, events);
                    };
                    if let Some(mode) = mode_of(&m.actions) {
                        board.mode = mode;
                    }
                    keep_away(board, &goals);
                    for g in goals {
                        running.planner.append_goal(g.fact);
                        running.goals.push(GoalEntry {
                            command: command_id,
                            done_words: g.done_words,
                        });
                    }
                    running.commands.push(command_id);
                    let text = format!("After that, I will {}.", words(&m));
                    let event = self.event(command_id, MissionStatus::Running, text);
                    (AckOutcome::Accepted, vec![event])
                }
            },
        }
    }

    fn goals(
        &mut self,
        m: &MissionMsg,
        domain: &AgentDomain,
        board: &Board,
    ) -> Result<Vec<MissionGoal>, MissionError> {
        goals_for(&m.actions, domain, board, &mut self.next_step)
    }

    fn start(
        &mut self,
        command_id: Uuid,
        m: &MissionMsg,
        goals: Vec<MissionGoal>,
    ) -> Vec<MissionEvent> {
        let planner = Planner::new(goals.iter().map(|g| g.fact.clone()).collect());
        self.running = Some(Running {
            planner,
            goals: goals
                .into_iter()
                .map(|g| GoalEntry {
                    command: command_id,
                    done_words: g.done_words,
                })
                .collect(),
            commands: vec![command_id],
            told: 0,
        });
        vec![self.event(
            command_id,
            MissionStatus::Running,
            format!("On it: I will {}.", words(m)),
        )]
    }

    /// Halts the running mission; every command it still served ends `Canceled`.
    pub fn halt(&mut self, board: &mut Board, why: &str) -> Vec<MissionEvent> {
        let Some(mut running) = self.running.take() else {
            return vec![];
        };
        running.planner.halt(board);
        self.ended = Some(tree_view(
            &self.robot,
            &running,
            board,
            MissionStatus::Canceled,
        ));
        let open: Vec<Uuid> = running
            .commands
            .iter()
            .copied()
            .filter(|c| {
                running
                    .last_goal_of(*c)
                    .is_some_and(|last| last >= running.told)
            })
            .collect();
        open.into_iter()
            .map(|c| self.event(c, MissionStatus::Canceled, why.to_string()))
            .collect()
    }

    /// One tick of the running mission.
    pub fn tick(&mut self, board: &mut Board, domain: &AgentDomain) -> Vec<MissionEvent> {
        let Some(running) = self.running.as_mut() else {
            return vec![];
        };
        let outcome = running.planner.tick(board, domain);
        let done = match outcome {
            Outcome::Succeeded => running.goals.len(),
            _ => running.planner.goals_done(),
        };
        let mut said = std::mem::take(&mut board.said);
        // Each finished goal speaks: what was said during the tick belongs to the first of
        // them, then its completion words.
        let mut lines: Vec<(Uuid, MissionStatus, String)> = Vec::new();
        let mut finished_commands: Vec<(Uuid, bool)> = Vec::new();
        for i in running.told..done {
            let entry = &running.goals[i];
            let mut texts: Vec<String> = if i == running.told {
                std::mem::take(&mut said)
            } else {
                vec![]
            };
            texts.extend(entry.done_words.clone());
            let last_of_command = running.last_goal_of(entry.command) == Some(i);
            let n = texts.len();
            for (k, text) in texts.into_iter().enumerate() {
                let status = if last_of_command && k + 1 == n {
                    MissionStatus::Succeeded
                } else {
                    MissionStatus::Running
                };
                lines.push((entry.command, status, text));
            }
            if last_of_command {
                finished_commands.push((entry.command, n > 0));
            }
        }
        let current = running.goals.get(done).map(|g| g.command);
        running.told = done;
        let mut events = Vec::new();
        for (command, status, text) in lines {
            events.push(self.event(command, status, text));
        }
        for (command, spoke) in finished_commands {
            if !spoke {
                events.push(self.event(command, MissionStatus::Succeeded, "Done.".into()));
            }
        }
        match outcome {
            Outcome::Running => {
                if let Some(command) = current {
                    for text in said {
                        events.push(self.event(command, MissionStatus::Running, text));
                    }
                }
            }
            Outcome::Succeeded => {
                if let Some(running) = self.running.take() {
                    self.ended = Some(tree_view(
                        &self.robot,
                        &running,
                        board,
                        MissionStatus::Succeeded,
                    ));
                }
            }
            Outcome::Failed(why) => {
                let Some(running) = self.running.take() else {
                    return events;
                };
                tracing::info!(robot = %self.robot, %why, tree = %running.planner.tree.render(), "mission failed");
                self.ended = Some(tree_view(
                    &self.robot,
                    &running,
                    board,
                    MissionStatus::Failed,
                ));
                if let Some(command) = current {
                    let last = said.pop();
                    for text in said {
                        events.push(self.event(command, MissionStatus::Running, text));
                    }
                    let text = last.unwrap_or_else(|| format!("I could not finish: {why}."));
                    events.push(self.event(command, MissionStatus::Failed, text));
                    let later: Vec<Uuid> = running
                        .commands
                        .iter()
                        .copied()
                        .filter(|c| *c != command && running.last_goal_of(*c) > Some(done))
                        .collect();
                    for c in later {
                        events.push(self.event(
                            c,
                            MissionStatus::Canceled,
                            "I did not start this: the mission before it failed.".into(),
                        ));
                    }
                }
            }
        }
        events
    }

    /// The running mission's tree for the operator.
    pub fn view(&self, board: &Board) -> Option<MissionTree> {
        let running = self.running.as_ref()?;
        Some(tree_view(
            &self.robot,
            running,
            board,
            MissionStatus::Running,
        ))
    }

    /// The tree of the mission that ended since the last call, with its final status.
    pub fn take_ended(&mut self) -> Option<MissionTree> {
        self.ended.take()
    }
}

fn tree_view(robot: &str, running: &Running, board: &Board, status: MissionStatus) -> MissionTree {
    MissionTree {
        robot: robot.to_string(),
        commands: running.commands.clone(),
        status,
        mode: board.mode,
        tree: running.planner.tree.root.view(),
        expansions: running
            .planner
            .expansions
            .iter()
            .map(|e| e.to_string())
            .collect(),
        ticks: running.planner.tree.ticks(),
        unix_ms: 0,
    }
}

/// Tells the blackboard what each goal's navigation keeps away from.
fn keep_away(board: &mut Board, goals: &[MissionGoal]) {
    for g in goals {
        board.keep_away(&g.fact, &g.avoid);
    }
}

fn only_modifies(m: &MissionMsg) -> bool {
    !m.actions.is_empty() && m.actions.iter().all(|a| matches!(a, Action::Modify { .. }))
}

fn words(m: &MissionMsg) -> String {
    m.actions
        .iter()
        .filter(|a| !matches!(a, Action::Modify { .. }))
        .map(action_words)
        .collect::<Vec<_>>()
        .join(", then ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::board::{GoalState, Request};
    use crate::planning::conditions::Conditions;
    use crate::planning::domain::Library;
    use schemas::behavior::{ActionOutcome, BehaviorGoal};
    use schemas::common::{Platform, Pose2, Vec2};
    use schemas::mission::{Goal, Modifier, Relation};
    use std::time::Instant;

    fn goal(phrase: &str, x: f64) -> Goal {
        Goal {
            object: Uuid::new_v4(),
            phrase: phrase.into(),
            object_type: "cone".into(),
            position: Vec2::new(x, 0.0),
        }
    }

    fn navigate(g: &Goal) -> Action {
        Action::Navigate {
            goal: g.clone(),
            relation: Relation::At,
            modifiers: vec![],
            avoid: vec![],
        }
    }

    fn setup(platform: Platform) -> (Executor, Board, AgentDomain) {
        let lib = Library::shipped().expect("loads");
        let mut board = Board::new(0.45, Conditions::new(&lib.conditions).expect("compiles"));
        board.pose = Some(Pose2::default());
        std::sync::Arc::make_mut(&mut board.world).apply_snapshot(schemas::world::WorldSnapshot {
            revision: 0,
            objects: vec![],
        });
        (
            Executor::new("husky"),
            board,
            AgentDomain::new(lib, platform),
        )
    }

    fn execute(actions: Vec<Action>) -> CommandBody {
        CommandBody::Execute(MissionMsg { actions })
    }

    fn tick(ex: &mut Executor, board: &mut Board, domain: &AgentDomain) -> Vec<MissionEvent> {
        board.begin_tick(Instant::now());
        ex.tick(board, domain)
    }

    /// The goals sent so far, emptying the outbox; cancels are returned apart.
    fn sent(board: &mut Board) -> (Vec<(Uuid, BehaviorGoal)>, Vec<Uuid>) {
        let (mut goals, mut cancels) = (vec![], vec![]);
        for r in board.outbox.drain(..) {
            match r {
                Request::Send(g) => goals.push((g.goal_id, g.goal)),
                Request::Cancel { goal_id, .. } => cancels.push(goal_id),
            }
        }
        (goals, cancels)
    }

    fn finish(board: &mut Board, id: Uuid, text: &str) {
        board.goals.insert(
            id,
            GoalState::Done {
                outcome: ActionOutcome::Succeeded,
                text: text.into(),
            },
        );
    }

    /// The behavior aborts the first goal sent with `text`; the mission's last event after it.
    fn abort_first_goal(
        ex: &mut Executor,
        board: &mut Board,
        domain: &AgentDomain,
        text: &str,
    ) -> MissionEvent {
        tick(ex, board, domain);
        let (goals, _) = sent(board);
        board.goals.insert(
            goals[0].0,
            GoalState::Done {
                outcome: ActionOutcome::Aborted,
                text: text.into(),
            },
        );
        let events = tick(ex, board, domain);
        events.last().expect("an event").clone()
    }

    #[test]
    fn a_navigation_is_expanded_dispatched_and_told() {
        let (mut ex, mut board, domain) = setup(Platform::Husky);
        let cone = goal("the cone", 5.0);
        let a = Uuid::new_v4();
        let (ack, events) = ex.command(&mut board, &domain, a, execute(vec![navigate(&cone)]));
        assert_eq!(ack, AckOutcome::Accepted);
        assert_eq!(events[0].text, "On it: I will navigate to the cone.");
        assert!(tick(&mut ex, &mut board, &domain).is_empty());
        let (goals, _) = sent(&mut board);
        let [(id, BehaviorGoal::Approach { goal: g, .. })] = goals.as_slice() else {
            panic!("{goals:?}")
        };
        assert_eq!(g.object, cone.object);
        let view = ex.view(&board).expect("running");
        assert_eq!(
            view.expansions,
            ["near(the cone) failed: expanded with approach"]
        );
        assert_eq!(view.tree.children[0].children[1].status, "running");
        // The navigation reports success and the robot is there.
        finish(&mut board, *id, "");
        board.pose = Some(Pose2::new(4.8, 0.0, 0.0));
        let events = tick(&mut ex, &mut board, &domain);
        assert_eq!(events.len(), 1, "{events:?}");
        assert_eq!(events[0].status, MissionStatus::Succeeded);
        assert_eq!(events[0].text, "I reached the cone.");
        assert!(!ex.is_running());
        assert_eq!(
            ex.take_ended().map(|t| t.status),
            Some(MissionStatus::Succeeded)
        );
    }

    #[test]
    fn instead_halts_the_running_action_and_starts_the_new_mission() {
        let (mut ex, mut board, domain) = setup(Platform::Husky);
        let (a, b) = (Uuid::new_v4(), Uuid::new_v4());
        ex.command(
            &mut board,
            &domain,
            a,
            execute(vec![navigate(&goal("the cone", 5.0))]),
        );
        tick(&mut ex, &mut board, &domain);
        let (first, _) = sent(&mut board);
        let (ack, events) = ex.command(
            &mut board,
            &domain,
            b,
            execute(vec![navigate(&goal("waypoint bravo", -5.0))]),
        );
        assert_eq!(ack, AckOutcome::Accepted);
        let (_, cancels) = sent(&mut board);
        assert_eq!(cancels, [first[0].0], "the running goal was canceled");
        assert_eq!(
            events
                .iter()
                .map(|e| (e.command_id, e.status))
                .collect::<Vec<_>>(),
            [(a, MissionStatus::Canceled), (b, MissionStatus::Running)]
        );
        tick(&mut ex, &mut board, &domain);
        let (goals, _) = sent(&mut board);
        assert!(
            matches!(&goals[0].1, BehaviorGoal::Approach { goal, .. } if goal.phrase == "waypoint bravo")
        );
    }

    #[test]
    fn after_that_appends_to_the_running_tree() {
        let (mut ex, mut board, domain) = setup(Platform::Husky);
        let (a, b) = (Uuid::new_v4(), Uuid::new_v4());
        let cone = goal("the cone", 5.0);
        ex.command(&mut board, &domain, a, execute(vec![navigate(&cone)]));
        tick(&mut ex, &mut board, &domain);
        let (first, _) = sent(&mut board);
        let barrel = goal("the barrel", 10.0);
        let (_, events) = ex.command(
            &mut board,
            &domain,
            b,
            CommandBody::Append(MissionMsg {
                actions: vec![navigate(&barrel)],
            }),
        );
        assert_eq!(events[0].text, "After that, I will navigate to the barrel.");
        assert!(board.outbox.is_empty(), "the running action goes on");
        assert_eq!(ex.view(&board).expect("running").tree.children.len(), 2);
        finish(&mut board, first[0].0, "");
        board.pose = Some(Pose2::new(4.8, 0.0, 0.0));
        let events = tick(&mut ex, &mut board, &domain);
        assert_eq!(
            events
                .iter()
                .map(|e| (e.command_id, e.status, e.text.as_str()))
                .collect::<Vec<_>>(),
            [(a, MissionStatus::Succeeded, "I reached the cone.")]
        );
        let (goals, _) = sent(&mut board);
        assert!(
            matches!(&goals[0].1, BehaviorGoal::Approach { goal, .. } if goal.object == barrel.object)
        );
        assert_eq!(ex.view(&board).expect("running").commands, [a, b]);
    }

    #[test]
    fn stop_halts_at_once() {
        let (mut ex, mut board, domain) = setup(Platform::Husky);
        let (a, s) = (Uuid::new_v4(), Uuid::new_v4());
        ex.command(
            &mut board,
            &domain,
            a,
            execute(vec![navigate(&goal("the cone", 5.0))]),
        );
        tick(&mut ex, &mut board, &domain);
        let (first, _) = sent(&mut board);
        let (_, events) = ex.command(&mut board, &domain, s, CommandBody::Stop);
        let (_, cancels) = sent(&mut board);
        assert_eq!(
            cancels,
            [first[0].0],
            "canceled in the command, not at the next tick"
        );
        assert_eq!(
            events
                .iter()
                .map(|e| (e.command_id, e.status))
                .collect::<Vec<_>>(),
            [(a, MissionStatus::Canceled), (s, MissionStatus::Succeeded)]
        );
        assert!(!ex.is_running());
    }

    #[test]
    fn go_covertly_changes_the_mode_and_keeps_the_goal() {
        let (mut ex, mut board, domain) = setup(Platform::Husky);
        let alpha = goal("waypoint alpha", 20.0);
        ex.command(
            &mut board,
            &domain,
            Uuid::new_v4(),
            execute(vec![navigate(&alpha)]),
        );
        tick(&mut ex, &mut board, &domain);
        let (first, _) = sent(&mut board);
        board.goals.insert(first[0].0, GoalState::Accepted);
        let m = Uuid::new_v4();
        let (_, events) = ex.command(
            &mut board,
            &domain,
            m,
            execute(vec![Action::Modify {
                modifiers: vec![Modifier::Covertly],
            }]),
        );
        assert_eq!(
            events[0].text,
            "I will carry on covertly, to the same goal."
        );
        assert!(ex.is_running());
        tick(&mut ex, &mut board, &domain);
        let (goals, _) = sent(&mut board);
        let [(_, BehaviorGoal::Approach { goal, mode, .. })] = goals.as_slice() else {
            panic!("{goals:?}")
        };
        assert_eq!((goal.object, *mode), (alpha.object, NavMode::Covert));
    }

    #[test]
    fn a_platform_without_the_capability_answers_that_it_cannot() {
        let (mut ex, mut board, domain) = setup(Platform::Husky);
        let (ack, events) = ex.command(
            &mut board,
            &domain,
            Uuid::new_v4(),
            execute(vec![Action::Clear {
                goal: goal("the debris", 3.0),
            }]),
        );
        let AckOutcome::Rejected { reason } = ack else {
            panic!("{ack:?}")
        };
        assert_eq!(
            reason,
            "I can't clear the debris: that needs an arm that can pick things up and set them down, and a husky has none"
        );
        assert!(events.is_empty() && !ex.is_running());
        let (ack, _) = ex.command(
            &mut board,
            &domain,
            Uuid::new_v4(),
            execute(vec![Action::Push {
                goal: goal("the barrel", 3.0),
            }]),
        );
        assert!(
            matches!(ack, AckOutcome::Rejected { reason } if reason.contains("an arm to push with"))
        );
    }

    #[test]
    fn a_report_speaks_the_description_and_a_failed_action_fails_the_mission_in_words() {
        let (mut ex, mut board, domain) = setup(Platform::Husky);
        let a = Uuid::new_v4();
        ex.command(&mut board, &domain, a, execute(vec![Action::Report]));
        tick(&mut ex, &mut board, &domain);
        let (goals, _) = sent(&mut board);
        assert_eq!(goals[0].1, BehaviorGoal::Describe);
        finish(&mut board, goals[0].0, "I see a cone ahead.");
        let events = tick(&mut ex, &mut board, &domain);
        assert_eq!(events.len(), 1);
        assert_eq!(
            (events[0].status, events[0].text.as_str()),
            (MissionStatus::Succeeded, "I see a cone ahead.")
        );

        let b = Uuid::new_v4();
        ex.command(
            &mut board,
            &domain,
            b,
            execute(vec![navigate(&goal("the cone", 5.0))]),
        );
        let last = abort_first_goal(
            &mut ex,
            &mut board,
            &domain,
            "I could not reach the cone: I am stuck.",
        );
        assert_eq!(
            (last.status, last.text.as_str()),
            (
                MissionStatus::Failed,
                "I could not reach the cone: I am stuck."
            )
        );
        assert!(!ex.is_running());
    }

    #[test]
    fn a_behavior_that_does_not_answer_fails_its_action() {
        let (mut ex, mut board, domain) = setup(Platform::HuskyUr5);
        let a = Uuid::new_v4();
        let barrel = goal("the barrel", 0.6);
        let (ack, _) = ex.command(
            &mut board,
            &domain,
            a,
            execute(vec![Action::Push { goal: barrel }]),
        );
        assert_eq!(ack, AckOutcome::Accepted);
        // In reach already: the push goes to the manipulation server, which is not running.
        tick(&mut ex, &mut board, &domain);
        let (goals, _) = sent(&mut board);
        assert!(matches!(&goals[0].1, BehaviorGoal::Manipulate { verb, .. } if verb == "push"));
        board.goals.insert(
            goals[0].0,
            GoalState::Rejected("my manipulation behavior is not running on this robot".into()),
        );
        let events = tick(&mut ex, &mut board, &domain);
        let last = events.last().expect("an event");
        assert_eq!(last.status, MissionStatus::Failed);
        assert_eq!(
            last.text,
            "I could not push the barrel: my manipulation behavior is not running on this robot."
        );
    }

    /// The goals as sent survive the wire.
    fn over_the_wire(goals: &[(Uuid, BehaviorGoal)]) {
        for (id, goal) in goals {
            let sent = schemas::behavior::ActionGoal {
                goal_id: *id,
                goal: goal.clone(),
            };
            let bytes = schemas::encode(&sent).expect("encodes");
            let back: schemas::behavior::ActionGoal = schemas::decode(&bytes).expect("decodes");
            assert_eq!(back, sent);
        }
    }

    #[test]
    fn a_turn_is_sent_from_the_heading_it_began_at_and_told_when_it_holds() {
        let (mut ex, mut board, domain) = setup(Platform::Husky);
        board.pose = Some(Pose2::new(1.0, 2.0, 0.3));
        let a = Uuid::new_v4();
        let (_, events) = ex.command(
            &mut board,
            &domain,
            a,
            execute(vec![Action::Turn { degrees: 180.0 }]),
        );
        assert_eq!(events[0].text, "On it: I will turn around.");
        tick(&mut ex, &mut board, &domain);
        let (goals, _) = sent(&mut board);
        over_the_wire(&goals);
        let [(id, BehaviorGoal::Turn { heading })] = goals.as_slice() else {
            panic!("{goals:?}")
        };
        let expected = 0.3 + std::f64::consts::PI - std::f64::consts::TAU;
        assert!((heading - expected).abs() < 1e-9, "{heading}");
        board.goals.insert(*id, GoalState::Accepted);
        // Halfway round: not done, and nothing sent again.
        board.pose = Some(Pose2::new(1.0, 2.0, 1.9));
        assert!(tick(&mut ex, &mut board, &domain).is_empty());
        assert!(board.outbox.is_empty());
        // Within 5° of the heading it began at plus 180°.
        board.pose = Some(Pose2::new(1.0, 2.0, expected + 0.07));
        let events = tick(&mut ex, &mut board, &domain);
        assert_eq!(
            events
                .iter()
                .map(|e| (e.status, e.text.as_str()))
                .collect::<Vec<_>>(),
            [(MissionStatus::Succeeded, "I turned around.")]
        );
        let (_, cancels) = sent(&mut board);
        assert_eq!(cancels, [*id], "the turn is stopped once the heading holds");

        // Turning left then right: each from where the one before it ended.
        let b = Uuid::new_v4();
        board.pose = Some(Pose2::new(0.0, 0.0, 0.0));
        ex.command(
            &mut board,
            &domain,
            b,
            execute(vec![
                Action::Turn { degrees: 90.0 },
                Action::Turn { degrees: -90.0 },
            ]),
        );
        tick(&mut ex, &mut board, &domain);
        let (goals, _) = sent(&mut board);
        let [(_, BehaviorGoal::Turn { heading })] = goals.as_slice() else {
            panic!("{goals:?}")
        };
        assert!((heading - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        board.pose = Some(Pose2::new(0.0, 0.0, 1.6));
        let events = tick(&mut ex, &mut board, &domain);
        assert_eq!(events[0].text, "I turned left.");
        let (goals, _) = sent(&mut board);
        let [(_, BehaviorGoal::Turn { heading })] = goals.as_slice() else {
            panic!("{goals:?}")
        };
        assert!(
            (heading - (1.6 - std::f64::consts::FRAC_PI_2)).abs() < 1e-9,
            "{heading}"
        );
        board.pose = Some(Pose2::new(0.0, 0.0, 0.05));
        let events = tick(&mut ex, &mut board, &domain);
        assert_eq!(
            (events[0].status, events[0].text.as_str()),
            (MissionStatus::Succeeded, "I turned right.")
        );
    }

    #[test]
    fn a_move_measures_from_where_it_began_even_when_sent_again() {
        let (mut ex, mut board, domain) = setup(Platform::Husky);
        let start = Pose2::new(1.0, 1.0, 0.0);
        board.pose = Some(start);
        ex.command(
            &mut board,
            &domain,
            Uuid::new_v4(),
            execute(vec![Action::Move { metres: 3.0 }]),
        );
        tick(&mut ex, &mut board, &domain);
        let (goals, _) = sent(&mut board);
        over_the_wire(&goals);
        let [(first, BehaviorGoal::Move { from, metres, mode })] = goals.as_slice() else {
            panic!("{goals:?}")
        };
        assert_eq!((*from, *metres, *mode), (start, 3.0, NavMode::Normal));
        board.goals.insert(*first, GoalState::Accepted);
        // "Go slowly" halfway: the same move, sent again in the new mode, from the same start.
        board.pose = Some(Pose2::new(2.5, 1.0, 0.0));
        ex.command(
            &mut board,
            &domain,
            Uuid::new_v4(),
            execute(vec![Action::Modify {
                modifiers: vec![Modifier::Slowly],
            }]),
        );
        tick(&mut ex, &mut board, &domain);
        let (goals, _) = sent(&mut board);
        let [(_, BehaviorGoal::Move { from, metres, mode })] = goals.as_slice() else {
            panic!("{goals:?}")
        };
        assert_eq!((*from, *metres, *mode), (start, 3.0, NavMode::Slow));
        // 3 m along the start heading (a little to the side is still on it).
        board.pose = Some(Pose2::new(3.9, 1.1, 0.1));
        let events = tick(&mut ex, &mut board, &domain);
        let last = events.last().expect("an event");
        assert_eq!(
            (last.status, last.text.as_str()),
            (MissionStatus::Succeeded, "I moved forward 3 metres.")
        );

        // Backing up faces the same way and ends behind.
        board.pose = Some(Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2));
        ex.command(
            &mut board,
            &domain,
            Uuid::new_v4(),
            execute(vec![Action::Move { metres: -2.0 }]),
        );
        tick(&mut ex, &mut board, &domain);
        sent(&mut board);
        board.pose = Some(Pose2::new(0.0, 2.0, std::f64::consts::FRAC_PI_2));
        assert!(
            tick(&mut ex, &mut board, &domain).is_empty(),
            "2 m ahead is not backing up"
        );
        board.pose = Some(Pose2::new(0.05, -1.9, std::f64::consts::FRAC_PI_2));
        let events = tick(&mut ex, &mut board, &domain);
        assert_eq!(events[0].text, "I backed up 2 metres.");
    }

    #[test]
    fn a_move_that_meets_an_obstacle_fails_in_the_behavior_s_words() {
        let (mut ex, mut board, domain) = setup(Platform::Husky);
        ex.command(
            &mut board,
            &domain,
            Uuid::new_v4(),
            execute(vec![Action::Move { metres: 5.0 }]),
        );
        let last = abort_first_goal(
            &mut ex,
            &mut board,
            &domain,
            "I could not move forward 5 metres: something is in my way.",
        );
        assert_eq!(
            (last.status, last.text.as_str()),
            (
                MissionStatus::Failed,
                "I could not move forward 5 metres: something is in my way."
            )
        );
    }

    #[test]
    fn what_to_avoid_goes_with_its_navigation_only() {
        let (mut ex, mut board, domain) = setup(Platform::Husky);
        let (case, cone) = (goal("the pelican case", 10.0), goal("the cone", 5.0));
        let barrel = goal("the barrel", -5.0);
        let away = Action::Navigate {
            goal: case.clone(),
            relation: Relation::At,
            modifiers: vec![],
            avoid: vec![cone.clone()],
        };
        let (_, events) = ex.command(
            &mut board,
            &domain,
            Uuid::new_v4(),
            execute(vec![away, navigate(&barrel)]),
        );
        assert_eq!(
            events[0].text,
            "On it: I will navigate to the pelican case, keeping away from the cone, then navigate to the barrel."
        );
        tick(&mut ex, &mut board, &domain);
        let (goals, _) = sent(&mut board);
        over_the_wire(&goals);
        let [
            (
                id,
                BehaviorGoal::Avoiding {
                    goal,
                    avoid,
                    clearance,
                },
            ),
        ] = goals.as_slice()
        else {
            panic!("{goals:?}")
        };
        assert!(
            matches!(goal.as_ref(), BehaviorGoal::Approach { goal, .. } if goal.object == case.object)
        );
        assert_eq!(avoid, &[cone]);
        assert_eq!(*clearance, crate::planning::tolerances::AVOID_CLEARANCE);
        assert_eq!(goals[0].1.server(), schemas::behavior::Server::Navigation);
        finish(&mut board, *id, "");
        board.pose = Some(Pose2::new(9.8, 0.0, 0.0));
        tick(&mut ex, &mut board, &domain);
        let (goals, _) = sent(&mut board);
        assert!(
            matches!(goals.as_slice(), [(_, BehaviorGoal::Approach { goal, .. })] if goal.object == barrel.object),
            "the next navigation keeps away from nothing: {goals:?}"
        );
    }

    #[test]
    fn a_place_goal_is_driven_to_at_its_point_and_never_looked_up() {
        let (mut ex, mut board, domain) = setup(Platform::Husky);
        let between = Goal {
            object: Uuid::nil(),
            phrase: "the place between the barriers".into(),
            object_type: "place".into(),
            position: Vec2::new(6.0, 10.0),
        };
        let back = Goal {
            object: Uuid::nil(),
            phrase: "where I started".into(),
            object_type: "place".into(),
            position: Vec2::new(0.0, 0.0),
        };
        let a = Uuid::new_v4();
        ex.command(
            &mut board,
            &domain,
            a,
            execute(vec![
                Action::Navigate {
                    goal: between.clone(),
                    relation: Relation::Behind,
                    modifiers: vec![],
                    avoid: vec![],
                },
                navigate(&back),
            ]),
        );
        tick(&mut ex, &mut board, &domain);
        let (goals, _) = sent(&mut board);
        let [(id, BehaviorGoal::DriveTo { goal, point, .. })] = goals.as_slice() else {
            panic!("{goals:?}")
        };
        assert_eq!((goal, *point), (&between, between.position));
        // Within half a metre of the point, whatever the navigation server said.
        board.goals.insert(*id, GoalState::Accepted);
        board.pose = Some(Pose2::new(6.3, 9.65, 0.0));
        let events = tick(&mut ex, &mut board, &domain);
        assert_eq!(events[0].text, "I reached the place between the barriers.");
        // The second place is another point, though both have no object.
        let (goals, cancels) = sent(&mut board);
        assert_eq!(cancels, [*id]);
        let [(_, BehaviorGoal::DriveTo { point, .. })] = goals.as_slice() else {
            panic!("{goals:?}")
        };
        assert_eq!(*point, back.position);
        assert!(tick(&mut ex, &mut board, &domain).is_empty());
        board.pose = Some(Pose2::new(0.3, 0.3, 0.0));
        let events = tick(&mut ex, &mut board, &domain);
        assert_eq!(
            (events[0].status, events[0].text.as_str()),
            (MissionStatus::Succeeded, "I reached where I started.")
        );

        // A place is no thing to push or follow.
        let (ack, _) = ex.command(
            &mut board,
            &domain,
            Uuid::new_v4(),
            execute(vec![Action::Follow { goal: back }]),
        );
        assert_eq!(
            ack,
            AckOutcome::Rejected {
                reason: "I can't follow where I started: where I started is a place, not a thing"
                    .into()
            }
        );
    }
}
