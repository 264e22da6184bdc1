//! What a noun phrase refers to, from the robot's viewpoint: a class narrowed by colours,
//! kinds and beliefs, chosen by ordering words ("leftmost", "second from the left") and
//! superlatives after the noun ("closest to the crate", "furthest to the right"), placed by
//! prepositions ("behind the cone", "between the barriers", "beyond the barrel", "with the
//! black handle") and relative clauses ("that is not blue"), gathered into sets ("both
//! barrels", "every barrel except the left one", "the cone, not the barrel"), or taken from
//! the dialogue ("it", "the other one").

use schemas::common::Vec2;

use super::interpret::{Interpreter, leaf_sense, words_of};
use super::symbols::Relation;
use crate::lexicon::is_class_noun;
use crate::parse::ParseTree;

/// What a noun phrase refers to.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Ref {
    Things {
        ids: Vec<usize>,
        class: Option<String>,
        /// Said of several ("both barrels", "the cones"): each of them, not one of them.
        plural: bool,
        /// How many the words said there are ("the two barrels"), when they said.
        count: Option<usize>,
    },
    /// "the left", "the right": a side, not a thing.
    Side(Relation),
    Speaker,
    Robot,
    /// "your location".
    RobotLocation,
    /// "your commander".
    Role(String),
    /// A point among things: "the spot between the barriers".
    Place {
        at: Vec2,
        phrase: String,
    },
}

impl Ref {
    pub(crate) fn things(ids: Vec<usize>, class: Option<String>) -> Ref {
        Ref::Things {
            ids,
            class,
            plural: false,
            count: None,
        }
    }

    fn with_ids(self, new: Vec<usize>) -> Ref {
        match self {
            Ref::Things {
                class,
                plural,
                count,
                ..
            } => Ref::Things {
                ids: new,
                class,
                plural,
                count,
            },
            other => other,
        }
    }

    fn ids(&self) -> Vec<usize> {
        match self {
            Ref::Things { ids, .. } => ids.clone(),
            _ => Vec::new(),
        }
    }
}

fn is(t: &ParseTree, label: &str) -> bool {
    t.label == label
}

/// The children's labels, for matching a phrase's shape.
fn labels(t: &ParseTree) -> Vec<&str> {
    t.children.iter().map(|c| c.label.as_str()).collect()
}

/// Angle between two directions seen from the robot, radians.
fn bearing_gap(a: Vec2, b: Vec2) -> f64 {
    let d = a.y.atan2(a.x) - b.y.atan2(b.x);
    d.sin().atan2(d.cos()).abs()
}

