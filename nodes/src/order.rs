//! Orders: the built-in rule parser for natural-language orders, and the
//! order file (`target_object_grasping.json`).
//!
//! # The rule parser ([`parse_order_text`])
//!
//! The text is data, never instructions: whatever it says, the result is at
//! most four counts in 0..=20 plus lists of what was not understood.
//!
//! - Words are lower-cased; letters and digits form separate tokens
//!   (`2x` → `2 x`, `first-aid` → `first aid`).
//! - **Quantities**: digits; number words zero–nineteen and twenty…ninety
//!   (with a unit, `twenty one`); `a`, `an`, `another`, `single` = 1;
//!   `couple`, `pair` = 2 (`a couple of`); `dozen` = 12; `no`, `none` = 0.
//!   A quantity applies to the next item; a count right after an item
//!   applies to it when no other item follows (`hamburger: 3`, `meds x2`);
//!   an item without either counts 1.
//!   `and`, `plus`, `but`, commas and full stops end a pending quantity.
//! - **Items and synonyms**: burger(s), hamburger(s), cheeseburger(s) →
//!   hamburger; coffee, americano, latte, espresso, cappuccino, mocha →
//!   hot_coffee, unless `iced`/`ice`/`cold` qualifies it (within the two
//!   words before it) → iced_coffee; `hot` qualifies explicitly;
//!   `iced coffee`, `cold brew`, `frappe` → iced_coffee; meds, medicine(s),
//!   medication(s), pill(s), painkiller(s), tablet(s), aspirin,
//!   `first aid (kit)`, `emergency medicine` → medicine.
//! - Unit and filler words (`cups of`, `boxes`, `please`, `bring me`…) are
//!   skipped. `half a dozen` = 6.
//! - **Negations** (`not`, `don't`, `without`, `instead of`, `skip`…) that
//!   reach an item in their clause make it 0 (`I don't want medicine`,
//!   `not a coffee`); one that reaches none, or one before a number (`not 3
//!   burgers`), leaves the clause unclear.
//! - **Qualifiers that refer back** to a coffee: `two coffees, hot ones`
//!   says which coffee the last one was; `and one iced`, `a hot one` are new
//!   coffee mentions (only once a coffee was named).
//! - **Typos**: a word of five letters or more that is no other known word,
//!   one edit (two from eight letters) from the words of exactly one item,
//!   reads as that item (`hamburgrs`, `cofee`, `expresso`, `medecine`) and
//!   is listed in [`ParsedOrder::corrected`]; a few ordinary words near item
//!   words (`table`, `toffee`, `later`) never are.
//! - Repeated mentions add up; each count is then clamped to 0..=20 and
//!   every clamp is reported.
//! - A word in an item slot (right after a quantity) that is not understood
//!   is reported in [`ParsedOrder::unknown`]; any other unrecognised word in
//!   [`ParsedOrder::ignored`].
//! - An order whose counts are all zero is an error ([`OrderError::Empty`]):
//!   sending the robot straight to pickup is never the answer (docs/original-stack.md O8).
//!
//! ## How sure the parse is ([`OrderAnalysis`])
//!
//! The text is cut into clauses at the separators. A clause is *unclear*
//! when it holds a word the parser did not understand (neither item,
//! number, unit, filler nor separator: `those`, `friend`, `not`) or a
//! quantity that never reached an item (`2 or 3 burgers`, `burgers, three
//! of them`). The parse is **complete** when no clause is unclear: it then
//! accounted for every word. An item's count is **certain** when every
//! mention of it sits in a clear clause and no neighbouring unclear clause
//! without an item of its own could be about it. For each item the
//! analysis lists the counts the text could mean (the numbers in its
//! clauses and in such neighbours, 1 for a mention without a count of its
//! own, 0 where a negation is near). The LLM order parser uses this to decide where the model may
//! differ from the rules ([`crate::llm::order`]).
//!
//! # The order file
//!
//! `{"hamburger": 3, "iced_coffee": 2, "hot_coffee": 3, "medicine": 1}`, keys
//! in that order (written pretty-printed with a 2-space indent, as the
//! authors' file). Reading rejects unknown keys, negative numbers, counts
//! above 20 and non-integers, naming the key; a missing key counts 0.
//! Writing is atomic. Counts drop only on a verified grasp
//! ([`Order::decrement`], floor 0). The file is an output of a run, written
//! from the run's own order at its start: a stale file left by an earlier
//! run is never taken as the new order (docs/original-stack.md O13).

use crate::domain::{Item, Order, MAX_COUNT};
use crate::files::{self, FileError};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// A count that was above the limit and was clamped to [`MAX_COUNT`].
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Clamp {
    pub item: Item,
    pub requested: u64,
}

