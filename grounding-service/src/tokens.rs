//! Normalisation: case and punctuation do not matter, contractions are spelt out ("don't" →
//! "do not", "where's" → "where is"), and numbers keep their decimal point ("2.5").

/// Lower-cased words, punctuation dropped (hyphens inside words and decimal points inside
/// numbers kept), contractions spelt out, a number glued to its unit split off ("5m").
pub fn tokenize(text: &str) -> Vec<String> {
    let lower = text.to_lowercase().replace(['\u{2019}', '\u{2018}'], "'");
    let mut out = Vec::new();
    for raw in lower.split(|c: char| c.is_whitespace()) {
        for piece in split_punctuation(raw) {
            expand(&piece, &mut out);
        }
    }
    out
}

/// Splits at punctuation other than a hyphen or apostrophe inside a word and a point
/// between digits.
fn split_punctuation(word: &str) -> Vec<String> {
    let chars: Vec<char> = word.chars().collect();
    let mut pieces = Vec::new();
    let mut current = String::new();
    for (k, &c) in chars.iter().enumerate() {
        let inside = |p: fn(char) -> bool| {
            k > 0 && k + 1 < chars.len() && p(chars[k - 1]) && p(chars[k + 1])
        };
        let keep = c.is_alphanumeric()
            || ((c == '-' || c == '\'') && inside(char::is_alphanumeric))
            || (c == '.' && inside(|d| d.is_ascii_digit()));
        if keep {
            current.push(c);
        } else if !current.is_empty() {
            pieces.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        pieces.push(current);
    }
    pieces
}

/// Spells out a contraction and splits a number from its unit, pushing the words.
fn expand(word: &str, out: &mut Vec<String>) {
    let whole: Option<&[&str]> = match word {
        "can't" | "cannot" => Some(&["can", "not"]),
        "won't" => Some(&["will", "not"]),
        "shan't" => Some(&["shall", "not"]),
        "ain't" => Some(&["is", "not"]),
        "let's" => Some(&["let", "us"]),
        _ => None,
    };
    if let Some(words) = whole {
        out.extend(words.iter().map(|w| w.to_string()));
        return;
    }
    for (suffix, tail) in [
        ("n't", "not"),
        ("'re", "are"),
        ("'m", "am"),
        ("'d", "would"),
        ("'ll", "will"),
        ("'ve", "have"),
        ("'s", "is"),
    ] {
        if let Some(stem) = word.strip_suffix(suffix)
            && !stem.is_empty()
        {
            out.push(stem.to_string());
            // "'s" after a noun is a possessive ("husky's"): the noun alone.
            let copula = matches!(
                stem,
                "it" | "that"
                    | "what"
                    | "where"
                    | "there"
                    | "here"
                    | "who"
                    | "how"
                    | "he"
                    | "she"
                    | "this"
            );
            if suffix != "'s" || copula {
                out.push(tail.to_string());
            }
            return;
        }
    }
    // "5m", "2.5m", "10ft": the number and its unit.
    let digits = word
        .char_indices()
        .take_while(|(_, c)| c.is_ascii_digit() || *c == '.')
        .last()
        .map_or(0, |(i, c)| i + c.len_utf8());
    if digits > 0 && digits < word.len() && word[digits..].chars().all(char::is_alphabetic) {
        out.push(word[..digits].to_string());
        out.push(word[digits..].to_string());
        return;
    }
    let trimmed = word.trim_matches(|c: char| c == '-' || c == '\'');
    if !trimmed.is_empty() {
        out.push(trimmed.to_string());
    }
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

    #[test]
    fn contractions_are_spelt_out() {
        assert_eq!(tokenize("don't go"), ["do", "not", "go"]);
        assert_eq!(tokenize("Don’t push it"), ["do", "not", "push", "it"]);
        assert_eq!(tokenize("that's enough"), ["that", "is", "enough"]);
        assert_eq!(
            tokenize("where's the cone?"),
            ["where", "is", "the", "cone"]
        );
        assert_eq!(
            tokenize("I'd like you to"),
            ["i", "would", "like", "you", "to"]
        );
        assert_eq!(tokenize("can't, won't"), ["can", "not", "will", "not"]);
        assert_eq!(tokenize("let's go"), ["let", "us", "go"]);
        assert_eq!(
            tokenize("the barrel isn't full"),
            ["the", "barrel", "is", "not", "full"]
        );
        assert_eq!(tokenize("husky's cone"), ["husky", "cone"]);
    }

    #[test]
    fn numbers_keep_their_point_and_lose_their_unit() {
        assert_eq!(
            tokenize("move forward 2.5 m."),
            ["move", "forward", "2.5", "m"]
        );
        assert_eq!(tokenize("back up 2m"), ["back", "up", "2", "m"]);
        assert_eq!(tokenize("go 10ft"), ["go", "10", "ft"]);
        assert_eq!(tokenize("at 3."), ["at", "3"]);
    }
}
