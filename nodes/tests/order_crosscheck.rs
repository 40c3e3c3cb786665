//! The rule parser's completeness judgement and the cross-check of a
//! model's order counts against the text (`reconcile`): on a varied set of
//! orders (digits, number words, synonyms, distractors), a wrong model
//! answer is never taken where the text says otherwise. The orders are a
//! case table, `tests/cases/order_crosscheck.yaml`.

mod common;

use canopy_nodes::domain::{Item, Order};
use canopy_nodes::llm::{reconcile, OrderSource};
use canopy_nodes::order::{analyse_order_text, parse_order_text};
use common::ensure;
use serde::Deserialize;

fn o([h, ic, hc, m]: [u32; 4]) -> Order {
    Order::new(h, ic, hc, m)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Counted {
    name: String,
    text: String,
    counts: [u32; 4],
}

common::named!(Counted, Unclear, Gap);

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Unclear {
    name: String,
    text: String,
    dangling: Option<Vec<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Gap {
    name: String,
    text: String,
    model: [u32; 4],
    want: [u32; 4],
    source: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Table {
    complete: Vec<Counted>,
    incomplete: Vec<Unclear>,
    wrong_answers: Vec<[u32; 4]>,
    gaps: Vec<Gap>,
}

fn table() -> Table {
    common::load_cases("order_crosscheck.yaml")
}

#[test]
fn complete_orders_are_judged_complete_and_counted_right() {
    let n = common::run_cases(&table().complete, |c| {
        let text = &c.text;
        let p = parse_order_text(text).map_err(|e| e.to_string())?;
        ensure(p.order == o(c.counts), || format!("counted {:?}", p.order))?;
        ensure(p.analysis.complete, || {
            format!(
                "ignored {:?} unknown {:?} dangling {:?}",
                p.ignored, p.unknown, p.analysis.dangling
            )
        })?;
        for item in Item::ALL {
            ensure(p.analysis.is_certain(item), || format!("{item} uncertain"))?;
            // Named with a negation ("no burgers", "not the coffee"): 0.
            let negated = ["no ", "not ", "don't "].iter().any(|n| text.contains(n));
            let mentioned = p.analysis.is_mentioned(item);
            ensure(
                mentioned == (p.order.get(item) > 0) || (mentioned && negated),
                || format!("{item}: mentioned {mentioned}"),
            )?;
        }
        Ok(())
    });
    assert_eq!(n, 17, "complete orders in order_crosscheck.yaml");
}

#[test]
fn orders_with_words_not_understood_are_never_complete() {
    let n = common::run_cases(&table().incomplete, |c| {
        let p = analyse_order_text(&c.text);
        ensure(!p.analysis.complete, || "judged complete".into())?;
        if let Some(d) = &c.dangling {
            ensure(&p.analysis.dangling == d, || {
                format!("dangling {:?}", p.analysis.dangling)
            })?;
        }
        Ok(())
    });
    assert_eq!(n, 8, "incomplete orders in order_crosscheck.yaml");
}

#[test]
fn a_complete_rule_parse_wins_over_any_other_model_answer() {
    let t = table();
    assert_eq!(t.wrong_answers.len(), 5);
    common::run_cases(&t.complete, |c| {
        let rule = parse_order_text(&c.text).map_err(|e| e.to_string())?;
        let truth = o(c.counts);
        let right = reconcile(&truth, &rule);
        ensure(right.order == truth, || {
            format!("right answer gave {right:?}")
        })?;
        ensure(right.source == OrderSource::Llm, || format!("{right:?}"))?;
        ensure(right.disagreements.is_empty(), || format!("{right:?}"))?;
        for w in t
            .wrong_answers
            .iter()
            .map(|&w| o(w))
            .filter(|w| *w != truth)
        {
            let r = reconcile(&w, &rule);
            ensure(r.order == truth, || format!("model {w:?} was taken"))?;
            ensure(r.source == OrderSource::Rule, || format!("{w:?}: {r:?}"))?;
            ensure(!r.disagreements.is_empty(), || format!("{w:?}: {r:?}"))?;
        }
        Ok(())
    });
}

#[test]
fn the_model_fills_gaps_only_where_the_text_supports_it() {
    let n = common::run_cases(&table().gaps, |c| {
        let rule = analyse_order_text(&c.text);
        let r = reconcile(&o(c.model), &rule);
        ensure(r.order == o(c.want), || {
            format!("model {:?} -> {r:?}", c.model)
        })?;
        ensure(r.source.as_str() == c.source, || format!("{r:?}"))
    });
    assert_eq!(n, 8, "gap cases in order_crosscheck.yaml");
}

#[test]
fn a_model_answer_for_an_order_the_rules_cannot_read_is_not_shopped() {
    let rule = analyse_order_text("two whoppers please");
    assert!(rule.order.is_complete());
    let r = reconcile(&o([2, 0, 0, 0]), &rule);
    assert!(r.order.is_complete(), "{r:?}");
}
