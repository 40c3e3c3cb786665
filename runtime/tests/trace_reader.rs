//! The trace reader on hand-made fixtures: good traces read whole, each
//! corrupt one fails with its own error on the right line.

use canopy_runtime::trace::reader::{TraceError, TraceErrorKind, TraceReader};
use canopy_runtime::trace::{EndStatus, TraceStatus};
use std::path::PathBuf;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/traces")
        .join(name)
}

/// Reads a whole trace, returning the number of ticks or the first error.
fn read_all(name: &str) -> Result<u64, TraceError> {
    let mut r = TraceReader::open(fixture(name))?;
    while r.next_tick()?.is_some() {}
    Ok(r.ticks_read())
}

fn err_of(name: &str) -> TraceError {
    match read_all(name) {
        Ok(n) => panic!("{name}: expected an error, read {n} ticks"),
        Err(e) => e,
    }
}

#[test]
fn good_trace_reads_whole() {
    let mut r = TraceReader::open(fixture("small.jsonl")).unwrap();
    assert_eq!(r.header().main, "main");
    assert_eq!(r.header().seed, 7);
    assert_eq!(r.header().nodes.len(), 5);
    assert_eq!(r.header().nodes[3].label(), "approach");
    assert_eq!(r.header().nodes[4].label(), "wait");
    assert_eq!(r.header().nodes[1].label(), "gate_open");
    let ticks: Vec<_> = r.by_ref().collect::<Result<_, _>>().unwrap();
    assert_eq!(ticks.len(), 7);
    assert_eq!(ticks[3].halted, vec![4]);
    assert_eq!(
        ticks[3].nodes,
        vec![(0, TraceStatus::Failure), (1, TraceStatus::Failure)]
    );
    assert_eq!(ticks[2].bb["tag_pose"], serde_json::json!([1.0, 2.0]));
    let end = r.end().unwrap();
    assert_eq!((end.tick, end.status), (6, EndStatus::Success));
    assert!(r.truncation().is_none());
}

#[test]
fn trace_without_end_record_reads_whole() {
    assert_eq!(read_all("small-prefix.jsonl").unwrap(), 5);
}

fn assert_at(name: &str, line: usize, check: impl Fn(&TraceErrorKind) -> bool) {
    let e = err_of(name);
    assert_eq!(e.line, Some(line), "{name}: {e}");
    assert!(check(&e.kind), "{name}: unexpected kind: {e}");
    let msg = e.to_string();
    let loc = format!("{name}:{line}: ");
    assert!(msg.contains(&loc), "{name}: message `{msg}` lacks `{loc}`");
}

/// [`assert_at`] for a bad record whose message mentions `needle`.
fn assert_bad_record_at(name: &str, line: usize, needle: &str) {
    assert_at(
        name,
        line,
        |k| matches!(k, TraceErrorKind::BadRecord(m) if m.contains(needle)),
    );
}

#[test]
fn truncated_last_line_is_reported_on_its_line() {
    assert_at("corrupt-truncated.jsonl", 6, |k| {
        matches!(k, TraceErrorKind::Truncated(_))
    });
    assert!(err_of("corrupt-truncated.jsonl").is_truncated());
}

#[test]
fn truncated_tail_can_be_skipped_keeping_complete_ticks() {
    let mut r = TraceReader::open(fixture("corrupt-truncated.jsonl"))
        .unwrap()
        .allow_truncated_tail(true);
    let mut n = 0;
    while let Some(t) = r.next_tick().unwrap() {
        assert_eq!(t.tick, n);
        n += 1;
    }
    assert_eq!(n, 4, "lines 2..=5 are complete ticks 0..=3");
    let t = r.truncation().expect("the cut line is kept");
    assert_eq!(t.line, Some(6));
}

#[test]
fn allowing_truncation_does_not_hide_corruption() {
    let mut r = TraceReader::open(fixture("corrupt-bad-json.jsonl"))
        .unwrap()
        .allow_truncated_tail(true);
    let e = loop {
        match r.next_tick() {
            Ok(Some(_)) => {}
            Ok(None) => panic!("corruption mid-file must not end the trace quietly"),
            Err(e) => break e,
        }
    };
    assert_eq!(e.line, Some(4));
}

#[test]
fn bad_json() {
    assert_at("corrupt-bad-json.jsonl", 4, |k| {
        matches!(k, TraceErrorKind::BadJson(_))
    });
}

