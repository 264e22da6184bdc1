//! The DCG's complete space for one utterance, and weighing all of it at one phrase.
//!
//! Most of the space is two products: every action × target × relation, and every thing ×
//! property × value. A factor's features read such a symbol only through a few flags (does
//! the action fit the verbs, the target the children's referent, …; see
//! `features::action_flags`), so each product is weighed by flag combination: one logit per
//! combination, its log-probability counted once per member, its members listed only when
//! the decision is "expressed". The symbols the children expressed are weighed on their own.
//! Decisions, log-probabilities and the runner-up are those of weighing every symbol one by
//! one (tested against doing exactly that).

use super::features::{self, SIGNATURES, action_fits, relation_fits, signature, subject_fits};
use super::infer::{Decision, Run};
use super::keys::{FastMap, Referent, SymbolKeys, WorldIndex};
use super::space::{self, FACT_VALUES};
use super::view::NodeView;
use crate::semantics::symbols::{ActionKind, Relation, Symbol};

/// A symbol listed on its own, with its position in `space::complete`'s order.
struct Listed {
    position: usize,
    symbol: Symbol,
    keys: SymbolKeys,
    slot: usize,
}

/// Every action × target × relation.
struct Actions {
    start: usize,
    kinds: &'static [ActionKind],
    targets: Vec<Option<String>>,
    referents: Vec<Referent>,
    relations: &'static [Option<Relation>],
}

/// Every thing × property × value ("true", "false").
struct Facts {
    /// Position of each thing's first fact.
    starts: Vec<usize>,
    ids: Vec<String>,
    properties: Vec<&'static str>,
}

pub(super) struct CompleteSpace {
    listed: Vec<Listed>,
    actions: Actions,
    facts: Facts,
    slot_of: FastMap<(u64, u64, u64), usize>,
    pub(super) len: usize,
}

impl CompleteSpace {
    /// Every symbol listed on its own, no products (the reference the products are tested
    /// against).
    pub(super) fn listed(index: &WorldIndex) -> Self {
        let mut listed = Vec::new();
        let mut slot_of = FastMap::default();
        for (position, symbol) in space::complete(index.world).into_iter().enumerate() {
            let keys = SymbolKeys::new(index, &symbol);
            let next = slot_of.len();
            let slot = *slot_of
                .entry((keys.kind, keys.attr, keys.attr_plain))
                .or_insert(next);
            listed.push(Listed {
                position,
                symbol,
                keys,
                slot,
            });
        }
        CompleteSpace {
            len: listed.len(),
            listed,
            actions: Actions {
                start: 0,
                kinds: &[],
                targets: vec![],
                referents: vec![],
                relations: &[],
            },
            facts: Facts {
                starts: vec![],
                ids: vec![],
                properties: vec![],
            },
            slot_of,
        }
    }

    pub(super) fn new(index: &WorldIndex) -> Self {
        let world = index.world;
        let layout = space::layout(world);
        let mut listed = Vec::new();
        let mut position = 0;
        let mut list = |symbol: Symbol, position: usize| {
            listed.push(Listed {
                position,
                keys: SymbolKeys::new(index, &symbol),
                symbol,
                slot: 0,
            })
        };
        for s in layout.head {
            list(s, position);
            position += 1;
        }
        let actions = Actions {
            start: position,
            kinds: layout.actions,
            referents: layout
                .targets
                .iter()
                .map(|t| match t {
                    None => Referent::None,
                    Some(t) if *t == world.speaker => Referent::Speaker,
                    Some(t) => index.index(t).map_or(Referent::Unknown, Referent::Thing),
                })
                .collect(),
            targets: layout.targets,
            relations: layout.relations,
        };
        position += actions.kinds.len() * actions.targets.len() * actions.relations.len();
        for s in layout.ambiguous {
            list(s, position);
            position += 1;
        }
        let properties = layout.fact_properties;
        let mut starts = Vec::with_capacity(world.things.len());
        for location in layout.locations {
            starts.push(position);
            position += properties.len() * FACT_VALUES.len();
            if let Some(s) = location {
                list(s, position);
                position += 1;
            }
        }
        list(layout.role, position);
        position += 1;
        let mut space = CompleteSpace {
            listed,
            actions,
            facts: Facts {
                starts,
                ids: world.things.iter().map(|t| t.id.clone()).collect(),
                properties,
            },
            slot_of: FastMap::default(),
            len: position,
        };
        for i in 0..space.listed.len() {
            let keys = space.listed[i].keys.clone();
            space.listed[i].slot = space.slot(&keys);
        }
        space
    }

    /// Symbols of one kind and attribute share a slot for their shared logits.
    fn slot(&mut self, k: &SymbolKeys) -> usize {
        let next = self.slot_of.len();
        *self
            .slot_of
            .entry((k.kind, k.attr, k.attr_plain))
            .or_insert(next)
    }

