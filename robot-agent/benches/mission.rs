//! The executor's cost (issue 6): ticks of a 200-node tree whose conditions are Lua, one
//! condition evaluation, and one PA-BT expansion of a failed condition with the shipped
//! domain. At 10 Hz the executor must spend well under 1 % of a core: a tick under 1 ms.
//!
//! `cargo bench -p robot-agent --bench mission`

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;
use std::time::Instant;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use robot_agent::planning::board::Board;
use robot_agent::planning::bt::{Behavior, Node, Status, Tree};
use robot_agent::planning::conditions::Conditions;
use robot_agent::planning::domain::{AgentDomain, Library};
use robot_agent::planning::fact::{Arg, Fact};
use robot_agent::planning::pabt::Planner;
use schemas::common::{Platform, Pose2, Vec2};
use schemas::mission::Goal;
use schemas::world::{Category, Geometry, Source, WorldObject, WorldSnapshot};
use uuid::Uuid;

/// An action with a fixed status: done, or (the last one) still running.
struct Fixed(Status);

impl Behavior<Board> for Fixed {
    fn tick(&mut self, _: &mut Board) -> Status {
        self.0
    }
    fn name(&self) -> String {
        "act".into()
    }
}

fn barrel(i: usize) -> WorldObject {
    WorldObject {
        id: Uuid::from_u128(i as u128 + 1),
        category: Category::Object,
        object_type: "barrel".into(),
        subtype: None,
        label: None,
        pose: Pose2::new(2.0 + i as f64, (i % 7) as f64 - 3.0, 0.0),
        velocity: Vec2::default(),
        geometry: Geometry::Box {
            length: 0.6,
            width: 0.6,
        },
        color: None,
        properties: Default::default(),
        source: Source::Map,
        observations: 1,
        updated_unix_ms: 0,
        revision: 1,
        provenance: vec![],
    }
}

fn goal(o: &WorldObject) -> Arg {
    Arg::Object(Goal {
        object: o.id,
        phrase: format!("barrel {}", o.id.as_u128()),
        object_type: "barrel".into(),
        position: o.pose.position(),
    })
}

fn board(lib: &Library, objects: Vec<WorldObject>) -> Board {
    let mut board = Board::new(0.5, Conditions::new(&lib.conditions).expect("compiles"));
    board.pose = Some(Pose2::new(2.0, -2.3, 0.0));
    std::sync::Arc::make_mut(&mut board.world).apply_snapshot(WorldSnapshot {
        revision: 1,
        objects,
    });
    board
}

/// 40 groups of `Fallback[near(far)?, Sequence[in_reach(close)?, act]]` under a reactive
/// sequence: 201 nodes, 80 Lua conditions evaluated on every tick.
fn tree_of_200(objects: &[WorldObject]) -> Tree<Board> {
    let groups = (0..40)
        .map(|i| {
            let far = &objects[(i % 20) + 20];
            let close = &objects[0];
            let act = if i == 39 {
                Status::Running
            } else {
                Status::Success
            };
            Node::fallback(vec![
                Node::condition(Fact::new("near", vec![goal(far)])),
                Node::reactive_sequence(vec![
                    Node::condition(Fact::new("in_reach", vec![goal(close)])),
                    Node::action(Fixed(act)),
                ]),
            ])
        })
        .collect();
    Tree::new(Node::reactive_sequence(groups))
}

fn benches(c: &mut Criterion) {
    let lib = Library::shipped().expect("the shipped domain loads");
    let objects: Vec<WorldObject> = (0..40).map(barrel).collect();
    let mut b = board(&lib, objects.clone());

    let mut tree = tree_of_200(&objects);
    assert_eq!(tree.root.size(), 201);
    b.begin_tick(Instant::now());
    assert_eq!(tree.tick(&mut b), Status::Running);
    c.bench_function("tick_200_node_tree_lua", |bench| {
        bench.iter(|| {
            b.begin_tick(Instant::now());
            black_box(tree.tick(&mut b))
        })
    });

    let near = Fact::new("near", vec![goal(&objects[3])]);
    c.bench_function("lua_condition_eval", |bench| {
        bench.iter(|| black_box(b.conditions().eval(&near)))
    });

    // One expansion of a failed goal with the platform's domain: `pushed(barrel)` becomes
    // `Fallback[pushed?, Sequence[in_reach?, hand_empty?, push]]`.
    let domain = AgentDomain::new(lib.clone(), Platform::HuskyUr5);
    let pushed = Fact::new("pushed", vec![goal(&objects[10])]);
    c.bench_function("expand_failed_condition", |bench| {
        bench.iter_batched(
            || Planner::<Board>::new(vec![pushed.clone()]),
            |mut planner| {
                planner.expand(&vec![0], &domain);
                black_box(planner.tree.root.size())
            },
            BatchSize::SmallInput,
        )
    });

    // A first planner tick of a fresh mission: every expansion until the tree runs.
    let mut b = board(&lib, objects.clone());
    c.bench_function("plan_first_tick_push", |bench| {
        bench.iter_batched(
            || Planner::<Board>::new(vec![pushed.clone()]),
            |mut planner| {
                b.begin_tick(Instant::now());
                let outcome = planner.tick(&mut b, &domain);
                b.outbox.clear();
                b.goals.clear();
                black_box(outcome)
            },
            BatchSize::SmallInput,
        )
    });
}

criterion_group!(mission, benches);
criterion_main!(mission);
