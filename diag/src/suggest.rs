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

/// Up to three node paths close to `query` (paths are segments joined by
/// ` > `), best first: whole paths by edit distance, and paths whose last
/// segments (as many as the query has) are close to it. For a query that
/// names a node of a tree or a trace, where [`did_you_mean`]'s one word
/// would miss a path that ends right.
pub fn near_paths(paths: &[&str], query: &str) -> Vec<String> {
    let q_segs = query.split(" > ").count();
    let mut scored: Vec<(f64, &str)> = paths
        .iter()
        .map(|p| {
            let whole = strsim::normalized_levenshtein(p, query);
            let segs: Vec<&str> = p.split(" > ").collect();
            let tail = segs[segs.len().saturating_sub(q_segs)..].join(" > ");
            let part = strsim::normalized_levenshtein(&tail, query);
            (whole.max(part), *p)
        })
        .filter(|(s, _)| *s >= 0.75)
        .collect();
    scored.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(b.1)));
    scored
        .into_iter()
        .take(3)
        .map(|(_, p)| p.to_string())
        .collect()
}

/// The suggestions as a clause to end a one-line message: empty for none,
/// `` ; did you mean `x`? `` for one, else a list of them, one a line.
pub fn did_you_mean_clause<S: AsRef<str>>(suggestions: &[S]) -> String {
    match suggestions {
        [] => String::new(),
        [one] => format!("; did you mean `{}`?", one.as_ref()),
        many => format!(
            "; did you mean one of:\n{}",
            many.iter()
                .map(|c| format!("  {}", c.as_ref()))
                .collect::<Vec<_>>()
                .join("\n")
        ),
    }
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

    #[test]
    fn paths_close_by_their_tail() {
        let paths = ["main > fetch > grasp", "main > fetch > place", "main > go"];
        assert_eq!(near_paths(&paths, "grap"), vec!["main > fetch > grasp"]);
        assert_eq!(
            near_paths(&paths, "fetch > grasp")[0],
            "main > fetch > grasp"
        );
        assert!(near_paths(&paths, "zzz").is_empty());
    }

    #[test]
    fn clauses() {
        assert_eq!(did_you_mean_clause::<&str>(&[]), "");
        assert_eq!(did_you_mean_clause(&["a"]), "; did you mean `a`?");
        assert_eq!(
            did_you_mean_clause(&["a", "b"]),
            "; did you mean one of:\n  a\n  b"
        );
    }
}
