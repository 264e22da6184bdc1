//! The grammar data file (`data/grammar.cfg`): production rules with one or two symbols on the
//! right and an optional log-weight.

use std::collections::HashMap;

/// The grammar shipped with the service.
pub const DEFAULT_GRAMMAR: &str = include_str!("../../data/grammar.cfg");

/// Index of a symbol in the grammar's symbol table.
pub type Sym = usize;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("grammar {file}:{line}: {message}")]
pub struct GrammarError {
    pub file: String,
    pub line: usize,
    pub message: String,
}

/// The line after which rules are for reading only (see [`Grammar::spoken`]).
pub const READING_ONLY: &str = "%reading-only";

#[derive(Debug, Clone)]
pub struct Grammar {
    symbols: Vec<String>,
    index: HashMap<String, Sym>,
    /// `lhs -> child`, weight.
    pub unary: Vec<(Sym, Sym, f64)>,
    /// `lhs -> left right`, weight.
    pub binary: Vec<(Sym, Sym, Sym, f64)>,
    pub root: Sym,
    /// How many of `unary` and `binary` come before the `%reading-only` line: the rules the
    /// robot's own phrases are generated from. The ones after it are read, never said.
    pub spoken: (usize, usize),
}

impl Grammar {
    /// Parses rules; `preterminals` are the lexicon's tags, which need no rule of their own.
    pub fn parse<'a>(
        file: &str,
        text: &str,
        preterminals: impl IntoIterator<Item = &'a str>,
    ) -> Result<Grammar, GrammarError> {
        let mut g = Grammar {
            symbols: Vec::new(),
            index: HashMap::new(),
            unary: Vec::new(),
            binary: Vec::new(),
            root: 0,
            spoken: (usize::MAX, usize::MAX),
        };
        let err = |line: usize, message: String| GrammarError {
            file: file.into(),
            line,
            message,
        };
        let mut used: Vec<(String, usize)> = Vec::new();
        let mut defined: Vec<String> = preterminals.into_iter().map(str::to_string).collect();
        for tag in &defined {
            g.intern(tag);
        }
        for (n, raw) in text.lines().enumerate() {
            let line = n + 1;
            let content = raw.split('#').next().unwrap_or("").trim();
            if content.is_empty() {
                continue;
            }
            if content == READING_ONLY {
                g.spoken = (g.unary.len(), g.binary.len());
                continue;
            }
            let (lhs, rhs) = content.split_once("->").ok_or_else(|| {
                err(
                    line,
                    format!("expected `LHS -> RHS [weight]`, got {content:?}"),
                )
            })?;
            let lhs = lhs.trim();
            if lhs.is_empty() || lhs.contains(char::is_whitespace) {
                return Err(err(line, format!("bad left-hand side {lhs:?}")));
            }
            let mut parts: Vec<&str> = rhs.split_whitespace().collect();
            let weight = match parts.last().map(|p| p.parse::<f64>()) {
                Some(Ok(w)) => {
                    parts.pop();
                    w
                }
                _ => 0.0,
            };
            if !weight.is_finite() || weight > 0.0 {
                return Err(err(
                    line,
                    "a weight is a log-probability: finite and ≤ 0".into(),
                ));
            }
            let l = g.intern(lhs);
            defined.push(lhs.to_string());
            match parts.as_slice() {
                [a] => {
                    let a = g.intern(a);
                    g.unary.push((l, a, weight));
                }
                [a, b] => {
                    let (a, b) = (g.intern(a), g.intern(b));
                    g.binary.push((l, a, b, weight));
                }
                _ => {
                    return Err(err(
                        line,
                        format!("one or two symbols on the right, got {}", parts.len()),
                    ));
                }
            }
            for p in parts {
                used.push((p.to_string(), line));
            }
        }
        for (sym, line) in used {
            if !defined.contains(&sym) {
                return Err(err(
                    line,
                    format!("{sym} is neither a rule's left-hand side nor a lexicon tag"),
                ));
            }
        }
        g.root = *g
            .index
            .get("ROOT")
            .ok_or_else(|| err(0, "no ROOT rule".into()))?;
        Ok(g)
    }

    fn intern(&mut self, name: &str) -> Sym {
        if let Some(&s) = self.index.get(name) {
            return s;
        }
        self.symbols.push(name.to_string());
        self.index.insert(name.to_string(), self.symbols.len() - 1);
        self.symbols.len() - 1
    }

    /// The symbol for `name`, if any rule mentions it.
    pub fn symbol(&self, name: &str) -> Option<Sym> {
        self.index.get(name).copied()
    }

    pub fn name(&self, sym: Sym) -> &str {
        &self.symbols[sym]
    }

    pub fn len(&self) -> usize {
        self.symbols.len()
    }

    pub fn is_empty(&self) -> bool {
        self.symbols.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rules_weights_and_errors() {
        let g = Grammar::parse(
            "g",
            "ROOT -> VP\nVP -> VB PP -0.5 # comment\nPP -> TO NP\nNP -> NN\n",
            ["VB", "TO", "NN"],
        )
        .expect("valid");
        assert_eq!(g.unary.len(), 2);
        assert_eq!(g.binary.len(), 2);
        assert_eq!(g.binary[0].3, -0.5);
        let e = Grammar::parse("g", "ROOT -> VP\nVP -> VB XX\n", ["VB"]).expect_err("XX undefined");
        assert_eq!(e.line, 2);
        assert!(e.message.contains("XX"));
        assert!(Grammar::parse("g", "ROOT -> A B C\n", ["A", "B", "C"]).is_err());
        assert!(
            Grammar::parse("g", "VP -> VB\n", ["VB"]).is_err(),
            "no ROOT"
        );
    }
}
