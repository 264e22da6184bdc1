//! A behavior-tree engine with BehaviorTree.CPP's semantics, and the tree surgery the PA-BT
//! planner needs.
//!
//! Control nodes: a sequence with memory (`SequenceWithMemory`: a finished child is not
//! ticked again, a failed one is retried on the next tick), a reactive sequence and a reactive
//! fallback (every tick starts from the first child; a child that was running is halted when
//! an earlier child takes over, before anything else runs). Leaves are conditions, evaluated by
//! the [`Blackboard`], and actions ([`Behavior`]s). The engine does no I/O: leaves read and
//! write the blackboard, and the agent carries out what they asked for after the tick.

use std::fmt;

use schemas::behavior::TreeNode;

/// Result of ticking a node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    Success,
    Failure,
    Running,
}

impl Status {
    fn word(status: Option<Status>) -> &'static str {
        match status {
            None => "idle",
            Some(Status::Success) => "success",
            Some(Status::Failure) => "failure",
            Some(Status::Running) => "running",
        }
    }
}

/// What conditions are evaluated against.
pub trait Blackboard {
    /// A condition's identity: the planner compares them to find what an action undoes.
    type Cond: Clone + PartialEq + fmt::Display;
    /// Why a condition could not be evaluated; its text is kept on the condition's node.
    type Error: fmt::Display;
    /// Whether `cond` holds now; an error fails the condition's node with the message.
    fn check(&mut self, cond: &Self::Cond) -> Result<bool, Self::Error>;
}

/// An action leaf.
pub trait Behavior<B>: Send {
    fn tick(&mut self, board: &mut B) -> Status;
    /// Called when a running action is preempted; it must stop what it started.
    fn halt(&mut self, _board: &mut B) {}
    fn name(&self) -> String;
    /// Why the action last failed, for the operator's view of the tree.
    fn message(&self) -> Option<String> {
        None
    }
}

pub enum Node<B: Blackboard> {
    Sequence {
        children: Vec<Node<B>>,
        /// With memory: the first child not yet finished. Reactive: the running child.
        current: usize,
        memory: bool,
        status: Option<Status>,
    },
    /// Reactive fallback.
    Fallback {
        children: Vec<Node<B>>,
        running: Option<usize>,
        status: Option<Status>,
    },
    Condition {
        cond: B::Cond,
        status: Option<Status>,
        message: Option<String>,
        /// The planner has replaced this condition by `Fallback[it, achievers…]`.
        expanded: bool,
        /// The tick (counted by [`Tree`]) that last evaluated it.
        ticked: u64,
    },
    Action {
        behavior: Box<dyn Behavior<B>>,
        /// Conditions the action's effects make false, for the planner's conflict check.
        undoes: Vec<B::Cond>,
        status: Option<Status>,
    },
}

impl<B: Blackboard> Node<B> {
    pub fn sequence_with_memory(children: Vec<Node<B>>) -> Self {
        Node::Sequence {
            children,
            current: 0,
            memory: true,
            status: None,
        }
    }

    pub fn reactive_sequence(children: Vec<Node<B>>) -> Self {
        Node::Sequence {
            children,
            current: 0,
            memory: false,
            status: None,
        }
    }

    pub fn fallback(children: Vec<Node<B>>) -> Self {
        Node::Fallback {
            children,
            running: None,
            status: None,
        }
    }

    pub fn condition(cond: B::Cond) -> Self {
        Node::Condition {
            cond,
            status: None,
            message: None,
            expanded: false,
            ticked: 0,
        }
    }

    pub fn action(behavior: impl Behavior<B> + 'static) -> Self {
        Self::action_undoing(Box::new(behavior), Vec::new())
    }

    pub fn action_undoing(behavior: Box<dyn Behavior<B>>, undoes: Vec<B::Cond>) -> Self {
        Node::Action {
            behavior,
            undoes,
            status: None,
        }
    }

    pub fn status(&self) -> Option<Status> {
        match self {
            Node::Sequence { status, .. }
            | Node::Fallback { status, .. }
            | Node::Condition { status, .. }
            | Node::Action { status, .. } => *status,
        }
    }

    pub fn children(&self) -> &[Node<B>] {
        match self {
            Node::Sequence { children, .. } | Node::Fallback { children, .. } => children,
            _ => &[],
        }
    }

