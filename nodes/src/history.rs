//! The history of a run: junction visits, decisions, store entries, grasps.
//!
//! - **One clock** (fixing the original's bug 1, which stamped junction lines
//!   with wall-clock time and action lines with ROS time): every event carries
//!   `t`, robot time in seconds since the run started, and `unix`, the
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
//!   bug 12).
//! - **Facts**: [`HistoryFacts`] is the bounded summary a policy needs
//!   (visited store instances, tried branches, recent decisions, counts),
//!   used in prompts instead of the ever-growing log (original bug 6).

use crate::domain::{Direction, Item, NextAction, Order, Poi, StoreType, Target};
use crate::files::{FileError, FileQueue, JsonlWriter, LineWriter};
use crate::semantic_map::{junction_number, parse_pair, RobotPose2d, StoreInstance};
use chrono::{DateTime, FixedOffset, NaiveDateTime};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::path::{Path, PathBuf};

/// What happened.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EventKind {
    /// The user's order text arrived.
    OrderReceived { text: String },
    /// The robot stopped at a junction and mapped it.
    JunctionVisit {
        junction: String,
        pose: RobotPose2d,
        /// Pair strings as in the map, `"left --- pharmacy"`.
        pairs: Vec<String>,
    },
    /// A policy chose the next action at a junction.
    Decision {
        junction: String,
        action: NextAction,
        policy: String,
        reason: String,
    },
    /// The robot tried to enter a store.
    StoreEntry {
        junction: String,
        direction: Direction,
        store: StoreType,
        success: bool,
    },
    /// One grasp attempt (success = verified: the object is gone from the shelf).
    Grasp { item: Item, success: bool },
    /// Items collected in one store visit.
    Collected { items: Order },
    /// A store visit's grasping ended. `shelf_done`: the whole shelf was
    /// looked over and nothing wanted was in sight; false when the visit
    /// was cut short (a failure, a timeout, a halt) or gave up on wanted
    /// items, i.e. wanted stock may be left there.
    VisitEnded { shelf_done: bool },
}

/// One history event on the run's single clock.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// Robot time, seconds since the run started.
    pub t: f64,
    /// Wall-clock unix time: run start + `t`.
    pub unix: f64,
    #[serde(flatten)]
    pub kind: EventKind,
}

/// The run's clock: robot time plus the wall-clock time of the run start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HistoryClock {
    pub run_start_unix: f64,
}

impl HistoryClock {
    /// `run_start_unix` is read once, outside any tick, by the run's owner.
    pub fn new(run_start_unix: f64) -> Self {
        HistoryClock { run_start_unix }
    }

    /// An event at robot time `t`.
    pub fn event(&self, t: f64, kind: EventKind) -> Event {
        Event {
            t,
            unix: self.run_start_unix + t,
            kind,
        }
    }
}

/// Appends events to `history.jsonl`, one flushed line each, and keeps the
/// running [`HistoryFacts`].
#[derive(Debug)]
pub struct HistoryWriter {
    clock: HistoryClock,
    out: JsonlWriter,
    facts: HistoryFacts,
    /// The original text form, appended per event (times in UTC).
    text: Option<LineWriter>,
}

impl HistoryWriter {
    /// Creates (truncates) `path`.
    pub fn create(path: &Path, clock: HistoryClock) -> Result<Self, FileError> {
        Ok(HistoryWriter {
            clock,
            out: JsonlWriter::create(path)?,
            facts: HistoryFacts::default(),
            text: None,
        })
    }

    /// Also writes the original text log (`historical_robot_trajectory.json`)
    /// at `path` (created, truncated), one line per event as it happens, so
    /// a killed run leaves it as current as `history.jsonl`.
    pub fn with_text(mut self, path: &Path) -> Result<Self, FileError> {
        self.text = Some(LineWriter::create(path)?);
        Ok(self)
    }

    /// From now on both files are written through `queue` (the writer
    /// thread: a tick recording an event does not wait on the disk).
    pub fn queued(mut self, queue: &FileQueue) -> Result<Self, FileError> {
        self.out = self.out.queued(queue)?;
        self.text = match self.text.take() {
            Some(t) => Some(t.queued(queue)?),
            None => None,
        };
        Ok(self)
    }