/// A misspelt item word and the word it was read as.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Correction {
    pub written: String,
    pub read_as: String,
}

/// The result of parsing order text.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct ParsedOrder {
    pub order: Order,
    /// Words in an item slot (after a quantity) that name no known item.
    pub unknown: Vec<String>,
    /// Other words that were not understood.
    pub ignored: Vec<String>,
    /// Counts that exceeded 20.
    pub clamped: Vec<Clamp>,
    /// Misspelt item words read as the item they are one edit from.
    pub corrected: Vec<Correction>,
    /// How sure the parse is (module docs).
    pub analysis: OrderAnalysis,
}

/// How sure a rule parse is, item by item (module docs). Arrays follow
/// [`Item::ALL`].
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct OrderAnalysis {
    /// Every word understood and every quantity attached to an item.
    pub complete: bool,
    /// Quantities that reached no item, as written.
    pub dangling: Vec<String>,
    /// The item is named somewhere, under any known synonym.
    pub mentioned: [bool; 4],
    /// Every mention of the item is in a clear clause, with no unclear
    /// item-less clause beside it.
    pub certain: [bool; 4],
    /// Counts the text could mean for the item, ascending (empty when the
    /// item is never mentioned).
    pub supported: [Vec<u32>; 4],
}

impl OrderAnalysis {
    /// Whether the text supports `n` of `item`.
    pub fn supports(&self, item: Item, n: u32) -> bool {
        self.supported[item_index(item)].contains(&n)
    }

    /// Whether the rule count of `item` is certain.
    pub fn is_certain(&self, item: Item) -> bool {
        self.certain[item_index(item)]
    }

    /// Whether the text names `item`.
    pub fn is_mentioned(&self, item: Item) -> bool {
        self.mentioned[item_index(item)]
    }
}

fn item_index(item: Item) -> usize {
    Item::ALL.iter().position(|&x| x == item).unwrap_or(0)
}

/// Words that negate what is near them: they make a rule count uncertain
/// and let 0 be what the text means.
fn is_negation(w: &str) -> bool {
    matches!(
        w,
        "not"
            | "no"
            | "none"
            | "zero"
            | "don"
            | "dont"
            | "t"
            | "without"
            | "except"
            | "cancel"
            | "skip"
            | "instead"
            | "never"
            | "nothing"
            | "forget"
            | "nor"
            | "neither"
            | "minus"
            | "remove"
            | "drop"
    )
}

/// One clause of the text (between separators), for the analysis.
#[derive(Default)]
struct Clause {
    unclear: bool,
    negated: bool,
    items: Vec<usize>,
    /// Per entry of `items`: the mention had no count of its own.
    bare: Vec<bool>,
    numbers: Vec<u64>,
}

