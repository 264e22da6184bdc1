//! The PA-BT mission planner (paper §3.3.1; Colledanchise, Almeida & Ögren, ICRA 2019).
//!
//! A mission starts as a sequence with memory of goal conditions only. Whenever the tree
//! fails, the first condition that failed and has not been expanded is replaced by
//! `Fallback[condition, Sequence[preconditions…, action]…]` with every action template that
//! achieves it, and the tree is ticked again. When an expansion's actions undo a condition
//! established to its left in the enclosing sequence, the new subtree moves left of it (the
//! conflict resolution of Colledanchise & Ögren). The mission fails only once every failed
//! condition has been expanded and the tree still fails.
//!
//! The planner is generic over the blackboard and the domain, so it is tested on symbolic
//! domains; the agent's domain lives in [`crate::planning::domain`].

use std::fmt;

use crate::planning::bt::{Behavior, Blackboard, Node, Path, Status, Tree};

/// A grounded action template: what must hold before, what holds after, what stops holding.
#[derive(Debug, Clone, PartialEq)]
pub struct Template<C> {
    pub name: String,
    pub pre: Vec<C>,
    pub add: Vec<C>,
    pub del: Vec<C>,
}

/// The planning domain: the actions that can achieve a condition, and their behaviors.
pub trait Domain<B: Blackboard> {
    /// Templates whose effects make `cond` true, preferred first.
    fn achievers(&self, cond: &B::Cond) -> Vec<Template<B::Cond>>;
    /// The action leaf that carries out `template`.
    fn behavior(&self, template: &Template<B::Cond>) -> Box<dyn Behavior<B>>;
    /// Whether the delete effect `del` (which may be a pattern) makes `cond` false.
    fn undoes(&self, del: &B::Cond, cond: &B::Cond) -> bool {
        del == cond
    }
}

/// One step of the planner, for the log and the operator.
#[derive(Debug, Clone, PartialEq)]
pub struct Expansion {
    pub condition: String,
    pub achievers: Vec<String>,
    /// Conditions the new subtree was moved in front of, to resolve a conflict.
    pub moved_before: Vec<String>,
    pub note: Option<String>,
}

impl fmt::Display for Expansion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.achievers.is_empty() {
            write!(f, "{} failed and no action achieves it", self.condition)?;
        } else {
            write!(
                f,
                "{} failed: expanded with {}",
                self.condition,
                self.achievers.join(" | ")
            )?;
        }
        if !self.moved_before.is_empty() {
            write!(
                f,
                "; moved before {} because it would undo it",
                self.moved_before.join(", ")
            )?;
        }
        if let Some(note) = &self.note {
            write!(f, " ({note})")?;
        }
        Ok(())
    }
}

/// Result of one planner tick.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    Running,
    Succeeded,
    /// Every failed condition was expanded and the tree still fails; the text says which
    /// conditions could not be made true.
    Failed(String),
}

/// Expansions allowed in one mission before it is declared unplannable.
pub const MAX_EXPANSIONS: usize = 512;

/// A mission tree and the planner that grows it.
pub struct Planner<B: Blackboard> {
    pub tree: Tree<B>,
    pub expansions: Vec<Expansion>,
}

impl<B: Blackboard> Planner<B> {
    /// A mission of `goals`, to be achieved in this order.
    pub fn new(goals: Vec<B::Cond>) -> Self {
        Self {
            tree: Tree::new(Node::sequence_with_memory(
                goals.into_iter().map(Node::condition).collect(),
            )),
            expansions: Vec::new(),
        }
    }

    /// Adds a goal after the existing ones ("after that …").
    pub fn append_goal(&mut self, goal: B::Cond) {
        if let Node::Sequence { children, .. } = &mut self.tree.root {
            children.push(Node::condition(goal));
        }
    }

    /// Number of root goals finished so far in this run of the root sequence.
    pub fn goals_done(&self) -> usize {
        match &self.tree.root {
            Node::Sequence { current, .. } => *current,
            _ => 0,
        }
    }

    pub fn goal_count(&self) -> usize {
        self.tree.root.children().len()
    }

    /// Ticks the tree; on failure, expands and re-ticks until it runs, succeeds, or has
    /// nothing left to expand.
    pub fn tick(&mut self, board: &mut B, domain: &impl Domain<B>) -> Outcome {
        let mut status = self.tree.tick(board);
        while status == Status::Failure {
            let Some(path) = self.tree.condition_to_expand() else {
                return Outcome::Failed(self.why_failed());
            };
            if self.expansions.len() >= MAX_EXPANSIONS {
                return Outcome::Failed(format!(
                    "the plan needed more than {MAX_EXPANSIONS} expansions"
                ));
            }
            self.expand(&path, domain);
            status = self.tree.tick(board);
        }
        match status {
            Status::Running => Outcome::Running,
            _ => Outcome::Succeeded,
        }
    }

