//! The history of a run: junction visits, decisions, store entries, grasps.
//!
//! - **One clock** (the original stamped junction lines with wall-clock
//!   time and action lines with ROS time: docs/original-stack.md O1): every
//!   event carries `t`, robot time in seconds since the run started, and `unix`, the
//!   wall-clock time of the run start plus `t`. The wall clock is read once,
//!   by whoever starts the run ([`HistoryClock::new`]); nothing reads it later.
//! - **JSON Lines** (`history.jsonl`): one event per line, appended and
//!   flushed per event ([`HistoryWriter`]), read back by [`read_jsonl`].
//! - **Text form**: [`render_line`] writes the original
//!   `historical_robot_trajectory.json` line formats; [`parse_text_log`]
//!   reads the authors' text log back into events, tolerating malformed lines.
//! - **Collected items** are recorded from verified grasps (`Grasp`,
//!   `Collected` events), never inferred from a smaller order file (the
//!   original logged any decrease, even a new smaller order, as "retrieved":
//!   docs/original-stack.md O12).
//! - **Facts**: [`HistoryFacts`] is the bounded summary a policy needs
//!   (visited store instances, tried branches, recent decisions, counts),
//!   used in prompts instead of the ever-growing log (docs/original-stack.md O6).

mod event;
mod facts;
mod jsonl;
mod text;

pub use event::{Event, EventKind, HistoryClock};
pub use facts::{
    HistoryFacts, RecentDecision, TriedBranch, VisitFacts, MAX_VISITS_PER_INSTANCE,
    RECENT_DECISIONS, RECORD_STAND_OFF_M, SAME_PLACE_M, WATCHDOG_DECISIONS,
};
pub use jsonl::{parse_jsonl, read_any, read_jsonl, HistoryError, HistoryWriter};
pub use text::{action_text, parse_text_log, render_line, render_text, TextLog, TextWarning};