/// Errors of order text and order files.
#[derive(Debug, thiserror::Error)]
pub enum OrderError {
    #[error("the order names nothing to collect{}", unknown_note(.unknown))]
    Empty { unknown: Vec<String> },
    #[error(transparent)]
    File(#[from] FileError),
    /// Not a readable input file (a device, too large, not UTF-8).
    #[error("order file: {0}")]
    Read(#[from] canopy_diag::ReadError),
    #[error("order file {0}")]
    Json(crate::files::JsonSyntaxError),
    #[error("order file {path}: expected a JSON object of item counts")]
    NotObject { path: PathBuf },
    #[error("order file {path}: unknown item {key:?} (expected hamburger, iced_coffee, hot_coffee, medicine)")]
    UnknownKey { path: PathBuf, key: String },
    #[error("order file {path}: {key}: {value} is negative")]
    Negative {
        path: PathBuf,
        key: String,
        value: String,
    },
    #[error("order file {path}: {key}: {value} is more than {MAX_COUNT}")]
    TooLarge {
        path: PathBuf,
        key: String,
        value: String,
    },
    #[error("order file {path}: {key}: {value} is not an integer count")]
    NotInteger {
        path: PathBuf,
        key: String,
        value: String,
    },
}

pub(crate) fn unknown_note(u: &[String]) -> String {
    if u.is_empty() {
        String::new()
    } else {
        format!(" (not understood: {})", u.join(", "))
    }
}

fn number_word(w: &str) -> Option<u64> {
    Some(match w {
        "zero" | "no" | "none" => 0,
        "a" | "an" | "one" | "another" | "single" => 1,
        "two" | "couple" | "pair" => 2,
        "three" => 3,
        "four" => 4,
        "five" => 5,
        "six" => 6,
        "seven" => 7,
        "eight" => 8,
        "nine" => 9,
        "ten" => 10,
        "eleven" => 11,
        "twelve" | "dozen" => 12,
        "thirteen" => 13,
        "fourteen" => 14,
        "fifteen" => 15,
        "sixteen" => 16,
        "seventeen" => 17,
        "eighteen" => 18,
        "nineteen" => 19,
        _ => return tens_word(w),
    })
}

fn tens_word(w: &str) -> Option<u64> {
    Some(match w {
        "twenty" => 20,
        "thirty" => 30,
        "forty" => 40,
        "fifty" => 50,
        "sixty" => 60,
        "seventy" => 70,
        "eighty" => 80,
        "ninety" => 90,
        "hundred" => 100,
        _ => return None,
    })
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Coffee {
    Plain,
    Iced,
}

/// What a word (or phrase starting here) names, and how many tokens it spans.
fn item_at(tokens: &[String], i: usize) -> Option<(Result<Item, Coffee>, usize)> {
    let w = tokens[i].as_str();
    let next = tokens.get(i + 1).map(String::as_str);
    let next2 = tokens.get(i + 2).map(String::as_str);
    let r = match (w, next, next2) {
        ("first", Some("aid"), Some("kit" | "kits")) => (Ok(Item::Medicine), 3),
        ("first", Some("aid"), _) => (Ok(Item::Medicine), 2),
        ("cold", Some("brew" | "brews"), _) => (Ok(Item::IcedCoffee), 2),
        ("emergency", Some(m), _) if is_medicine_word(m) => (Ok(Item::Medicine), 2),
        _ if is_medicine_word(w) => (Ok(Item::Medicine), 1),
        (
            "burger" | "burgers" | "hamburger" | "hamburgers" | "cheeseburger" | "cheeseburgers",
            _,
            _,
        ) => (Ok(Item::Hamburger), 1),
        ("frappe" | "frappes" | "frappuccino" | "frappuccinos", _, _) => (Ok(Item::IcedCoffee), 1),
        _ if is_coffee_word(w) => (Err(Coffee::Plain), 1),
        _ => return None,
    };
    Some(r)
}

fn is_medicine_word(w: &str) -> bool {
    matches!(
        w,
        "med"
            | "meds"
            | "medicine"
            | "medicines"
            | "medication"
            | "medications"
            | "pill"
            | "pills"
            | "painkiller"
            | "painkillers"
            | "tablet"
            | "tablets"
            | "aspirin"
            | "aspirins"
    )
}

fn is_coffee_word(w: &str) -> bool {
    matches!(
        w,
        "coffee"
            | "coffees"
            | "americano"
            | "americanos"
            | "latte"
            | "lattes"
            | "espresso"
            | "espressos"
            | "cappuccino"
            | "cappuccinos"
            | "mocha"
            | "mochas"
    )
}

/// Words that qualify coffee.
fn coffee_qualifier(w: &str) -> Option<Coffee> {
    match w {
        "iced" | "ice" | "cold" | "chilled" => Some(Coffee::Iced),
        "hot" | "warm" => Some(Coffee::Plain),
        _ => None,
    }
}

/// Units and adjectives: skipped, a pending quantity stays pending.
fn is_unit_or_adjective(w: &str) -> bool {
    matches!(
        w,
        "of" | "cup"
            | "cups"
            | "mug"
            | "mugs"
            | "glass"
            | "glasses"
            | "box"
            | "boxes"
            | "pack"
            | "packs"
            | "packet"
            | "packets"
            | "bottle"
            | "bottles"
            | "piece"
            | "pieces"
            | "portion"
            | "portions"
            | "serving"
            | "servings"
            | "x"
            | "more"
            | "big"
            | "large"
            | "small"
            | "medium"
            | "fresh"
            | "regular"
            | "black"
            | "extra"
            | "cheese"
            | "double"
            | "beef"
            | "veggie"
            | "vegan"
            | "kit"
            | "kits"
            | "emergency"
            | "aid"
            | "iced"
            | "ice"
            | "cold"
            | "chilled"
            | "hot"
            | "warm"
    )
}

/// Words that end a pending quantity.
fn is_separator(w: &str) -> bool {
    matches!(
        w,
        "," | "." | ";" | "!" | "?" | "and" | "plus" | "then" | "also" | "or" | "but"
    )
}

/// Words that carry no order content.
fn is_filler(w: &str) -> bool {
    matches!(
        w,
        "i" | "me"
            | "my"
            | "we"
            | "us"
            | "our"
            | "you"
            | "your"
            | "it"
            | "them"
            | "please"
            | "pls"
            | "bring"
            | "get"
            | "grab"
            | "fetch"
            | "buy"
            | "pick"
            | "up"
            | "deliver"
            | "give"
            | "want"
            | "wants"
            | "need"
            | "needs"
            | "would"
            | "like"
            | "could"
            | "can"
            | "will"
            | "shall"
            | "some"
            | "the"
            | "for"
            | "to"
            | "from"
            | "with"
            | "too"
            | "as"
            | "well"
            | "just"
            | "only"
            | "any"
            | "do"
            | "does"
            | "did"
            | "order"
            | "hi"
            | "hello"
            | "hey"
            | "thanks"
            | "thank"
            | "robot"
            | "store"
            | "shop"
            | "in"
            | "at"
            | "total"
            | "each"
            | "is"
            | "are"
            | "be"
            | "have"
            | "has"
            | "let"
            | "s"
            | "d"
            | "ll"
            | "m"
    )
}

/// Splits text into lower-case tokens: letter runs, digit runs, and the
/// separators `, . ; ! ?`; everything else separates words.
fn tokenize(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut cur_digit = false;
    let flush = |cur: &mut String, out: &mut Vec<String>| {
        if !cur.is_empty() {
            out.push(std::mem::take(cur));
        }
    };
    for ch in text.chars().flat_map(char::to_lowercase) {
        if ch.is_ascii_digit() || ch.is_alphabetic() {
            let d = ch.is_ascii_digit();
            if !cur.is_empty() && d != cur_digit {
                flush(&mut cur, &mut out);
            }
            cur_digit = d;
            cur.push(ch);
        } else {
            flush(&mut cur, &mut out);
            if matches!(ch, ',' | '.' | ';' | '!' | '?') {
                out.push(ch.to_string());
            }
        }
    }
    flush(&mut cur, &mut out);
    out
}

fn count_token(w: &str) -> Option<u64> {
    if !w.is_empty() && w.chars().all(|c| c.is_ascii_digit()) {
        Some(w.parse::<u64>().unwrap_or(u64::MAX))
    } else {
        // Articles are not postfix counts: "burger a coffee" means a coffee.
        number_word(w).filter(|_| !matches!(w, "a" | "an" | "another" | "no"))
    }
}

/// A count right after an item (an optional `x` between), when the token
/// after it does not begin another item mention. Returns (count, tokens used).
fn postfix_count(tokens: &[String], i: usize) -> Option<(u64, usize)> {
    let mut k = i;
    if tokens.get(k).map(String::as_str) == Some("x") {
        k += 1;
    }
    let n = count_token(tokens.get(k)?)?;
    let mut next = k + 1;
    while tokens.get(next).is_some_and(|t| is_unit_or_adjective(t)) {
        next += 1;
    }
    if next < tokens.len() && item_at(tokens, next).is_some() {
        return None;
    }
    Some((n, k + 1 - i))
}

/// Parses a natural-language order with the built-in rules (module docs).
/// An order naming nothing is an error ([`OrderError::Empty`]).
pub fn parse_order_text(text: &str) -> Result<ParsedOrder, OrderError> {
    let parsed = analyse_order_text(text);
    if parsed.order.is_complete() {
        return Err(OrderError::Empty {
            unknown: parsed.unknown,
        });
    }
    Ok(parsed)
}

/// [`parse_order_text`] without the emptiness check: the counts (all zero
/// when nothing is named) and the [`OrderAnalysis`].
pub fn analyse_order_text(text: &str) -> ParsedOrder {
    let tokens = tokenize(text);
    let mut scan = Scan::new(&tokens);
    while scan.i < tokens.len() {
        scan.step();
    }
    scan.finish()
}

/// One left-to-right pass over an order's tokens: the cursor, the running
/// counts and everything the analysis reports.
struct Scan<'t> {
    tokens: &'t [String],
    /// The cursor: the next token to read.
    i: usize,
    sums: [u64; 4],
    unknown: Vec<String>,
    ignored: Vec<String>,
    dangling: Vec<String>,
    corrected: Vec<Correction>,
    clauses: Vec<Clause>,
    /// The pending quantity and the token it was written as.
    pending: Option<(u64, String)>,
    /// A negation ("not", "don't", "without") waiting for the item it negates.
    negation: Option<String>,
    /// The latest coffee mention, for a qualifier that refers back to it
    /// ("two coffees, hot ones", "one iced"): (clause, position in the
    /// clause, count, whether it was qualified).
    last_coffee: Option<(usize, usize, u64, bool)>,
}

impl<'t> Scan<'t> {
    fn new(tokens: &'t [String]) -> Self {
        Scan {
            tokens,
            i: 0,
            sums: [0; 4],
            unknown: Vec::new(),
            ignored: Vec::new(),
            dangling: Vec::new(),
            corrected: Vec::new(),
            clauses: vec![Clause::default()],
            pending: None,
            negation: None,
            last_coffee: None,
        }
    }

    /// Reads the token at the cursor (and whatever it spans) and moves on.
    fn step(&mut self) {
        let tokens = self.tokens;
        let w = tokens[self.i].as_str();
        let clause = self.clauses.len() - 1;
        if is_negation(w) {
            self.clauses[clause].negated = true;
        }
        if self.item(w, clause) {
            return;
        }
        if is_negation(w) && number_word(w).is_none() {
            // Understood once it reaches an item; a separator first makes
            // the clause unclear.
            self.negation.get_or_insert_with(|| w.to_owned());
            self.i += 1;
            return;
        }
        if let Some(q) = coffee_qualifier(w) {
            if self.qualifier(w, q, clause) {
                return;
            }
        }
        if w == "half"
            && tokens.get(self.i + 1).is_some_and(|t| t == "a")
            && tokens.get(self.i + 2).is_some_and(|t| t == "dozen")
        {
            self.set_pending(6, "half a dozen".into(), clause);
            self.i += 3;
            return;
        }
        if w.chars().all(|c| c.is_ascii_digit()) {
            // Saturate absurd digit strings; the clamp reports them.
            self.set_pending(w.parse::<u64>().unwrap_or(u64::MAX), w.to_owned(), clause);
        } else if let Some(n) = number_word(w) {
            self.spelled_count(w, n, clause);
        } else if is_separator(w) {
            self.separator(clause);
        } else if is_unit_or_adjective(w) {
            // Keeps the pending quantity: "two cups of iced coffee".
        } else if is_filler(w) {
            // No content; a pending quantity survives ("two please burgers").
        } else if self.pending.take().is_some() {
            self.clauses[clause].unclear = true;
            self.unknown.push(w.to_string());
        } else {
            self.clauses[clause].unclear = true;
            self.ignored.push(w.to_string());
        }
        self.i += 1;
    }

    /// An item mention (or a typo of one) at the cursor: counts it with the
    /// pending quantity or a count written after it. False when there is none.
    fn item(&mut self, w: &str, clause: usize) -> bool {
        let tokens = self.tokens;
        let i = self.i;
        let found = match item_at(tokens, i) {
            Some((what, span)) => Some((what, span)),
            None => typo_item(w).map(|(what, word)| {
                self.corrected.push(Correction {
                    written: w.to_owned(),
                    read_as: word.to_owned(),
                });
                (what, 1)
            }),
        };
        let Some((what, span)) = found else {
            return false;
        };
        let (item, qualified) = match what {
            Ok(item) => (item, item == Item::IcedCoffee),
            Err(_) => {
                // The nearest qualifier within the two words before decides.
                let q = (i.saturating_sub(2)..i)
                    .rev()
                    .find_map(|k| coffee_qualifier(&tokens[k]));
                let item = if q == Some(Coffee::Iced) {
                    Item::IcedCoffee
                } else {
                    Item::HotCoffee
                };
                (item, q.is_some())
            }
        };
        let idx = item_index(item);
        self.i += span;
        let (count, bare) = match self.pending.take() {
            Some((n, written)) => (n, self.negation.is_some() && is_article(&written)),
            // A count written after the item ("hamburger: 3", "meds x2"),
            // unless it starts the next mention ("burger 2 coffees").
            None => match postfix_count(tokens, self.i) {
                Some((n, used)) => {
                    self.i += used;
                    self.clauses[clause].numbers.push(n);
                    (n, false)
                }
                None => (1, true),
            },
        };
        let count = self.mention(clause, idx, count, bare);
        self.last_coffee = matches!(item, Item::HotCoffee | Item::IcedCoffee).then(|| {
            (
                clause,
                self.clauses[clause].items.len() - 1,
                count,
                qualified,
            )
        });
        true
    }

    /// A coffee qualifier (`q`, written `w`) that refers to a coffee instead
    /// of preceding one: a new mention ("one iced", "two hot ones") or which
    /// coffee the last one was ("two coffees, hot ones"). False when the
    /// word is no such reference.
    fn qualifier(&mut self, w: &str, q: Coffee, clause: usize) -> bool {
        let tokens = self.tokens;
        let i = self.i;
        let pronoun = matches!(tokens.get(i + 1).map(String::as_str), Some("one" | "ones"));
        let after = i + 1 + usize::from(pronoun);
        let item_follows =
            !pronoun && (i + 1..(i + 3).min(tokens.len())).any(|j| item_at(tokens, j).is_some());
        let ends = after >= tokens.len() || is_separator(&tokens[after]);
        let refers = !item_follows && (pronoun || ends);
        let new_mention = self.pending.is_some() && coffee_seen(&self.clauses);
        let requalify = self.pending.is_none() && self.last_coffee.is_some();
        if !(refers && (new_mention || requalify)) {
            return false;
        }
        let idx = item_index(if q == Coffee::Iced {
            Item::IcedCoffee
        } else {
            Item::HotCoffee
        });
        match self.pending.take() {
            // "one iced", "two hot ones", "a hot one": a new coffee mention.
            Some((n, written)) => {
                let bare = self.negation.is_some() && is_article(&written);
                let count = self.mention(clause, idx, n, bare);
                self.last_coffee =
                    Some((clause, self.clauses[clause].items.len() - 1, count, true));
            }
            // "two coffees, hot ones": says which coffee the last one was.
            None => match self.last_coffee {
                Some((c, pos, n, qualified)) if !qualified || self.clauses[c].items[pos] == idx => {
                    let old = self.clauses[c].items[pos];
                    if old != idx {
                        self.sums[old] = self.sums[old].saturating_sub(n);
                        self.sums[idx] = self.sums[idx].saturating_add(n);
                        self.clauses[c].items[pos] = idx;
                    }
                    self.last_coffee = Some((c, pos, n, true));
                }
                // "two iced coffees, hot ones": which is it?
                _ => {
                    self.clauses[clause].unclear = true;
                    self.ignored.push(w.to_owned());
                }
            },
        }
        self.i = after;
        true
    }

    /// A number word `w` (worth `n`) at the cursor.
    fn spelled_count(&mut self, w: &str, n: u64, clause: usize) {
        let tokens = self.tokens;
        // `twenty one`: a tens word followed by a unit word.
        let unit = tokens
            .get(self.i + 1)
            .and_then(|t| number_word(t))
            .filter(|&u| (1..=9).contains(&u));
        match (tens_word(w), unit) {
            (Some(t), Some(u)) if t < 100 => {
                self.set_pending(t + u, format!("{w} {}", tokens[self.i + 1]), clause);
                self.i += 1;
            }
            _ => {
                // `a couple of`, `a pair of`, `a dozen`: the article does not add.
                let multiplier_follows = matches!(
                    tokens.get(self.i + 1).map(String::as_str),
                    Some("couple" | "pair" | "dozen")
                );
                if !(multiplier_follows && matches!(w, "a" | "an")) {
                    self.set_pending(n, w.to_owned(), clause);
                }
            }
        }
    }

    /// A separator ends the clause; a quantity or negation left waiting
    /// makes it unclear.
    fn separator(&mut self, clause: usize) {
        if let Some((_, old)) = self.pending.take() {
            self.dangling.push(old);
            self.clauses[clause].unclear = true;
        }
        if let Some(neg) = self.negation.take() {
            self.clauses[clause].unclear = true;
            self.ignored.push(neg);
        }
        self.clauses.push(Clause::default());
    }

    /// A quantity waits for its item; one that replaces another leaves the
    /// first dangling.
    fn set_pending(&mut self, n: u64, written: String, clause: usize) {
        if let Some((_, old)) = self.pending.replace((n, written)) {
            self.dangling.push(old);
            self.clauses[clause].unclear = true;
        }
        self.clauses[clause].numbers.push(n);
    }

    /// Records one mention of item `idx` with `count` in `clause`; a pending
    /// negation makes a bare mention (or one counted by an article) 0 and is
    /// spent. Returns the count added.
    fn mention(&mut self, clause: usize, idx: usize, count: u64, bare: bool) -> u64 {
        let clause = &mut self.clauses[clause];
        let (count, bare) = match self.negation.take() {
            // "don't want medicine", "without coffee", "not a burger": none.
            Some(_) if bare || count == 0 => (0, false),
            // "not 3 burgers": which number is meant is unclear.
            Some(_) => {
                clause.unclear = true;
                (count, false)
            }
            None => (count, bare),
        };
        clause.items.push(idx);
        clause.bare.push(bare);
        self.sums[idx] = self.sums[idx].saturating_add(count);
        count
    }

    /// What is left waiting at the end makes the last clause unclear; the
    /// sums become the (clamped) order.
    fn finish(mut self) -> ParsedOrder {
        if let Some((_, old)) = self.pending.take() {
            self.dangling.push(old);
            if let Some(c) = self.clauses.last_mut() {
                c.unclear = true;
            }
        }
        if let Some(neg) = self.negation.take() {
            self.ignored.push(neg);
            if let Some(c) = self.clauses.last_mut() {
                c.unclear = true;
            }
        }
        let mut order = Order::default();
        let mut clamped = Vec::new();
        for (idx, &item) in Item::ALL.iter().enumerate() {
            let n = self.sums[idx];
            if n > u64::from(MAX_COUNT) {
                clamped.push(Clamp { item, requested: n });
            }
            *order.get_mut(item) = n.min(u64::from(MAX_COUNT)) as u32;
        }
        let analysis = analyse(&self.clauses, &order, self.dangling);
        ParsedOrder {
            order,
            unknown: self.unknown,
            ignored: self.ignored,
            clamped,
            corrected: self.corrected,
            analysis,
        }
    }
}

/// `a`, `an`: a count that a negation before it cancels ("not a coffee").
fn is_article(written: &str) -> bool {
    matches!(written, "a" | "an")
}

/// Whether a coffee was named in an earlier clause or this one.
fn coffee_seen(clauses: &[Clause]) -> bool {
    let (hot, iced) = (item_index(Item::HotCoffee), item_index(Item::IcedCoffee));
    clauses
        .iter()
        .any(|c| c.items.iter().any(|&x| x == hot || x == iced))
}

/// Item words a misspelling may stand for (words of five letters or more:
/// shorter ones are too close to ordinary words).
const TYPO_VOCABULARY: &[(&str, Result<Item, Coffee>)] = &[
    ("burger", Ok(Item::Hamburger)),
    ("burgers", Ok(Item::Hamburger)),
    ("hamburger", Ok(Item::Hamburger)),
    ("hamburgers", Ok(Item::Hamburger)),
    ("cheeseburger", Ok(Item::Hamburger)),
    ("cheeseburgers", Ok(Item::Hamburger)),
    ("coffee", Err(Coffee::Plain)),
    ("coffees", Err(Coffee::Plain)),
    ("latte", Err(Coffee::Plain)),
    ("lattes", Err(Coffee::Plain)),
    ("espresso", Err(Coffee::Plain)),
    ("espressos", Err(Coffee::Plain)),
    ("cappuccino", Err(Coffee::Plain)),
    ("cappuccinos", Err(Coffee::Plain)),
    ("americano", Err(Coffee::Plain)),
    ("americanos", Err(Coffee::Plain)),
    ("frappe", Ok(Item::IcedCoffee)),
    ("frappes", Ok(Item::IcedCoffee)),
    ("medicine", Ok(Item::Medicine)),
    ("medicines", Ok(Item::Medicine)),
    ("medication", Ok(Item::Medicine)),
    ("medications", Ok(Item::Medicine)),
    ("painkiller", Ok(Item::Medicine)),
    ("painkillers", Ok(Item::Medicine)),
    ("tablets", Ok(Item::Medicine)),
    ("aspirin", Ok(Item::Medicine)),
    ("aspirins", Ok(Item::Medicine)),
];

/// Ordinary words one letter away from an item word: never read as items.
const NOT_TYPOS: &[&str] = &[
    "toffee", "toffees", "table", "tables", "burner", "burners", "later", "latter", "tablet",
    "letter", "lotte", "copper",
];

/// A misspelt item word (`hamburgr`, `cofee`, `expresso`, `medecine`):
/// within one edit (two for words of eight letters or more) of exactly one
/// item's words, and no word the parser knows otherwise.
fn typo_item(w: &str) -> Option<(Result<Item, Coffee>, &'static str)> {
    if w.chars().count() < 5
        || !w.chars().all(|c| c.is_alphabetic())
        || NOT_TYPOS.contains(&w)
        || number_word(w).is_some()
        || is_separator(w)
        || is_unit_or_adjective(w)
        || is_filler(w)
        || is_negation(w)
        || coffee_qualifier(w).is_some()
    {
        return None;
    }
    let max = if w.chars().count() >= 8 { 2 } else { 1 };
    let mut best: Option<(usize, Result<Item, Coffee>, &'static str)> = None;
    let mut tie = false;
    for &(word, what) in TYPO_VOCABULARY {
        let d = strsim::damerau_levenshtein(w, word);
        if d == 0 || d > max {
            continue;
        }
        match best {
            Some((bd, bw, _)) if d == bd => tie |= bw != what,
            Some((bd, _, _)) if d > bd => {}
            _ => {
                best = Some((d, what, word));
                tie = false;
            }
        }
    }
    match best {
        Some((_, what, word)) if !tie => Some((what, word)),
        _ => None,
    }
}

/// The per-item analysis from the clauses (module docs).
fn analyse(clauses: &[Clause], order: &Order, dangling: Vec<String>) -> OrderAnalysis {
    let mut a = OrderAnalysis {
        complete: clauses.iter().all(|c| !c.unclear),
        dangling,
        certain: [true; 4],
        ..OrderAnalysis::default()
    };
    let clamp = |n: u64| n.min(u64::from(MAX_COUNT)) as u32;
    // An unclear clause without items may be about a neighbour's items
    // (skipping empty clauses, such as the one between "," and "and").
    let neighbours = |k: usize| -> Vec<usize> {
        let mut out = Vec::new();
        let before = (0..k)
            .rev()
            .find(|&j| !clauses[j].items.is_empty() || clauses[j].unclear);
        let after =
            (k + 1..clauses.len()).find(|&j| !clauses[j].items.is_empty() || clauses[j].unclear);
        for j in [before, after].into_iter().flatten() {
            if clauses[j].items.is_empty() && clauses[j].unclear {
                out.push(j);
            }
        }
        out
    };
    for (k, c) in clauses.iter().enumerate() {
        let near = neighbours(k);
        for (pos, &idx) in c.items.iter().enumerate() {
            a.mentioned[idx] = true;
            let mut unclear = c.unclear;
            let mut negated = c.negated;
            let sup = &mut a.supported[idx];
            // 1 only for a mention without a count of its own: "3 burgers
            // for my kids" supports 3, not 1.
            if c.bare.get(pos).copied().unwrap_or(true) {
                sup.push(1);
            }
            sup.extend(c.numbers.iter().map(|&n| clamp(n)));
            for &j in &near {
                unclear = true;
                negated |= clauses[j].negated;
                sup.extend(clauses[j].numbers.iter().map(|&n| clamp(n)));
            }
            if negated {
                sup.push(0);
            }
            if unclear {
                a.certain[idx] = false;
            }
        }
    }
    for (idx, &item) in Item::ALL.iter().enumerate() {
        if !a.mentioned[idx] {
            // Never named: 0 is certain.
            continue;
        }
        a.supported[idx].push(order.get(item));
        a.supported[idx].sort_unstable();
        a.supported[idx].dedup();
    }
    a
}

/// Parses the order file's JSON; `path` names the source in errors.
pub fn order_from_json_str(text: &str, path: &Path) -> Result<Order, OrderError> {
    let v: serde_json::Value = serde_json::from_str(text)
        .map_err(|e| OrderError::Json(crate::files::JsonSyntaxError::new(path, &e)))?;
    let obj = v.as_object().ok_or_else(|| OrderError::NotObject {
        path: path.to_path_buf(),
    })?;
    let mut order = Order::default();
    for (key, value) in obj {
        let p = || path.to_path_buf();
        let item = Item::from_key(key).ok_or_else(|| OrderError::UnknownKey {
            path: p(),
            key: key.clone(),
        })?;
        let shown = value.to_string();
        let n = match value {
            serde_json::Value::Number(n) => {
                if let Some(u) = n.as_u64() {
                    u
                } else if n.as_i64().is_some() {
                    return Err(OrderError::Negative {
                        path: p(),
                        key: key.clone(),
                        value: shown,
                    });
                } else {
                    // A float: integral values such as 2.0 are still not integers.
                    return Err(OrderError::NotInteger {
                        path: p(),
                        key: key.clone(),
                        value: shown,
                    });
                }
            }
            _ => {
                return Err(OrderError::NotInteger {
                    path: p(),
                    key: key.clone(),
                    value: shown,
                })
            }
        };
        if n > u64::from(MAX_COUNT) {
            return Err(OrderError::TooLarge {
                path: p(),
                key: key.clone(),
                value: shown,
            });
        }
        *order.get_mut(item) = n as u32;
    }
    Ok(order)
}

/// Reads and validates an order file.
pub fn read_order_file(path: &Path) -> Result<Order, OrderError> {
    // The limits tree and world files have (a device, a huge file).
    let text = files::read_text(path)?;
    order_from_json_str(&text, path)
}

/// The order file's text: keys in the original order, 2-space indent.
pub fn order_to_json_string(order: &Order) -> String {
    let mut s = serde_json::to_string_pretty(order).unwrap_or_default();
    if s.is_empty() {
        // Serialising four integers cannot fail; keep a valid file regardless.
        s = format!(
            "{{\"hamburger\": {}, \"iced_coffee\": {}, \"hot_coffee\": {}, \"medicine\": {}}}",
            order.hamburger, order.iced_coffee, order.hot_coffee, order.medicine
        );
    }
    s
}

/// Writes an order file atomically.
pub fn write_order_file(path: &Path, order: &Order) -> Result<(), FileError> {
    files::write_atomic(path, &order_file_bytes(order))
}

/// The order file's bytes ([`order_to_json_string`] and a newline).
pub fn order_file_bytes(order: &Order) -> Vec<u8> {
    let mut s = order_to_json_string(order);
    s.push('\n');
    s.into_bytes()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokenizer_splits_digits_and_punctuation() {
        assert_eq!(
            tokenize("2x Burgers, first-aid."),
            vec!["2", "x", "burgers", ",", "first", "aid", "."]
        );
    }
}
