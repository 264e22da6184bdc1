//! Parse trees, printed in the bracketed style of the paper's Figure 4.

/// A node of a parse tree. Leaves carry the words they cover and the lexicon sense.
#[derive(Debug, Clone, PartialEq)]
pub struct ParseTree {
    pub label: String,
    pub children: Vec<ParseTree>,
    /// For leaves: the words and their sense.
    pub word: Option<(String, String)>,
    /// Word span `start..end` in the parsed words.
    pub span: (usize, usize),
    /// Log-weight of the derivation below this node.
    pub score: f64,
}

impl ParseTree {
    pub fn leaf(
        label: String,
        words: String,
        sense: String,
        span: (usize, usize),
        score: f64,
    ) -> Self {
        Self {
            label,
            children: Vec::new(),
            word: Some((words, sense)),
            span,
            score,
        }
    }

    pub fn node(label: String, children: Vec<ParseTree>, span: (usize, usize), score: f64) -> Self {
        Self {
            label,
            children,
            word: None,
            span,
            score,
        }
    }

    /// The tree with grammar plumbing removed: `_` helpers spliced into their parents, unary
    /// chains collapsed to their lowest node, `ROOT` dropped.
    pub fn simplified(&self) -> ParseTree {
        if self.word.is_none() && self.children.len() == 1 && !self.children[0].is_leaf() {
            return self.children[0].simplified();
        }
        if self.word.is_none()
            && self.children.len() == 1
            && self.children[0].is_leaf()
            && (self.label.starts_with('_') || self.label == "ROOT")
        {
            return self.children[0].clone();
        }
        let mut children = Vec::new();
        for c in &self.children {
            let c = c.simplified();
            if c.label.starts_with('_') {
                children.extend(c.children);
            } else {
                children.push(c);
            }
        }
        ParseTree {
            children,
            ..self.clone()
        }
    }

    pub fn is_leaf(&self) -> bool {
        self.word.is_some()
    }

    /// Leaves in order.
    pub fn leaves(&self) -> Vec<&ParseTree> {
        if self.is_leaf() {
            return vec![self];
        }
        self.children.iter().flat_map(|c| c.leaves()).collect()
    }

    /// Bracketed form of the simplified tree: `(VP (VB drive) (PP (TO to) (NP (DT the) (NN cone))))`.
    /// Words, not their senses: two parses that differ only in the senses they read words in
    /// ("box": a box or a crate) print the same.
    pub fn bracketed(&self) -> String {
        let t = self.simplified();
        let mut out = String::new();
        t.write(&mut out);
        out
    }

    fn write(&self, out: &mut String) {
        out.push('(');
        out.push_str(&self.label);
        if let Some((words, _)) = &self.word {
            out.push(' ');
            out.push_str(words);
        }
        for c in &self.children {
            out.push(' ');
            c.write(out);
        }
        out.push(')');
    }
}
