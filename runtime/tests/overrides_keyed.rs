//! Overrides in the parameter-file form (`KEY: VALUE`, what a ROS node's
//! private parameters are) and by leaf type: the same checks and located
//! diagnostics as `--set`.

mod loader_support;

use canopy_runtime::ir::{NodeDef, NodeKind, TreeSet, Value};
use canopy_runtime::loader::{self, overrides::apply_counted, overrides::Override};
use std::path::Path;

const TREE: &str = "\
trees:
  main:
    sequence:
      - move_to: { goal: 1.0, name: first }
      - move_to: { goal: 2.0 }
      - say: { text: hi }
";

fn set() -> TreeSet {
    let reg = loader_support::registry();
    loader::load_str(Path::new("t.yaml"), TREE, &reg).expect("tree loads")
}

fn speeds(set: &TreeSet) -> Vec<Option<Value>> {
    fn go(n: &NodeDef, out: &mut Vec<Option<Value>>) {
        if let NodeKind::Leaf {
            type_name, params, ..
        } = &n.kind
        {
            if type_name == "move_to" {
                out.push(params.get("speed").cloned());
            }
        }
        n.children.iter().for_each(|c| go(c, out));
    }
    let mut v = Vec::new();
    go(&set.trees[&set.main].root, &mut v);
    v
}

fn keyed(key: &str, value: &str) -> Override {
    Override::keyed(key, value, "ROS parameter")
        .expect("well formed")
        .leaf_type_or_node()
}

#[test]
fn a_leaf_type_sets_every_leaf_and_a_name_one_node() {
    let reg = loader_support::registry();
    let mut s = set();
    let n = apply_counted(&mut s, &[keyed("~move_to/speed", "0.5")], &reg).expect("applies");
    assert_eq!(n, 2);
    assert_eq!(speeds(&s), vec![Some(Value::Float(0.5)); 2]);
    let n = apply_counted(&mut s, &[keyed("~first/speed", "1.5")], &reg).expect("applies");
    assert_eq!(n, 1);
    assert_eq!(
        speeds(&s),
        vec![Some(Value::Float(1.5)), Some(Value::Float(0.5))]
    );
}

#[test]
fn bad_values_names_and_types_are_located_in_the_setting() {
    let reg = loader_support::registry();
    let render = |o: Override| {
        let mut s = set();
        let d = apply_counted(&mut s, &[o], &reg).expect_err("refused");
        canopy_diag::render_all(&d)
    };
    let e = render(keyed("~move_to/speed", "9.0"));
    assert!(e.contains("out of range"), "{e}");
    assert!(e.contains("--> ROS parameter:1:17"), "{e}");
    assert!(e.contains("~move_to/speed: 9.0"), "{e}");
    let e = render(keyed("~move_to/sped", "0.2"));
    assert!(e.contains("has no parameter `sped`"), "{e}");
    assert!(e.contains("speed"), "the suggestion: {e}");
    let e = render(keyed("~no_such/speed", "0.2"));
    assert!(e.contains("no node matches `no_such`"), "{e}");
    assert!(e.contains("is no leaf type either"), "{e}");
    let e = render(keyed("~move_to/mode", "\"medium\""));
    assert!(e.contains("medium"), "{e}");
    // A leaf type the tree does not use.
    let e = render(keyed("~detect/threshold", "0.5"));
    assert!(e.contains("the tree has no leaf of type `detect`"), "{e}");
    // Malformed keys.
    assert!(Override::keyed("~speed", "1", "ROS parameter").is_err());
    assert!(Override::keyed("~move_to/", "1", "ROS parameter").is_err());
    assert!(Override::keyed("~move_to/speed", " ", "ROS parameter").is_err());
}

#[test]
fn without_leaf_type_or_node_a_type_is_only_a_path() {
    let reg = loader_support::registry();
    let mut s = set();
    // As for --set: `move_to` is the label of the unnamed leaf only.
    let o = Override::keyed("move_to/speed", "0.5", "x").expect("well formed");
    assert_eq!(apply_counted(&mut s, &[o], &reg).expect("applies"), 1);
    assert_eq!(
        speeds(&s),
        vec![Some(Value::Float(1.0)), Some(Value::Float(0.5))]
    );
}
