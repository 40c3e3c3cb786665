//! Checking a run against the scenario: which substitutions matched, the
//! planned path checks, the initial blackboard, the expectations.

use super::*;

/// Every substitution must replace something; a path names one leaf.
pub(super) fn check_hits<C>(
    scenario: &Scenario,
    tree: &Tree<C>,
    registry: &Registry<C>,
    hits: &[Vec<String>],
    diags: &mut Vec<Diagnostic>,
) {
    let leaf_paths: Vec<&str> = tree
        .nodes()
        .iter()
        .filter(|n| n.leaf_type.is_some())
        .map(|n| n.path.as_str())
        .collect();
    for (s, hit) in scenario.substitute.iter().zip(hits) {
        match &s.matcher {
            Matcher::Path(p) if hit.is_empty() => {
                let mut d = scenario.diag(
                    s.match_span,
                    format!("no leaf of tree `{}` has the path `{p}`", tree.name()),
                );
                // A control node there? Say so: only leaves can be scripted.
                if let Some(n) = tree.nodes().iter().find(|n| path_matches(p, &n.path)) {
                    d = d.note(format!(
                        "`{}` is a `{}` node; only registered leaves can be substituted",
                        n.path, n.kind
                    ));
                } else {
                    let sugg = canopy_diag::near_paths(&leaf_paths, p);
                    d = d.suggest(sugg.into_iter().next());
                }
                diags.push(d);
            }
            Matcher::Path(p) if hit.len() > 1 => diags.push(
                scenario
                    .diag(
                        s.match_span,
                        format!(
                            "the path `{p}` matches {} leaves; write more of it",
                            hit.len()
                        ),
                    )
                    .note(format!("matches: {}", quoted_list(hit))),
            ),
            Matcher::Leaf(t) if hit.is_empty() => {
                let used: Vec<&str> = tree
                    .nodes()
                    .iter()
                    .filter_map(|n| n.leaf_type.as_deref())
                    .collect();
                let mut d = scenario.diag(
                    s.match_span,
                    format!("tree `{}` has no leaf of type `{t}`", tree.name()),
                );
                d = d.suggest(did_you_mean(t, used.iter().copied()));
                diags.push(d);
            }
            _ => {}
        }
        // A write names a port of the leaf or an existing blackboard entry.
        let ports: Vec<&str> = hit
            .iter()
            .filter_map(|p| tree.node_by_path(p)?.leaf_type.as_deref())
            .filter_map(|t| registry.spec(t))
            .flat_map(|spec| spec.ports.iter().map(|p| p.name))
            .collect();
        for (k, v) in &s.writes {
            let keys = tree.blackboard().keys();
            match keys.iter().position(|x| *x == k.value) {
                Some(i) => {
                    let ty = tree.blackboard().types()[i];
                    if !ports.contains(&k.value.as_str()) && convert(&ty, v).is_none() {
                        diags.push(scenario.diag(
                            k.span,
                            format!(
                                "blackboard entry `{}` has type {}; {} does not convert to it",
                                k.value,
                                ty.name,
                                show(v)
                            ),
                        ));
                    }
                }
                None if ports.contains(&k.value.as_str()) || hit.is_empty() => {}
                None => diags.push(
                    scenario
                        .diag(
                            k.span,
                            format!(
                                "`{}` is neither a port of the leaf nor a blackboard entry",
                                k.value
                            ),
                        )
                        .suggest(did_you_mean(
                            &k.value,
                            ports.iter().copied().chain(keys.iter().map(String::as_str)),
                        )),
                ),
            }
        }
    }
}

/// An expectation with its node resolved.
pub(super) enum Planned {
    Status(FinalStatus, Span),
    Reached(u32, Span),
    NotReached(u32, Span),
    Halted(u32, Span),
    NotHalted(u32, Span),
    TicksAtMost(u64, Span),
    TicksAtLeast(u64, Span),
    Bb(String, serde_json::Value, Span),
}

pub(super) fn plan_checks<C>(
    scenario: &Scenario,
    tree: &Tree<C>,
    diags: &mut Vec<Diagnostic>,
) -> Vec<Planned> {
    let paths: Vec<&str> = tree.nodes().iter().map(|n| n.path.as_str()).collect();
    let e = &scenario.expect;
    let mut out = Vec::with_capacity(e.count());
    if let Some(s) = &e.status {
        out.push(Planned::Status(s.value, s.span));
    }
    let mut resolve =
        |q: &Spanned<String>, mk: fn(u32, Span) -> Planned, out: &mut Vec<Planned>| {
            match resolve_path(&paths, &q.value) {
                Ok(i) => out.push(mk(i as u32, q.span)),
                Err(LookupError::Unknown { suggestions, .. }) => {
                    let mut d = scenario.diag(
                        q.span,
                        format!("no node of tree `{}` matches `{}`", tree.name(), q.value),
                    );
                    d = d.suggest(suggestions.into_iter().next());
                    diags.push(d);
                }
                Err(LookupError::Ambiguous { candidates, .. }) => diags.push(
                    scenario
                        .diag(
                            q.span,
                            format!(
                                "`{}` matches {} nodes; write more of the path",
                                q.value,
                                candidates.len()
                            ),
                        )
                        .note(format!("matches: {}", quoted_list(&candidates))),
                ),
            }
        };
    for q in &e.reached {
        resolve(q, Planned::Reached, &mut out);
    }
    for q in &e.not_reached {
        resolve(q, Planned::NotReached, &mut out);
    }
    for q in &e.halted {
        resolve(q, Planned::Halted, &mut out);
    }
    for q in &e.not_halted {
        resolve(q, Planned::NotHalted, &mut out);
    }
    if let Some(n) = &e.ticks_at_most {
        out.push(Planned::TicksAtMost(n.value, n.span));
    }
    if let Some(n) = &e.ticks_at_least {
        out.push(Planned::TicksAtLeast(n.value, n.span));
    }
    let keys = tree.blackboard().keys();
    for (k, v) in &e.blackboard {
        if keys.contains(&k.value) {
            out.push(Planned::Bb(k.value.clone(), v.clone(), k.span));
        } else {
            diags.push(
                scenario
                    .diag(
                        k.span,
                        format!(
                            "tree `{}` has no blackboard entry `{}`",
                            tree.name(),
                            k.value
                        ),
                    )
                    .suggest(did_you_mean(&k.value, keys.iter().map(String::as_str))),
            );
        }
    }
    out
}

