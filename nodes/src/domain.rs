//! The vocabulary of the shopping task, shared by the leaves, the policies
//! and the files: items, orders, directions, points of interest, actions.
//!
//! String forms are the original stack's (`left---hamburger_store`,
//! `"left --- pharmacy"`, `{"hamburger": 3, ...}`), so its files and topics
//! stay compatible.

use serde::{Deserialize, Serialize};
use std::fmt;

/// A graspable item kind; the keys of the order file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Item {
    Hamburger,
    IcedCoffee,
    HotCoffee,
    Medicine,
}

impl Item {
    /// In the order file's key order.
    pub const ALL: [Item; 4] = [
        Item::Hamburger,
        Item::IcedCoffee,
        Item::HotCoffee,
        Item::Medicine,
    ];

    pub fn key(self) -> &'static str {
        match self {
            Item::Hamburger => "hamburger",
            Item::IcedCoffee => "iced_coffee",
            Item::HotCoffee => "hot_coffee",
            Item::Medicine => "medicine",
        }
    }

    pub fn from_key(s: &str) -> Option<Item> {
        Item::ALL.iter().copied().find(|i| i.key() == s)
    }
}

impl fmt::Display for Item {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.key())
    }
}

/// The most of one item an order may ask for.
pub const MAX_COUNT: u32 = 20;

/// Remaining (or requested) counts per item: the original
/// `target_object_grasping.json`, `{"hamburger": 3, "iced_coffee": 2, ...}`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Order {
    pub hamburger: u32,
    pub iced_coffee: u32,
    pub hot_coffee: u32,
    pub medicine: u32,
}

impl Order {
    /// An order of `hamburger`, `iced_coffee`, `hot_coffee` and `medicine`
    /// (the field order, which is [`Item::ALL`]'s).
    pub const fn new(hamburger: u32, iced_coffee: u32, hot_coffee: u32, medicine: u32) -> Order {
        Order {
            hamburger,
            iced_coffee,
            hot_coffee,
            medicine,
        }
    }

    /// The original's example order.
    pub const EXAMPLE: Order = Order {
        hamburger: 3,
        iced_coffee: 2,
        hot_coffee: 3,
        medicine: 1,
    };

    pub fn get(&self, item: Item) -> u32 {
        match item {
            Item::Hamburger => self.hamburger,
            Item::IcedCoffee => self.iced_coffee,
            Item::HotCoffee => self.hot_coffee,
            Item::Medicine => self.medicine,
        }
    }

    pub fn get_mut(&mut self, item: Item) -> &mut u32 {
        match item {
            Item::Hamburger => &mut self.hamburger,
            Item::IcedCoffee => &mut self.iced_coffee,
            Item::HotCoffee => &mut self.hot_coffee,
            Item::Medicine => &mut self.medicine,
        }
    }

    /// The items with a count, as `2 hamburger, 1 medicine` (keys in
    /// [`Item::ALL`] order); empty when nothing is counted.
    pub fn summary(&self) -> String {
        let parts: Vec<String> = Item::ALL
            .iter()
            .filter(|&&i| self.get(i) > 0)
            .map(|&i| format!("{} {}", self.get(i), i.key()))
            .collect();
        parts.join(", ")
    }

    /// Total number of items still wanted.
    pub fn total(&self) -> u32 {
        Item::ALL.iter().map(|&i| self.get(i)).sum()
    }

    /// Nothing left to collect.
    pub fn is_complete(&self) -> bool {
        self.total() == 0
    }

    /// One `item` was collected (a verified grasp): its count drops by one,
    /// never below zero. Returns whether the count was above zero.
    pub fn decrement(&mut self, item: Item) -> bool {
        let c = self.get_mut(item);
        let had = *c > 0;
        *c = c.saturating_sub(1);
        had
    }
}

impl fmt::Display for Order {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "hamburger={}, iced_coffee={}, hot_coffee={}, medicine={}",
            self.hamburger, self.iced_coffee, self.hot_coffee, self.medicine
        )
    }
}

/// A branch at a junction, as seen by the robot facing the signboard.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    Left,
    Straight,
    Right,
}

impl Direction {
    pub const ALL: [Direction; 3] = [Direction::Left, Direction::Straight, Direction::Right];

