//! A broad table of orders as customers write them (numbers as digits and
//! words up to twenty, multipliers, synonyms singular and plural, negations,
//! qualifiers that refer back, repeated mentions, distractors, typos),
//! each against many model answers. The safety property of the order
//! cross-check: whatever the model answers, the order used is exactly what
//! the text asked, or the disagreement is reported and the rule parser's
//! answer is used; a wrong model answer is never taken silently.

mod common;

use canopy_nodes::domain::{Item, Order};
use canopy_nodes::llm::{reconcile, OrderSource};
use canopy_nodes::order::analyse_order_text;
use common::NUMBER_WORDS;

fn o([h, ic, hc, m]: [u32; 4]) -> Order {
    Order::new(h, ic, hc, m)
}

/// (text, counts: hamburger, iced_coffee, hot_coffee, medicine).
fn table() -> Vec<(String, [u32; 4])> {
    let mut t: Vec<(String, [u32; 4])> = Vec::new();
    // Every count 1..=20, as digits and as words, for each kind of item
    // under one of its names (plural and singular).
    for n in 1..=20u32 {
        let w = NUMBER_WORDS[n as usize];
        let pl = |one: &str, many: &str| {
            if n == 1 {
                one.to_owned()
            } else {
                many.to_owned()
            }
        };
        t.push((
            format!("{n} {}", pl("hamburger", "hamburgers")),
            [n, 0, 0, 0],
        ));
        t.push((format!("{w} {}", pl("burger", "burgers")), [n, 0, 0, 0]));
        t.push((
            format!("{w} iced {}", pl("coffee", "coffees")),
            [0, n, 0, 0],
        ));
        t.push((format!("{n} hot {}", pl("latte", "lattes")), [0, 0, n, 0]));
        t.push((format!("{w} {} please", pl("pill", "pills")), [0, 0, 0, n]));
        t.push((format!("{n} cheeseburgers and {w} medicines"), [n, 0, 0, n]));
    }
    // The orders as written, from the case file.
    for (group, cases) in cases().iter() {
        let group = group.as_str().unwrap_or_default();
        if matches!(group, "distracted" | "no_order" | "not_items") {
            continue;
        }
        let cases: Vec<(String, [u32; 4])> = serde_yaml::from_value(cases.clone())
            .unwrap_or_else(|e| panic!("order_table.yaml, {group}: {e}"));
        t.extend(cases);
    }
    t
}

/// Model answers: right, and the kinds of wrong a small model gives.
fn answers(truth: Order) -> Vec<Order> {
    let mut v = vec![
        truth,
        o([1, 1, 1, 1]),
        o([1, 3, 2, 4]),
        o([0, 0, 0, 1]),
        o([20, 20, 20, 20]),
        o([2, 0, 0, 1]),
        o([3, 2, 3, 1]),
        // hot and iced swapped
        Order {
            iced_coffee: truth.hot_coffee,
            hot_coffee: truth.iced_coffee,
            ..truth
        },
    ];
    for item in Item::ALL {
        for d in [-1i64, 1] {
            let mut w = truth;
            let n = i64::from(truth.get(item)) + d;
            if (0..=20).contains(&n) {
                *w.get_mut(item) = n as u32;
                v.push(w);
            }
        }
    }
    v
}

/// The case file `tests/cases/order_table.yaml`: groups of `[text, counts]`.
fn cases() -> serde_yaml::Mapping {
    common::load_cases("order_table.yaml")
}

/// Orders of the table with words that carry no order (the parse is
/// right but rightly not complete: those words were not understood).
fn distracted() -> Vec<String> {
    list("distracted")
}

/// A list of texts of the case file.
fn list(name: &str) -> Vec<String> {
    serde_yaml::from_value(cases()[name].clone())
        .unwrap_or_else(|e| panic!("order_table.yaml: {name}: {e}"))
}

#[test]
fn the_rule_parser_reads_every_order_of_the_table_exactly_and_completely() {
    let mut wrong = Vec::new();
    let distracted = distracted();
    assert_eq!(distracted.len(), 4);
    let table = table();
    assert_eq!(table.len(), 20 * 6 + 43, "generated and written orders");
    for (text, c) in table {
        let p = analyse_order_text(&text);
        let complete = p.analysis.complete || distracted.contains(&text);
        if p.order != o(c) || !complete {
            wrong.push(format!(
                "{text:?}: read {:?} (complete {}), want {c:?}; ignored {:?} unknown {:?} dangling {:?}",
                p.order, p.analysis.complete, p.ignored, p.unknown, p.analysis.dangling
            ));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn a_wrong_model_answer_is_never_taken_silently_on_any_order_of_the_table() {
    let mut bad = Vec::new();
    for (text, c) in table() {
        let truth = o(c);
        let rule = analyse_order_text(&text);
        for model in answers(truth) {
            let r = reconcile(&model, &rule);
            let reported = !r.disagreements.is_empty();
            let ok = if model == truth {
                r.order == truth && !reported && r.source == OrderSource::Llm
            } else {
                // Exactly right, or reported with the rule parser's answer.
                (r.order == truth || r.order == rule.order) && reported
            };
            if !ok {
                bad.push(format!("{text:?}: model {model:?} -> {r:?}"));
            }
        }
    }
    assert!(bad.is_empty(), "{} cases:\n{}", bad.len(), bad.join("\n"));
}

#[test]
fn orders_that_name_nothing_to_fetch_are_no_order_whatever_the_model_says() {
    let texts = list("no_order");
    assert_eq!(texts.len(), 7);
    for text in &texts {
        let rule = analyse_order_text(text);
        assert!(rule.order.is_complete(), "{text}: {:?}", rule.order);
        for model in answers(Order::default()) {
            let r = reconcile(&model, &rule);
            assert!(r.order.is_complete(), "{text}: model {model:?} -> {r:?}");
        }
    }
}

#[test]
fn typos_are_read_only_when_one_item_is_near() {
    let p = analyse_order_text("2 hamburgrs and a cofee");
    assert_eq!(p.order, o([2, 0, 1, 0]));
    let fixed: Vec<(&str, &str)> = p
        .corrected
        .iter()
        .map(|c| (c.written.as_str(), c.read_as.as_str()))
        .collect();
    assert_eq!(fixed, [("hamburgrs", "hamburgers"), ("cofee", "coffee")]);
    // Ordinary words near item words, and short words, are not items.
    let texts = list("not_items");
    assert_eq!(texts.len(), 6);
    for text in &texts {
        let p = analyse_order_text(text);
        assert!(p.order.is_complete(), "{text}: {:?}", p.order);
        assert!(p.corrected.is_empty(), "{text}: {:?}", p.corrected);
    }
}