#[test]
fn header_missing() {
    assert_at("corrupt-no-header.jsonl", 1, |k| {
        matches!(k, TraceErrorKind::HeaderMissing("tick"))
    });
}

#[test]
fn header_not_first() {
    assert_at("corrupt-header-not-first.jsonl", 1, |k| {
        matches!(k, TraceErrorKind::HeaderMissing("tick"))
    });
}

#[test]
fn unknown_node_ids() {
    assert_at("corrupt-unknown-node.jsonl", 4, |k| {
        matches!(
            k,
            TraceErrorKind::UnknownNode {
                id: 9,
                field: "nodes",
                count: 5
            }
        )
    });
    assert_at("corrupt-unknown-halted.jsonl", 5, |k| {
        matches!(
            k,
            TraceErrorKind::UnknownNode {
                id: 12,
                field: "halted",
                ..
            }
        )
    });
}

#[test]
fn ticks_and_times_must_advance() {
    assert_at("corrupt-tick-backwards.jsonl", 5, |k| {
        matches!(k, TraceErrorKind::NonMonotonicTick { prev: 2, got: 1 })
    });
    assert_at("corrupt-time-backwards.jsonl", 5, |k| {
        matches!(k, TraceErrorKind::NonMonotonicTime { .. })
    });
}

#[test]
fn wrong_record_type() {
    assert_bad_record_at("corrupt-wrong-type.jsonl", 3, "frame");
}

#[test]
fn record_after_end() {
    assert_at("corrupt-after-end.jsonl", 10, |k| {
        matches!(k, TraceErrorKind::AfterEnd)
    });
}

#[test]
fn bad_format_and_version() {
    assert_at(
        "corrupt-bad-format.jsonl",
        1,
        |k| matches!(k, TraceErrorKind::BadFormat(f) if f == "other-trace"),
    );
    assert_at("corrupt-bad-version.jsonl", 1, |k| {
        matches!(k, TraceErrorKind::UnsupportedVersion(9))
    });
}

#[test]
fn bad_records() {
    assert_bad_record_at("corrupt-missing-field.jsonl", 3, "bb");
    assert_bad_record_at("corrupt-bad-status.jsonl", 3, "X");
    assert_at("corrupt-blank-line.jsonl", 4, |k| {
        matches!(k, TraceErrorKind::EmptyLine)
    });
    assert_at(
        "corrupt-bad-parent.jsonl",
        1,
        |k| matches!(k, TraceErrorKind::BadNodeTable(m) if m.contains("unknown parent 44")),
    );
}

#[test]
fn empty_and_missing_files() {
    assert_at("corrupt-empty.jsonl", 1, |k| {
        matches!(k, TraceErrorKind::Empty)
    });
    let e = err_of("no-such-trace.jsonl");
    assert_eq!(e.line, None);
    assert!(matches!(e.kind, TraceErrorKind::Io(_)));
    assert!(e.to_string().contains("no-such-trace.jsonl"));
}

#[test]
fn records_round_trip_through_serde() {
    use canopy_runtime::trace::Record;
    let text = std::fs::read_to_string(fixture("small.jsonl")).unwrap();
    for line in text.lines() {
        let rec: Record = serde_json::from_str(line).unwrap();
        let back = serde_json::to_string(&rec).unwrap();
        let a: serde_json::Value = serde_json::from_str(line).unwrap();
        let b: serde_json::Value = serde_json::from_str(&back).unwrap();
        assert_eq!(a, b);
    }
}

#[test]
fn end_record_halts_must_be_known_nodes() {
    assert_at("corrupt-end-halted.jsonl", 7, |k| {
        matches!(
            k,
            TraceErrorKind::UnknownNode {
                id: 31,
                field: "halted",
                ..
            }
        )
    });
    assert_eq!(read_all("small-stopped.jsonl").unwrap(), 5);
}

mod fuzz {
    use super::fixture;
    use canopy_runtime::trace::analyze;
    use canopy_runtime::trace::reader::TraceReader;
    use proptest::prelude::*;