    /// Continues an existing `history.jsonl` (a resumed run): its events
    /// rebuild the facts, new events are appended. A missing file starts empty.
    pub fn open_append(path: &Path, clock: HistoryClock) -> Result<Self, HistoryError> {
        let facts = match std::fs::metadata(path) {
            Ok(_) => HistoryFacts::from_events(&read_jsonl(path)?),
            Err(_) => HistoryFacts::default(),
        };
        Ok(HistoryWriter {
            clock,
            out: JsonlWriter::open_append(path)?,
            facts,
            text: None,
        })
    }

    /// Records an event at robot time `t`: writes it and updates the facts.
    pub fn record(&mut self, t: f64, kind: EventKind) -> Result<Event, FileError> {
        let ev = self.clock.event(t, kind);
        self.out.append(&ev)?;
        self.facts.apply(&ev);
        if let Some(w) = self.text.as_mut() {
            if let Some(line) = render_line(&ev, utc()) {
                w.line(&line)?;
            }
        }
        Ok(ev)
    }

    pub fn facts(&self) -> &HistoryFacts {
        &self.facts
    }

    pub fn clock(&self) -> HistoryClock {
        self.clock
    }
}

/// A history file that could not be read.
#[derive(Debug, thiserror::Error)]
pub enum HistoryError {
    #[error(transparent)]
    File(#[from] FileError),
    /// Not a readable input file (a device, too large, not UTF-8).
    #[error("history: {0}")]
    Read(#[from] canopy_diag::ReadError),
    #[error("history {path}: line {line}: {message}")]
    Line {
        path: PathBuf,
        line: usize,
        message: String,
    },
}

/// Reads a `history.jsonl` file. Blank lines are skipped; a bad line is an
/// error naming the line, except a truncated last line (a crash mid-write),
/// which is dropped.
pub fn read_jsonl(path: &Path) -> Result<Vec<Event>, HistoryError> {
    let text = crate::files::read_text(path)?;
    parse_jsonl(&text, path)
}

/// Parses JSON Lines history text; `path` names the source in errors.
pub fn parse_jsonl(text: &str, path: &Path) -> Result<Vec<Event>, HistoryError> {
    let mut out = Vec::new();
    let complete = text.ends_with('\n');
    let lines: Vec<&str> = text.lines().collect();
    for (i, line) in lines.iter().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str::<Event>(line) {
            Ok(ev) => out.push(ev),
            Err(_) if i + 1 == lines.len() && !complete => break,
            Err(e) => {
                return Err(HistoryError::Line {
                    path: path.to_path_buf(),
                    line: i + 1,
                    message: e.to_string(),
                })
            }
        }
    }
    Ok(out)
}

/// `junction_3` → `junction 3` as the original text writes it; other names as they are.
fn text_junction(name: &str) -> String {
    match junction_number(name) {
        Some(n) => format!("junction {n}"),
        None => name.to_string(),
    }
}

fn text_time(unix: f64, offset: FixedOffset) -> String {
    let secs = unix.floor();
    let dt = if secs.is_finite() && secs.abs() < 1e15 {
        DateTime::from_timestamp(secs as i64, 0)
    } else {
        None
    };
    match dt {
        Some(d) => d
            .with_timezone(&offset)
            .format("%Y-%m-%dT%H:%M:%S")
            .to_string(),
        None => "0000-00-00T00:00:00".to_string(),
    }
}

/// The original "the robot is …" movement phrase for an action.
pub fn action_text(action: &NextAction) -> String {
    let motion = match action.direction {
        Direction::Left => "the robot is turning to the left".to_string(),
        Direction::Right => "the robot is turning to the right".to_string(),
        Direction::Straight => "the robot is going straight forward".to_string(),
    };
    let then = match action.target {
        Target::Continue => "just continue".to_string(),
        t => format!("enter the {}", t.label()),
    };
    format!("{motion}, and then {then}.")
}

/// Renders one event as a line of the original text log, with its time in
/// `offset` (the original used the robot's local time). Events the original
/// never logged (store entries, single grasps) give `None`; `Collected` with
/// nothing in it too.
pub fn render_line(ev: &Event, offset: FixedOffset) -> Option<String> {
    let body = match &ev.kind {
        EventKind::JunctionVisit {
            junction,
            pose,
            pairs,
        } => format!(
            "the robot has stopped at {} (pose: x={:.3}, y={:.3}, yaw={:.3}), and it observes: {}.",
            text_junction(junction),
            pose.x,
            pose.y,
            pose.yaw,
            pairs.join("; ")
        ),
        EventKind::Decision { action, .. } => action_text(action),
        EventKind::Collected { items } => {
            let parts: Vec<String> = Item::ALL
                .iter()
                .filter(|&&i| items.get(i) > 0)
                .map(|&i| format!("{} {}", items.get(i), i.key()))
                .collect();
            if parts.is_empty() {
                return None;
            }
            format!("the robot successfully retrieved {}.", parts.join(", "))
        }
        EventKind::OrderReceived { text } => {
            format!("The robot receives a command from the user: {text}")
        }
        EventKind::StoreEntry { .. } | EventKind::Grasp { .. } | EventKind::VisitEnded { .. } => {
            return None
        }
    };
    Some(format!("[{}] {}", text_time(ev.unix, offset), body))
}

/// UTC, the zone the text log is written in.
fn utc() -> FixedOffset {
    chrono::Offset::fix(&chrono::Utc)
}

/// Renders a whole history as the original text log (one line per event
/// that has a text form, each ending in a newline).
pub fn render_text(events: &[Event], offset: FixedOffset) -> String {
    let mut s = String::new();
    for ev in events {
        if let Some(l) = render_line(ev, offset) {
            s.push_str(&l);
            s.push('\n');
        }
    }
    s
}

/// A line of a text log that could not be turned into an event.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct TextWarning {
    /// 1-based line number.
    pub line: usize,
    pub message: String,
}

