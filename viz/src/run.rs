//! A run directory, read for pictures: the trace (tree, node statuses and
//! the robot per tick), the world as run (`world.yaml`), the history
//! (junction visits, decisions, grasps) and the summary. Nothing outside the
//! directory is read.

use canopy_nodes::history::{Event, EventKind};
use canopy_runtime::trace::reader::TraceReader;
use canopy_runtime::trace::{EndRecord, Header, TraceStatus};
use canopy_sim::{SimConfig, World};
use std::path::{Path, PathBuf};

/// Why a run cannot be drawn (bad input).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(
        "{dir}: no trace.jsonl (was the run made with --no-trace, or is this not a run directory?)"
    )]
    NoTrace { dir: PathBuf },
    #[error("{0}")]
    Trace(#[from] canopy_runtime::trace::reader::TraceError),
    #[error("{path}: the trace has no ticks")]
    NoTicks { path: PathBuf },
    #[error("{dir}: no world.yaml (runs made before pictures existed do not keep their world; re-run the mission)")]
    NoWorld { dir: PathBuf },
    #[error("{path}: {message}")]
    World { path: PathBuf, message: String },
    #[error("{path}: {message}")]
    History { path: PathBuf, message: String },
    #[error("{0}")]
    Moment(String),
}

/// Which tick to draw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Moment {
    Tick(u64),
    /// The last tick at or before this time, seconds.
    Time(f64),
    End,
}

/// The robot on one tick (see the trace's `robot` object).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RobotState {
    pub odom: Option<[f64; 3]>,
    pub truth: Option<[f64; 3]>,
    pub cmd: [f64; 3],
    pub cmd_by: Option<u32>,
    pub collisions: u64,
    pub contact: bool,
    /// Detections in the latest frame per sensor, `(sensor, count)`.
    pub det: Vec<(String, u64)>,
    pub carried: [u32; 4],
    pub taken: Vec<u32>,
}

impl RobotState {
    fn from_json(v: &serde_json::Value) -> RobotState {
        let tri = |k: &str| -> Option<[f64; 3]> {
            let a = v.get(k)?.as_array()?;
            let f = |i: usize| a.get(i).and_then(|x| x.as_f64());
            Some([f(0)?, f(1)?, f(2)?])
        };
        let mut carried = [0; 4];
        if let Some(a) = v.get("carried").and_then(|c| c.as_array()) {
            for (slot, n) in carried.iter_mut().zip(a) {
                *slot = n.as_u64().unwrap_or(0).min(u32::MAX as u64) as u32;
            }
        }
        RobotState {
            odom: tri("odom"),
            truth: tri("truth"),
            cmd: tri("cmd").unwrap_or([0.0; 3]),
            cmd_by: v
                .get("cmd_by")
                .and_then(|x| x.as_u64())
                .and_then(|x| u32::try_from(x).ok()),
            collisions: v.get("collisions").and_then(|x| x.as_u64()).unwrap_or(0),
            contact: v.get("contact").and_then(|x| x.as_bool()).unwrap_or(false),
            det: v
                .get("det")
                .and_then(|d| d.as_object())
                .map(|d| {
                    d.iter()
                        .map(|(k, n)| (k.clone(), n.as_u64().unwrap_or(0)))
                        .collect()
                })
                .unwrap_or_default(),
            carried,
            taken: v
                .get("taken")
                .and_then(|t| t.as_array())
                .map(|a| {
                    a.iter()
                        .filter_map(|x| x.as_u64().and_then(|x| u32::try_from(x).ok()))
                        .collect()
                })
                .unwrap_or_default(),
        }
    }
}

/// One tick, as much as pictures need.
#[derive(Clone, Debug)]
pub struct Tick {
    pub tick: u64,
    pub t: f64,
    pub nodes: Vec<(u32, TraceStatus)>,
    pub halted: Vec<u32>,
    /// Blackboard writes (kept only where the tick wrote any).
    pub bb: Vec<(String, serde_json::Value)>,
    pub robot: Option<RobotState>,
}

/// A node's state at a tick, for colouring.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NodeState {
    /// Not visited yet.
    Idle,
    /// Visited at this tick with this status.
    Now(TraceStatus),
    /// Last visited earlier with this status.
    Earlier(TraceStatus),
    /// Halted (at this tick or earlier) and not visited since.
    Halted,
}

/// Everything drawn from a run directory.
pub struct Run {
    pub dir: PathBuf,
    pub header: Header,
    pub world: World,
    pub sim: SimConfig,
    pub ticks: Vec<Tick>,
    pub end: Option<EndRecord>,
    /// The trace's cut last line (a killed run), if any.
    pub truncated: Option<String>,
    /// The history events; empty when the run kept none.
    pub events: Vec<Event>,
    /// The summary's failure notes (`t=12.35 path: reason`).
    pub failures: Vec<String>,
}

