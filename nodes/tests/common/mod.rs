//! Helpers shared by the nodes tests: the authors' fixture files, junction
//! records and histories written in a line, and the case-file convention.
//!
//! **Case files** (`tests/cases/*.yaml`) hold a test's table: each case has
//! a `name`, and a table-driven test runs every case, then fails once,
//! naming each case that failed ([`run_cases`]).
//!
//! **Expected output** (`tests/cases/*.out.json`): what the code produced
//! for each case, compared as a whole ([`check_expected`]). With
//! `CANOPY_BLESS=1` in the environment the file is rewritten instead of
//! compared (review the diff, then commit it); the root tests use the same
//! switch.
#![allow(dead_code)]

use canopy_nodes::domain::NextAction;
use canopy_nodes::history::{parse_text_log, Event, EventKind, HistoryClock, HistoryFacts};
use canopy_nodes::semantic_map::{JunctionRecord, RobotPose2d, SemanticMap};
use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

/// The number words the order parser knows, `NUMBER_WORDS[n]` for `n` in 0..=20.
pub const NUMBER_WORDS: [&str; 21] = [
    "zero",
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

/// A file of the authors' run under `tests/fixtures/original/`.
pub fn original(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/original")
        .join(name)
}

/// The authors' semantic map (`semantic_map.json`).
pub fn authors_map() -> SemanticMap {
    SemanticMap::load(&original("semantic_map.json")).expect("the authors' map loads")
}

/// The events of the authors' text log (`historical_robot_trajectory.json`).
pub fn authors_events() -> Vec<Event> {
    let path = original("historical_robot_trajectory.json");
    let text = std::fs::read_to_string(&path).expect("the authors' log reads");
    parse_text_log(&text).events
}

/// A junction record at `(x, y)` facing `yaw`, with its pairs sorted as the
/// map keeps them.
pub fn junction(name: &str, x: f64, y: f64, yaw: f64, pairs: &[&str]) -> JunctionRecord {
    let mut p: Vec<String> = pairs.iter().map(|s| s.to_string()).collect();
    p.sort();
    JunctionRecord {
        name: name.into(),
        poi_pairs: p,
        created_at_unix: 0.0,
        robot_pose_2d: RobotPose2d { x, y, z: 0.0, yaw },
        tag_ids: Vec::new(),
    }
}

/// An action as the topic writes it (`left---cafe`).
pub fn act(s: &str) -> NextAction {
    NextAction::parse_topic(s).unwrap_or_else(|| panic!("not an action: {s:?}"))
}

/// The facts of `kinds`, one second apart from time 0.
pub fn facts_of(kinds: Vec<EventKind>) -> HistoryFacts {
    let clock = HistoryClock::new(0.0);
    let events: Vec<_> = kinds
        .into_iter()
        .enumerate()
        .map(|(i, k)| clock.event(i as f64, k))
        .collect();
    HistoryFacts::from_events(&events)
}

/// The rule policy's decision to take `a` at `junction`.
pub fn took(junction: &str, a: &str) -> EventKind {
    EventKind::Decision {
        junction: junction.into(),
        action: act(a),
        policy: "rule".into(),
        reason: String::new(),
    }
}

/// `tests/cases/<name>`.
pub fn case_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/cases")
        .join(name)
}

/// Reads the case file `tests/cases/<name>` (YAML).
pub fn load_cases<T: DeserializeOwned>(name: &str) -> T {
    let path = case_path(name);
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("case file {}: {e}", path.display()));
    serde_yaml::from_str(&text).unwrap_or_else(|e| panic!("case file {}: {e}", path.display()))
}

/// Something with a name, for the failure report of [`run_cases`].
pub trait Named {
    fn name(&self) -> &str;
}

/// Implements [`Named`] for case types with a `name: String` field.
#[allow(unused_macros)] // not every test crate has case types
macro_rules! named {
    ($($t:ty),+ $(,)?) => {
        $(impl crate::common::Named for $t {
            fn name(&self) -> &str {
                &self.name
            }
        })+
    };
}
#[allow(unused_imports)]
pub(crate) use named;