/// The events read from an original text log, and what was skipped.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TextLog {
    pub events: Vec<Event>,
    pub warnings: Vec<TextWarning>,
}

/// Parses the original text log (`historical_robot_trajectory.json`, plain
/// text despite its name). Never fails: lines it cannot read become warnings.
///
/// - Times are read as written and taken as UTC (the original wrote local
///   time without a zone); `t` and `unix` both carry that value, because the
///   original mixes clocks (bug 1) and no run start is known.
/// - Decision lines carry no junction: they are attributed to the junction
///   of the latest junction line (a decision before any junction line is a
///   warning), with policy `"original"`.
/// - The original's own malformed-input records
///   (`(next_controller_action malformed) raw: …`) are warnings.
pub fn parse_text_log(text: &str) -> TextLog {
    let mut log = TextLog::default();
    let mut current: Option<String> = None;
    for (i, raw) in text.lines().enumerate() {
        let lineno = i + 1;
        let line = raw.trim_end_matches('\r');
        if line.trim().is_empty() {
            continue;
        }
        let mut warn = |m: String| {
            log.warnings.push(TextWarning {
                line: lineno,
                message: m,
            })
        };
        let Some((stamp, body)) = split_stamp(line) else {
            warn("no [YYYY-MM-DDTHH:MM:SS] timestamp".into());
            continue;
        };
        let Some(unix) = stamp else {
            warn("unreadable timestamp".into());
            continue;
        };
        let body = body.trim();
        let kind = if let Some(rest) = body.strip_prefix("the robot has stopped at ") {
            match parse_junction_line(rest) {
                Ok(k) => {
                    if let EventKind::JunctionVisit { junction, .. } = &k {
                        current = Some(junction.clone());
                    }
                    k
                }
                Err(m) => {
                    warn(m);
                    continue;
                }
            }
        } else if body.starts_with("the robot is ") || body.starts_with("the robot will move ") {
            let action = match parse_action_line(body) {
                Ok(a) => a,
                Err(m) => {
                    warn(m);
                    continue;
                }
            };
            let Some(junction) = current.clone() else {
                warn("decision before any junction line".into());
                continue;
            };
            EventKind::Decision {
                junction,
                action,
                policy: "original".into(),
                reason: String::new(),
            }
        } else if let Some(rest) = body.strip_prefix("the robot successfully retrieved ") {
            match parse_retrieved(rest) {
                Ok(items) => EventKind::Collected { items },
                Err(m) => {
                    warn(m);
                    continue;
                }
            }
        } else if let Some(rest) = body.strip_prefix("The robot receives a command from the user:")
        {
            EventKind::OrderReceived {
                text: rest.trim().to_string(),
            }
        } else if body.starts_with("(next_controller_action malformed)")
            || body.starts_with("(semantic_mapping_entries parse error)")
        {
            warn(format!("the original logged malformed input: {body}"));
            continue;
        } else {
            warn(format!("unrecognised line: {}", clip(body)));
            continue;
        };
        log.events.push(Event {
            t: unix,
            unix,
            kind,
        });
    }
    log
}

