//! Facts: the grounded conditions a mission's tree is made of (`near(the cone)`), their
//! arguments, and the keys that name them in the achieved-effects set and in Lua. The
//! conditions, the blackboard, the action leaf, the domain and the missions all speak of
//! facts; kept apart from all of them, none of those needs another for this vocabulary.

use std::fmt;

use schemas::mission::Goal;

/// An argument of a fact.
#[derive(Debug, Clone)]
pub enum Arg {
    /// A world-model object, with what the grounding knew of it.
    Object(Goal),
    Number(f64),
    Word(String),
    /// Matches anything (only in the `undoes` of a template).
    Any,
}

impl PartialEq for Arg {
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (Arg::Object(a), Arg::Object(b)) => a.object == b.object,
            (Arg::Number(a), Arg::Number(b)) => a.to_bits() == b.to_bits(),
            (Arg::Word(a), Arg::Word(b)) => a == b,
            (Arg::Any, Arg::Any) => true,
            _ => false,
        }
    }
}

impl Arg {
    /// How the argument is spelled in a fact's key, and passed to Lua.
    pub fn key(&self) -> String {
        match self {
            Arg::Object(g) => g.object.to_string(),
            Arg::Number(n) => format_number(*n),
            Arg::Word(w) => w.clone(),
            Arg::Any => "_".into(),
        }
    }

    fn matches(&self, other: &Arg) -> bool {
        matches!(self, Arg::Any) || self == other
    }
}

/// Numbers in keys: integers without a fraction, so Lua's `3` and Rust's `3.0` agree.
pub fn format_number(n: f64) -> String {
    if n.fract() == 0.0 && n.abs() < 1e15 {
        format!("{}", n as i64)
    } else {
        format!("{n}")
    }
}

/// A grounded condition: `near(the cone)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Fact {
    pub predicate: String,
    pub args: Vec<Arg>,
}

impl Fact {
    pub fn new(predicate: &str, args: Vec<Arg>) -> Self {
        Self {
            predicate: predicate.into(),
            args,
        }
    }

    /// The fact's identity as a string: `near(3f2a…)`, for the achieved-effects set.
    pub fn key(&self) -> String {
        fact_key(&self.predicate, self.args.iter().map(Arg::key))
    }

    /// Whether this fact (a pattern with `_`) covers `other`.
    pub fn covers(&self, other: &Fact) -> bool {
        self.predicate == other.predicate
            && self.args.len() == other.args.len()
            && self.args.iter().zip(&other.args).all(|(a, b)| a.matches(b))
    }

    /// The objects the fact is about.
    pub fn objects(&self) -> impl Iterator<Item = &Goal> {
        self.args.iter().filter_map(|a| match a {
            Arg::Object(g) => Some(g),
            _ => None,
        })
    }
}

pub fn fact_key(predicate: &str, args: impl Iterator<Item = String>) -> String {
    format!("{predicate}({})", args.collect::<Vec<_>>().join(","))
}

impl fmt::Display for Fact {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let args: Vec<String> = self
            .args
            .iter()
            .map(|a| match a {
                Arg::Object(g) => g.phrase.clone(),
                Arg::Number(n) => format!("{:.1}", n).trim_end_matches(".0").to_string(),
                Arg::Word(w) => w.clone(),
                Arg::Any => "_".into(),
            })
            .collect();
        write!(f, "{}({})", self.predicate, args.join(", "))
    }
}