    pub fn halt(&mut self, board: &mut B) {
        self.tree.halt(board);
    }

    /// Replaces the condition at `path` by its achievers and resolves conflicts.
    pub fn expand(&mut self, path: &Path, domain: &impl Domain<B>) {
        let Some(Node::Condition { cond, .. }) = self.tree.get(path) else {
            return;
        };
        let cond = cond.clone();
        let mut expansion = Expansion {
            condition: cond.to_string(),
            achievers: Vec::new(),
            moved_before: Vec::new(),
            note: None,
        };
        if self.ancestor_conditions(path).contains(&cond) {
            // Achieving it would need itself: expanding again would never end.
            expansion.note = Some("it is needed to achieve itself".into());
            self.mark_expanded(path);
            self.log(expansion);
            return;
        }
        let templates = domain.achievers(&cond);
        if templates.is_empty() {
            self.mark_expanded(path);
            self.log(expansion);
            return;
        }
        let mut children = vec![Node::Condition {
            cond: cond.clone(),
            status: None,
            message: None,
            expanded: true,
            ticked: 0,
        }];
        for t in &templates {
            expansion.achievers.push(t.name.clone());
            let action = Node::action_undoing(domain.behavior(t), t.del.clone());
            children.push(if t.pre.is_empty() {
                action
            } else {
                let mut seq: Vec<Node<B>> = t.pre.iter().cloned().map(Node::condition).collect();
                seq.push(action);
                Node::reactive_sequence(seq)
            });
        }
        self.tree.replace(path, Node::fallback(children));
        let dels: Vec<B::Cond> = templates.iter().flat_map(|t| t.del.clone()).collect();
        expansion.moved_before = self.resolve_conflicts(path, &dels, domain);
        self.log(expansion);
    }

    fn log(&mut self, expansion: Expansion) {
        tracing::info!(%expansion, "plan expanded");
        self.expansions.push(expansion);
    }

    fn mark_expanded(&mut self, path: &[usize]) {
        if let Some(Node::Condition { expanded, .. }) = self.tree.get_mut(path) {
            *expanded = true;
        }
    }

    /// The conditions guarded by the fallbacks above `path`.
    fn ancestor_conditions(&self, path: &[usize]) -> Vec<B::Cond> {
        (0..path.len())
            .filter_map(|depth| match self.tree.get(&path[..depth]) {
                Some(Node::Fallback { children, .. }) => match children.first() {
                    Some(Node::Condition { cond, .. }) => Some(cond.clone()),
                    _ => None,
                },
                _ => None,
            })
            .collect()
    }

    /// Moves the subtree at `path` left in its enclosing reactive sequence while its actions
    /// undo a condition established by an earlier sibling. The root's goals keep the order
    /// the operator gave them: that order is a constraint, not a conflict.
    fn resolve_conflicts(
        &mut self,
        path: &[usize],
        dels: &[B::Cond],
        domain: &impl Domain<B>,
    ) -> Vec<String> {
        let mut moved = Vec::new();
        if dels.is_empty() || path.is_empty() {
            return moved;
        }
        let (parent, mut index) = (path[..path.len() - 1].to_vec(), path[path.len() - 1]);
        if !matches!(
            self.tree.get(&parent),
            Some(Node::Sequence { memory: false, .. })
        ) {
            return moved;
        }
        while let Some(seq) = self.tree.get(&parent) {
            let conflict = seq.children()[..index].iter().rposition(|sibling| {
                established(sibling).is_some_and(|c| dels.iter().any(|d| domain.undoes(d, c)))
            });
            let Some(to) = conflict else { break };
            if let Some(c) = established(&seq.children()[to]) {
                moved.push(c.to_string());
            }
            self.tree.move_left(&parent, index, to);
            index = to;
        }
        moved
    }

