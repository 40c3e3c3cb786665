//! The YAML model never panics and its spans always lie inside the text.

use canopy_diag::{yaml, SourceFile, Yaml, YamlKind};
use proptest::prelude::*;

fn check_spans(y: &Yaml, len: usize) {
    assert!(y.span.start <= y.span.end && y.span.end <= len);
    match &y.kind {
        YamlKind::Map(m) => {
            for (k, v) in m {
                assert!(k.span.start <= k.span.end && k.span.end <= len);
                check_spans(v, len);
            }
        }
        YamlKind::Seq(s) => s.iter().for_each(|v| check_spans(v, len)),
        YamlKind::Scalar(_) => {}
    }
}

fn run(text: &str) {
    let file = SourceFile::new("fuzz.yaml", text);
    match yaml::parse(&file) {
        Ok(doc) => check_spans(&doc, text.len()),
        Err(d) => {
            let r = d.render();
            assert!(r.starts_with("error: "));
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, rng_seed: proptest::test_runner::RngSeed::Fixed(7), ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_text(s in "\\PC{0,200}") {
        run(&s);
    }

    #[test]
    fn yamlish_text(parts in proptest::collection::vec(
        prop_oneof![
            Just("a:"), Just(" "), Just("\n"), Just("  "), Just("- "), Just("["), Just("]"),
            Just("{"), Just("}"), Just(","), Just("'"), Just("\""), Just("&x "), Just("*x"),
            Just("!t "), Just("? "), Just(": "), Just("#c"), Just("|"), Just(">"), Just("---\n"),
            Just("\t"), Just("é"), Just("1.5"), Just("~"), Just("\r"),
        ], 0..60)) {
        run(&parts.concat());
    }
}

/// A generated document: nested mappings and lists of plain scalars.
#[derive(Clone, Debug)]
enum Doc {
    Scalar(u8),
    Seq(Vec<Doc>),
    Map(Vec<Doc>),
}

fn doc() -> impl Strategy<Value = Doc> {
    let leaf = (0u8..4).prop_map(Doc::Scalar);
    leaf.prop_recursive(5, 120, 6, |inner| {
        prop_oneof![
            proptest::collection::vec(inner.clone(), 0..6).prop_map(Doc::Seq),
            proptest::collection::vec(inner, 0..6).prop_map(Doc::Map),
        ]
    })
}

fn render(d: &Doc, out: &mut String) {
    match d {
        Doc::Scalar(k) => out.push_str(["x", "1", "~", "true"][*k as usize]),
        Doc::Seq(items) => {
            out.push('[');
            for (i, v) in items.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                render(v, out);
            }
            out.push(']');
        }
        Doc::Map(items) => {
            out.push('{');
            for (i, v) in items.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                out.push_str(&format!("k{i}: "));
                render(v, out);
            }
            out.push('}');
        }
    }
}

/// Values as the bound counts them: every node and every mapping key.
fn values(y: &Yaml) -> usize {
    1 + match &y.kind {
        YamlKind::Map(m) => m.iter().map(|(_, v)| 1 + values(v)).sum(),
        YamlKind::Seq(s) => s.iter().map(values).sum(),
        YamlKind::Scalar(_) => 0,
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, rng_seed: proptest::test_runner::RngSeed::Fixed(11), ..ProptestConfig::default() })]

    /// The value bound (which keeps a huge file cheap to refuse) is exact:
    /// a document is refused iff it holds more values than the bound, and
    /// the refusal says so, located in the file.
    #[test]
    fn the_value_bound_is_exact(d in doc(), limit in 1usize..120) {
        let mut text = String::new();
        render(&d, &mut text);
        let file = SourceFile::new("gen.yaml", text.clone());
        let full = yaml::parse(&file).expect("a generated document parses");
        let n = values(&full);
        match yaml::parse_with_limits(&file, yaml::DEFAULT_MAX_DEPTH, limit) {
            Ok(y) => {
                prop_assert!(n <= limit, "{n} values passed a bound of {limit}: {text}");
                prop_assert_eq!(y, full);
            }
            Err(e) => {
                prop_assert!(n > limit, "{n} values refused by a bound of {limit}: {e}");
                let msg = e.render();
                prop_assert!(msg.contains(&format!("more than {limit} YAML values")), "{}", msg);
            }
        }
    }
}