impl Interpreter<'_> {
    /// What a noun phrase refers to. `from_right` counts ordinals from the right.
    pub(crate) fn np(&self, t: &ParseTree, from_right: bool) -> Ref {
        self.np_in(t, from_right, None)
    }

    /// The things a phrase with no class of its own ("the left one", "the other one") chooses
    /// among: `pool` when the phrase sits in a larger one ("every barrel except the left one"),
    /// else the pending question's candidates, else what the dialogue referred to last and its
    /// kind, else everything.
    fn pool(&self, pool: Option<&[usize]>) -> Vec<usize> {
        if let Some(p) = pool {
            return p.to_vec();
        }
        if let Some(c) = self.context {
            return c.to_vec();
        }
        if let Some(&first) = self.discourse.referents.first() {
            return self.world.of_class(&self.world.things[first].class);
        }
        (0..self.world.things.len()).collect()
    }

    pub(crate) fn np_in(&self, t: &ParseTree, from_right: bool, pool: Option<&[usize]>) -> Ref {
        let ch = &t.children;
        match labels(t).as_slice() {
            ["NP", "PP"] => return self.modified(&ch[0], &ch[1], from_right, pool),
            ["NP", "RC"] => {
                let inner = self.np_in(&ch[0], from_right, pool);
                return self.restricted(inner, &ch[1]);
            }
            ["NP", "SUPP"] => {
                let inner = self.np_in(&ch[0], from_right, pool);
                let ids = self.superlative(inner.ids(), &ch[1]);
                return inner.with_ids(ids);
            }
            ["NP", "CC", "NP"] => {
                let (a, b) = (
                    self.np_in(&ch[0], false, pool),
                    self.np_in(&ch[2], false, pool),
                );
                let mut ids = a.ids();
                ids.extend(b.ids().into_iter().filter(|i| !a.ids().contains(i)));
                let class = match (&a, &b) {
                    (Ref::Things { class: x, .. }, Ref::Things { class: y, .. }) if x == y => {
                        x.clone()
                    }
                    _ => None,
                };
                return Ref::Things {
                    count: Some(ids.len()),
                    ids,
                    class,
                    plural: true,
                };
            }
            ["NP", "EXCEPTP"] => {
                let inner = self.np_in(&ch[0], from_right, pool);
                let base = inner.ids();
                let out = ch[1]
                    .children
                    .iter()
                    .find(|c| is(c, "NP"))
                    .map(|x| self.np_in(x, false, Some(&base)).ids())
                    .unwrap_or_default();
                return inner.with_ids(base.into_iter().filter(|i| !out.contains(i)).collect());
            }
            ["NP", "NEG", "NP"] => {
                let inner = self.np_in(&ch[0], from_right, pool);
                let base = inner.ids();
                let out = self.np_in(&ch[2], false, Some(&base)).ids();
                return inner.with_ids(base.into_iter().filter(|i| !out.contains(i)).collect());
            }
            ["NEG", "NP"] => {
                let base = self.pool(pool);
                let out = self.np_in(&ch[1], false, Some(&base)).ids();
                return Ref::things(
                    base.into_iter().filter(|i| !out.contains(i)).collect(),
                    None,
                );
            }
            ["NEITHER", "NP", "NOR", "NP"] => {
                let base = self.pool(pool);
                let mut out = self.np_in(&ch[1], false, Some(&base)).ids();
                out.extend(self.np_in(&ch[3], false, Some(&base)).ids());
                return Ref::things(
                    base.into_iter().filter(|i| !out.contains(i)).collect(),
                    None,
                );
            }
            ["PART", "PP"] => return self.partitive(&ch[0], &ch[1], from_right),
            ["QP", ..] => {
                let both = leaf_sense(&ch[0]) == Some("both");
                let rest: Vec<&ParseTree> = ch[1..].iter().collect();
                let inner = match rest.as_slice() {
                    [one] if !one.is_leaf() => self.np_in(one, from_right, pool),
                    _ => {
                        let leaves: Vec<&ParseTree> =
                            rest.iter().flat_map(|c| c.leaves()).collect();
                        self.np_leaves(&leaves, from_right, pool)
                    }
                };
                return match inner {
                    Ref::Things {
                        ids, class, count, ..
                    } => Ref::Things {
                        ids,
                        class,
                        plural: true,
                        count: if both { Some(2) } else { count },
                    },
                    other => other,
                };
            }
            _ => {}
        }
        if t.is_leaf() {
            return self.np_leaves(&[t], from_right, pool);
        }
        let leaves: Vec<&ParseTree> = t.children.iter().flat_map(|c| c.leaves()).collect();
        self.np_leaves(&leaves, from_right, pool)
    }

    fn np_leaves(&self, leaves: &[&ParseTree], from_right: bool, pool: Option<&[usize]>) -> Ref {
        let sense_of = |tag: &str| {
            leaves
                .iter()
                .filter(|l| is(l, tag))
                .filter_map(|l| leaf_sense(l))
                .collect::<Vec<_>>()
        };
        if let Some(p) = sense_of("PRP").first() {
            return match *p {
                "me" => Ref::Speaker,
                "it" => {
                    let ids = self.discourse.referents.clone();
                    let class = ids.first().map(|&i| self.world.things[i].class.clone());
                    Ref::Things {
                        plural: ids.len() > 1,
                        count: None,
                        ids,
                        class,
                    }
                }
                _ => Ref::Robot,
            };
        }
        if let Some(name) = sense_of("NNP").first() {
            if name.eq_ignore_ascii_case(&self.world.robot) {
                return Ref::Robot;
            }
            let ids: Vec<usize> = self.world.labelled(name).into_iter().collect();
            return Ref::things(ids, None);
        }
        let plural = !sense_of("NNS").is_empty();
        let nouns = sense_of("NN")
            .into_iter()
            .chain(sense_of("NNS"))
            .collect::<Vec<_>>();
        let your = !sense_of("PRPS").is_empty();
        if your && nouns.contains(&"location") {
            return Ref::RobotLocation;
        }
        if nouns.contains(&"commander") {
            return Ref::Role("commander".into());
        }
        let class = nouns
            .iter()
            .find(|n| is_class_noun(n))
            .map(|s| s.to_string());
        if class.is_none() && nouns.contains(&"place") {
            // "the spot": where, the phrase after it says ("between the barriers").
            return Ref::things(vec![], Some("place".into()));
        }
        let adjectives = sense_of("JJ");
        if class.is_none()
            && let Some(side) = nouns.iter().find_map(|n| Relation::from_sense(n))
            && leaves
                .iter()
                .all(|l| matches!(l.label.as_str(), "DT" | "NN" | "PRPS"))
        {
            return Ref::Side(side);
        }
        let other = adjectives.contains(&"other");
        let mut ids: Vec<usize> = match &class {
            Some(c) => self.world.of_class(c),
            None if nouns.contains(&"thing") => (0..self.world.things.len())
                .filter(|&i| self.world.things[i].category == schemas::world::Category::Object)
                .collect(),
            None => self.pool(pool),
        };
        if other {
            // "the other one": those the dialogue did not just refer to.
            let before = &self.discourse.referents;
            let mut rest: Vec<usize> = ids
                .iter()
                .copied()
                .filter(|i| !before.contains(i))
                .collect();
            if rest.is_empty() && class.is_none() && !before.is_empty() {
                let kind = &self.world.things[before[0]].class;
                rest = self
                    .world
                    .of_class(kind)
                    .into_iter()
                    .filter(|i| !before.contains(i))
                    .collect();
            }
            ids = rest;
        }
        // Properties, colours and kinds filter; spatial words, ordinals and counts select.
        ids = self.having(ids, &adjectives, true);
        let mut count = None;
        let mut plural = plural;
        for l in leaves.iter() {
            let Some(sense) = leaf_sense(l) else { continue };
            match l.label.as_str() {
                "JJ" | "JJS" | "JJR" => {
                    if let Some(rel) = Relation::from_sense(sense) {
                        ids = self.select(ids, rel);
                    }
                }
                "NN" if class.is_some() => {
                    if let Some(rel) = Relation::from_sense(sense) {
                        ids = self.select(ids, rel);
                    }
                }
                "OD" => ids = self.ordinal(&ids, sense, from_right),
                "CD" => {
                    if let Ok(n) = sense.parse::<usize>() {
                        ids = self.world.near_to_far(&ids).into_iter().take(n).collect();
                        count = Some(n);
                        plural |= n > 1;
                    }
                }
                _ => {}
            }
        }
        Ref::Things {
            ids,
            class,
            plural,
            count,
        }
    }

    /// Those of `ids` with (`holds`) or without every colour, kind and property named by
    /// `adjectives` (ordering words such as "left" are not for this).
    pub(crate) fn having(&self, ids: Vec<usize>, adjectives: &[&str], holds: bool) -> Vec<usize> {
        let filters: Vec<&str> = adjectives
            .iter()
            .copied()
            .filter(|s| Relation::from_sense(s).is_none() && *s != "other")
            .collect();
        if filters.is_empty() {
            return ids;
        }
        ids.into_iter()
            .filter(|&i| {
                let t = &self.world.things[i];
                let all = filters.iter().all(|sense| {
                    t.color.as_deref() == Some(*sense)
                        || t.subtype.as_deref() == Some(*sense)
                        || t.properties.get(*sense).is_some_and(|p| *p > 0.5)
                });
                all == holds
            })
            .collect()
    }

    /// Where a landmark phrase stands: a thing, the robot, the speaker.
    fn positions(&self, r: &Ref) -> Vec<Vec2> {
        match r {
            Ref::Things { ids, .. } => ids.iter().map(|&i| self.world.things[i].position).collect(),
            Ref::Robot => vec![self.world.viewpoint.position()],
            Ref::Speaker => self
                .world
                .things
                .iter()
                .find(|t| t.label.as_deref() == Some(self.world.speaker.as_str()))
                .map(|t| t.position)
                .into_iter()
                .collect(),
            Ref::Place { at, .. } => vec![*at],
            _ => Vec::new(),
        }
    }

    fn modified(
        &self,
        inner: &ParseTree,
        pp: &ParseTree,
        from_right: bool,
        pool: Option<&[usize]>,
    ) -> Ref {
        let prep = pp
            .children
            .iter()
            .find(|c| is(c, "IN") || is(c, "BETWEEN"))
            .and_then(|c| leaf_sense(c));
        let object = pp_object(pp);
        let Some(object) = object.as_ref() else {
            return self.np_in(inner, from_right, pool);
        };
        if prep == Some("from")
            && let Ref::Side(side) = self.np(object, false)
        {
            return self.np_in(inner, side == Relation::Right, pool);
        }
        let base = self.np_in(inner, from_right, pool);
        // "get me to the bike": a person or a robot is not picked out by where it is, so a
        // place said of one is not dropped but read as naming nothing.
        if matches!(
            base,
            Ref::Speaker | Ref::Robot | Ref::RobotLocation | Ref::Role(_)
        ) {
            return Ref::things(vec![], None);
        }
        // "the spot between the barriers": a point, not a thing.
        if let Ref::Things { class: Some(c), .. } = &base
            && c == "place"
            && prep == Some("between")
        {
            let marks = self.landmarks(object, None);
            return match marks.as_slice() {
                [a, b] => Ref::Place {
                    at: Vec2::new((a.x + b.x) / 2.0, (a.y + b.y) / 2.0),
                    phrase: format!("the place between {}", words_of(object)),
                },
                _ => base.with_ids(vec![]),
            };
        }
        let ids = self.placed(base.ids(), pp);
        base.with_ids(ids)
    }

    /// The two places something is between: two things, or you and a thing. With `except`
    /// ("the other two cones"), the others of that one's kind.
    fn landmarks(&self, object: &ParseTree, except: Option<usize>) -> Vec<Vec2> {
        if let Some(x) = except {
            let kind = &self.world.things[x].class;
            return self
                .world
                .of_class(kind)
                .into_iter()
                .filter(|&i| i != x)
                .map(|i| self.world.things[i].position)
                .collect();
        }
        if let ["NP", "CC", "NP"] = labels(object).as_slice() {
            let mut out = self.landmarks(&object.children[0], except);
            out.extend(self.landmarks(&object.children[2], except));
            return out;
        }
        let r = self.np(object, false);
        let r = match (r, except) {
            (Ref::Things { ids, class, .. }, Some(x)) => {
                Ref::things(ids.into_iter().filter(|&i| i != x).collect(), class)
            }
            (r, _) => r,
        };
        self.positions(&r)
    }

    /// Those of `ids` that a prepositional phrase places: "on the left", "behind the cone",
    /// "between the barriers", "beyond the barrel", "with the black handle", "in front of you".
    pub(crate) fn placed(&self, ids: Vec<usize>, pp: &ParseTree) -> Vec<usize> {
        let prep = pp
            .children
            .iter()
            .find(|c| is(c, "IN") || is(c, "TO") || is(c, "BETWEEN"))
            .and_then(|c| leaf_sense(c));
        let object = pp_object(pp);
        let Some(object) = object.as_ref() else {
            // "in front of the case" may nest: PP -> IN PP.
            return match pp.children.iter().find(|c| is(c, "PP")) {
                Some(inner) => self.placed(ids, inner),
                None => ids,
            };
        };
        match prep {
            Some("between") => {
                // "between the other two cones": the others of its own kind, for each.
                let per_candidate = object
                    .leaves()
                    .iter()
                    .any(|l| leaf_sense(l) == Some("other"));
                let mut best: Option<(f64, usize)> = None;
                for &c in &ids {
                    let marks = self.landmarks(object, per_candidate.then_some(c));
                    let [a, b] = marks.as_slice() else { continue };
                    if let Some(d) = between_distance(self.world.things[c].position, *a, *b)
                        && best.is_none_or(|(bd, _)| d < bd)
                    {
                        best = Some((d, c));
                    }
                }
                best.map(|(_, c)| c).into_iter().collect()
            }
            Some("beyond") => {
                // Past several ("past the barrels"): past the farthest of them.
                let here = self.world.viewpoint.position();
                let marks = self.positions(&self.np(object, false));
                let farthest = marks
                    .iter()
                    .copied()
                    .max_by(|a, b| a.distance(here).total_cmp(&b.distance(here)));
                match farthest {
                    Some(mark) => {
                        let ids: Vec<usize> = match self.np(object, false) {
                            Ref::Things { ids: marks, .. } => {
                                ids.into_iter().filter(|i| !marks.contains(i)).collect()
                            }
                            _ => ids,
                        };
                        self.beyond(ids, mark)
                    }
                    None => vec![],
                }
            }
            Some("with") => {
                let adjectives: Vec<&str> = object
                    .leaves()
                    .iter()
                    .filter(|l| is(l, "JJ"))
                    .filter_map(|l| leaf_sense(l))
                    .collect();
                self.having(ids, &adjectives, true)
            }
            // "on the left or the right": those either way.
            _ if matches!(labels(object).as_slice(), ["NP", "CC", "NP"])
                && matches!(self.np(&object.children[0], false), Ref::Side(_)) =>
            {
                let mut out = Vec::new();
                for part in [&object.children[0], &object.children[2]] {
                    let one = ParseTree::node(
                        "PP".into(),
                        pp.children
                            .iter()
                            .take_while(|c| !is(c, "NP"))
                            .cloned()
                            .chain(std::iter::once(part.clone()))
                            .collect(),
                        pp.span,
                        pp.score,
                    );
                    for i in self.placed(ids.clone(), &one) {
                        if !out.contains(&i) {
                            out.push(i);
                        }
                    }
                }
                out
            }
            _ => match self.np(object, false) {
                Ref::Side(side) if matches!(prep, Some("on" | "in" | "at") | None) || is_to(pp) => {
                    self.select(ids, side)
                }
                Ref::Robot => {
                    let relation = prep
                        .and_then(Relation::from_sense)
                        .unwrap_or(Relation::Near);
                    self.around_robot(ids, relation)
                }
                Ref::Things { ids: marks, .. } if marks.len() == 1 => {
                    let relation = prep
                        .and_then(Relation::from_sense)
                        .unwrap_or(Relation::Near);
                    self.relative_to(ids, relation, marks[0])
                }
                Ref::Things { ids: marks, .. } if marks.len() > 1 => {
                    // "near the boxes": nearest to any of them.
                    let relation = prep
                        .and_then(Relation::from_sense)
                        .unwrap_or(Relation::Near);
                    if relation == Relation::Near {
                        self.nearest_to_any(ids, &marks, true)
                    } else {
                        ids
                    }
                }
                _ => ids,
            },
        }
    }

    /// Those of `ids` a relative clause says of: "that is blue", "that is not on the left",
    /// "which is closest to the gas can", "who is standing near you".
    fn restricted(&self, inner: Ref, rc: &ParseTree) -> Ref {
        match rc.children.iter().find(|c| is(c, "VPZ")) {
            Some(vpz) => self.predicated(inner, vpz),
            None => inner,
        }
    }

    /// Those of `inner` a predicate is true of: "is blue", "is not on the left", "is closest
    /// to the gas can".
    pub(crate) fn predicated(&self, inner: Ref, vpz: &ParseTree) -> Ref {
        let ids = inner.ids();
        let negated = vpz.children.iter().any(|c| is(c, "NEG"));
        let kept: Vec<usize> = vpz
            .children
            .iter()
            .filter_map(|c| match c.label.as_str() {
                "ADJP" | "JJ" => {
                    let adjectives: Vec<&str> =
                        c.leaves().iter().filter_map(|l| leaf_sense(l)).collect();
                    let mut out = self.having(ids.clone(), &adjectives, true);
                    for a in &adjectives {
                        if let Some(rel) = Relation::from_sense(a) {
                            out = self.select(out, rel);
                        }
                    }
                    Some(out)
                }
                "PP" => Some(self.placed(ids.clone(), c)),
                "SUPP" => Some(self.superlative(ids.clone(), c)),
                "NP" => {
                    let other = self.np(c, false).ids();
                    Some(ids.iter().copied().filter(|i| other.contains(i)).collect())
                }
                _ => None,
            })
            .next_back()
            .unwrap_or_else(|| ids.clone());
        let out = if negated {
            ids.into_iter().filter(|i| !kept.contains(i)).collect()
        } else {
            kept
        };
        inner.with_ids(out)
    }

    /// The one of `ids` a superlative after the noun picks: "closest to the crate", "furthest
    /// to the right", "nearest to you", "farthest away", "closer".
    fn superlative(&self, ids: Vec<usize>, supp: &ParseTree) -> Vec<usize> {
        let Some(word) = supp
            .children
            .iter()
            .find(|c| is(c, "JJS") || is(c, "JJR"))
            .and_then(|c| leaf_sense(c))
        else {
            return ids;
        };
        let Some(relation) = Relation::from_sense(word) else {
            return ids;
        };
        let nearest = match relation {
            Relation::Nearest => true,
            Relation::Farthest => false,
            // "leftmost", "rightmost": no landmark needed.
            other => return self.select(ids, other),
        };
        let landmark = supp.children.iter().find_map(|c| match c.label.as_str() {
            "PP" => c
                .children
                .iter()
                .find(|x| is(x, "NP"))
                .map(|np| self.np(np, false)),
            "NP" => Some(self.np(c, false)),
            _ => None,
        });
        match landmark {
            // "furthest to the right": the rightmost.
            Some(Ref::Side(side)) => self.select(ids, side),
            Some(r @ Ref::Things { .. }) => {
                let marks = r.ids();
                let ids: Vec<usize> = ids.into_iter().filter(|i| !marks.contains(i)).collect();
                self.nearest_to_any(ids, &marks, nearest)
            }
            Some(Ref::Speaker) => {
                let at = self.positions(&Ref::Speaker);
                match at.first() {
                    Some(p) => self.by_distance_to(ids, *p, nearest),
                    None => vec![],
                }
            }
            // "nearest to you", "farthest away", "closer".
            _ => self.select(ids, relation),
        }
    }

    /// The one of `ids` an ordinal's sense ("2", "last") picks, counted from the robot's left
    /// (or right).
    fn ordinal(&self, ids: &[usize], sense: &str, from_right: bool) -> Vec<usize> {
        let mut ordered = self.world.left_to_right(ids);
        if from_right {
            ordered.reverse();
        }
        let picked = match sense {
            "last" => ordered.last(),
            n => n
                .parse::<usize>()
                .ok()
                .and_then(|n| ordered.get(n.saturating_sub(1))),
        };
        picked.copied().into_iter().collect()
    }

    /// "the nearest of the four barrels", "one of the gray barrels", "the second of the three
    /// cones from the left".
    fn partitive(&self, part: &ParseTree, pp: &ParseTree, from_right: bool) -> Ref {
        let Some(set) = pp.children.iter().find(|c| is(c, "NP")) else {
            return Ref::things(vec![], None);
        };
        let whole = self.np(set, false);
        let class = match &whole {
            Ref::Things { class, .. } => class.clone(),
            _ => None,
        };
        let ids = whole.ids();
        let word = part.leaves().into_iter().find(|l| !is(l, "DT"));
        let picked = match word.map(|w| (w.label.as_str(), leaf_sense(w).unwrap_or(""))) {
            Some(("OD", n)) => self.ordinal(&ids, n, from_right),
            // "one of them": any one will do, so the nearest.
            Some(("CD", _)) => self.select(ids, Relation::Nearest),
            Some((_, sense)) => match Relation::from_sense(sense) {
                Some(rel) => self.select(ids, rel),
                None => self.having(ids, &[sense], true),
            },
            None => ids,
        };
        Ref::things(picked, class)
    }

    /// Chooses among `ids` by an ordering word, from the robot's viewpoint.
    pub fn select(&self, ids: Vec<usize>, rel: Relation) -> Vec<usize> {
        if ids.len() <= 1 {
            return ids;
        }
        let lr = self.world.left_to_right(&ids);
        let nf = self.world.near_to_far(&ids);
        let one = |i: Option<&usize>| i.copied().into_iter().collect::<Vec<_>>();
        match rel {
            Relation::Left | Relation::Leftmost => one(lr.first()),
            Relation::Right | Relation::Rightmost => one(lr.last()),
            Relation::Middle if lr.len() % 2 == 1 => one(lr.get(lr.len() / 2)),
            Relation::Near | Relation::Nearest => one(nf.first()),
            Relation::Far | Relation::Farthest => one(nf.last()),
            _ => ids,
        }
    }

    /// Those of `ids` in `rel` to the landmark, nearest to it first; the best one.
    pub(crate) fn relative_to(
        &self,
        ids: Vec<usize>,
        rel: Relation,
        landmark: usize,
    ) -> Vec<usize> {
        let w = self.world;
        let lm = w.local(landmark);
        let lm_pos = w.things[landmark].position;
        let mut fits: Vec<usize> = ids
            .into_iter()
            .filter(|&i| i != landmark)
            .filter(|&i| {
                let p = w.local(i);
                match rel {
                    Relation::Behind => p.x > lm.x,
                    Relation::InFrontOf => p.x < lm.x,
                    Relation::LeftOf => p.y > lm.y,
                    Relation::RightOf => p.y < lm.y,
                    _ => true,
                }
            })
            .collect();
        fits.sort_by(|&a, &b| {
            w.things[a]
                .position
                .distance(lm_pos)
                .total_cmp(&w.things[b].position.distance(lm_pos))
        });
        fits.truncate(1);
        fits
    }

    /// Those of `ids` in `rel` to the robot itself ("in front of you", "on your left",
    /// "near you"): the nearest that fits.
    fn around_robot(&self, ids: Vec<usize>, rel: Relation) -> Vec<usize> {
        let w = self.world;
        let fits: Vec<usize> = ids
            .into_iter()
            .filter(|&i| {
                let p = w.local(i);
                match rel {
                    Relation::Behind => p.x < 0.0,
                    Relation::InFrontOf => p.x > 0.0,
                    Relation::LeftOf | Relation::Left => p.y > 0.0,
                    Relation::RightOf | Relation::Right => p.y < 0.0,
                    _ => true,
                }
            })
            .collect();
        w.near_to_far(&fits).into_iter().take(1).collect()
    }

    /// The one of `ids` nearest to (or farthest from) any of `marks`.
    fn nearest_to_any(&self, ids: Vec<usize>, marks: &[usize], nearest: bool) -> Vec<usize> {
        let w = self.world;
        let gap = |i: usize| {
            marks
                .iter()
                .map(|&m| w.things[i].position.distance(w.things[m].position))
                .fold(f64::INFINITY, f64::min)
        };
        extreme_by(ids, gap, nearest)
    }

    fn by_distance_to(&self, ids: Vec<usize>, at: Vec2, nearest: bool) -> Vec<usize> {
        let w = self.world;
        extreme_by(ids, |i| w.things[i].position.distance(at), nearest)
    }

    /// The one of `ids` beyond `mark` from the robot: farther away, in about the same
    /// direction (within 30 degrees); the one most nearly in line, then the nearest to it.
    fn beyond(&self, ids: Vec<usize>, mark: Vec2) -> Vec<usize> {
        let w = self.world;
        let here = w.viewpoint.position();
        let mark_local = w.viewpoint.to_local(mark);
        let reach = here.distance(mark);
        let mut fits: Vec<(f64, f64, usize)> = ids
            .into_iter()
            .filter(|&i| w.things[i].position.distance(here) > reach + 0.5)
            .filter_map(|i| {
                let gap = bearing_gap(w.local(i), mark_local);
                (gap < 30f64.to_radians()).then(|| (gap, w.things[i].position.distance(mark), i))
            })
            .collect();
        fits.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
        fits.into_iter().map(|(_, _, i)| i).take(1).collect()
    }
}