    fn tick(&mut self, board: &mut B, tick: u64) -> Status {
        let result = match self {
            Node::Sequence {
                children,
                current,
                memory: true,
                ..
            } => {
                let mut result = Status::Success;
                while *current < children.len() {
                    match children[*current].tick(board, tick) {
                        Status::Success => *current += 1,
                        other => {
                            result = other;
                            break;
                        }
                    }
                }
                if result == Status::Success {
                    *current = 0;
                }
                result
            }
            Node::Sequence {
                children,
                current,
                memory: false,
                ..
            } => {
                let mut result = Status::Success;
                for i in 0..children.len() {
                    match children[i].tick(board, tick) {
                        Status::Success => continue,
                        other => {
                            // A later child that was running loses its turn to this one.
                            if *current > i {
                                children[*current].halt(board);
                            }
                            *current = i;
                            result = other;
                            break;
                        }
                    }
                }
                if result != Status::Running {
                    *current = 0;
                }
                result
            }
            Node::Fallback {
                children, running, ..
            } => {
                let mut result = Status::Failure;
                for i in 0..children.len() {
                    let status = children[i].tick(board, tick);
                    if status == Status::Failure {
                        continue;
                    }
                    if let Some(r) = *running
                        && r > i
                    {
                        children[r].halt(board);
                    }
                    *running = (status == Status::Running).then_some(i);
                    result = status;
                    break;
                }
                if result == Status::Failure {
                    *running = None;
                }
                result
            }
            Node::Condition {
                cond,
                message,
                ticked,
                ..
            } => {
                *ticked = tick;
                match board.check(cond) {
                    Ok(true) => {
                        *message = None;
                        Status::Success
                    }
                    Ok(false) => {
                        *message = None;
                        Status::Failure
                    }
                    Err(e) => {
                        *message = Some(e.to_string());
                        Status::Failure
                    }
                }
            }
            Node::Action { behavior, .. } => behavior.tick(board),
        };
        match self {
            Node::Sequence { status, .. }
            | Node::Fallback { status, .. }
            | Node::Condition { status, .. }
            | Node::Action { status, .. } => *status = Some(result),
        }
        result
    }

    /// Stops every running descendant.
    pub fn halt(&mut self, board: &mut B) {
        match self {
            Node::Sequence {
                children,
                current,
                memory,
                status,
            } => {
                if *status == Some(Status::Running)
                    && let Some(child) = children.get_mut(*current)
                {
                    child.halt(board);
                }
                if !*memory {
                    *current = 0;
                }
                if *status == Some(Status::Running) {
                    *status = None;
                }
            }
            Node::Fallback {
                children,
                running,
                status,
            } => {
                if let Some(r) = running.take() {
                    children[r].halt(board);
                }
                if *status == Some(Status::Running) {
                    *status = None;
                }
            }
            Node::Condition { .. } => {}
            Node::Action {
                behavior, status, ..
            } => {
                if *status == Some(Status::Running) {
                    behavior.halt(board);
                    *status = None;
                }
            }
        }
    }

    fn kind(&self) -> &'static str {
        match self {
            Node::Sequence { memory: true, .. } => "sequence*",
            Node::Sequence { .. } => "sequence",
            Node::Fallback { .. } => "fallback",
            Node::Condition { .. } => "condition",
            Node::Action { .. } => "action",
        }
    }

    fn label(&self) -> String {
        match self {
            Node::Sequence { memory: true, .. } => "Sequence*".into(),
            Node::Sequence { .. } => "Sequence".into(),
            Node::Fallback { .. } => "Fallback".into(),
            Node::Condition { cond, .. } => format!("{cond}?"),
            Node::Action { behavior, .. } => behavior.name(),
        }
    }

    fn message(&self) -> Option<String> {
        match self {
            Node::Condition { message, .. } => message.clone(),
            Node::Action {
                behavior, status, ..
            } if *status == Some(Status::Failure) => behavior.message(),
            _ => None,
        }
    }

    /// The operator's view of this node and its subtree.
    pub fn view(&self) -> TreeNode {
        TreeNode {
            kind: self.kind().into(),
            name: self.label(),
            status: Status::word(self.status()).into(),
            message: self.message(),
            children: self.children().iter().map(Node::view).collect(),
        }
    }

    /// Number of nodes in the subtree.
    pub fn size(&self) -> usize {
        1 + self.children().iter().map(Node::size).sum::<usize>()
    }

    fn render_into(&self, depth: usize, out: &mut String) {
        let pad = "  ".repeat(depth);
        let status = Status::word(self.status());
        out.push_str(&format!("{pad}{} [{status}]", self.label()));
        if let Some(m) = self.message() {
            out.push_str(&format!(" ({m})"));
        }
        out.push('\n');
        for c in self.children() {
            c.render_into(depth + 1, out);
        }
    }
}