/// Runs `check` on every case (a failed check returns its complaint, or
/// panics), then fails once, naming every case that failed. Returns how many
/// cases ran, so a test can assert that the file was not emptied.
pub fn run_cases<C: Named>(cases: &[C], mut check: impl FnMut(&C) -> Result<(), String>) -> usize {
    let mut failed = Vec::new();
    for c in cases {
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| check(c)));
        match r {
            Ok(Ok(())) => {}
            Ok(Err(why)) => failed.push(format!("case {:?}: {why}", c.name())),
            Err(p) => {
                let why = p
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_else(|| "panicked".into());
                failed.push(format!("case {:?}: {why}", c.name()));
            }
        }
    }
    assert!(
        failed.is_empty(),
        "{} of {} cases failed:\n{}",
        failed.len(),
        cases.len(),
        failed.join("\n")
    );
    cases.len()
}

/// Fails unless `cond`, with `why`.
pub fn ensure(cond: bool, why: impl FnOnce() -> String) -> Result<(), String> {
    if cond {
        Ok(())
    } else {
        Err(why())
    }
}

/// Whether `CANOPY_BLESS=1`: expected files are rewritten, not compared.
pub fn blessing() -> bool {
    std::env::var("CANOPY_BLESS").is_ok_and(|v| v == "1")
}

/// Compares `actual` with the expected file `tests/cases/<name>`; with
/// `CANOPY_BLESS=1` writes it instead. A missing file is a failure that
/// says how to create it.
pub fn check_expected(name: &str, actual: &str) {
    let path = case_path(name);
    if blessing() {
        std::fs::write(&path, actual)
            .unwrap_or_else(|e| panic!("blessing {}: {e}", path.display()));
        return;
    }
    let expected = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "expected file {}: {e} (run with CANOPY_BLESS=1 to write it)",
            path.display()
        )
    });
    if expected != actual {
        let line = expected
            .lines()
            .zip(actual.lines())
            .position(|(a, b)| a != b)
            .unwrap_or_else(|| expected.lines().count().min(actual.lines().count()));
        panic!(
            "{} differs from the output at line {}:\n  expected: {}\n  actual:   {}\n\
             (if the change is intended, rerun with CANOPY_BLESS=1 and review the diff)",
            path.display(),
            line + 1,
            expected.lines().nth(line).unwrap_or("<end of file>"),
            actual.lines().nth(line).unwrap_or("<end of output>"),
        );
    }
}

/// A scripted server reply as a case file writes it (see
/// `canopy_testkit::Reply`).
#[derive(serde::Deserialize, Clone, Debug)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ReplySpec {
    Content(String),
    EmptyChoices,
    Status(u16),
    RateLimited(String),
    Delayed { secs: f64, then: Box<ReplySpec> },
    CloseMidResponse,
    CloseWithoutResponse,
}

impl ReplySpec {
    pub fn reply(&self) -> canopy_testkit::Reply {
        use canopy_testkit::Reply;
        match self {
            ReplySpec::Content(s) => Reply::content(s.clone()),
            ReplySpec::EmptyChoices => Reply::EmptyChoices,
            ReplySpec::Status(s) => Reply::Status(*s),
            ReplySpec::RateLimited(r) => Reply::RateLimited {
                retry_after: r.clone(),
            },
            ReplySpec::Delayed { secs, then } => {
                Reply::delayed(std::time::Duration::from_secs_f64(*secs), then.reply())
            }
            ReplySpec::CloseMidResponse => Reply::CloseMidResponse,
            ReplySpec::CloseWithoutResponse => Reply::CloseWithoutResponse,
        }
    }
}

/// `key` of the JSON body of the first request `server` received.
pub fn first_request_field(
    server: &canopy_testkit::ChatServer,
    key: &str,
) -> Option<serde_json::Value> {
    let reqs = server.requests();
    let body = reqs.first()?.json()?;
    body.get(key).cloned()
}

/// Starts a decision at robot time `time_s` and polls it as a leaf does
/// (one poll per 5 ms "tick") until it ends: the outcome and how long it
/// took. Fails after 30 s.
pub fn decide_polling(
    p: &mut canopy_nodes::llm::LlmPolicy,
    i: &canopy_nodes::policy::DecisionInput,
    time_s: f64,
) -> (canopy_nodes::llm::DecisionOutcome, std::time::Duration) {
    use std::time::{Duration, Instant};
    let start = Instant::now();
    let mut pending = p.start(i, time_s);
    loop {
        if let std::task::Poll::Ready(o) = pending.poll() {
            return (o, start.elapsed());
        }
        assert!(start.elapsed() < Duration::from_secs(30), "never finished");
        std::thread::sleep(Duration::from_millis(5));
    }
}
