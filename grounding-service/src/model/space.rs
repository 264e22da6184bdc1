//! The symbol spaces searched for each phrase: the DCG's complete space, the same for every
//! phrase of an utterance, and the ADCG's, built from what the phrase's words and children
//! already expressed.

use std::collections::BTreeSet;

use super::view::NodeView;
use crate::semantics::symbols::{ActionKind, Modifier, Relation, Sequencing, Symbol};
use crate::semantics::world::GroundingWorld;

const ACTIONS: [ActionKind; 11] = [
    ActionKind::Navigate,
    ActionKind::Follow,
    ActionKind::Report,
    ActionKind::Push,
    ActionKind::Clear,
    ActionKind::PickUp,
    ActionKind::Place,
    ActionKind::Inspect,
    ActionKind::Stop,
    ActionKind::Wait,
    ActionKind::Modify,
];
const RELATIONS: [Relation; 14] = [
    Relation::Left,
    Relation::Right,
    Relation::Middle,
    Relation::Leftmost,
    Relation::Rightmost,
    Relation::Nearest,
    Relation::Farthest,
    Relation::Near,
    Relation::Far,
    Relation::Behind,
    Relation::InFrontOf,
    Relation::LeftOf,
    Relation::RightOf,
    Relation::NextTo,
];
const GOAL_RELATIONS: [Option<Relation>; 6] = [
    None,
    Some(Relation::Behind),
    Some(Relation::InFrontOf),
    Some(Relation::LeftOf),
    Some(Relation::RightOf),
    Some(Relation::Near),
];
const PROPERTIES: [&str; 16] = [
    "full",
    "empty",
    "heavy",
    "light",
    "dangerous",
    "safe",
    "red",
    "orange",
    "yellow",
    "green",
    "blue",
    "black",
    "white",
    "gray",
    "brown",
    "commander",
];

/// The world's objects and classes.
fn things(world: &GroundingWorld) -> Vec<Symbol> {
    let mut s: Vec<Symbol> = world
        .things
        .iter()
        .map(|t| Symbol::Object { id: t.id.clone() })
        .collect();
    let classes: BTreeSet<&str> = world.things.iter().map(|t| t.class.as_str()).collect();
    s.extend(classes.iter().map(|c| Symbol::ObjectType {
        class: c.to_string(),
    }));
    s
}

/// The symbols a word can name whatever the world: relations, properties, numbers, actions,
/// manners, orderings, the speaker and the addressee.
fn word_symbols() -> Vec<Symbol> {
    let mut s: Vec<Symbol> = RELATIONS
        .iter()
        .map(|&relation| Symbol::Relation { relation })
        .collect();
    s.extend(PROPERTIES.iter().map(|p| Symbol::Property {
        name: p.to_string(),
    }));
    s.extend((1..=5).map(|n| Symbol::Ordinal { n }));
    s.extend((2..=5).map(|n| Symbol::Count { n }));
    s.extend(ACTIONS.iter().map(|&action| Symbol::ActionType { action }));
    s.extend(MODIFIERS.map(|modifier| Symbol::Modifier { modifier }));
    s.extend(SEQUENCINGS.map(|sequencing| Symbol::Sequence { sequencing }));
    s.push(Symbol::Speaker);
    s.push(Symbol::Addressee);
    s
}

const MODIFIERS: [Modifier; 4] = [
    Modifier::Quickly,
    Modifier::Slowly,
    Modifier::Covertly,
    Modifier::Carefully,
];
const SEQUENCINGS: [Sequencing; 3] = [Sequencing::Then, Sequencing::First, Sequencing::Instead];

/// How many symbols [`complete`] holds, without building them.
pub fn complete_len(world: &GroundingWorld) -> usize {
    let n = world.things.len();
    let classes = world
        .things
        .iter()
        .map(|t| t.class.as_str())
        .collect::<BTreeSet<_>>()
        .len();
    let waypoints = world
        .things
        .iter()
        .filter(|t| t.class == "waypoint")
        .count();
    let words = RELATIONS.len()
        + PROPERTIES.len()
        + 5
        + 4
        + ACTIONS.len()
        + MODIFIERS.len()
        + SEQUENCINGS.len()
        + 2;
    let facts = n * (PROPERTIES.len() - 1) * 2 + waypoints + 1;
    n + classes
        + words
        + ACTIONS.len() * (n + 2) * GOAL_RELATIONS.len()
        + ACTIONS.len() * classes
        + facts
}

