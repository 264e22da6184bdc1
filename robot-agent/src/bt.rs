//! A small behavior-tree engine with BehaviorTree.CPP's halting semantics.
//!
//! Trees are generic over a context `C` that leaves read and write; the engine does no I/O,
//! so the agent ticks a tree, then carries out what the leaves asked for.

/// Result of ticking a node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    Success,
    Failure,
    Running,
}

/// A leaf: a condition or an action.
pub trait Behavior<C>: Send {
    fn tick(&mut self, ctx: &mut C) -> Status;
    /// Called when a running leaf is preempted; it must stop what it started.
    fn halt(&mut self, _ctx: &mut C) {}
    fn name(&self) -> String;
}

/// A condition leaf from a predicate; conditions never return `Running`.
pub struct Condition<C> {
    name: String,
    check: Box<dyn Fn(&C) -> bool + Send>,
}

impl<C> Condition<C> {
    pub fn new(name: impl Into<String>, check: impl Fn(&C) -> bool + Send + 'static) -> Self {
        Self {
            name: name.into(),
            check: Box::new(check),
        }
    }
}

impl<C> Behavior<C> for Condition<C> {
    fn tick(&mut self, ctx: &mut C) -> Status {
        if (self.check)(ctx) {
            Status::Success
        } else {
            Status::Failure
        }
    }

    fn name(&self) -> String {
        self.name.clone()
    }
}

pub enum Node<C> {
    /// Ticks children in order; remembers the child it reached, so a finished child is not
    /// redone on later ticks (a "sequence with memory").
    Sequence {
        children: Vec<Node<C>>,
        current: usize,
    },
    /// Reactive fallback: ticks children from the first on every tick and halts any later
    /// child that was running when an earlier one stops failing.
    Fallback {
        children: Vec<Node<C>>,
        running: Option<usize>,
    },
    Leaf {
        behavior: Box<dyn Behavior<C>>,
        status: Option<Status>,
    },
}

impl<C> Node<C> {
    pub fn sequence(children: Vec<Node<C>>) -> Self {
        Node::Sequence {
            children,
            current: 0,
        }
    }

    pub fn fallback(children: Vec<Node<C>>) -> Self {
        Node::Fallback {
            children,
            running: None,
        }
    }

    pub fn leaf(behavior: impl Behavior<C> + 'static) -> Self {
        Node::Leaf {
            behavior: Box::new(behavior),
            status: None,
        }
    }

    pub fn tick(&mut self, ctx: &mut C) -> Status {
        match self {
            Node::Sequence { children, current } => {
                while *current < children.len() {
                    match children[*current].tick(ctx) {
                        Status::Success => *current += 1,
                        Status::Running => return Status::Running,
                        Status::Failure => {
                            *current = 0;
                            return Status::Failure;
                        }
                    }
                }
                *current = 0;
                Status::Success
            }
            Node::Fallback { children, running } => {
                for i in 0..children.len() {
                    let status = children[i].tick(ctx);
                    if status == Status::Failure {
                        continue;
                    }
                    if let Some(r) = *running
                        && r > i
                    {
                        children[r].halt(ctx);
                    }
                    *running = (status == Status::Running).then_some(i);
                    return status;
                }
                *running = None;
                Status::Failure
            }
            Node::Leaf { behavior, status } => {
                let s = behavior.tick(ctx);
                *status = Some(s);
                s
            }
        }
    }

    /// For a sequence, how many children have finished in the current run.
    pub fn finished_children(&self) -> Option<usize> {
        match self {
            Node::Sequence { current, .. } => Some(*current),
            _ => None,
        }
    }

    /// Stops every running descendant.
    pub fn halt(&mut self, ctx: &mut C) {
        match self {
            Node::Sequence { children, current } => {
                if let Some(child) = children.get_mut(*current) {
                    child.halt(ctx);
                }
                *current = 0;
            }
            Node::Fallback { children, running } => {
                if let Some(r) = running.take() {
                    children[r].halt(ctx);
                }
            }
            Node::Leaf { behavior, status } => {
                if *status == Some(Status::Running) {
                    behavior.halt(ctx);
                }
                *status = None;
            }
        }
    }

    /// The tree as indented text with each node's last status, for logs and consoles.
    pub fn render(&self) -> String {
        let mut out = String::new();
        self.render_into(0, &mut out);
        out
    }

    fn render_into(&self, depth: usize, out: &mut String) {
        let pad = "  ".repeat(depth);
        match self {
            Node::Sequence { children, .. } | Node::Fallback { children, .. } => {
                let kind = if matches!(self, Node::Sequence { .. }) {
                    "Sequence"
                } else {
                    "Fallback"
                };
                out.push_str(&format!("{pad}{kind}\n"));
                for c in children {
                    c.render_into(depth + 1, out);
                }
            }
            Node::Leaf { behavior, status } => {
                let status = status.map_or_else(|| "idle".to_string(), |s| format!("{s:?}"));
                out.push_str(&format!("{pad}{} [{status}]\n", behavior.name()));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Default)]
    struct Log {
        ticks: Vec<String>,
        halts: Vec<String>,
        done: bool,
    }

    /// Runs for `n` ticks, then succeeds.
    struct Countdown {
        name: &'static str,
        left: u32,
    }

    impl Behavior<Log> for Countdown {
        fn tick(&mut self, ctx: &mut Log) -> Status {
            ctx.ticks.push(self.name.into());
            if self.left == 0 {
                ctx.done = true;
                Status::Success
            } else {
                self.left -= 1;
                Status::Running
            }
        }
        fn halt(&mut self, ctx: &mut Log) {
            ctx.halts.push(self.name.into());
        }
        fn name(&self) -> String {
            self.name.into()
        }
    }

    #[test]
    fn sequence_remembers_finished_children() {
        let mut ctx = Log::default();
        let mut tree = Node::sequence(vec![
            Node::leaf(Countdown { name: "a", left: 1 }),
            Node::leaf(Countdown { name: "b", left: 1 }),
        ]);
        let statuses: Vec<Status> = (0..3).map(|_| tree.tick(&mut ctx)).collect();
        assert_eq!(
            statuses,
            [Status::Running, Status::Running, Status::Success]
        );
        assert_eq!(
            ctx.ticks,
            ["a", "a", "b", "b"],
            "a finished child is not ticked again"
        );
    }

    #[test]
    fn fallback_halts_a_running_action_when_its_condition_comes_true() {
        let mut ctx = Log::default();
        let mut tree = Node::fallback(vec![
            Node::leaf(Condition::new("done?", |c: &Log| c.ticks.len() >= 3)),
            Node::leaf(Countdown {
                name: "act",
                left: 10,
            }),
        ]);
        assert_eq!(tree.tick(&mut ctx), Status::Running);
        assert_eq!(tree.tick(&mut ctx), Status::Running);
        assert_eq!(tree.tick(&mut ctx), Status::Running);
        assert_eq!(
            tree.tick(&mut ctx),
            Status::Success,
            "the condition now holds"
        );
        assert_eq!(ctx.halts, ["act"], "the running action was halted");
        assert!(
            tree.render().contains("done? [Success]"),
            "{}",
            tree.render()
        );
    }

    #[test]
    fn halt_reaches_the_running_leaf() {
        let mut ctx = Log::default();
        let mut tree = Node::sequence(vec![Node::fallback(vec![Node::leaf(Countdown {
            name: "x",
            left: 5,
        })])]);
        tree.tick(&mut ctx);
        tree.halt(&mut ctx);
        assert_eq!(ctx.halts, ["x"]);
    }
}