    /// Reads everything and runs every analysis; errors are fine, panics are not.
    fn exercise(bytes: &[u8]) {
        if let Ok(mut r) = TraceReader::new(bytes, "fuzz.jsonl") {
            while let Ok(Some(_)) = r.next_tick() {}
        }
        if let Ok(mut r) =
            TraceReader::new(bytes, "fuzz.jsonl").map(|r| r.allow_truncated_tail(true))
        {
            let _ = analyze::stats(&mut r, analyze::Window::all());
        }
        if let Ok(mut r) = TraceReader::new(bytes, "fuzz.jsonl") {
            let _ = analyze::snapshot(&mut r, analyze::Moment::Tick(3));
        }
        if let Ok(mut r) = TraceReader::new(bytes, "fuzz.jsonl") {
            let _ = analyze::transitions(&mut r, 0, analyze::Window::all(), None);
        }
        if let (Ok(mut a), Ok(mut b)) = (
            TraceReader::new(bytes, "a.jsonl"),
            TraceReader::new(
                &include_bytes!("../../tests/traces/small.jsonl")[..],
                "b.jsonl",
            ),
        ) {
            let _ = analyze::diff(&mut a, &mut b);
        }
    }

    /// A trace whose node table has `parents` (`None`: a root), and one
    /// tick visiting every node.
    fn table_trace(parents: &[Option<usize>]) -> String {
        let nodes: Vec<serde_json::Value> = parents
            .iter()
            .enumerate()
            .map(|(i, p)| {
                serde_json::json!({"id": i, "parent": p, "kind": "sequence", "leaf_type": null,
                    "name": null, "path": format!("n{i}"), "file": "t.yaml", "line": 1, "col": 1})
            })
            .collect();
        let h = serde_json::json!({"type": "header", "format": "canopy-trace", "version": 1,
            "main": "main", "nodes": nodes, "config": {}, "seed": 0, "rate_hz": 20.0});
        let visits: Vec<serde_json::Value> = (0..parents.len())
            .map(|i| serde_json::json!([i, "R"]))
            .collect();
        let t = serde_json::json!({"type": "tick", "tick": 0, "t": 0.0, "nodes": visits,
            "halted": [], "bb": {}});
        format!("{h}\n{t}\n")
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, rng_seed: proptest::test_runner::RngSeed::Fixed(9), ..ProptestConfig::default() })]

        /// Node tables of any shape (long chains, bushes, forests, cycles,
        /// forward parents): a table is accepted iff it is one tree, and
        /// what is accepted renders in space linear in the node count,
        /// whatever the depth.
        #[test]
        fn any_node_table_is_judged_and_rendered_linearly(
            n in 1usize..3000,
            chain in 0.0f64..1.0,
            picks in proptest::collection::vec((any::<u32>(), 0.0f64..1.0), 3000),
            roots in 0usize..3,
            cycle in any::<bool>(),
        ) {
            let mut parents: Vec<Option<usize>> = (0..n)
                .map(|i| match i {
                    0 => None,
                    // Mostly a chain (deep), else any earlier node (a bush).
                    _ if picks[i].1 < chain => Some(i - 1),
                    _ => Some(picks[i].0 as usize % i),
                })
                .collect();
            for r in 0..roots.min(n - 1) {
                parents[n - 1 - r] = None;
            }
            if cycle && n > 1 {
                parents[0] = Some(n - 1);
            }
            let is_tree = {
                let root_count = parents.iter().filter(|p| p.is_none()).count();
                // Built from earlier parents only, the table is a forest; the
                // cycle (when added) takes node 0's root away.
                root_count == 1
            };
            let text = table_trace(&parents);
            match TraceReader::new(text.as_bytes(), "table.jsonl") {
                Ok(mut r) => {
                    prop_assert!(is_tree, "accepted a table with {} roots", parents.iter().filter(|p| p.is_none()).count());
                    let snap = analyze::snapshot(&mut r, analyze::Moment::Last).unwrap();
                    let shown = analyze::render_snapshot(r.header(), &snap);
                    let bound = 2 * analyze::MAX_INDENT + 64;
                    prop_assert!(shown.len() <= (n + 2) * bound, "{} bytes for {n} nodes", shown.len());
                    prop_assert_eq!(shown.lines().count(), n + 2);
                }
                Err(e) => prop_assert!(!is_tree, "refused a tree: {e}"),
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 256, rng_seed: proptest::test_runner::RngSeed::Fixed(7), ..ProptestConfig::default() })]

        #[test]
        fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
            exercise(&bytes);
        }

        #[test]
        fn mutated_traces_never_panic(
            cut in 0usize..2000,
            flips in proptest::collection::vec((0usize..2000, any::<u8>()), 0..6),
        ) {
            let mut bytes = std::fs::read(fixture("small.jsonl")).unwrap();
            for (i, b) in flips {
                let n = bytes.len();
                bytes[i % n] = b;
            }
            let n = bytes.len();
            bytes.truncate(cut % (n + 1));
            exercise(&bytes);
        }
    }
}