/// The complete space in its parts, in the order [`complete`] lists them: `head` (objects,
/// classes, word symbols), every action × target × relation, `ambiguous`, then for each
/// thing its properties true and false (and for a waypoint, the robot's being there), and
/// last the speaker's role.
pub struct Layout {
    pub head: Vec<Symbol>,
    pub actions: &'static [ActionKind],
    pub targets: Vec<Option<String>>,
    pub relations: &'static [Option<Relation>],
    pub ambiguous: Vec<Symbol>,
    /// The properties a thing can be declared to have or lack.
    pub fact_properties: Vec<&'static str>,
    /// Per thing: "your location is …" if it is a waypoint.
    pub locations: Vec<Option<Symbol>>,
    pub role: Symbol,
}

pub const FACT_VALUES: [&str; 2] = ["true", "false"];

pub fn layout(world: &GroundingWorld) -> Layout {
    let mut head = things(world);
    head.extend(word_symbols());
    let targets: Vec<Option<String>> = std::iter::once(None)
        .chain(std::iter::once(Some(world.speaker.clone())))
        .chain(world.things.iter().map(|t| Some(t.id.clone())))
        .collect();
    let classes: BTreeSet<&str> = world.things.iter().map(|t| t.class.as_str()).collect();
    let ambiguous = ACTIONS
        .iter()
        .flat_map(|&action| {
            classes.iter().map(move |c| Symbol::Ambiguous {
                action,
                class: c.to_string(),
            })
        })
        .collect();
    let locations = world
        .things
        .iter()
        .map(|t| {
            (t.class == "waypoint").then(|| Symbol::Fact {
                object: world.robot.clone(),
                property: "location".into(),
                value: t.label.clone().unwrap_or_else(|| t.id.clone()),
            })
        })
        .collect();
    Layout {
        head,
        actions: &ACTIONS,
        targets,
        relations: &GOAL_RELATIONS,
        ambiguous,
        fact_properties: PROPERTIES
            .iter()
            .copied()
            .filter(|p| *p != "commander")
            .collect(),
        locations,
        role: Symbol::Fact {
            object: world.speaker.clone(),
            property: "role".into(),
            value: "commander".into(),
        },
    }
}

/// Every symbol the world allows: the DCG searches all of them for every phrase.
pub fn complete(world: &GroundingWorld) -> Vec<Symbol> {
    let layout = layout(world);
    let mut s = Vec::with_capacity(complete_len(world));
    s.extend(layout.head);
    for &action in layout.actions {
        for target in &layout.targets {
            for &relation in layout.relations {
                s.push(Symbol::Action {
                    action,
                    target: target.clone(),
                    relation,
                });
            }
        }
    }
    s.extend(layout.ambiguous);
    for (t, location) in world.things.iter().zip(layout.locations) {
        for p in &layout.fact_properties {
            for value in FACT_VALUES {
                s.push(Symbol::Fact {
                    object: t.id.clone(),
                    property: p.to_string(),
                    value: value.into(),
                });
            }
        }
        s.extend(location);
    }
    s.push(layout.role);
    s
}