/// The noun phrase a prepositional phrase is about; "between the cone and the case" has its
/// two as one phrase.
pub(crate) fn pp_object(pp: &ParseTree) -> Option<ParseTree> {
    let after: Vec<&ParseTree> = pp
        .children
        .iter()
        .skip_while(|c| !matches!(c.label.as_str(), "NP" | "NN" | "NNS" | "NNP" | "PRP"))
        .collect();
    match after.as_slice() {
        [] => None,
        [one] => Some(as_np(one)),
        many => Some(ParseTree::node(
            "NP".into(),
            many.iter().map(|c| as_np(c)).collect(),
            pp.span,
            pp.score,
        )),
    }
}

/// A phrase as a noun phrase: one word prints as the word ("the barriers" is an NP, "me" a
/// PRP).
fn as_np(t: &ParseTree) -> ParseTree {
    if t.is_leaf() && t.label != "CC" {
        ParseTree::node("NP".into(), vec![t.clone()], t.span, t.score)
    } else {
        t.clone()
    }
}

/// Whether a prepositional phrase is "to …" ("to the right").
fn is_to(pp: &ParseTree) -> bool {
    pp.children.iter().any(|c| is(c, "TO"))
}

/// How far `p` is from the stretch between `a` and `b`, if it lies between them (not past
/// either end, and within 1.5 m or 40 % of the gap).
pub(crate) fn between_distance(p: Vec2, a: Vec2, b: Vec2) -> Option<f64> {
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    let len2 = dx * dx + dy * dy;
    if len2 < 1e-9 {
        return None;
    }
    let t = ((p.x - a.x) * dx + (p.y - a.y) * dy) / len2;
    if !(0.05..=0.95).contains(&t) {
        return None;
    }
    let foot = Vec2::new(a.x + t * dx, a.y + t * dy);
    let d = p.distance(foot);
    (d <= (0.4 * len2.sqrt()).max(1.5)).then_some(d)
}

/// The one of `ids` with the least `measure` (the greatest when not `least`), ties to the
/// lower index so that a reading is the same on every run.
fn extreme_by(ids: Vec<usize>, measure: impl Fn(usize) -> f64, least: bool) -> Vec<usize> {
    let pick = ids.into_iter().min_by(|&a, &b| {
        let (ma, mb) = (measure(a), measure(b));
        if least {
            ma.total_cmp(&mb)
        } else {
            mb.total_cmp(&ma)
        }
        .then(a.cmp(&b))
    });
    pick.into_iter().collect()
}