/// Child indices from the root to a node.
pub type Path = Vec<usize>;

/// A tree with its tick counter: the root of a mission.
pub struct Tree<B: Blackboard> {
    pub root: Node<B>,
    ticks: u64,
}

impl<B: Blackboard> Tree<B> {
    pub fn new(root: Node<B>) -> Self {
        Self { root, ticks: 0 }
    }

    pub fn tick(&mut self, board: &mut B) -> Status {
        self.ticks += 1;
        self.root.tick(board, self.ticks)
    }

    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    pub fn halt(&mut self, board: &mut B) {
        self.root.halt(board);
    }

    /// The tree as indented text with each node's last status, for logs and tests.
    pub fn render(&self) -> String {
        let mut out = String::new();
        self.root.render_into(0, &mut out);
        out
    }

    /// The first condition, in tick order, that failed in the last tick and has not been
    /// expanded yet (PA-BT's `GetConditionToExpand`).
    pub fn condition_to_expand(&self) -> Option<Path> {
        fn walk<B: Blackboard>(node: &Node<B>, tick: u64, path: &mut Path) -> bool {
            match node {
                Node::Condition {
                    status: Some(Status::Failure),
                    expanded: false,
                    ticked,
                    ..
                } if *ticked == tick => true,
                _ => {
                    for (i, c) in node.children().iter().enumerate() {
                        path.push(i);
                        if walk(c, tick, path) {
                            return true;
                        }
                        path.pop();
                    }
                    false
                }
            }
        }
        let mut path = Path::new();
        walk(&self.root, self.ticks, &mut path).then_some(path)
    }

    pub fn get(&self, path: &[usize]) -> Option<&Node<B>> {
        let mut node = &self.root;
        for &i in path {
            node = node.children().get(i)?;
        }
        Some(node)
    }

    pub fn get_mut(&mut self, path: &[usize]) -> Option<&mut Node<B>> {
        let mut node = &mut self.root;
        for &i in path {
            node = match node {
                Node::Sequence { children, .. } | Node::Fallback { children, .. } => {
                    children.get_mut(i)?
                }
                _ => return None,
            };
        }
        Some(node)
    }

    /// Puts `node` in place of the node at `path`, returning the old one.
    pub fn replace(&mut self, path: &[usize], node: Node<B>) -> Option<Node<B>> {
        let slot = self.get_mut(path)?;
        Some(std::mem::replace(slot, node))
    }