impl Run {
    /// Reads a run directory.
    pub fn load(dir: &Path) -> Result<Run, RunError> {
        let trace = dir.join("trace.jsonl");
        if !trace.is_file() {
            return Err(RunError::NoTrace {
                dir: dir.to_path_buf(),
            });
        }
        let mut r = TraceReader::open(&trace)?.allow_truncated_tail(true);
        let mut ticks = Vec::new();
        while let Some(mut tk) = r.next_tick()? {
            let robot = tk.robot.take().map(|v| RobotState::from_json(&v));
            ticks.push(Tick {
                tick: tk.tick,
                t: tk.t,
                nodes: tk.nodes,
                halted: tk.halted,
                bb: tk.bb.into_iter().collect(),
                robot,
            });
        }
        if ticks.is_empty() {
            return Err(RunError::NoTicks { path: trace });
        }
        let truncated = r.truncation().map(|e| e.to_string());
        let end = r.end().cloned();
        let header = r.header().clone();

        let wpath = dir.join("world.yaml");
        if !wpath.is_file() {
            return Err(RunError::NoWorld {
                dir: dir.to_path_buf(),
            });
        }
        let world = canopy_sim::world::load_file(&wpath).map_err(|d| RunError::World {
            path: wpath.clone(),
            message: canopy_diag::render_all(&d),
        })?;
        let sim = SimConfig::for_world(&world);

        let hpath = dir.join("history.jsonl");
        let events = if hpath.is_file() {
            canopy_nodes::history::read_jsonl(&hpath).map_err(|e| RunError::History {
                path: hpath.clone(),
                message: e.to_string(),
            })?
        } else {
            Vec::new()
        };
        // The summary is optional decoration: a killed run's may be the
        // "in progress" one.
        let failures = std::fs::read_to_string(dir.join("summary.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| {
                v.get("failures")?.as_array().map(|a| {
                    a.iter()
                        .filter_map(|s| s.as_str().map(str::to_string))
                        .collect()
                })
            })
            .unwrap_or_default();
        Ok(Run {
            dir: dir.to_path_buf(),
            header,
            world,
            sim,
            ticks,
            end,
            truncated,
            events,
            failures,
        })
    }

    /// The index into [`Run::ticks`] of a moment, or a message saying
    /// what range is valid.
    pub fn index_of(&self, m: Moment) -> Result<usize, RunError> {
        let (first, last) = match (self.ticks.first(), self.ticks.last()) {
            (Some(f), Some(l)) => (f, l),
            _ => return Err(RunError::Moment("the trace has no ticks".into())),
        };
        let range = format!(
            "the trace has ticks {}..={} (t = {:.2} ..= {:.2} s)",
            first.tick, last.tick, first.t, last.t
        );
        match m {
            Moment::End => Ok(self.ticks.len() - 1),
            Moment::Tick(n) => self
                .ticks
                .binary_search_by_key(&n, |t| t.tick)
                .map_err(|_| RunError::Moment(format!("tick {n} is not in the trace: {range}"))),
            Moment::Time(t) => {
                let period = if self.header.rate_hz > 0.0 {
                    1.0 / self.header.rate_hz
                } else {
                    0.0
                };
                // Half a microsecond of slack: tick times are sums of periods.
                let k = self.ticks.partition_point(|tk| tk.t <= t + 5e-7);
                if !t.is_finite() || k == 0 || t > last.t + period {
                    return Err(RunError::Moment(format!(
                        "time {t} s is outside the run: {range}"
                    )));
                }
                Ok(k - 1)
            }
        }
    }

    /// Every node's state as of tick index `k`.
    pub fn node_states(&self, k: usize) -> Vec<NodeState> {
        let n = self.header.nodes.len();
        let mut visit: Vec<Option<(usize, TraceStatus)>> = vec![None; n];
        let mut halt: Vec<Option<usize>> = vec![None; n];
        for (i, tk) in self.ticks.iter().enumerate().take(k + 1) {
            for &(id, s) in &tk.nodes {
                if let Some(v) = visit.get_mut(id as usize) {
                    *v = Some((i, s));
                }
            }
            for &id in &tk.halted {
                if let Some(h) = halt.get_mut(id as usize) {
                    *h = Some(i);
                }
            }
        }
        (0..n)
            .map(|i| match (visit[i], halt[i]) {
                (Some((v, _)), Some(h)) if h >= v => NodeState::Halted,
                (None, Some(_)) => NodeState::Halted,
                (Some((v, s)), _) if v == k => NodeState::Now(s),
                (Some((_, s)), _) => NodeState::Earlier(s),
                (None, None) => NodeState::Idle,
            })
            .collect()
    }

    /// The latest value of blackboard key `key` written at or before tick index `k`.
    pub fn bb_at(&self, key: &str, k: usize) -> Option<&serde_json::Value> {
        self.ticks[..=k.min(self.ticks.len() - 1)]
            .iter()
            .rev()
            .find_map(|tk| tk.bb.iter().find(|(kk, _)| kk == key).map(|(_, v)| v))
    }

    /// History events up to time `t`.
    pub fn events_until(&self, t: f64) -> impl Iterator<Item = &Event> {
        self.events.iter().filter(move |e| e.t <= t + 5e-7)
    }

    /// The failure notes recorded at or before time `t` for node `path`.
    pub fn failure_for(&self, path: &str, t: f64) -> Option<String> {
        self.failures.iter().rev().find_map(|f| {
            let rest = f.strip_prefix("t=")?;
            let (time, rest) = rest.split_once(' ')?;
            let time: f64 = time.parse().ok()?;
            let reason = rest.strip_prefix(path)?.strip_prefix(": ")?;
            (time <= t + 0.005).then(|| reason.to_string())
        })
    }
}

/// The grasps that succeeded up to time `t`, per item (the order file's order).
pub fn collected_until(run: &Run, t: f64) -> [u32; 4] {
    let mut c = [0; 4];
    for e in run.events_until(t) {
        if let EventKind::Grasp {
            item,
            success: true,
        } = &e.kind
        {
            if let Some(i) = canopy_nodes::domain::Item::ALL
                .iter()
                .position(|x| x == item)
            {
                c[i] += 1;
            }
        }
    }
    c
}
