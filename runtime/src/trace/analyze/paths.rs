//! Node paths as typed: normalising a query and resolving it to one node
//! of a trace's table (exact, suffix, subsequence, substring).

use super::*;

/// Normalises a node path as typed: `a>b [1] >  c` → `a > b[1] > c`;
/// `/` separates segments too (`approach/tag_approach`); a leading `...`
/// (written `... > x`) is dropped, it only says "suffix".
pub fn normalize_path(q: &str) -> String {
    let parts: Vec<String> = q
        .split(['>', '/'])
        .map(|p| p.split_whitespace().collect::<String>())
        .filter(|p| !p.is_empty())
        .collect();
    let parts: Vec<&str> = parts
        .iter()
        .map(String::as_str)
        .skip_while(|p| *p == "..." || *p == "…")
        .collect();
    parts.join(" > ")
}

/// Whether a typed segment names a path segment: equal, or equal once the
/// path segment's child index is dropped (`steps` names `steps[1]`).
pub(super) fn seg_matches(query: &str, seg: &str) -> bool {
    query == seg
        || (!query.ends_with(']')
            && seg
                .rfind('[')
                .is_some_and(|i| seg.ends_with(']') && &seg[..i] == query))
}

/// A segment that stands for an unnamed node (`sequence[1]`, `repeat`).
pub(super) fn is_positional(seg: &str) -> bool {
    let base = seg.split('[').next().unwrap_or(seg);
    crate::ir::is_control(base)
}

/// Whether the typed segments `q` occur in `path` in order, the last one
/// being the path's last segment (`approach > tag_approach` names
/// `main > ... > approach > fallback[0] > tag_approach`). `strict`: only
/// unnamed (positional) segments may lie between two matched ones, so the
/// query lists every named ancestor below its first segment.
pub(super) fn subsequence_matches(q: &[&str], path: &str, strict: bool) -> bool {
    let segs: Vec<&str> = path.split(" > ").collect();
    let (Some(ql), Some(pl)) = (q.last(), segs.last()) else {
        return false;
    };
    if !seg_matches(ql, pl) {
        return false;
    }
    // Match the ancestors right to left, from the segment before the last.
    let mut end = segs.len() - 1;
    for qs in q[..q.len() - 1].iter().rev() {
        let mut found = None;
        for k in (0..end).rev() {
            if seg_matches(qs, segs[k]) {
                found = Some(k);
                break;
            }
            if strict && !is_positional(segs[k]) {
                return false;
            }
        }
        match found {
            Some(k) => end = k,
            None => return false,
        }
    }
    true
}

/// Finds the one path `query` names among `paths`: an exact match, else the
/// only path ending with it at a ` > ` boundary, else the only path whose
/// segments contain the query's in order ending at the node itself (named
/// ancestors and subtrees are enough: `approach/tag_approach`; first with
/// only unnamed nodes between them, then with anything between), else the
/// only path that contains it as text. Returns the index into `paths`.
pub fn resolve_path(paths: &[&str], query: &str) -> Result<usize, LookupError> {
    let q = normalize_path(query);
    if q.is_empty() {
        return Err(LookupError::Unknown {
            query: query.to_string(),
            suggestions: Vec::new(),
        });
    }
    if let Some(i) = paths.iter().position(|p| *p == q) {
        return Ok(i);
    }
    let pick = |hits: Vec<usize>| -> Option<Result<usize, LookupError>> {
        // A subtree whose root has the tree's own name (`approach >
        // approach`) matches twice, on one line of descent: the root, the
        // named node, is meant (the subtree node itself is transparent).
        let nested = hits.windows(2).all(|w| {
            paths[w[1]].starts_with(paths[w[0]])
                && paths[w[1]][paths[w[0]].len()..].starts_with(" > ")
        });
        match hits.len() {
            0 => None,
            1 => Some(Ok(hits[0])),
            _ if nested => hits.last().map(|&i| Ok(i)),
            _ => Some(Err(LookupError::Ambiguous {
                query: query.to_string(),
                candidates: hits.iter().map(|&i| paths[i].to_string()).collect(),
            })),
        }
    };
    let tail = format!(" > {q}");
    let suffix: Vec<usize> = (0..paths.len())
        .filter(|&i| paths[i].ends_with(&tail))
        .collect();
    if let Some(r) = pick(suffix) {
        return r;
    }
    let q_segs: Vec<&str> = q.split(" > ").collect();
    for strict in [true, false] {
        let subseq: Vec<usize> = (0..paths.len())
            .filter(|&i| subsequence_matches(&q_segs, paths[i], strict))
            .collect();
        if let Some(r) = pick(subseq) {
            return r;
        }
    }
    let sub: Vec<usize> = (0..paths.len())
        .filter(|&i| paths[i].contains(q.as_str()))
        .collect();
    if let Some(r) = pick(sub) {
        return r;
    }
    Err(LookupError::Unknown {
        query: query.to_string(),
        suggestions: canopy_diag::near_paths(paths, &q),
    })
}

/// Finds a node of a trace by path (see [`resolve_path`]).
pub fn resolve_node(header: &Header, query: &str) -> Result<u32, LookupError> {
    let paths: Vec<&str> = header.nodes.iter().map(|n| n.path.as_str()).collect();
    resolve_path(&paths, query).map(|i| i as u32)
}

/// Children of each node, in id order.
pub fn children(header: &Header) -> Vec<Vec<u32>> {
    let mut ch = vec![Vec::new(); header.nodes.len()];
    for n in &header.nodes {
        if let Some(p) = n.parent {
            ch[p as usize].push(n.id);
        }
    }
    ch
}

/// The root's id.
pub fn root(header: &Header) -> u32 {
    header
        .nodes
        .iter()
        .find(|n| n.parent.is_none())
        .map(|n| n.id)
        .unwrap_or(0)
}

/// Node ids in depth-first order with their depth (root depth 0).
pub fn preorder(header: &Header) -> Vec<(u32, usize)> {
    let ch = children(header);
    let mut out = Vec::with_capacity(header.nodes.len());
    let mut stack = vec![(root(header), 0usize)];
    while let Some((id, d)) = stack.pop() {
        out.push((id, d));
        for &c in ch[id as usize].iter().rev() {
            stack.push((c, d + 1));
        }
    }
    out
}
