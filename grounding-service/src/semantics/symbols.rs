//! The symbolic representation groundings are expressed in (paper §3.2.2): objects and
//! classes, spatial relations, object and action properties, ordinals and counts, actions,
//! ordering constraints, ambiguity symbols and the speaker.

use serde::{Deserialize, Serialize};

/// Spatial relations and orderings, from the robot's viewpoint (left is +y in its frame).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Relation {
    Left,
    Right,
    Middle,
    Leftmost,
    Rightmost,
    Nearest,
    Farthest,
    Near,
    Far,
    Behind,
    InFrontOf,
    LeftOf,
    RightOf,
    NextTo,
}

impl Relation {
    /// The relation a lexicon sense names, if it is one.
    pub fn from_sense(sense: &str) -> Option<Relation> {
        use Relation::*;
        Some(match sense {
            "left" => Left,
            "right" => Right,
            "middle" => Middle,
            "leftmost" => Leftmost,
            "rightmost" => Rightmost,
            "nearest" | "nearer" => Nearest,
            "farthest" | "farther" => Farthest,
            "near" => Near,
            "far" => Far,
            "behind" => Behind,
            "in_front_of" => InFrontOf,
            "left_of" => LeftOf,
            "right_of" => RightOf,
            _ => return None,
        })
    }

    /// Where an action ends relative to its target, as the JSON output names it.
    pub fn goal_name(self) -> Option<&'static str> {
        Some(match self {
            Relation::Behind => "behind",
            Relation::InFrontOf => "in_front_of",
            Relation::LeftOf => "left_of",
            Relation::RightOf => "right_of",
            Relation::Near | Relation::NextTo => "near",
            _ => return None,
        })
    }
}

/// What a command asks a robot to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionKind {
    Navigate,
    Follow,
    Report,
    Push,
    Clear,
    PickUp,
    Place,
    Inspect,
    Stop,
    Wait,
    /// Changes how the current mission is done ("go covertly").
    Modify,
    /// Turns on the spot ("turn around", "turn left").
    Turn,
    /// Drives straight forward or back by a distance ("back up 2 meters").
    Move,
    /// Goes back to where the last mission began ("go back").
    Return,
    /// Not an action but a constraint: keeps away from the target ("stay away from the cone").
    Avoid,
}

impl ActionKind {
    pub fn from_sense(sense: &str) -> Option<ActionKind> {
        use ActionKind::*;
        Some(match sense {
            "navigate" => Navigate,
            "follow" => Follow,
            "report" => Report,
            "push" => Push,
            "clear" => Clear,
            "pick_up" => PickUp,
            "place" => Place,
            "inspect" => Inspect,
            "stop" => Stop,
            "wait" => Wait,
            "turn" => Turn,
            "reverse" => Move,
            "return" => Return,
            "avoid" => Avoid,
            _ => return None,
        })
    }

    /// Whether the action needs an object to act on or go to.
    pub fn needs_target(self) -> bool {
        !matches!(
            self,
            ActionKind::Report
                | ActionKind::Stop
                | ActionKind::Wait
                | ActionKind::Modify
                | ActionKind::Turn
                | ActionKind::Move
                | ActionKind::Return
        )
    }

    /// Whether the robot moves when it does this.
    pub fn moves(self) -> bool {
        !matches!(
            self,
            ActionKind::Report
                | ActionKind::Stop
                | ActionKind::Wait
                | ActionKind::Modify
                | ActionKind::Avoid
        )
    }
}

/// How an action should be carried out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Modifier {
    Quickly,
    Slowly,
    Covertly,
    Carefully,
}

impl Modifier {
    pub fn from_sense(sense: &str) -> Option<Modifier> {
        Some(match sense {
            "quickly" => Modifier::Quickly,
            "slowly" => Modifier::Slowly,
            "covertly" => Modifier::Covertly,
            "carefully" => Modifier::Carefully,
            _ => return None,
        })
    }
}

/// How an utterance's actions relate to the mission before it, or to each other.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sequencing {
    /// "and then", "after that": after what came before.
    Then,
    /// "but first": before what came before.
    First,
    /// "instead": replaces the pending action.
    Instead,
}

impl Sequencing {
    pub fn from_sense(sense: &str) -> Option<Sequencing> {
        Some(match sense {
            "then" => Sequencing::Then,
            "first" => Sequencing::First,
            "instead" => Sequencing::Instead,
            _ => return None,
        })
    }
}

/// One symbol of the grounding space. Objects are named by their id in the grounding world
/// (a scenario id, or a world-model uuid).
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(tag = "symbol", rename_all = "snake_case")]
pub enum Symbol {
    Object {
        id: String,
    },
    ObjectType {
        class: String,
    },
    Relation {
        relation: Relation,
    },
    Property {
        name: String,
    },
    Ordinal {
        n: u8,
    },
    Count {
        n: u8,
    },
    ActionType {
        action: ActionKind,
    },
    Modifier {
        modifier: Modifier,
    },
    Sequence {
        sequencing: Sequencing,
    },
    /// The person speaking ("me", "I").
    Speaker,
    /// The addressed robot ("you", "your").
    Addressee,
    /// A grounded action.
    Action {
        action: ActionKind,
        target: Option<String>,
        relation: Option<Relation>,
    },
    /// An action whose object class is known but not which instance (paper §5.2).
    Ambiguous {
        action: ActionKind,
        class: String,
    },
    /// A declared property of an object.
    Fact {
        object: String,
        property: String,
        value: String,
    },
}
