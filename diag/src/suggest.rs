//! "Did you mean" suggestions.

/// The candidate closest to `word`, when it is close enough to be a likely
/// misspelling: Damerau-Levenshtein distance at most one third of the
/// word's length (at least 1), or normalised similarity of 0.8 and up, or a
/// case-insensitive match. Ties go to the first candidate in order.
pub fn did_you_mean<'a, I, S>(word: &str, candidates: I) -> Option<String>
where
    I: IntoIterator<Item = S>,
    S: AsRef<str> + 'a,
{
    let lower = word.to_lowercase();
    let max_dist = (word.chars().count() / 3).max(1);
    let mut best: Option<(usize, String)> = None;
    for c in candidates {
        let c = c.as_ref();
        if c == word {
            continue;
        }
        let dist = if c.to_lowercase() == lower {
            0
        } else {
            strsim::damerau_levenshtein(word, c)
        };
        let close = dist <= max_dist || strsim::normalized_damerau_levenshtein(word, c) >= 0.8;
        if close && best.as_ref().is_none_or(|(d, _)| dist < *d) {
            best = Some((dist, c.to_string()));
        }
    }
    best.map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggests_close_words_only() {
        let kinds = [
            "sequence",
            "reactive_sequence",
            "fallback",
            "repeat",
            "retry",
        ];
        assert_eq!(did_you_mean("sequnce", kinds), Some("sequence".into()));
        assert_eq!(did_you_mean("Fallback", kinds), Some("fallback".into()));
        assert_eq!(did_you_mean("reapet", kinds), Some("repeat".into()));
        assert_eq!(
            did_you_mean("reactive_sequnce", kinds),
            Some("reactive_sequence".into())
        );
        assert_eq!(did_you_mean("banana", kinds), None);
        assert_eq!(did_you_mean("x", kinds), None);
        assert_eq!(did_you_mean("sequence", kinds), None);
    }
}