    fn action(&self, a: usize, t: usize, r: usize) -> Symbol {
        Symbol::Action {
            action: self.actions.kinds[a],
            target: self.actions.targets[t].clone(),
            relation: self.actions.relations[r],
        }
    }

    fn action_position(&self, a: usize, t: usize, r: usize) -> usize {
        let (targets, relations) = (self.actions.targets.len(), self.actions.relations.len());
        self.actions.start + (a * targets + t) * relations + r
    }

    fn fact(&self, i: usize, p: usize, v: usize) -> Symbol {
        Symbol::Fact {
            object: self.facts.ids[i].clone(),
            property: self.facts.properties[p].to_string(),
            value: FACT_VALUES[v].to_string(),
        }
    }

    fn fact_position(&self, i: usize, p: usize, v: usize) -> usize {
        self.facts.starts[i] + p * FACT_VALUES.len() + v
    }

    /// Every symbol in `space::complete`'s order (for tests).
    #[cfg(test)]
    pub(super) fn symbols(&self) -> Vec<Symbol> {
        let mut all: Vec<(usize, Symbol)> = self
            .listed
            .iter()
            .map(|l| (l.position, l.symbol.clone()))
            .collect();
        for a in 0..self.actions.kinds.len() {
            for t in 0..self.actions.targets.len() {
                for r in 0..self.actions.relations.len() {
                    all.push((self.action_position(a, t, r), self.action(a, t, r)));
                }
            }
        }
        for i in 0..self.facts.ids.len() {
            for p in 0..self.facts.properties.len() {
                for v in 0..FACT_VALUES.len() {
                    all.push((self.fact_position(i, p, v), self.fact(i, p, v)));
                }
            }
        }
        all.sort_by_key(|(p, _)| *p);
        all.into_iter().map(|(_, s)| s).collect()
    }
}

