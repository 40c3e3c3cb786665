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
