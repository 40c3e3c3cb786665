//! The loader never panics: arbitrary bytes, arbitrary text, and arbitrary
//! YAML structures built from the language's own words.

mod loader_support;

use canopy_diag::SourceFile;
use canopy_runtime::loader;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use std::path::Path;

fn check(text: &str) {
    let reg = loader_support::registry();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/trees/fuzz.yaml");
    match loader::load_str(&path, text, &reg) {
        Ok(set) => assert!(set.trees.contains_key(&set.main)),
        Err(diags) => {
            assert!(!diags.is_empty());
            for d in &diags {
                assert!(d.line >= 1, "unlocated diagnostic: {d}");
                let _ = d.render();
            }
        }
    }
}

/// Words the fuzzer writes, besides every control keyword (from the
/// table the loader reads, so a new kind is fuzzed too).
const WORDS: &[&str] = &[
    "trees",
    "main",
    "include",
    "main_tree",
    "on_finish",
    "root",
    "restart",
    "end",
    "tree",
    "ports",
    "child",
    "children",
    "name",
    "seconds",
    "attempts",
    "count",
    "success_threshold",
    "failure_threshold",
    "move_to",
    "detect",
    "say",
    "count",
    "read_blob",
    "ok",
    "goal",
    "speed",
    "mode",
    "reached",
    "threshold",
    "target",
    "text",
    "message",
    "n",
    "total",
    "data",
    "fast",
    "{goal}",
    "{n}",
    "{x}",
    "{bad key}",
    "lib/common.yaml",
    "lib/more.yaml",
    "nope.yaml",
    "valid-include.yaml",
    "",
];

fn words() -> Vec<&'static str> {
    let mut w = WORDS.to_vec();
    w.extend(canopy_runtime::ir::CONTROLS.iter().map(|c| c.keyword));
    w
}

fn yaml_value() -> impl Strategy<Value = serde_yaml::Value> {
    use serde_yaml::Value as V;
    let leaf = prop_oneof![
        Just(V::Null),
        any::<bool>().prop_map(V::Bool),
        (-5i64..70).prop_map(|i| V::Number(i.into())),
        (-3.0f64..3.0).prop_map(|f| V::Number(f.into())),
        proptest::sample::select(words()).prop_map(|w| V::String(w.to_string())),
    ];
    leaf.prop_recursive(8, 96, 5, |inner| {
        prop_oneof![
            proptest::collection::vec(inner.clone(), 0..5).prop_map(V::Sequence),
            proptest::collection::vec((proptest::sample::select(words()), inner), 0..4).prop_map(
                |kv| {
                    let mut m = serde_yaml::Mapping::new();
                    for (k, v) in kv {
                        m.insert(V::String(k.to_string()), v);
                    }
                    V::Mapping(m)
                }
            ),
        ]
    })
}

/// Mostly tree-shaped documents: `trees:` with a few named roots.
fn tree_doc() -> impl Strategy<Value = String> {
    (
        proptest::collection::vec((proptest::sample::select(words()), yaml_value()), 1..4),
        yaml_value(),
    )
        .prop_map(|(trees, extra)| {
            let mut m = serde_yaml::Mapping::new();
            for (k, v) in trees {
                m.insert(serde_yaml::Value::String(k.to_string()), v);
            }
            let mut top = serde_yaml::Mapping::new();
            top.insert("trees".into(), serde_yaml::Value::Mapping(m));
            if let serde_yaml::Value::Mapping(e) = extra {
                for (k, v) in e {
                    top.insert(k, v);
                }
            }
            serde_yaml::to_string(&serde_yaml::Value::Mapping(top)).unwrap_or_default()
        })
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 400,
        rng_seed: RngSeed::Fixed(0x5eed),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
        // Invalid UTF-8 is the caller's error; anything else goes through.
        if let Ok(file) = SourceFile::from_bytes(Path::new("fuzz.yaml"), bytes) {
            check(&file.text);
        }
    }

    #[test]
    fn arbitrary_text(s in "\\PC{0,300}") {
        check(&s);
    }

    #[test]
    fn arbitrary_yaml(v in yaml_value()) {
        check(&serde_yaml::to_string(&v).unwrap_or_default());
    }

    #[test]
    fn tree_shaped_yaml(doc in tree_doc()) {
        check(&doc);
    }

    #[test]
    fn mutated_case_files(case in 0usize..64, pos in any::<prop::sample::Index>(), cut in 0usize..40, insert in proptest::sample::select(&["", " ", "\n", "- ", "{", "}", "[", "]", ":", "\"", "  ", "ok: {}", "&a", "*a"][..])) {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/trees");
        let mut files: Vec<_> = std::fs::read_dir(&dir).unwrap().filter_map(|e| e.ok()).map(|e| e.path()).filter(|p| p.extension().is_some_and(|x| x == "yaml")).collect();
        files.sort();
        let text = std::fs::read_to_string(&files[case % files.len()]).unwrap();
        let mut i = pos.index(text.len() + 1);
        while !text.is_char_boundary(i) { i -= 1; }
        let mut j = (i + cut).min(text.len());
        while !text.is_char_boundary(j) { j -= 1; }
        let mutated = format!("{}{}{}", &text[..i], insert, &text[j..]);
        check(&mutated);
    }
}

#[test]
fn deep_nesting_is_an_error_not_a_crash() {
    let deep = format!("trees:\n  main: {}{}", "[".repeat(5000), "]".repeat(5000));
    check(&deep);
    let mut block = String::from("trees:\n  main:\n");
    for i in 0..2000 {
        block.push_str(&"  ".repeat(i + 2));
        block.push_str("inverter:\n");
    }
    check(&block);
    let flow = format!(
        "trees:\n  main: {}ok: {{}}{}",
        "{inverter: ".repeat(3000),
        "}".repeat(3000)
    );
    check(&flow);
}
