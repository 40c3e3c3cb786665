//! The original text log (`historical_robot_trajectory.json`): rendering
//! events as its lines and reading its lines back.

use super::event::{Event, EventKind};
use crate::domain::{Direction, Item, NextAction, Order, Target};
use crate::semantic_map::{junction_number, parse_pair, RobotPose2d};
use chrono::{DateTime, FixedOffset, NaiveDateTime};
use serde::Serialize;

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
            let parts = items.summary();
            if parts.is_empty() {
                return None;
            }
            format!("the robot successfully retrieved {parts}.")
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
pub(super) fn utc() -> FixedOffset {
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
///   original mixes clocks (docs/original-stack.md O1) and no run start is known.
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::StoreType;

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
