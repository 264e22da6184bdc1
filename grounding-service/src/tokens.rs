//! Normalisation: case and punctuation do not matter.

/// Lower-cased words, punctuation dropped (hyphens inside words kept).
pub fn tokenize(text: &str) -> Vec<String> {
    text.split(|c: char| c.is_whitespace() || (c.is_ascii_punctuation() && c != '-' && c != '\''))
        .map(|w| {
            w.trim_matches(|c: char| c == '-' || c == '\'')
                .to_lowercase()
        })
        .filter(|w| !w.is_empty())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::tokenize;

    #[test]
    fn case_and_punctuation_do_not_matter() {
        assert_eq!(
            tokenize("Drive to the CONE!"),
            ["drive", "to", "the", "cone"]
        );
        assert_eq!(
            tokenize("husky, go to waypoint alpha."),
            ["husky", "go", "to", "waypoint", "alpha"]
        );
        assert_eq!(tokenize("  gas-can  "), ["gas-can"]);
    }
}