fn clip(s: &str) -> String {
    let mut out: String = s.chars().take(80).collect();
    if s.chars().count() > 80 {
        out.push('…');
    }
    out
}

/// Splits `[2025-12-26T12:29:03] rest`; the stamp is `None` when unreadable.
fn split_stamp(line: &str) -> Option<(Option<f64>, &str)> {
    let rest = line.strip_prefix('[')?;
    let (stamp, body) = rest.split_once(']')?;
    let t = NaiveDateTime::parse_from_str(stamp.trim(), "%Y-%m-%dT%H:%M:%S")
        .ok()
        .map(|d| d.and_utc().timestamp() as f64);
    Some((t, body))
}

fn parse_num(s: &str, key: &str) -> Result<f64, String> {
    let v = s
        .trim()
        .strip_prefix(key)
        .and_then(|v| v.strip_prefix('='))
        .ok_or_else(|| format!("expected {key}=… in pose"))?;
    v.trim()
        .parse::<f64>()
        .map_err(|_| format!("bad number {v:?} for {key}"))
}

/// `junction 1 (pose: x=0.013, y=0.306, yaw=1.551), and it observes: left --- a; right --- b.`
fn parse_junction_line(rest: &str) -> Result<EventKind, String> {
    let (name, rest) = rest
        .split_once(" (pose:")
        .ok_or("junction line without (pose: …)")?;
    let name = name.trim();
    let junction = match name
        .strip_prefix("junction ")
        .map(|n| n.trim().parse::<u32>())
    {
        Some(Ok(n)) => format!("junction_{n}"),
        _ => name.replace(' ', "_"),
    };
    let (pose, rest) = rest.split_once(')').ok_or("pose without ')'")?;
    let fields: Vec<&str> = pose.split(',').collect();
    if fields.len() != 3 {
        return Err("pose must be x=…, y=…, yaw=…".into());
    }
    let pose = RobotPose2d {
        x: parse_num(fields[0], "x")?,
        y: parse_num(fields[1], "y")?,
        z: 0.0,
        yaw: parse_num(fields[2], "yaw")?,
    };
    let obs = rest
        .split_once("observes:")
        .map(|(_, o)| o)
        .ok_or("junction line without 'it observes:'")?;
    let obs = obs.trim().trim_end_matches('.').trim();
    let mut pairs = Vec::new();
    for p in obs.split(';').map(str::trim).filter(|p| !p.is_empty()) {
        let (d, poi) = parse_pair(p).ok_or_else(|| format!("bad pair {p:?}"))?;
        pairs.push(crate::semantic_map::format_pair(d, poi));
    }
    Ok(EventKind::JunctionVisit {
        junction,
        pose,
        pairs,
    })
}

