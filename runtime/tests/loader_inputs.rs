//! Hostile input classes for the loader, bounded in time: a BOM before any
//! text, invalid UTF-8 anywhere (always located by line and column), alias
//! bombs, files over the size limit, endless devices, and a file with so
//! many errors that only a capped number is reported.

mod loader_support;

use canopy_diag::{ReadError, SourceFile, MAX_FILE_BYTES, MAX_PER_FILE};
use canopy_runtime::loader;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use std::path::Path;

const VALID: &str = "trees:\n  main:\n    wait: { seconds: 1 }\n";

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: 256,
        rng_seed: RngSeed::Fixed(9),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(config())]

    /// A BOM never changes what a file means.
    #[test]
    fn a_bom_before_any_text_is_ignored(text in "[ -~\n]{0,200}") {
        let plain = SourceFile::from_bytes(Path::new("a.yaml"), text.clone().into_bytes()).unwrap();
        let mut b = vec![0xEF, 0xBB, 0xBF];
        b.extend_from_slice(text.as_bytes());
        let bom = SourceFile::from_bytes(Path::new("a.yaml"), b).unwrap();
        prop_assert_eq!(&plain.text, &bom.text);
    }

    /// Invalid UTF-8 is reported at the line and column where it starts.
    #[test]
    fn invalid_utf8_is_located(lines in proptest::collection::vec("[a-z: ]{0,20}", 1..8),
                               bad in 0x80u8..=0xFF, at in 0usize..8) {
        let at = at.min(lines.len() - 1);
        let mut bytes = Vec::new();
        for (i, l) in lines.iter().enumerate() {
            bytes.extend_from_slice(l.as_bytes());
            if i == at {
                bytes.push(bad);
                bytes.push(b'x');
            }
            bytes.push(b'\n');
        }
        // 0xC2..=0xF4 followed by 'x' is still invalid, as is any lone byte.
        match SourceFile::from_bytes(Path::new("b.yaml"), bytes) {
            Err(ReadError::NotUtf8 { line, col, .. }) => {
                prop_assert_eq!(line, at + 1);
                prop_assert_eq!(col, lines[at].chars().count() + 1);
            }
            other => prop_assert!(false, "{other:?}"),
        }
    }
}

#[test]
fn a_valid_tree_with_a_bom_loads() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("bom.yaml");
    let mut b = vec![0xEF, 0xBB, 0xBF];
    b.extend_from_slice(VALID.as_bytes());
    std::fs::write(&f, b).unwrap();
    loader::load_file(&f, &loader_support::registry()).unwrap();
}

#[test]
fn alias_bombs_are_refused_without_expanding() {
    let mut bomb = String::from("a0: &a0 [x, x, x, x, x, x, x, x, x, x]\n");
    for i in 1..10 {
        let p = i - 1;
        bomb.push_str(&format!(
            "a{i}: &a{i} [*a{p}, *a{p}, *a{p}, *a{p}, *a{p}, *a{p}, *a{p}, *a{p}, *a{p}, *a{p}]\n"
        ));
    }
    bomb.push_str("trees:\n  main:\n    wait: { seconds: 1 }\n");
    let err =
        loader::load_str(Path::new("bomb.yaml"), &bomb, &loader_support::registry()).unwrap_err();
    assert!(
        err.iter()
            .any(|d| d.message.contains("anchor") || d.message.contains("alias")),
        "{err:?}"
    );
}

#[test]
fn files_over_the_limit_and_devices_are_refused_at_once() {
    let reg = loader_support::registry();
    let e = loader::load_file(Path::new("/dev/zero"), &reg).unwrap_err();
    assert!(e[0].message.contains("not a regular file"), "{e:?}");
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("big.yaml");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(MAX_FILE_BYTES + 1).unwrap();
    let e = loader::load_file(&big, &reg).unwrap_err();
    assert!(e[0].message.contains("too large"), "{e:?}");
}

#[test]
fn many_errors_in_one_file_are_capped() {
    let mut text = String::from("trees:\n  main:\n    sequence:\n");
    for _ in 0..500 {
        text.push_str("      - no_such_leaf: {}\n");
    }
    let err =
        loader::load_str(Path::new("many.yaml"), &text, &loader_support::registry()).unwrap_err();
    assert_eq!(err.len(), MAX_PER_FILE + 1);
    assert!(
        err[MAX_PER_FILE]
            .message
            .contains("more errors in this file"),
        "{}",
        err[MAX_PER_FILE]
    );
}
