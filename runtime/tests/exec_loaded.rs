//! The executor on trees read by the real loader: subtree port remapping,
//! source locations in the trace header, on_finish.

mod exec_common;

use std::path::Path;

use canopy_runtime::loader::load_str;
use canopy_runtime::trace::writer::{JsonlWriter, SharedBuffer};
use canopy_runtime::trace::{Record, TraceStatus};
use canopy_runtime::{Status, TickOutcome, TraceMeta, Tree};
use exec_common::*;

const TREE: &str = r#"trees:
  main:
    on_finish: end
    root:
      sequence:
        - writer: { value: 42, out: "{goal}" }
        - subtree:
            tree: use_target
            ports: { target: "{goal}" }
        - subtree:
            tree: use_target
            ports: { target: 7 }
  use_target:
    sequence:
      - mock: { name: Work, script: "R,S" }
      - reader: { in: "{target}" }
"#;

#[test]
fn loaded_tree_runs_with_remapped_ports_and_source_locations() {
    let reg = registry();
    let set = load_str(Path::new("trees/remap.yaml"), TREE, &reg)
        .unwrap_or_else(|d| panic!("load failed: {d:?}"));
    let mut tree = Tree::build(&set, &reg).unwrap();
    let buf = SharedBuffer::new();
    tree.set_trace(
        Box::new(JsonlWriter::new(buf.clone())),
        &TraceMeta {
            config: serde_json::json!({"tree": "trees/remap.yaml"}),
            seed: 1,
            rate_hz: 20.0,
        },
    )
    .unwrap();
    let mut env = Env::default();
    let mut k = 0;
    let outcome = loop {
        let o = tree.tick(&mut env, k as f64 * 0.05).unwrap();
        k += 1;
        if o != TickOutcome::Running || k > 20 {
            break o;
        }
    };
    assert_eq!(outcome, TickOutcome::Finished(Status::Success));
    // Tick 0: the first Work starts; tick 1: it finishes and the second
    // starts; tick 2: the second finishes.
    assert_eq!(k, 3);
    // The first expansion reads the parent's `goal`, the second the literal.
    let seen: Vec<_> = env.seen.iter().map(|(_, v)| *v).collect();
    assert_eq!(seen, vec![Some(42), Some(7)]);

    let text = buf.text();
    let Ok(Record::Header(h)) = serde_json::from_str::<Record>(text.lines().next().unwrap()) else {
        panic!("no header")
    };
    let work: Vec<_> = h
        .nodes
        .iter()
        .filter(|n| n.name.as_deref() == Some("Work") || n.leaf_type.as_deref() == Some("mock"))
        .collect();
    assert_eq!(work.len(), 2, "the subtree is expanded twice");
    assert!(work[0]
        .path
        .starts_with("main > sequence[1] > use_target > "));
    assert!(work[1]
        .path
        .starts_with("main > sequence[2] > use_target > "));
    assert!(h.nodes.iter().all(|n| n.file == "trees/remap.yaml"));
    // The mock leaf is written on line 15 of the file, in both expansions.
    assert_eq!((work[0].line, work[1].line), (15, 15));
    let writer = h
        .nodes
        .iter()
        .find(|n| n.leaf_type.as_deref() == Some("writer"))
        .unwrap();
    assert_eq!(writer.line, 6);
    // The last tick shows the root succeeding.
    let last_tick = text
        .lines()
        .rev()
        .find_map(|l| match serde_json::from_str::<Record>(l) {
            Ok(Record::Tick(t)) => Some(t),
            _ => None,
        })
        .unwrap();
    assert_eq!(last_tick.nodes[0], (0, TraceStatus::Success));
}