/// `the robot is turning to the left, and then enter the cafe.` and friends.
fn parse_action_line(body: &str) -> Result<NextAction, String> {
    let (motion, then) = body
        .split_once(", and then ")
        .ok_or("action line without ', and then'")?;
    let direction = match motion.trim() {
        "the robot is turning to the left" => Direction::Left,
        "the robot is turning to the right" => Direction::Right,
        "the robot is going straight forward" => Direction::Straight,
        m => {
            // `the robot will move '<dir>'`: the original's form for anything else.
            let d = m
                .strip_prefix("the robot will move ")
                .map(|d| d.trim().trim_matches('\'').to_lowercase());
            match d.as_deref().and_then(Direction::from_label) {
                Some(d) => d,
                None => return Err(format!("unknown direction in {:?}", clip(m))),
            }
        }
    };
    let then = then.trim().trim_end_matches('.').trim();
    let target = if then == "just continue" {
        Target::Continue
    } else if let Some(t) = then.strip_prefix("enter the ") {
        Target::from_label(t.trim()).ok_or_else(|| format!("unknown target {t:?}"))?
    } else {
        return Err(format!("unknown action {:?}", clip(then)));
    };
    Ok(NextAction::new(direction, target))
}

/// `1 hamburger, 2 medicine.`
fn parse_retrieved(rest: &str) -> Result<Order, String> {
    let mut o = Order::default();
    for part in rest.trim().trim_end_matches('.').split(',') {
        let part = part.trim();
        if part.is_empty() {
            continue;
        }
        let (n, item) = part
            .split_once(' ')
            .ok_or_else(|| format!("bad item count {part:?}"))?;
        let n: u32 = n.parse().map_err(|_| format!("bad count {n:?}"))?;
        let item = Item::from_key(item.trim()).ok_or_else(|| format!("unknown item {item:?}"))?;
        let c = o.get_mut(item);
        *c = c.saturating_add(n);
    }
    Ok(o)
}

/// Reads a history file of either kind: JSON Lines (a `.jsonl` name, or a
/// first non-blank line starting with `{`) or the original text log.
/// Returns the events and the text parser's warnings.
pub fn read_any(path: &Path) -> Result<TextLog, HistoryError> {
    let text = crate::files::read_text(path)?;
    let is_jsonl = path.extension().is_some_and(|e| e == "jsonl")
        || text
            .lines()
            .find(|l| !l.trim().is_empty())
            .is_some_and(|l| l.trim_start().starts_with('{'));
    if is_jsonl {
        Ok(TextLog {
            events: parse_jsonl(&text, path)?,
            warnings: Vec::new(),
        })
    } else {
        Ok(parse_text_log(&text))
    }
}

/// How many recent decisions [`HistoryFacts`] keeps by default.
pub const RECENT_DECISIONS: usize = 8;

/// One recent decision, oldest first in [`HistoryFacts::recent_decisions`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecentDecision {
    pub junction: String,
    pub action: NextAction,
}

/// A branch taken at a junction: how often, and when last (in decision order).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct TriedBranch {
    pub junction: String,
    pub direction: Direction,
    pub times: u32,
    /// Sequence number of the latest decision or entry that took it.
    pub last_seq: u64,
}

/// The bounded summary of a history that policies (and the LLM prompt) use.
///
/// Its size grows with the map (at most one entry per junction direction),
/// never with the length of the run: `recent_decisions` is a fixed-size window.
///
/// - A store instance `(junction, direction, store)` is **visited** once a
///   decision chose to enter it or a store entry names it (successful or not:
///   a store that could not be entered is not retried forever).
/// - A branch `(junction, direction)` is **tried** once a decision took it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HistoryFacts {
    pub visited_instances: BTreeSet<StoreInstance>,
    pub tried_branches: Vec<TriedBranch>,
    pub recent_decisions: VecDeque<RecentDecision>,
    pub recent_capacity: usize,
    /// Visits per junction name.
    pub junction_visits: BTreeMap<String, u32>,
    pub decisions: u32,
    pub store_entries: u32,
    pub failed_store_entries: u32,
    pub grasps_succeeded: u32,
    pub grasps_failed: u32,
    /// Items collected so far (from `Collected` events).
    pub collected: Order,
    /// The latest junction visited, if any.
    pub last_junction: Option<String>,
    /// Store visits per instance, and whether the latest left wanted
    /// stock behind (see [`HistoryFacts::may_revisit`]).
    pub visits: Vec<VisitFacts>,
    /// The instance being visited (between its entry and its end).
    current_visit: Option<StoreInstance>,
    /// `decisions` when the mission last made progress toward the order: a
    /// junction seen for the first time, a store entered, an item grasped
    /// or collected, a new order received.
    pub decisions_at_progress: u32,
    seq: u64,
}