/// The ADCG's space for one phrase: concrete symbols its words or children name, and
/// abstract ones (actions, ambiguity, facts) composed only from what the children expressed.
pub fn adaptive(world: &GroundingWorld, v: &NodeView) -> Vec<Symbol> {
    let mut s: BTreeSet<Symbol> = v.union.clone();
    let word_of = |w: &str| v.words.iter().any(|(_, x)| *x == w);
    s.extend(v.named_all.iter().map(|&i| Symbol::Object {
        id: world.things[i].id.clone(),
    }));
    for (tag, sense) in &v.words {
        match *tag {
            "NN" | "NNS" => {
                if let Some(relation) = Relation::from_sense(sense) {
                    s.insert(Symbol::Relation { relation });
                } else {
                    s.insert(Symbol::ObjectType {
                        class: sense.to_string(),
                    });
                    s.extend(world.of_class(sense).into_iter().map(|i| Symbol::Object {
                        id: world.things[i].id.clone(),
                    }));
                }
            }
            "NNP" => s.extend(world.labelled(sense).map(|i| Symbol::Object {
                id: world.things[i].id.clone(),
            })),
            _ => {}
        }
    }
    for p in word_symbols() {
        let named = match &p {
            Symbol::Relation { relation } => v
                .words
                .iter()
                .any(|(_, w)| Relation::from_sense(w) == Some(*relation)),
            Symbol::Property { name } => word_of(name),
            Symbol::Ordinal { n } | Symbol::Count { n } => word_of(&n.to_string()),
            Symbol::ActionType { action } => v
                .words
                .iter()
                .any(|(t, w)| *t == "VB" && ActionKind::from_sense(w) == Some(*action)),
            Symbol::Modifier { modifier } => v
                .words
                .iter()
                .any(|(_, w)| Modifier::from_sense(w) == Some(*modifier)),
            Symbol::Sequence { sequencing } => v
                .words
                .iter()
                .any(|(t, w)| *t == "SEQ" && Sequencing::from_sense(w) == Some(*sequencing)),
            Symbol::Speaker => v.words.iter().any(|(t, w)| *t == "PRP" && *w == "me"),
            Symbol::Addressee => v
                .words
                .iter()
                .any(|(t, w)| matches!(*t, "PRP" | "PRPS") && matches!(*w, "you" | "your")),
            _ => false,
        };
        if named {
            s.insert(p);
        }
    }
    let targets: Vec<Option<String>> = std::iter::once(None)
        .chain(v.speaker_in_children.then(|| Some(world.speaker.clone())))
        .chain(
            v.child_objects
                .iter()
                .map(|&i| Some(world.things[i].id.clone())),
        )
        .collect();
    let relations: Vec<Option<Relation>> = std::iter::once(None)
        .chain(v.goal_relation.map(Some))
        .collect();
    for &action in &v.actions {
        for target in &targets {
            for &relation in &relations {
                s.insert(Symbol::Action {
                    action,
                    target: target.clone(),
                    relation,
                });
            }
        }
        if action == ActionKind::Navigate {
            s.insert(Symbol::Action {
                action: ActionKind::Modify,
                target: None,
                relation: None,
            });
        }
        let classes: BTreeSet<&str> = v
            .child_objects
            .iter()
            .map(|&i| world.things[i].class.as_str())
            .collect();
        s.extend(classes.iter().map(|c| Symbol::Ambiguous {
            action,
            class: c.to_string(),
        }));
    }
    for &i in &v.first_child_objects {
        for p in &v.predicate {
            for value in ["true", "false"] {
                s.insert(Symbol::Fact {
                    object: world.things[i].id.clone(),
                    property: p.to_string(),
                    value: value.into(),
                });
            }
        }
    }
    if v.union.contains(&Symbol::Addressee) {
        for &i in v
            .child_objects
            .iter()
            .filter(|&&i| world.things[i].class == "waypoint")
        {
            s.insert(Symbol::Fact {
                object: world.robot.clone(),
                property: "location".into(),
                value: world.things[i].label.clone().unwrap_or_default(),
            });
        }
    }
    if word_of("commander") {
        s.insert(Symbol::Fact {
            object: world.speaker.clone(),
            property: "role".into(),
            value: "commander".into(),
        });
    }
    s.into_iter().collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::semantics::world::Thing;
    use schemas::common::Vec2;
    use schemas::world::Category;

    #[test]
    fn the_complete_space_is_counted_as_it_is_built() {
        let thing = |id: &str, class: &str| Thing {
            id: id.into(),
            class: class.into(),
            category: Category::Object,
            position: Vec2::new(1.0, 0.0),
            label: (class == "waypoint").then(|| id.to_string()),
            color: None,
            subtype: None,
            properties: Default::default(),
        };
        let mut world = GroundingWorld::default();
        assert_eq!(complete_len(&world), complete(&world).len());
        world.things = vec![
            thing("b1", "barrel"),
            thing("b2", "barrel"),
            thing("alpha", "waypoint"),
            thing("c1", "cone"),
        ];
        assert_eq!(complete_len(&world), complete(&world).len());
    }
}
