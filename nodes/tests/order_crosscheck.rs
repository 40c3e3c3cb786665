//! The rule parser's completeness judgement and the cross-check of a
//! model's order counts against the text (`reconcile`): on a varied set of
//! orders (digits, number words, synonyms, distractors), a wrong model
//! answer is never taken where the text says otherwise.

use canopy_nodes::domain::{Item, Order};
use canopy_nodes::llm::{reconcile, OrderSource};
use canopy_nodes::order::{analyse_order_text, parse_order_text};

fn o(h: u32, ic: u32, hc: u32, m: u32) -> Order {
    Order {
        hamburger: h,
        iced_coffee: ic,
        hot_coffee: hc,
        medicine: m,
    }
}

/// Orders the rule parser understands word for word, with their counts.
const COMPLETE: &[(&str, [u32; 4])] = &[
    (
        "3 hamburgers, 2 iced coffees, 3 hot coffees and 1 medicine",
        [3, 2, 3, 1],
    ),
    (
        "bring two hamburgers and one emergency medicine",
        [2, 0, 0, 1],
    ),
    ("two burgers and a medicine please", [2, 0, 0, 1]),
    ("a cheeseburger and a latte", [1, 0, 1, 0]),
    ("Could you get me three cold brews?", [0, 3, 0, 0]),
    (
        "one iced latte, two espressos and a first aid kit",
        [0, 1, 2, 1],
    ),
    ("hamburger: 3, medicine x2", [3, 0, 0, 2]),
    ("a dozen burgers", [12, 0, 0, 0]),
    ("a couple of cappuccinos and some painkillers", [0, 0, 2, 1]),
    ("twenty one burgers", [20, 0, 0, 0]),
    ("I would like 4 hot coffees and no burgers", [0, 0, 4, 0]),
    (
        "Hi robot! Please fetch me 2 iced coffee, thanks",
        [0, 2, 0, 0],
    ),
    ("5 x burger; 1 x aspirin", [5, 0, 0, 1]),
    ("a burger and another burger", [2, 0, 0, 0]),
    ("pills", [0, 0, 0, 1]),
    // Negations that reach an item are understood: that item is 0.
    ("two burgers but not the coffee", [2, 0, 0, 0]),
    ("I don't want coffee, just a burger", [1, 0, 0, 0]),
];

/// Orders with words the parser does not understand (distractors,
/// negations, dangling quantities): never complete.
const INCOMPLETE: &[&str] = &[
    "my friend already has a burger, I need two lattes",
    "2 or 3 burgers",
    "burgers, three of them",
    "three of those burgers",
    "a burger, no wait, two burgers",
    "two whoppers and a medicine",
    "3 hamburgers, 2 iced coffees, 3 hot coffees and 1 medicine, have a nice day",
    "one burger for me and one for my wife",
];

#[test]
fn complete_orders_are_judged_complete_and_counted_right() {
    for (text, c) in COMPLETE {
        let p = parse_order_text(text).unwrap_or_else(|e| panic!("{text}: {e}"));
        assert_eq!(p.order, o(c[0], c[1], c[2], c[3]), "{text}");
        assert!(
            p.analysis.complete,
            "{text}: ignored {:?} unknown {:?} dangling {:?}",
            p.ignored, p.unknown, p.analysis.dangling
        );
        for item in Item::ALL {
            assert!(p.analysis.is_certain(item), "{text}: {item}");
            // Named with a negation ("no burgers", "not the coffee"): 0.
            let negated = ["no ", "not ", "don't "].iter().any(|n| text.contains(n));
            let mentioned = p.analysis.is_mentioned(item);
            assert!(
                mentioned == (p.order.get(item) > 0) || (mentioned && negated),
                "{text}: {item}"
            );
        }
    }
}