    pub fn label(self) -> &'static str {
        match self {
            Direction::Left => "left",
            Direction::Straight => "straight",
            Direction::Right => "right",
        }
    }

    pub fn from_label(s: &str) -> Option<Direction> {
        Direction::ALL.iter().copied().find(|d| d.label() == s)
    }

    /// The paper's direction code: 1 left, 2 straight, 3 right.
    pub fn code(self) -> u8 {
        match self {
            Direction::Left => 1,
            Direction::Straight => 2,
            Direction::Right => 3,
        }
    }

    pub fn from_code(c: u8) -> Option<Direction> {
        match c {
            1 => Some(Direction::Left),
            2 => Some(Direction::Straight),
            3 => Some(Direction::Right),
            _ => None,
        }
    }

    /// Heading change when taking this branch, radians (CCW +).
    pub fn turn_angle(self) -> f64 {
        match self {
            Direction::Left => std::f64::consts::FRAC_PI_2,
            Direction::Straight => 0.0,
            Direction::Right => -std::f64::consts::FRAC_PI_2,
        }
    }
}

/// A store type.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StoreType {
    ConvenienceStore,
    HamburgerStore,
    Pharmacy,
    Cafe,
}

impl StoreType {
    /// In the order of the paper's store-action codes 1..=4.
    pub const ALL: [StoreType; 4] = [
        StoreType::ConvenienceStore,
        StoreType::HamburgerStore,
        StoreType::Pharmacy,
        StoreType::Cafe,
    ];

    pub fn label(self) -> &'static str {
        match self {
            StoreType::ConvenienceStore => "convenience_store",
            StoreType::HamburgerStore => "hamburger_store",
            StoreType::Pharmacy => "pharmacy",
            StoreType::Cafe => "cafe",
        }
    }

    pub fn from_label(s: &str) -> Option<StoreType> {
        StoreType::ALL.iter().copied().find(|t| t.label() == s)
    }

    /// The paper's store-action code: 1 convenience, 2 hamburger, 3 pharmacy, 4 cafe.
    pub fn code(self) -> u8 {
        match self {
            StoreType::ConvenienceStore => 1,
            StoreType::HamburgerStore => 2,
            StoreType::Pharmacy => 3,
            StoreType::Cafe => 4,
        }
    }

    pub fn from_code(c: u8) -> Option<StoreType> {
        StoreType::ALL.iter().copied().find(|t| t.code() == c)
    }
}

/// What a signboard arrow points at: a store type or the pickup point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Poi {
    Store(StoreType),
    Pickup,
}

impl Poi {
    pub fn label(self) -> &'static str {
        match self {
            Poi::Store(s) => s.label(),
            Poi::Pickup => "pickup",
        }
    }

    pub fn from_label(s: &str) -> Option<Poi> {
        if s == "pickup" {
            Some(Poi::Pickup)
        } else {
            StoreType::from_label(s).map(Poi::Store)
        }
    }
}

/// The second half of a next action: enter a store, keep exploring, or go
/// to the pickup point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Target {
    Store(StoreType),
    Continue,
    Pickup,
}

impl Target {
    pub fn label(self) -> &'static str {
        match self {
            Target::Store(s) => s.label(),
            Target::Continue => "continue",
            Target::Pickup => "pickup",
        }
    }

    pub fn from_label(s: &str) -> Option<Target> {
        match s {
            "continue" => Some(Target::Continue),
            "pickup" => Some(Target::Pickup),
            _ => StoreType::from_label(s).map(Target::Store),
        }
    }

    /// The paper's store-action code (1..=4 stores, 5 continue or pickup).
    pub fn code(self) -> u8 {
        match self {
            Target::Store(s) => s.code(),
            Target::Continue | Target::Pickup => 5,
        }
    }
}

/// A junction decision: `/next_controller_action`, e.g. `left---hamburger_store`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct NextAction {
    pub direction: Direction,
    pub target: Target,
}

impl NextAction {
    pub fn new(direction: Direction, target: Target) -> Self {
        NextAction { direction, target }
    }

    /// The paper's constrained code `<d>|||<a>`.
    pub fn code(&self) -> String {
        format!("{}|||{}", self.direction.code(), self.target.code())
    }

    /// Parses the original topic form, as the original MainController does:
    /// split at the first `---`, strip, lower-case.
    pub fn parse_topic(s: &str) -> Option<NextAction> {
        let (d, t) = s.split_once("---")?;
        let d = Direction::from_label(&d.trim().to_lowercase())?;
        let t = Target::from_label(&t.trim().to_lowercase())?;
        Some(NextAction::new(d, t))
    }
}

/// The names of directions, store types and POIs are their labels.
macro_rules! display_label {
    ($($t:ty),*) => {$(
        impl fmt::Display for $t {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.label())
            }
        }
    )*};
}

display_label!(Direction, StoreType, Poi);

impl fmt::Display for NextAction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}---{}", self.direction.label(), self.target.label())
    }
}