    /// Why the mission failed: the failed goal, and the conditions under it that nothing could
    /// make true.
    fn why_failed(&self) -> String {
        fn blocked<B: Blackboard>(node: &Node<B>, out: &mut Vec<String>) {
            match node {
                Node::Condition {
                    cond,
                    status: Some(Status::Failure),
                    message,
                    ..
                } => out.push(match message {
                    Some(m) => format!("{cond} ({m})"),
                    None => cond.to_string(),
                }),
                Node::Fallback { children, .. } if children.len() > 1 => {
                    // The guarded condition failed; what matters is why its achievers did.
                    for c in &children[1..] {
                        blocked(c, out);
                    }
                }
                _ => {
                    for c in node.children() {
                        if c.status() == Some(Status::Failure) {
                            blocked(c, out);
                            break;
                        }
                    }
                }
            }
        }
        let goal = self.tree.root.children().get(self.goals_done());
        let name = goal.and_then(established).map(|c| c.to_string());
        let mut why = Vec::new();
        if let Some(g) = goal {
            blocked(g, &mut why);
        }
        why.dedup();
        let name = name.unwrap_or_else(|| "the mission".into());
        if why.is_empty() || why == [name.clone()] {
            format!("{name} could not be achieved")
        } else {
            format!("{name} could not be achieved: {} failed", why.join(", "))
        }
    }
}