/// Decisions without progress (no new junction, store entry or item)
/// after which the rule policy's progress watchdog takes over.
pub const WATCHDOG_DECISIONS: u32 = 16;

/// What the history says of the visits to one store instance.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct VisitFacts {
    pub instance: StoreInstance,
    /// Successful entries.
    pub entries: u32,
    /// Items the latest visit collected.
    pub collected_last: u32,
    /// The latest visit left wanted stock behind (cut short or gave up).
    pub left_stock: bool,
}

/// How many times the rule policy enters one store instance at most.
pub const MAX_VISITS_PER_INSTANCE: u32 = 3;

impl Default for HistoryFacts {
    fn default() -> Self {
        HistoryFacts::with_capacity(RECENT_DECISIONS)
    }
}

impl HistoryFacts {
    /// Empty facts keeping `recent` decisions.
    pub fn with_capacity(recent: usize) -> Self {
        HistoryFacts {
            visited_instances: BTreeSet::new(),
            tried_branches: Vec::new(),
            recent_decisions: VecDeque::new(),
            recent_capacity: recent,
            junction_visits: BTreeMap::new(),
            decisions: 0,
            store_entries: 0,
            failed_store_entries: 0,
            grasps_succeeded: 0,
            grasps_failed: 0,
            collected: Order::default(),
            last_junction: None,
            visits: Vec::new(),
            current_visit: None,
            decisions_at_progress: 0,
            seq: 0,
        }
    }

    /// Facts of a whole event list.
    pub fn from_events(events: &[Event]) -> Self {
        let mut f = HistoryFacts::default();
        for e in events {
            f.apply(e);
        }
        f
    }

    fn try_branch(&mut self, junction: &str, direction: Direction) {
        self.seq += 1;
        let seq = self.seq;
        match self
            .tried_branches
            .iter_mut()
            .find(|b| b.junction == junction && b.direction == direction)
        {
            Some(b) => {
                b.times += 1;
                b.last_seq = seq;
            }
            None => self.tried_branches.push(TriedBranch {
                junction: junction.to_string(),
                direction,
                times: 1,
                last_seq: seq,
            }),
        }
    }