    /// Moves child `from` of the sequence at `parent` to position `to < from`. A sequence with
    /// memory that had finished `to` or more children resumes at `to`, so the moved child runs.
    pub fn move_left(&mut self, parent: &[usize], from: usize, to: usize) -> bool {
        let Some(Node::Sequence {
            children,
            current,
            memory,
            ..
        }) = self.get_mut(parent)
        else {
            return false;
        };
        if to >= from || from >= children.len() {
            return false;
        }
        let child = children.remove(from);
        children.insert(to, child);
        if *memory {
            *current = (*current).min(to);
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    /// Facts that hold, and what the actions did.
    #[derive(Default)]
    struct Log {
        facts: HashSet<&'static str>,
        ticks: Vec<&'static str>,
        halts: Vec<&'static str>,
    }

    /// A condition that cannot be evaluated, as a Lua error would say it.
    #[derive(Debug, thiserror::Error)]
    #[error("attempt to compare nil with number")]
    struct Broken;

    impl Blackboard for Log {
        type Cond = &'static str;
        type Error = Broken;
        fn check(&mut self, cond: &&'static str) -> Result<bool, Broken> {
            if *cond == "broken" {
                return Err(Broken);
            }
            Ok(self.facts.contains(cond))
        }
    }

    /// Runs for `left` ticks, then makes `makes` true and succeeds.
    struct Countdown {
        name: &'static str,
        left: u32,
        makes: &'static str,
    }

    fn countdown(name: &'static str, left: u32) -> Node<Log> {
        Node::action(Countdown {
            name,
            left,
            makes: name,
        })
    }

    impl Behavior<Log> for Countdown {
        fn tick(&mut self, log: &mut Log) -> Status {
            log.ticks.push(self.name);
            if self.left == 0 {
                log.facts.insert(self.makes);
                Status::Success
            } else {
                self.left -= 1;
                Status::Running
            }
        }
        fn halt(&mut self, log: &mut Log) {
            log.halts.push(self.name);
        }
        fn name(&self) -> String {
            self.name.into()
        }
    }

    #[test]
    fn a_sequence_with_memory_does_not_redo_finished_children() {
        let mut log = Log::default();
        let mut tree = Tree::new(Node::sequence_with_memory(vec![
            countdown("a", 1),
            countdown("b", 1),
        ]));
        let statuses: Vec<Status> = (0..3).map(|_| tree.tick(&mut log)).collect();
        assert_eq!(
            statuses,
            [Status::Running, Status::Running, Status::Success]
        );
        assert_eq!(log.ticks, ["a", "a", "b", "b"]);
    }

    #[test]
    fn a_sequence_with_memory_retries_the_failed_child_not_the_finished_ones() {
        let mut log = Log::default();
        let mut tree = Tree::new(Node::sequence_with_memory(vec![
            countdown("a", 0),
            Node::condition("ready"),
            countdown("b", 0),
        ]));
        assert_eq!(tree.tick(&mut log), Status::Failure);
        log.facts.insert("ready");
        assert_eq!(tree.tick(&mut log), Status::Success);
        assert_eq!(log.ticks, ["a", "b"], "a ran once");
    }

    #[test]
    fn a_reactive_sequence_halts_its_running_action_when_an_earlier_condition_fails() {
        let mut log = Log::default();
        log.facts.insert("safe");
        let mut tree = Tree::new(Node::reactive_sequence(vec![
            Node::condition("safe"),
            countdown("drive", 10),
        ]));
        assert_eq!(tree.tick(&mut log), Status::Running);
        log.facts.remove("safe");
        assert_eq!(tree.tick(&mut log), Status::Failure);
        assert_eq!(
            log.halts,
            ["drive"],
            "halted in the tick the condition failed"
        );
    }

    #[test]
    fn a_fallback_halts_a_running_action_when_its_condition_comes_true() {
        let mut log = Log::default();
        let mut tree = Tree::new(Node::fallback(vec![
            Node::condition("done"),
            countdown("act", 10),
        ]));
        assert_eq!(tree.tick(&mut log), Status::Running);
        log.facts.insert("done");
        assert_eq!(tree.tick(&mut log), Status::Success);
        assert_eq!(log.halts, ["act"]);
        assert!(
            tree.render().contains("done? [success]"),
            "{}",
            tree.render()
        );
    }

    #[test]
    fn a_running_child_is_halted_before_an_earlier_one_runs() {
        // Two alternatives: while the second runs, the first becomes runnable again; the
        // second must be halted before the first is ticked to completion.
        let mut log = Log::default();
        let mut tree = Tree::new(Node::fallback(vec![
            Node::reactive_sequence(vec![Node::condition("near"), countdown("grab", 5)]),
            countdown("approach", 10),
        ]));
        assert_eq!(tree.tick(&mut log), Status::Running);
        assert_eq!(log.ticks, ["approach"]);
        log.facts.insert("near");
        assert_eq!(tree.tick(&mut log), Status::Running);
        assert_eq!(log.ticks, ["approach", "grab"]);
        assert_eq!(log.halts, ["approach"]);
    }

    #[test]
    fn halt_reaches_the_running_leaf_and_a_condition_error_fails_with_its_message() {
        let mut log = Log::default();
        let mut tree = Tree::new(Node::sequence_with_memory(vec![Node::fallback(vec![
            countdown("x", 5),
        ])]));
        tree.tick(&mut log);
        tree.halt(&mut log);
        assert_eq!(log.halts, ["x"]);

        let mut tree = Tree::new(Node::fallback(vec![Node::condition("broken")]));
        assert_eq!(tree.tick(&mut log), Status::Failure);
        let view = tree.root.view();
        assert_eq!(
            view.children[0].message.as_deref(),
            Some("attempt to compare nil with number")
        );
        assert_eq!(tree.condition_to_expand(), Some(vec![0]));
    }

    #[test]
    fn moving_a_child_left_resumes_a_memory_sequence_there() {
        let mut log = Log::default();
        let mut tree = Tree::new(Node::sequence_with_memory(vec![
            countdown("a", 0),
            countdown("b", 0),
            Node::condition("c"),
        ]));
        assert_eq!(tree.tick(&mut log), Status::Failure);
        assert!(tree.move_left(&[], 2, 0));
        log.facts.insert("c");
        assert_eq!(tree.tick(&mut log), Status::Success);
        assert_eq!(
            log.ticks,
            ["a", "b", "a", "b"],
            "the moved condition ran first"
        );
    }
}