/// The condition a subtree makes hold when it succeeds: a condition, or the one an expanded
/// fallback guards.
fn established<B: Blackboard>(node: &Node<B>) -> Option<&B::Cond> {
    match node {
        Node::Condition { cond, .. } => Some(cond),
        Node::Fallback { children, .. } => match children.first() {
            Some(Node::Condition { cond, .. }) => Some(cond),
            _ => None,
        },
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;

    /// A symbolic world: the facts that hold, and a log of the actions run.
    #[derive(Default)]
    struct World {
        facts: BTreeSet<String>,
        ran: Vec<String>,
        /// Actions that fail when run.
        broken: BTreeSet<String>,
    }

    impl Blackboard for World {
        type Cond = String;
        type Error = std::convert::Infallible;
        fn check(&mut self, cond: &String) -> Result<bool, Self::Error> {
            Ok(self.facts.contains(cond))
        }
    }

    /// Takes one tick to run, then applies its effects.
    struct Act {
        template: Template<String>,
        started: bool,
    }

    impl Behavior<World> for Act {
        fn tick(&mut self, w: &mut World) -> Status {
            if w.broken.contains(&self.template.name) {
                return Status::Failure;
            }
            if !self.started {
                self.started = true;
                w.ran.push(self.template.name.clone());
                return Status::Running;
            }
            self.started = false;
            for d in &self.template.del {
                w.facts.remove(d);
            }
            for a in &self.template.add {
                w.facts.insert(a.clone());
            }
            Status::Success
        }
        fn halt(&mut self, _: &mut World) {
            self.started = false;
        }
        fn name(&self) -> String {
            self.template.name.clone()
        }
    }

    /// STRIPS-like templates, looked up by what they add.
    struct Strips(Vec<Template<String>>);

    fn t(name: &str, pre: &[&str], add: &[&str], del: &[&str]) -> Template<String> {
        let v = |xs: &[&str]| xs.iter().map(|s| s.to_string()).collect();
        Template {
            name: name.into(),
            pre: v(pre),
            add: v(add),
            del: v(del),
        }
    }

    impl Domain<World> for Strips {
        fn achievers(&self, cond: &String) -> Vec<Template<String>> {
            self.0
                .iter()
                .filter(|t| t.add.contains(cond))
                .cloned()
                .collect()
        }
        fn behavior(&self, template: &Template<String>) -> Box<dyn Behavior<World>> {
            Box::new(Act {
                template: template.clone(),
                started: false,
            })
        }
    }

    fn run(planner: &mut Planner<World>, world: &mut World, domain: &Strips) -> Outcome {
        for _ in 0..100 {
            match planner.tick(world, domain) {
                Outcome::Running => continue,
                other => return other,
            }
        }
        panic!("no end:\n{}", planner.tree.render());
    }

    fn goals(gs: &[&str]) -> Vec<String> {
        gs.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn failed_conditions_are_expanded_first_failed_first() {
        let domain = Strips(vec![
            t(
                "pick",
                &["at_box", "hand_empty"],
                &["holding"],
                &["hand_empty"],
            ),
            t("walk_to_box", &[], &["at_box"], &[]),
            t("drop", &[], &["hand_empty"], &[]),
        ]);
        let mut world = World::default();
        let mut planner = Planner::new(goals(&["holding"]));
        assert_eq!(run(&mut planner, &mut world, &domain), Outcome::Succeeded);
        let order: Vec<&str> = planner
            .expansions
            .iter()
            .map(|e| e.condition.as_str())
            .collect();
        assert_eq!(order, ["holding", "at_box", "hand_empty"]);
        assert_eq!(world.ran, ["walk_to_box", "drop", "pick"]);
        assert!(
            planner.expansions[0]
                .to_string()
                .contains("expanded with pick")
        );
    }

    #[test]
    fn an_expansion_that_undoes_an_earlier_precondition_moves_left() {
        // To paint, be at the easel with the brush in hand; fetching the brush walks away
        // from the easel. Left unresolved, the tree would walk back and forth for ever.
        let domain = Strips(vec![
            t("paint", &["at_easel", "has_brush"], &["painted"], &[]),
            t("walk_to_easel", &[], &["at_easel"], &[]),
            t("fetch_brush", &[], &["has_brush"], &["at_easel"]),
        ]);
        let mut world = World::default();
        let mut planner = Planner::new(goals(&["painted"]));
        assert_eq!(run(&mut planner, &mut world, &domain), Outcome::Succeeded);
        let fetch = planner
            .expansions
            .iter()
            .find(|e| e.condition == "has_brush")
            .expect("has_brush was expanded");
        assert_eq!(fetch.moved_before, ["at_easel"]);
        assert_eq!(
            world.ran,
            ["walk_to_easel", "fetch_brush", "walk_to_easel", "paint"]
        );
        // In the final tree the brush comes before the easel.
        let text = planner.tree.render();
        let (brush, easel) = (
            text.find("has_brush?").expect("in tree"),
            text.find("at_easel?").expect("in tree"),
        );
        assert!(brush < easel, "{text}");
    }

    #[test]
    fn the_mission_fails_only_after_every_failed_condition_was_expanded() {
        let domain = Strips(vec![t("open_door", &["have_key"], &["door_open"], &[])]);
        let mut world = World::default();
        let mut planner = Planner::new(goals(&["door_open"]));
        let Outcome::Failed(why) = run(&mut planner, &mut world, &domain) else {
            panic!("should fail")
        };
        assert_eq!(
            planner
                .expansions
                .iter()
                .map(|e| e.condition.as_str())
                .collect::<Vec<_>>(),
            ["door_open", "have_key"]
        );
        assert!(planner.expansions[1].achievers.is_empty());
        assert!(why.contains("have_key"), "{why}");
        assert!(world.ran.is_empty());
    }

    #[test]
    fn a_failing_action_falls_back_to_the_next_achiever() {
        let domain = Strips(vec![
            t("drive_road", &[], &["at_goal"], &[]),
            t("drive_field", &[], &["at_goal"], &[]),
        ]);
        let mut world = World {
            broken: ["drive_road".to_string()].into(),
            ..World::default()
        };
        let mut planner = Planner::new(goals(&["at_goal"]));
        assert_eq!(run(&mut planner, &mut world, &domain), Outcome::Succeeded);
        assert_eq!(world.ran, ["drive_field"]);
        // Both broken: the mission fails with nothing left to expand.
        let mut world = World {
            broken: ["drive_road".to_string(), "drive_field".to_string()].into(),
            ..World::default()
        };
        let mut planner = Planner::new(goals(&["at_goal"]));
        assert!(matches!(
            run(&mut planner, &mut world, &domain),
            Outcome::Failed(_)
        ));
        assert_eq!(planner.expansions.len(), 1);
    }

    #[test]
    fn goals_run_in_order_an_achieved_goal_is_not_redone_and_goals_can_be_appended() {
        let domain = Strips(vec![
            t("go_a", &[], &["at_a"], &["at_b"]),
            t("go_b", &[], &["at_b"], &["at_a"]),
            t("go_c", &[], &["at_c"], &["at_b"]),
        ]);
        let mut world = World::default();
        let mut planner = Planner::new(goals(&["at_a", "at_b"]));
        assert_eq!(planner.tick(&mut world, &domain), Outcome::Running);
        planner.append_goal("at_c".into());
        assert_eq!(run(&mut planner, &mut world, &domain), Outcome::Succeeded);
        assert_eq!(
            world.ran,
            ["go_a", "go_b", "go_c"],
            "the sequence has memory"
        );
        assert_eq!(planner.goal_count(), 3);
    }

    #[test]
    fn a_condition_needed_to_achieve_itself_is_not_expanded_for_ever() {
        let domain = Strips(vec![
            t("a", &["q"], &["p"], &[]),
            t("b", &["p"], &["q"], &[]),
        ]);
        let mut world = World::default();
        let mut planner = Planner::new(goals(&["p"]));
        assert!(matches!(
            run(&mut planner, &mut world, &domain),
            Outcome::Failed(_)
        ));
        assert!(planner.expansions.len() <= 3, "{:?}", planner.expansions);
    }
}