pub(super) fn init_blackboard<C>(
    scenario: &Scenario,
    tree: &mut Tree<C>,
    diags: &mut Vec<Diagnostic>,
) {
    for (k, v) in &scenario.blackboard {
        let bb = tree.blackboard_mut();
        let Some(i) = bb.keys().iter().position(|x| *x == k.value) else {
            let keys: Vec<String> = bb.keys().to_vec();
            diags.push(
                scenario
                    .diag(
                        k.span,
                        format!("the tree has no blackboard entry `{}`", k.value),
                    )
                    .suggest(did_you_mean(&k.value, keys.iter().map(String::as_str)))
                    .note(if keys.is_empty() {
                        "the tree declares no blackboard entries".to_string()
                    } else {
                        format!("entries: {}", quoted_list(&keys))
                    }),
            );
            continue;
        };
        let ty = bb.types()[i];
        if !write_literal(bb, i as u32, &ty, v) {
            let why = if ty.from_literal.is_none() {
                format!("type {} has no literal form", ty.name)
            } else {
                format!("{} does not convert to {}", show(v), ty.name)
            };
            diags.push(scenario.diag(k.span, format!("blackboard entry `{}`: {why}", k.value)));
        }
    }
}

pub(super) fn evaluate<C>(
    scenario: &Scenario,
    tree: &Tree<C>,
    plan: &[Planned],
    seen: &Observed,
    status: FinalStatus,
) -> Vec<Check> {
    let at = |span: Span| {
        let (l, c) = scenario.source.line_col(span.start);
        format!("{}:{l}:{c}", scenario.path().display())
    };
    let path = |id: u32| tree.nodes()[id as usize].path.clone();
    // `what` node `id` was (`reached`, `not halted`): `counts[id]` above
    // zero, or zero when not `wanted`.
    let visits = |what: &str, verb: &str, counts: &[u64], id: u32, wanted: bool, span: Span| {
        let n = counts.get(id as usize).copied().unwrap_or(0);
        Check {
            what: format!("{what} {}", path(id)),
            passed: (n > 0) == wanted,
            detail: times(verb, n),
            at: at(span),
        }
    };
    plan.iter()
        .map(|p| match p {
            Planned::Status(want, span) => Check {
                what: format!("status is {}", want.word()),
                passed: *want == status,
                detail: format!("root {} after {} ticks", status.word(), seen.ticks),
                at: at(*span),
            },
            Planned::Reached(id, span) => {
                visits("reached", "ticked", &seen.visits, *id, true, *span)
            }
            Planned::NotReached(id, span) => {
                visits("not reached", "ticked", &seen.visits, *id, false, *span)
            }
            Planned::Halted(id, span) => visits("halted", "halted", &seen.halts, *id, true, *span),
            Planned::NotHalted(id, span) => {
                visits("not halted", "halted", &seen.halts, *id, false, *span)
            }
            Planned::TicksAtMost(n, span) => Check {
                what: format!("ticks at most {n}"),
                passed: seen.ticks <= *n,
                detail: format!("{} ticks", seen.ticks),
                at: at(*span),
            },
            Planned::TicksAtLeast(n, span) => Check {
                what: format!("ticks at least {n}"),
                passed: seen.ticks >= *n,
                detail: format!("{} ticks", seen.ticks),
                at: at(*span),
            },
            Planned::Bb(k, want, span) => {
                let got = seen.bb.get(k);
                Check {
                    what: format!("blackboard {k} = {want}"),
                    passed: got.is_some_and(|g| json_eq(g, want)),
                    detail: match got {
                        Some(g) => format!("was {g}"),
                        None => "never written".to_string(),
                    },
                    at: at(*span),
                }
            }
        })
        .collect()
}

pub(super) fn times(verb: &str, n: u64) -> String {
    match n {
        0 => format!("never {verb}"),
        1 => format!("{verb} once"),
        n => format!("{verb} {n} times"),
    }
}

/// JSON equality where numbers compare by value (`1` equals `1.0`).
pub(super) fn json_eq(a: &serde_json::Value, b: &serde_json::Value) -> bool {
    use serde_json::Value as J;
    match (a, b) {
        (J::Number(x), J::Number(y)) => x.as_f64() == y.as_f64(),
        (J::Array(x), J::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(p, q)| json_eq(p, q))
        }
        (J::Object(x), J::Object(y)) => {
            x.len() == y.len()
                && x.iter()
                    .all(|(k, v)| y.get(k).is_some_and(|w| json_eq(v, w)))
        }
        _ => a == b,
    }
}
