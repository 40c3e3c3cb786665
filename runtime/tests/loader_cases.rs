//! Runs every case file in `tests/trees/`: each `valid-*.yaml` must load,
//! each `invalid-*.yaml` must fail with every line of its `.expected` file
//! appearing in the rendered diagnostics. Plus direct checks of the IR the
//! loader builds.

mod loader_support;

use canopy_runtime::ir::{ControlKind, NodeDef, NodeKind, OnFinish, PortBinding, Value};
use canopy_runtime::loader::{self, path};
use std::path::{Path, PathBuf};

fn cases_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/trees")
}

fn case_files(prefix: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(cases_dir())
        .expect("tests/trees exists")
        .map(|e| e.expect("dir entry").path())
        .filter(|p| {
            let n = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
            n.starts_with(prefix) && n.ends_with(".yaml")
        })
        .collect();
    v.sort();
    v
}

#[test]
fn valid_cases_load() {
    let reg = loader_support::registry();
    let files = case_files("valid-");
    assert!(files.len() >= 3, "valid cases missing");
    for f in files {
        if let Err(d) = loader::load_file(&f, &reg) {
            panic!(
                "{} should load:\n{}",
                f.display(),
                canopy_diag::render_all(&d)
            );
        }
    }
}

#[test]
fn invalid_cases_report_their_message() {
    let reg = loader_support::registry();
    let files = case_files("invalid-");
    assert!(files.len() >= 25, "invalid cases missing");
    let mut failures = Vec::new();
    for f in &files {
        let expected_path = f.with_extension("expected");
        let expected = std::fs::read_to_string(&expected_path)
            .unwrap_or_else(|_| panic!("{} has no .expected file", f.display()));
        let lines: Vec<&str> = expected.lines().filter(|l| !l.trim().is_empty()).collect();
        assert!(!lines.is_empty(), "{} is empty", expected_path.display());
        match loader::load_file(f, &reg) {
            Ok(_) => failures.push(format!("{} loaded but must fail", f.display())),
            Err(diags) => {
                assert!(!diags.is_empty());
                let text = canopy_diag::render_all(&diags);
                for l in lines {
                    if !text.contains(l.trim()) {
                        failures.push(format!(
                            "{}: missing `{}` in:\n{text}",
                            f.display(),
                            l.trim()
                        ));
                    }
                }
                // Every diagnostic is located.
                for d in &diags {
                    assert!(d.line >= 1 && d.col >= 1, "unlocated: {d}");
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

#[test]
fn diagnostics_are_deterministic() {
    let reg = loader_support::registry();
    let f = cases_dir().join("invalid-many-errors.yaml");
    let a = loader::load_file(&f, &reg).unwrap_err();
    let b = loader::load_file(&f, &reg).unwrap_err();
    assert_eq!(a, b);
    assert_eq!(a.len(), 4, "{}", canopy_diag::render_all(&a));
    let lines: Vec<usize> = a.iter().map(|d| d.line).collect();
    assert_eq!(lines, [5, 6, 7, 8]);
}

fn load(text: &str) -> canopy_runtime::ir::TreeSet {
    let reg = loader_support::registry();
    match loader::load_str(Path::new("mem.yaml"), text, &reg) {
        Ok(t) => t,
        Err(d) => panic!("{}", canopy_diag::render_all(&d)),
    }
}

fn leaf(
    n: &NodeDef,
) -> (
    &str,
    &std::collections::BTreeMap<String, Value>,
    &std::collections::BTreeMap<String, PortBinding>,
) {
    match &n.kind {
        NodeKind::Leaf {
            type_name,
            params,
            ports,
        } => (type_name, params, ports),
        k => panic!("expected a leaf, got {k:?}"),
    }
}

#[test]
fn defaults_are_filled_and_ports_bound() {
    let t = load(
        "trees:\n  main:\n    sequence:\n      - move_to: { goal: 2, speed: 1 }\n      - detect: { threshold: 0.5 }\n",
    );
    assert_eq!(t.main, "main");
    let root = &t.trees["main"].root;
    assert_eq!(root.kind, NodeKind::Control(ControlKind::Sequence));
    assert_eq!((root.loc.line, root.loc.col), (3, 5));
    let (ty, params, ports) = leaf(&root.children[0]);
    assert_eq!(ty, "move_to");
    assert_eq!(params["speed"], Value::Float(1.0));
    assert_eq!(params["mode"], Value::Str("fast".into()));
    assert_eq!(params["attempts"], Value::Int(3));
    assert_eq!(params["verbose"], Value::Bool(false));
    assert_eq!(ports["goal"], PortBinding::Literal(Value::Int(2)));
    assert!(!ports.contains_key("reached"));
    let (_, _, ports) = leaf(&root.children[1]);
    assert_eq!(ports["target"], PortBinding::Key("target".into()));
    assert_eq!(t.trees["main"].on_finish, OnFinish::End);
}

#[test]
fn subtree_remapping_and_paths() {
    let reg = loader_support::registry();
    let t = loader::load_file(&cases_dir().join("valid-subtree-remap.yaml"), &reg)
        .unwrap_or_else(|d| panic!("{}", canopy_diag::render_all(&d)));
    assert_eq!(t.main, "mission");
    let mission = &t.trees["mission"];
    assert_eq!(mission.on_finish, OnFinish::Restart);
    let seq = &mission.root;
    let first = &seq.children[0];
    match &first.kind {
        NodeKind::Control(ControlKind::Subtree { tree, remap }) => {
            assert_eq!(tree, "go");
            assert_eq!(remap["where"], PortBinding::Key("home".into()));
            assert_eq!(remap["fast"], PortBinding::Literal(Value::Float(2.0)));
        }
        k => panic!("{k:?}"),
    }
    assert_eq!(first.children.len(), 1);
    let go = &first.children[0];
    // {where} is remapped to the parent's {home}; {arrived} is shared.
    let (_, _, ports) = leaf(&go.children[0]);
    assert_eq!(ports["goal"], PortBinding::Key("home".into()));
    assert_eq!(ports["reached"], PortBinding::Key("arrived".into()));
    // Nested: speak's {msg} -> go's {where_name} -> not remapped by mission.
    let speak = &go.children[1].children[0];
    let (_, _, ports) = leaf(speak);
    assert_eq!(ports["message"], PortBinding::Key("where_name".into()));
    // A literal given through the remap reaches the input port.
    let (_, _, ports) = leaf(&go.children[2]);
    assert_eq!(ports["goal"], PortBinding::Literal(Value::Float(2.0)));
    // The second use has no remap: keys pass through unchanged.
    let go2 = &seq.children[1].children[0];
    let (_, _, ports) = leaf(&go2.children[0]);
    assert_eq!(ports["goal"], PortBinding::Key("where".into()));
    // Paths.
    let mut paths = Vec::new();
    path::walk("mission", seq, &mut |_, p| paths.push(p.to_string()));
    assert_eq!(paths[0], "mission > sequence");
    // An unnamed subtree is called by the tree it runs.
    assert_eq!(paths[1], "mission > sequence[0] > go");
    assert_eq!(paths[2], "mission > sequence[0] > go > sequence");
    assert_eq!(
        paths[3],
        "mission > sequence[0] > go > sequence[0] > move_to"
    );
    assert_eq!(
        paths[5],
        "mission > sequence[0] > go > sequence[1] > speak > say"
    );
    // Every tree of the file is in the set, expanded.
    assert_eq!(t.trees.len(), 3);
    assert_eq!(t.files.len(), 1);
}

#[test]
fn includes_are_read_once_and_listed() {
    let reg = loader_support::registry();
    let entry = cases_dir().join("valid-include.yaml");
    let t = loader::load_file(&entry, &reg)
        .unwrap_or_else(|d| panic!("{}", canopy_diag::render_all(&d)));
    assert_eq!(t.files[0], entry);
    assert_eq!(t.files.len(), 3);
    assert!(t.trees.contains_key("common_leaf"));
    let speak = &t.trees["main"].root.children[1].children[0];
    let (_, _, ports) = leaf(speak);
    assert_eq!(
        ports["message"],
        PortBinding::Literal(Value::Str("hello there".into()))
    );
    assert!(speak.loc.file.ends_with("lib/common.yaml"));
    assert_eq!(speak.loc.line, 9);
}

#[test]
fn named_nodes_and_long_form() {
    let t = load(
        "trees:\n  main:\n    reactive_fallback:\n      name: guard\n      children:\n        - ok: { name: first }\n        - wait: { seconds: 1, name: pause }\n",
    );
    let root = &t.trees["main"].root;
    assert_eq!(root.name.as_deref(), Some("guard"));
    let mut paths = Vec::new();
    path::walk("main", root, &mut |_, p| paths.push(p.to_string()));
    assert_eq!(
        paths,
        [
            "main > guard",
            "main > guard[0] > first",
            "main > guard[1] > pause"
        ]
    );
    assert_eq!(
        root.children[1].kind,
        NodeKind::Control(ControlKind::Wait { seconds: 1.0 })
    );
}

#[test]
fn parallel_defaults_and_decorator_params() {
    let t = load(
        "trees:\n  main:\n    parallel:\n      - retry: { attempts: 2, child: { ok: {} } }\n      - repeat: { child: { ok: {} } }\n      - timeout: { seconds: 0.5, child: { inverter: { ok: {} } } }\n",
    );
    let root = &t.trees["main"].root;
    assert_eq!(
        root.kind,
        NodeKind::Control(ControlKind::Parallel {
            success_threshold: 3,
            failure_threshold: 1
        })
    );
    assert_eq!(
        root.children[0].kind,
        NodeKind::Control(ControlKind::Retry { attempts: 2 })
    );
    assert_eq!(
        root.children[1].kind,
        NodeKind::Control(ControlKind::Repeat { count: None })
    );
    assert_eq!(
        root.children[2].children[0].kind,
        NodeKind::Control(ControlKind::Inverter)
    );
}

#[test]
fn subtree_expansion_is_bounded() {
    // Each level uses the next twice: 2^30 leaves if expanded naively.
    let mut text = String::from("trees:\n  main:\n    subtree: t0\n");
    for i in 0..30 {
        text.push_str(&format!(
            "  t{i}:\n    sequence: [subtree: t{n}, subtree: t{n}]\n",
            n = i + 1
        ));
    }
    text.push_str("  t30:\n    ok: {}\n");
    let reg = loader_support::registry();
    let d = loader::load_str(Path::new("wide.yaml"), &text, &reg).unwrap_err();
    let all = canopy_diag::render_all(&d);
    assert!(all.contains("expand to more than 100000 nodes"), "{all}");
    assert_eq!(d.len(), 1, "{all}");
}