    /// Updates the facts with one event.
    pub fn apply(&mut self, ev: &Event) {
        match &ev.kind {
            EventKind::JunctionVisit { junction, .. } => {
                let n = self.junction_visits.entry(junction.clone()).or_insert(0);
                *n += 1;
                if *n == 1 {
                    self.decisions_at_progress = self.decisions;
                }
                self.last_junction = Some(junction.clone());
            }
            EventKind::Decision {
                junction, action, ..
            } => {
                self.decisions += 1;
                self.try_branch(junction, action.direction);
                if let Target::Store(s) = action.target {
                    self.visited_instances.insert(StoreInstance {
                        junction: junction.clone(),
                        direction: action.direction,
                        poi: Poi::Store(s),
                    });
                }
                if self.recent_capacity > 0 {
                    if self.recent_decisions.len() == self.recent_capacity {
                        self.recent_decisions.pop_front();
                    }
                    self.recent_decisions.push_back(RecentDecision {
                        junction: junction.clone(),
                        action: *action,
                    });
                }
            }
            EventKind::StoreEntry {
                junction,
                direction,
                store,
                success,
            } => {
                self.store_entries += 1;
                if !success {
                    self.failed_store_entries += 1;
                }
                let inst = StoreInstance {
                    junction: junction.clone(),
                    direction: *direction,
                    poi: Poi::Store(*store),
                };
                self.visited_instances.insert(inst.clone());
                if *success {
                    self.decisions_at_progress = self.decisions;
                    let i = match self.visits.iter().position(|v| v.instance == inst) {
                        Some(i) => i,
                        None => {
                            self.visits.push(VisitFacts {
                                instance: inst.clone(),
                                entries: 0,
                                collected_last: 0,
                                left_stock: false,
                            });
                            self.visits.len() - 1
                        }
                    };
                    let v = &mut self.visits[i];
                    v.entries += 1;
                    v.collected_last = 0;
                    v.left_stock = false;
                    self.current_visit = Some(inst);
                } else {
                    self.current_visit = None;
                }
            }
            EventKind::Grasp { success, .. } => {
                if *success {
                    self.decisions_at_progress = self.decisions;
                    self.grasps_succeeded += 1;
                } else {
                    self.grasps_failed += 1;
                }
            }
            EventKind::Collected { items } => {
                if !items.is_complete() {
                    self.decisions_at_progress = self.decisions;
                }
                for i in Item::ALL {
                    let c = self.collected.get_mut(i);
                    *c = c.saturating_add(items.get(i));
                }
                let cur = self.current_visit.as_ref();
                if let Some(v) = self.visits.iter_mut().find(|v| Some(&v.instance) == cur) {
                    v.collected_last = v.collected_last.saturating_add(items.total());
                }
            }
            EventKind::VisitEnded { shelf_done } => {
                if let Some(c) = self.current_visit.take() {
                    if let Some(v) = self.visits.iter_mut().find(|v| v.instance == c) {
                        v.left_stock = !shelf_done;
                    }
                }
            }
            // A new order starts a new mission: the watchdog starts over.
            EventKind::OrderReceived { .. } => self.decisions_at_progress = self.decisions,
        }
    }

    /// Whether the instance was visited.
    pub fn is_visited(&self, junction: &str, direction: Direction, poi: Poi) -> bool {
        self.visited_instances.contains(&StoreInstance {
            junction: junction.to_string(),
            direction,
            poi,
        })
    }

    /// Decisions taken since the last progress toward the order.
    pub fn decisions_without_progress(&self) -> u32 {
        self.decisions.saturating_sub(self.decisions_at_progress)
    }

    /// Whether the progress watchdog has tripped: [`WATCHDOG_DECISIONS`]
    /// decisions with no new junction, store entry or grasped item.
    pub fn stalled(&self) -> bool {
        self.decisions_without_progress() >= WATCHDOG_DECISIONS
    }

    /// Whether a visited instance may be entered again: its latest visit
    /// left wanted stock behind (cut short, or gave up on items it saw),
    /// and it was entered fewer than [`MAX_VISITS_PER_INSTANCE`] times.
    pub fn may_revisit(&self, junction: &str, direction: Direction, poi: Poi) -> bool {
        let key = StoreInstance {
            junction: junction.to_string(),
            direction,
            poi,
        };
        self.visits
            .iter()
            .find(|v| v.instance == key)
            .is_some_and(|v| v.left_stock && v.entries < MAX_VISITS_PER_INSTANCE)
    }

    /// The tried-branch record of `(junction, direction)`, if it was taken.
    pub fn tried(&self, junction: &str, direction: Direction) -> Option<&TriedBranch> {
        self.tried_branches
            .iter()
            .find(|b| b.junction == junction && b.direction == direction)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn action_lines_round_trip() {
        for d in Direction::ALL {
            for t in [
                Target::Continue,
                Target::Pickup,
                Target::Store(StoreType::Cafe),
            ] {
                let a = NextAction::new(d, t);
                assert_eq!(parse_action_line(&action_text(&a)).unwrap(), a);
            }
        }
    }

    #[test]
    fn retrieved_line() {
        let o = parse_retrieved("1 hamburger, 2 medicine.").unwrap();
        assert_eq!(o.hamburger, 1);
        assert_eq!(o.medicine, 2);
        assert!(parse_retrieved("1 pizza.").is_err());
    }
}
