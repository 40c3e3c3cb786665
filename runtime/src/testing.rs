//! Builders for tests and benchmarks: trees written as IR (no loader,
//! no file) and test leaf specs. The runtime's own tests, its benchmark and
//! other crates' tests build their mock registries from these instead of
//! each keeping a copy.
//!
//! Hidden from the docs and outside the semver promise: it is test
//! scaffolding, compiled always because it is a few small functions with
//! no dependencies (a cargo feature would need a self dev-dependency in
//! every crate that tests with it) and nothing on the tick path uses it.

use crate::ir::{
    ControlKind, NodeDef, NodeKind, OnFinish, PortBinding, SourceLoc, TreeDef, TreeSet, Value,
};
use crate::leaf::{BuildError, Leaf, LeafConfig};
use crate::registry::{Factory, LeafCategory, NodeSpec, ParamSpec, ParamType, PortSpec, Registry};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

/// The place every built node claims to come from.
pub fn loc() -> SourceLoc {
    SourceLoc {
        file: Arc::new(PathBuf::from("trees/test.yaml")),
        line: 1,
        col: 1,
    }
}

/// A control node over `children`.
pub fn control(kind: ControlKind, children: Vec<NodeDef>) -> NodeDef {
    NodeDef {
        kind: NodeKind::Control(kind),
        name: None,
        children,
        loc: loc(),
    }
}

/// A leaf of type `type_name` with these parameters and port bindings.
pub fn leaf(type_name: &str, params: &[(&str, Value)], ports: &[(&str, PortBinding)]) -> NodeDef {
    fn owned<V: Clone>(entries: &[(&str, V)]) -> BTreeMap<String, V> {
        entries
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect()
    }
    NodeDef {
        kind: NodeKind::Leaf {
            type_name: type_name.to_string(),
            params: owned(params),
            ports: owned(ports),
        },
        name: None,
        children: vec![],
        loc: loc(),
    }
}

/// `n` with a `name:`.
pub fn named(mut n: NodeDef, name: &str) -> NodeDef {
    n.name = Some(name.to_string());
    n
}

/// A set of one tree, `main`, over `root`.
pub fn tree_set(root: NodeDef, on_finish: OnFinish) -> TreeSet {
    let mut trees = BTreeMap::new();
    trees.insert(
        "main".to_string(),
        TreeDef {
            name: "main".into(),
            root,
            on_finish,
            loc: loc(),
        },
    );
    TreeSet {
        trees,
        main: "main".into(),
        files: vec![],
        digest: None,
    }
}

/// A test leaf's spec (documented as such).
pub fn spec(
    type_name: &'static str,
    category: LeafCategory,
    params: Vec<ParamSpec>,
    ports: Vec<PortSpec>,
) -> NodeSpec {
    NodeSpec {
        type_name,
        category,
        doc: "test leaf",
        params,
        ports,
    }
}

/// A boxed factory from a closure (names the type the registry wants).
pub fn factory<C, F>(f: F) -> Factory<C>
where
    F: Fn(&LeafConfig) -> Result<Box<dyn Leaf<C>>, BuildError> + Send + Sync + 'static,
{
    Box::new(f)
}

/// A required string parameter of a test leaf.
pub fn str_param(name: &'static str) -> ParamSpec {
    ParamSpec {
        name,
        ty: ParamType::Str { choices: None },
        default: None,
        doc: "test parameter",
    }
}

/// Registers `type_name`, a condition with one string parameter, `flag`,
/// whose leaf `make` builds from that parameter's value.
pub fn register_flag_condition<C, L>(
    reg: &mut Registry<C>,
    type_name: &'static str,
    make: fn(String) -> L,
) where
    L: Leaf<C> + 'static,
{
    reg.register(
        spec(
            type_name,
            LeafCategory::Condition,
            vec![str_param("flag")],
            vec![],
        ),
        factory(move |cfg| Ok(Box::new(make(cfg.str("flag")?.to_string())))),
    );
}

/// The environment variable that turns every expected-output check into a
/// rewrite of the expected file (`CANOPY_BLESS=1 cargo test ...`), after
/// an intended change.
pub const BLESS_VAR: &str = "CANOPY_BLESS";

/// Whether this run blesses expected outputs instead of checking them.
pub fn blessing() -> bool {
    std::env::var_os(BLESS_VAR).is_some_and(|v| v == "1")
}

/// Checks `got` against the expected file at `path`, or (when
/// [`blessing`]) writes it there. Panics naming the file and how to bless
/// it when they differ.
pub fn expect_text(path: &std::path::Path, got: &str) {
    if blessing() {
        if let Some(dir) = path.parent() {
            let _ = std::fs::create_dir_all(dir);
        }
        if let Err(e) = std::fs::write(path, got) {
            panic!("cannot bless {}: {e}", path.display());
        }
        return;
    }
    let want = std::fs::read_to_string(path).unwrap_or_else(|e| {
        panic!(
            "{}: {e}; write it with {BLESS_VAR}=1 and the same test",
            path.display()
        )
    });
    if want != got {
        let line = want
            .lines()
            .zip(got.lines())
            .position(|(a, b)| a != b)
            .unwrap_or_else(|| want.lines().count().min(got.lines().count()));
        panic!(
            "{} is stale (first difference on line {}): look at the change, then bless it with {BLESS_VAR}=1 and the same test",
            path.display(),
            line + 1
        );
    }
}