#[test]
fn orders_with_words_not_understood_are_never_complete() {
    for text in INCOMPLETE {
        let p = analyse_order_text(text);
        assert!(!p.analysis.complete, "{text}: judged complete");
    }
    assert_eq!(
        analyse_order_text("2 or 3 burgers").analysis.dangling,
        ["2"]
    );
    assert_eq!(
        analyse_order_text("burgers, three of them")
            .analysis
            .dangling,
        ["three"]
    );
}

#[test]
fn a_complete_rule_parse_wins_over_any_other_model_answer() {
    // The answers a 270M model gave in practice, and others.
    let wrong = [
        o(1, 1, 1, 1),
        o(1, 3, 2, 4),
        o(0, 0, 0, 1),
        o(20, 20, 20, 20),
        o(3, 0, 0, 0),
    ];
    for (text, c) in COMPLETE {
        let rule = parse_order_text(text).unwrap();
        let truth = o(c[0], c[1], c[2], c[3]);
        let right = reconcile(&truth, &rule);
        assert_eq!(right.order, truth, "{text}");
        assert_eq!(right.source, OrderSource::Llm, "{text}");
        assert!(right.disagreements.is_empty());
        for w in wrong.iter().filter(|w| **w != truth) {
            let r = reconcile(w, &rule);
            assert_eq!(r.order, truth, "{text}: model {w:?} was taken");
            assert_eq!(r.source, OrderSource::Rule, "{text}: {w:?}");
            assert!(!r.disagreements.is_empty());
        }
    }
}

#[test]
fn the_model_fills_gaps_only_where_the_text_supports_it() {
    // (text, model answer, expected result, expected source)
    let cases: &[(&str, Order, Order, OrderSource)] = &[
        // The quantity the rules lost to "those": the model's 3 is near.
        (
            "three of those burgers",
            o(3, 0, 0, 0),
            o(3, 0, 0, 0),
            OrderSource::Llm,
        ),
        // A number that appears nowhere is not taken.
        (
            "three of those burgers",
            o(7, 0, 0, 0),
            o(1, 0, 0, 0),
            OrderSource::Rule,
        ),
        // An item the text never names is not taken.
        (
            "three of those burgers",
            o(3, 0, 0, 2),
            o(3, 0, 0, 0),
            OrderSource::RuleAndLlm,
        ),
        // A negation near the coffee lets the model drop it.
        (
            "two burgers but not the coffee",
            o(2, 0, 0, 0),
            o(2, 0, 0, 0),
            OrderSource::Llm,
        ),
        // A dangling quantity in a clause about the burgers.
        (
            "burgers, three of them",
            o(3, 0, 0, 0),
            o(3, 0, 0, 0),
            OrderSource::Llm,
        ),
        // The certain clause stays certain beside an unclear one.
        (
            "my friend already has a burger, I need two lattes",
            o(0, 0, 1, 0),
            o(1, 0, 2, 0),
            OrderSource::Rule,
        ),
        // Gemma's 1/1/1/1 on the default order with a distractor tail: every
        // count sits in a clear clause, so none is taken.
        (
            "3 hamburgers, 2 iced coffees, 3 hot coffees and 1 medicine, have a nice day",
            o(1, 1, 1, 1),
            o(3, 2, 3, 1),
            OrderSource::Rule,
        ),
        // Unknown item names: nothing the text names, nothing taken.
        (
            "two whoppers and a medicine",
            o(2, 0, 0, 1),
            o(0, 0, 0, 1),
            OrderSource::Rule,
        ),
    ];
    for (text, model, want, source) in cases {
        let rule = analyse_order_text(text);
        let r = reconcile(model, &rule);
        assert_eq!(r.order, *want, "{text}: model {model:?} -> {r:?}");
        assert_eq!(r.source, *source, "{text}: {r:?}");
    }
}

#[test]
fn a_model_answer_for_an_order_the_rules_cannot_read_is_not_shopped() {
    let rule = analyse_order_text("two whoppers please");
    assert!(rule.order.is_complete());
    let r = reconcile(&o(2, 0, 0, 0), &rule);
    assert!(r.order.is_complete(), "{r:?}");
}
