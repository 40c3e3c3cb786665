//! A broad table of orders as customers write them (numbers as digits and
//! words up to twenty, multipliers, synonyms singular and plural, negations,
//! qualifiers that refer back, repeated mentions, distractors, typos),
//! each against many model answers. The safety property of the order
//! cross-check: whatever the model answers, the order used is exactly what
//! the text asked, or the disagreement is reported and the rule parser's
//! answer is used; a wrong model answer is never taken silently.

use canopy_nodes::domain::{Item, Order};
use canopy_nodes::llm::{reconcile, OrderSource};
use canopy_nodes::order::analyse_order_text;

fn o(c: [u32; 4]) -> Order {
    Order {
        hamburger: c[0],
        iced_coffee: c[1],
        hot_coffee: c[2],
        medicine: c[3],
    }
}

const WORDS: [&str; 20] = [
    "one",
    "two",
    "three",
    "four",
    "five",
    "six",
    "seven",
    "eight",
    "nine",
    "ten",
    "eleven",
    "twelve",
    "thirteen",
    "fourteen",
    "fifteen",
    "sixteen",
    "seventeen",
    "eighteen",
    "nineteen",
    "twenty",
];

/// (text, counts: hamburger, iced_coffee, hot_coffee, medicine).
fn table() -> Vec<(String, [u32; 4])> {
    let mut t: Vec<(String, [u32; 4])> = Vec::new();
    // Every count 1..=20, as digits and as words, for each kind of item
    // under one of its names (plural and singular).
    for n in 1..=20u32 {
        let w = WORDS[n as usize - 1];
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
    let fixed: &[(&str, [u32; 4])] = &[
        // Multipliers and number phrases.
        ("a couple of burgers", [2, 0, 0, 0]),
        ("a pair of iced lattes", [0, 2, 0, 0]),
        ("a dozen painkillers", [0, 0, 0, 12]),
        ("half a dozen burgers", [6, 0, 0, 0]),
        ("twenty one burgers", [20, 0, 0, 0]),
        ("twenty-two hot coffees", [0, 0, 20, 0]),
        ("an espresso and a cappuccino", [0, 0, 2, 0]),
        // Repeated mentions add up.
        ("1 hamburger and 2 more hamburgers", [3, 0, 0, 0]),
        ("a burger and another burger", [2, 0, 0, 0]),
        ("a burger, a burger and a burger", [3, 0, 0, 0]),
        // Qualifiers that refer back to the coffee.
        ("two coffees, hot ones, and one iced", [0, 1, 2, 0]),
        ("an iced coffee and a hot one", [0, 1, 1, 0]),
        ("two coffees, iced ones", [0, 2, 0, 0]),
        ("one coffee, iced, and a burger", [1, 1, 0, 0]),
        ("a latte and two iced ones", [0, 2, 1, 0]),
        // Negations.
        ("I don't want medicine, just 3 hamburgers", [3, 0, 0, 0]),
        ("3 hamburgers, no medicine", [3, 0, 0, 0]),
        ("two burgers but not the coffee", [2, 0, 0, 0]),
        ("I do not want any coffee, only a burger", [1, 0, 0, 0]),
        ("two lattes without medicine", [0, 0, 2, 0]),
        ("no hamburgers, two iced coffees", [0, 2, 0, 0]),
        ("a burger instead of a coffee", [1, 0, 0, 0]),
        ("zero burgers and 4 meds", [0, 0, 0, 4]),
        // Postfix counts and list formats.
        ("burgers x3, meds x2", [3, 0, 0, 2]),
        ("hamburger: 2, iced coffee: 1", [2, 1, 0, 0]),
        (
            "Two hamburgers. Three iced coffees. One aspirin.",
            [2, 3, 0, 1],
        ),
        ("5 x burger; 1 x first aid kit", [5, 0, 0, 1]),
        // Synonyms.
        ("a cheese burger and a cold brew", [1, 1, 0, 0]),
        ("two frappes and an americano", [0, 2, 1, 0]),
        ("three mochas and a medication", [0, 0, 3, 1]),
        ("an emergency medicine and two tablets", [0, 0, 0, 3]),
        ("a chilled latte and a warm latte", [0, 1, 1, 0]),
        // Distractors around a clear order.
        (
            "3 hamburgers, 2 iced coffees, 3 hot coffees and 1 medicine, have a nice day",
            [3, 2, 3, 1],
        ),
        (
            "3 hamburgers for my kids and 1 medicine for grandma",
            [3, 0, 0, 1],
        ),
        (
            "I need 2 burgers and my friend needs 1 medicine",
            [2, 0, 0, 1],
        ),
        (
            "Hello robot, could you please bring me 2 hot coffees? Thank you so much!",
            [0, 0, 2, 0],
        ),
        // Typos.
        ("2 hamburgrs", [2, 0, 0, 0]),
        ("three burgres", [3, 0, 0, 0]),
        ("a cofee", [0, 0, 1, 0]),
        ("two capuccinos and an expresso", [0, 0, 3, 0]),
        ("one medecine", [0, 0, 0, 1]),
        ("3 hamburguers and two ice cofees", [3, 2, 0, 0]),
        ("an asprin", [0, 0, 0, 1]),
    ];
    t.extend(fixed.iter().map(|(s, c)| (s.to_string(), *c)));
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

/// Orders of the table with words that carry no order (the parse is
/// right but rightly not complete: those words were not understood).
const DISTRACTED: &[&str] = &[
    "3 hamburgers, 2 iced coffees, 3 hot coffees and 1 medicine, have a nice day",
    "3 hamburgers for my kids and 1 medicine for grandma",
    "I need 2 burgers and my friend needs 1 medicine",
    "Hello robot, could you please bring me 2 hot coffees? Thank you so much!",
];

#[test]
fn the_rule_parser_reads_every_order_of_the_table_exactly_and_completely() {
    let mut wrong = Vec::new();
    for (text, c) in table() {
        let p = analyse_order_text(&text);
        let complete = p.analysis.complete || DISTRACTED.contains(&text.as_str());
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
    for text in [
        "no hamburgers",
        "no medicine please",
        "I don't want any coffee",
        "two whoppers",
        "a table for two",
        "a toffee",
        "nothing today, thanks",
    ] {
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
    for text in [
        "a table",
        "copper",
        "later",
        "a toffee",
        "pull",
        "a burner phone",
    ] {
        let p = analyse_order_text(text);
        assert!(p.order.is_complete(), "{text}: {:?}", p.order);
        assert!(p.corrected.is_empty(), "{text}: {:?}", p.corrected);
    }
}