impl Run<'_> {
    /// The DCG at one phrase: every symbol of the complete space.
    pub(super) fn weigh_complete(
        &mut self,
        view: &NodeView,
        space: &mut CompleteSpace,
    ) -> Decision {
        // `shared` grows as slots appear (see `shared_logit`); a new generation empties it.
        self.generation += 1;
        let mut decision = Decision::new();
        for l in &space.listed {
            let in_union = view.contains(&l.keys, &l.symbol);
            let logit = match signature(view, &l.keys, &l.symbol) {
                Some(sig) => self.shared_logit(view, (&l.symbol, &l.keys, l.slot), in_union, sig),
                None => self.logit(view, &l.keys, &l.symbol, in_union),
            };
            decision.add(l.position, &l.symbol, logit);
        }
        self.weigh_actions(view, space, &mut decision);
        self.weigh_facts(view, space, &mut decision);
        self.searched += space.len;
        decision
    }

    /// The logit of a symbol whose signature is `sig`, shared within the phrase.
    pub(super) fn shared_logit(
        &mut self,
        view: &NodeView,
        (s, k, slot): (&Symbol, &SymbolKeys, usize),
        in_union: bool,
        sig: u8,
    ) -> f64 {
        let at = (slot * 2 + usize::from(in_union)) * SIGNATURES + usize::from(sig);
        if at >= self.shared.len() {
            self.shared.resize(at + 1, (0, 0.0));
        }
        let (stamp, logit) = self.shared[at];
        if stamp == self.generation {
            return logit;
        }
        let logit = self.logit(view, k, s, in_union);
        self.shared[at] = (self.generation, logit);
        logit
    }

    /// Weighs a symbol the children expressed, on its own.
    fn weigh_expressed(
        &mut self,
        view: &NodeView,
        space: &mut CompleteSpace,
        (position, s): (usize, Symbol),
        decision: &mut Decision,
    ) {
        let k = SymbolKeys::new(self.index, &s);
        let slot = space.slot(&k);
        let logit = match signature(view, &k, &s) {
            Some(sig) => self.shared_logit(view, (&s, &k, slot), true, sig),
            None => self.logit(view, &k, &s, true),
        };
        decision.add(position, &s, logit);
    }

    fn weigh_actions(
        &mut self,
        view: &NodeView,
        space: &mut CompleteSpace,
        decision: &mut Decision,
    ) {
        let (kinds, targets, relations) = (
            space.actions.kinds.len(),
            space.actions.targets.len(),
            space.actions.relations.len(),
        );
        // Targets by (target fits, target given), relations by whether they fit.
        let target_class: Vec<usize> = (0..targets)
            .map(|t| {
                usize::from(features::target_fits(view, space.actions.referents[t]))
                    | usize::from(space.actions.targets[t].is_some()) << 1
            })
            .collect();
        let relation_fit: Vec<bool> = space
            .actions
            .relations
            .iter()
            .map(|&r| relation_fits(view, r))
            .collect();
        // What the children expressed, by (action, target, relation) index.
        let mut expressed: Vec<(usize, usize, usize)> = Vec::new();
        for s in &view.union {
            if let Symbol::Action {
                action,
                target,
                relation,
            } = s
                && let Some(a) = space.actions.kinds.iter().position(|k| k == action)
                && let Some(t) = space.actions.targets.iter().position(|x| x == target)
                && let Some(r) = space.actions.relations.iter().position(|x| x == relation)
            {
                expressed.push((a, t, r));
            }
        }
        for a in 0..kinds {
            let fits_action = action_fits(view, space.actions.kinds[a]);
            for class in 0..4 {
                let Some(t0) = target_class.iter().position(|&c| c == class) else {
                    continue;
                };
                for fits in [false, true] {
                    let Some(r0) = relation_fit.iter().position(|&f| f == fits) else {
                        continue;
                    };
                    let member =
                        |t: usize, r: usize| target_class[t] == class && relation_fit[r] == fits;
                    let total = target_class.iter().filter(|&&c| c == class).count()
                        * relation_fit.iter().filter(|&&f| f == fits).count();
                    let left_out = expressed
                        .iter()
                        .filter(|&&(x, t, r)| x == a && member(t, r))
                        .count();
                    if total == left_out {
                        continue;
                    }
                    let s = space.action(a, t0, r0);
                    let k = SymbolKeys::new(self.index, &s);
                    let slot = space.slot(&k);
                    let sig = u8::from(fits_action)
                        | u8::from(class & 1 == 1) << 1
                        | u8::from(fits) << 2
                        | u8::from(class & 2 == 2) << 3;
                    let logit = self.shared_logit(view, (&s, &k, slot), false, sig);
                    let members = (0..targets)
                        .flat_map(|t| (0..relations).map(move |r| (t, r)))
                        .filter(|&(t, r)| member(t, r) && !expressed.contains(&(a, t, r)));
                    let mut first = None;
                    let on = decision.add_many(total - left_out, logit);
                    for (t, r) in members {
                        first.get_or_insert((t, r));
                        if on {
                            decision.grounding.insert(space.action(a, t, r));
                        } else {
                            break;
                        }
                    }
                    if let Some((t, r)) = first {
                        decision.consider(space.action_position(a, t, r), logit, || {
                            space.action(a, t, r)
                        });
                    }
                }
            }
        }
        for (a, t, r) in expressed {
            let position = space.action_position(a, t, r);
            let s = space.action(a, t, r);
            self.weigh_expressed(view, space, (position, s), decision);
        }
    }

    fn weigh_facts(&mut self, view: &NodeView, space: &mut CompleteSpace, decision: &mut Decision) {
        let things = space.facts.ids.len();
        let subject: Vec<bool> = (0..things)
            .map(|i| subject_fits(view, Referent::Thing(i)))
            .collect();
        let mut expressed: Vec<(usize, usize, usize)> = Vec::new();
        for s in &view.union {
            if let Symbol::Fact {
                object,
                property,
                value,
            } = s
                && let Some(i) = space.facts.ids.iter().position(|x| x == object)
                && let Some(p) = space.facts.properties.iter().position(|x| x == property)
                && let Some(v) = FACT_VALUES.iter().position(|x| x == value)
            {
                expressed.push((i, p, v));
            }
        }
        for p in 0..space.facts.properties.len() {
            for v in 0..FACT_VALUES.len() {
                for about in [false, true] {
                    let Some(i0) = subject.iter().position(|&s| s == about) else {
                        continue;
                    };
                    let total = subject.iter().filter(|&&s| s == about).count();
                    let left_out = expressed
                        .iter()
                        .filter(|&&(i, q, w)| q == p && w == v && subject[i] == about)
                        .count();
                    if total == left_out {
                        continue;
                    }
                    let s = space.fact(i0, p, v);
                    let k = SymbolKeys::new(self.index, &s);
                    let slot = space.slot(&k);
                    let Some(sig) = signature(view, &k, &s) else {
                        continue;
                    };
                    let logit = self.shared_logit(view, (&s, &k, slot), false, sig);
                    let on = decision.add_many(total - left_out, logit);
                    let mut first = None;
                    for i in (0..things)
                        .filter(|&i| subject[i] == about && !expressed.contains(&(i, p, v)))
                    {
                        first.get_or_insert(i);
                        if on {
                            decision.grounding.insert(space.fact(i, p, v));
                        } else {
                            break;
                        }
                    }
                    if let Some(i) = first {
                        decision
                            .consider(space.fact_position(i, p, v), logit, || space.fact(i, p, v));
                    }
                }
            }
        }
        for (i, p, v) in expressed {
            let position = space.fact_position(i, p, v);
            let s = space.fact(i, p, v);
            self.weigh_expressed(view, space, (position, s), decision);
        }
    }
}
