//! `canopy eval`: many missions over families of worlds, seeds, orders,
//! fault settings and policies, run in parallel, summarised in a report
//! (docs/eval.md).
//!
//! A sweep is the cartesian product of its axes; each combination is an
//! *episode* with a stable index and id. Finished episodes are appended to
//! `episodes.jsonl` one line each (flushed), so a stopped sweep keeps them
//! and a rerun with the same `--out` runs only the rest. `--shard I/N`
//! runs the episodes whose index is I mod N; [`merge`] joins shards' files
//! into the report one run would have written. Every episode goes through
//! [`crate::mission`], the runner `canopy run` uses, so an episode is
//! reproduced with `canopy run --world W --seed S` (generated worlds are
//! written under `worlds/` in the output directory).

pub mod llm;
pub mod oracle;
pub mod plots;
pub mod report;
pub mod spec;

pub use report::{Report, REPORT_SCHEMA};
pub use spec::{Shard, SpecError, WorldSource};

use crate::mission::{self, MissionConfig, PolicyChoice, RunOptions, Summary};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// File names inside an eval directory.
pub const SWEEP_FILE: &str = "sweep.json";
pub const EPISODES_FILE: &str = "episodes.jsonl";
pub const REPORT_FILE: &str = "report.json";
pub const WORLDS_DIR: &str = "worlds";

/// Why a sweep cannot run or merge (bad input: exit code 2).
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    #[error("{0}")]
    Spec(#[from] SpecError),
    #[error("{0}")]
    Mission(#[from] mission::MissionError),
    #[error("{path}: {message}")]
    File { path: PathBuf, message: String },
    #[error("{0}")]
    Mismatch(String),
}

fn file_err(path: &Path, e: impl std::fmt::Display) -> EvalError {
    EvalError::File {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// What a sweep is: every axis, in the order episodes are enumerated
/// (worlds, then orders, then fault settings, then seeds, then policies:
/// the policies of one episode sit next to each other, so a shard holds
/// both halves of a pair as often as it can).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sweep {
    pub tree: PathBuf,
    pub worlds: Vec<WorldSource>,
    pub seeds: Vec<u64>,
    pub orders: Vec<String>,
    pub faults: Vec<Vec<(String, f64)>>,
    pub policies: Vec<PolicyChoice>,
    pub max_time: f64,
    pub llm_url: Option<String>,
    pub llm_model: Option<String>,
    /// Parameter overrides for every episode, `PATH.PARAM=VALUE` (`--set`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub set: Vec<String>,
}

/// One episode of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Episode {
    /// Position in the sweep's enumeration.
    pub index: usize,
    pub world: usize,
    pub order: usize,
    pub faults: usize,
    pub seed: u64,
    pub policy: PolicyChoice,
}

impl Sweep {
    /// Every episode, in sweep order.
    pub fn episodes(&self) -> Vec<Episode> {
        let mut out = Vec::new();
        for w in 0..self.worlds.len() {
            for o in 0..self.orders.len() {
                for f in 0..self.faults.len() {
                    for &seed in &self.seeds {
                        for &policy in &self.policies {
                            out.push(Episode {
                                index: out.len(),
                                world: w,
                                order: o,
                                faults: f,
                                seed,
                                policy,
                            });
                        }
                    }
                }
            }
        }
        out
    }

    /// The episode's stable id: `WORLD/oO/fF/sSEED/POLICY`.
    pub fn id(&self, e: &Episode) -> String {
        format!(
            "{}/o{}/f{}/s{}/{}",
            self.worlds[e.world].label(),
            e.order,
            e.faults,
            e.seed,
            e.policy.label()
        )
    }

    /// The world file an episode runs in (`None`: the built-in mall).
    /// Generated malls are generated with the episode's seed.
    pub fn world_file(&self, out: &Path, e: &Episode) -> Option<PathBuf> {
        match &self.worlds[e.world] {
            WorldSource::Default => None,
            WorldSource::File { path } => Some(path.clone()),
            WorldSource::Gen { rows, cols } => Some(
                out.join(WORLDS_DIR)
                    .join(format!("grid_{rows}x{cols}_seed{}.yaml", e.seed)),
            ),
        }
    }

    /// The mission configuration of an episode.
    pub fn config(&self, out: &Path, e: &Episode) -> MissionConfig {
        MissionConfig {
            tree: self.tree.clone(),
            world: self.world_file(out, e),
            order: self.orders[e.order].clone(),
            policy: e.policy,
            llm_url: self.llm_url.clone(),
            llm_model: self.llm_model.clone(),
            seed: e.seed,
            faults: self.faults[e.faults].clone(),
            map: None,
            max_time: self.max_time,
            set: self.set.clone(),
            perception: None,
        }
    }
}

/// What `sweep.json` holds: the sweep and the shard this directory runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepFile {
    pub sweep: Sweep,
    pub shard: Shard,
    /// Episodes in the whole sweep.
    pub episodes: usize,
}

/// One finished episode: a line of `episodes.jsonl`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Record {
    pub index: usize,
    pub id: String,
    pub world: String,
    /// The world file, to reproduce the episode with `canopy run`.
    pub world_file: Option<String>,
    pub order: usize,
    pub faults: String,
    pub seed: u64,
    pub policy: String,
    /// The episode's status word, as in `summary.json`
    /// (docs/json-output.md); files written before it read as empty.
    #[serde(default)]
    pub status: String,
    /// Ground truth: every item delivered and the robot in the pickup zone.
    pub success: bool,
    /// What the tree itself reported at the end (`None`: it did not finish).
    pub tree_success: Option<bool>,
    pub reason: String,
    /// For a failed episode: how it ended and the leaf failure before it,
    /// numbers masked so that like failures group together.
    pub failure_class: Option<String>,
    /// The last primitive failure as recorded (unmasked).
    pub last_failure: Option<String>,
    pub sim_time_s: f64,
    pub distance_m: f64,
    pub collisions: u32,
    pub recoveries: u32,
    pub grasp_attempts: u32,
    pub grasp_failures: u32,
    pub stores_entered: u32,
    pub junctions_mapped: u32,
    pub decisions: u32,
    pub llm_calls: u32,
    pub policy_fallbacks: u32,
    pub agreement_rate: Option<f64>,
    pub ticks: u64,
    /// The oracle route's distance for this world and order, m (`None`:
    /// the oracle has no route there; absent in records of older sweeps).
    #[serde(default)]
    pub oracle_distance_m: Option<f64>,
    /// The oracle route's estimated time, s.
    #[serde(default)]
    pub oracle_time_s: Option<f64>,
    /// The ahead-first bound's distance, m (`canopy world route
    /// --ahead-first`; absent in records of older sweeps).
    #[serde(default)]
    pub oracle_ahead_distance_m: Option<f64>,
    /// Wall-clock seconds the episode took (not part of a merged report's
    /// comparison: it depends on the machine).
    pub wall_time_s: f64,
    /// `--policy llm` episodes: the LLM layer's figures (docs/eval.md).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub llm: Option<llm::LlmFigures>,
}

impl Record {
    /// Distance driven over the oracle route's distance.
    pub fn distance_ratio(&self) -> Option<f64> {
        self.oracle_distance_m.map(|o| self.distance_m / o)
    }

    /// Sim time over the oracle route's estimated time.
    pub fn time_ratio(&self) -> Option<f64> {
        self.oracle_time_s.map(|o| self.sim_time_s / o)
    }

    /// Distance driven over the ahead-first bound's distance.
    pub fn ahead_ratio(&self) -> Option<f64> {
        self.oracle_ahead_distance_m.map(|o| self.distance_m / o)
    }
}

impl Record {
    fn of(
        sweep: &Sweep,
        out: &Path,
        e: &Episode,
        outcome: &mission::Outcome,
        bound: Option<oracle::Bound>,
    ) -> Record {
        let s: &Summary = &outcome.summary;
        let tree_success =
            if s.reason.starts_with("time limit") || s.reason.starts_with("tick error") {
                None
            } else {
                // The runner names the tree's status in every other ending.
                Some(s.success || s.reason.contains("ended with success"))
            };
        let last_failure = s.failures.last().map(|f| strip_time(f).to_string());
        let failure_class = (!s.success).then(|| failure_class(s, last_failure.as_deref()));
        Record {
            index: e.index,
            id: sweep.id(e),
            world: sweep.worlds[e.world].label(),
            world_file: sweep.world_file(out, e).map(|p| p.display().to_string()),
            order: e.order,
            faults: spec::faults_label(&sweep.faults[e.faults]),
            seed: e.seed,
            policy: e.policy.label().to_string(),
            status: s.status.to_string(),
            success: s.success,
            tree_success,
            reason: s.reason.clone(),
            failure_class,
            last_failure,
            sim_time_s: s.sim_time_s,
            distance_m: s.distance_m,
            collisions: s.collisions,
            recoveries: s.recoveries,
            grasp_attempts: s.grasp_attempts,
            grasp_failures: s.grasp_failures,
            stores_entered: s.stores_entered,
            junctions_mapped: s.junctions_mapped,
            decisions: s.decisions,
            llm_calls: s.llm_calls,
            policy_fallbacks: s.policy_fallbacks,
            agreement_rate: s.agreement_rate,
            ticks: s.ticks,
            oracle_distance_m: bound.map(|b| b.distance_m),
            oracle_time_s: bound.map(|b| b.time_s),
            oracle_ahead_distance_m: bound.and_then(|b| b.ahead_distance_m),
            wall_time_s: s.wall_time_s,
            llm: (e.policy == PolicyChoice::Llm)
                .then(|| llm::LlmFigures::of(&outcome.llm, s.decisions)),
        }
    }
}

/// `t=12.35 path: reason` → `path: reason`.
fn strip_time(f: &str) -> &str {
    match f.strip_prefix("t=") {
        Some(rest) => rest.split_once(' ').map_or(rest, |(_, r)| r),
        None => f,
    }
}

/// Digits (and the signs and points between them) become `#`, so that
/// "timed out after 12.5 s" and "timed out after 8 s" are one class.
fn mask_numbers(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut in_num = false;
    for ch in s.chars() {
        let numeric = ch.is_ascii_digit() || (in_num && ch == '.');
        if numeric {
            if !in_num {
                out.push('#');
            }
            in_num = true;
        } else {
            in_num = false;
            out.push(ch);
        }
    }
    out
}

/// How a failed episode ended (time bound, the tree's failure, or the
/// tree's success that ground truth refutes) and the leaf failure before
/// it (the leaf's name, not its whole path).
fn failure_class(s: &Summary, last: Option<&str>) -> String {
    let ending = if s.reason.starts_with("time limit") {
        "time limit"
    } else if s.reason.starts_with("tick error") {
        "tick error"
    } else if s.reason.contains("ended with success") {
        "false success"
    } else if s.reason.contains("tree failed although") {
        "tree failed after delivery"
    } else if s.reason.contains("not in the pickup zone") {
        "tree failed outside the pickup zone"
    } else {
        "tree failed, items missing"
    };
    match last {
        Some(l) => {
            let (path, why) = l.split_once(": ").unwrap_or((l, ""));
            let leaf = path.rsplit(" > ").next().unwrap_or(path);
            format!("{ending} | {}: {}", leaf, mask_numbers(why))
        }
        None => format!("{ending} | no leaf failure"),
    }
}

/// How a sweep run went.
#[derive(Debug)]
pub struct RunResult {
    pub report: Report,
    /// Episodes this run finished (not counting resumed ones).
    pub ran: usize,
    /// Episodes already in `episodes.jsonl` when it started.
    pub resumed: usize,
    /// Whether every episode of the shard is done.
    pub complete: bool,
}

/// How a run reports progress.
pub trait Progress: Sync {
    fn start(&self, total: usize, done: usize);
    fn finished(&self, r: &Record);
    fn end(&self);
}

/// No progress output.
pub struct Silent;
impl Progress for Silent {
    fn start(&self, _: usize, _: usize) {}
    fn finished(&self, _: &Record) {}
    fn end(&self) {}
}

/// Reads the records of `episodes.jsonl`. A last line cut short by a kill
/// is dropped (and the file truncated to the good lines when `repair`);
/// a bad line anywhere else is an error.
pub fn read_records(path: &Path, repair: bool) -> Result<Vec<Record>, EvalError> {
    let f = match File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(file_err(path, e)),
    };
    let mut lines: Vec<String> = Vec::new();
    for l in BufReader::new(f).lines() {
        lines.push(l.map_err(|e| file_err(path, e))?);
    }
    let mut out = Vec::new();
    let mut good_bytes = 0usize;
    let n = lines.len();
    for (i, line) in lines.iter().enumerate() {
        if line.trim().is_empty() {
            good_bytes += line.len() + 1;
            continue;
        }
        match serde_json::from_str::<Record>(line) {
            Ok(r) => {
                out.push(r);
                good_bytes += line.len() + 1;
            }
            Err(_) if i + 1 == n => {
                // A line cut short by a kill mid-write.
                if repair {
                    let f = OpenOptions::new()
                        .write(true)
                        .open(path)
                        .map_err(|e| file_err(path, e))?;
                    f.set_len(good_bytes as u64)
                        .map_err(|e| file_err(path, e))?;
                }
            }
            Err(e) => {
                return Err(EvalError::File {
                    path: path.to_path_buf(),
                    message: format!("line {}: not an episode record: {e}", i + 1),
                })
            }
        }
    }
    Ok(out)
}

/// Checks everything an episode needs before the first runs, so a bad
/// tree, world file, fault or LLM setting is one error up front.
fn preflight(sweep: &Sweep) -> Result<(), EvalError> {
    let reg = mission::registry();
    let mut set = canopy_runtime::loader::load_file(&sweep.tree, &reg)
        .map_err(mission::MissionError::Tree)?;
    if !sweep.set.is_empty() {
        use canopy_runtime::loader::overrides;
        let o = overrides::parse_all(&sweep.set, "--set").map_err(mission::MissionError::Tree)?;
        overrides::apply(&mut set, &o, &reg).map_err(mission::MissionError::Tree)?;
    }
    for w in &sweep.worlds {
        let world = match w {
            WorldSource::Default => mission::load_world(None)?,
            WorldSource::File { path } => mission::load_world(Some(path))?,
            WorldSource::Gen { .. } => continue,
        };
        for f in &sweep.faults {
            mission::faults_for(&world, f)?;
        }
    }
    if !(sweep.max_time.is_finite() && sweep.max_time > 0.0) {
        return Err(EvalError::Mismatch(format!(
            "--max-time must be a positive number of seconds, got {}",
            sweep.max_time
        )));
    }
    if sweep.policies.contains(&PolicyChoice::Llm) {
        let settings = canopy_nodes::llm::LlmSettings {
            url: sweep.llm_url.clone(),
            model: sweep.llm_model.clone(),
            ..Default::default()
        };
        canopy_nodes::llm::LlmConfig::from_env_and(&settings)
            .map_err(|e| mission::MissionError::Llm(e.to_string()))?;
    }
    Ok(())
}

/// Writes the generated worlds the shard's episodes need (deterministic
/// in the seed; an existing identical file is left alone).
fn write_worlds(sweep: &Sweep, out: &Path, todo: &[Episode]) -> Result<(), EvalError> {
    let mut need: BTreeMap<PathBuf, (usize, usize, u64)> = BTreeMap::new();
    for e in todo {
        if let (WorldSource::Gen { rows, cols }, Some(p)) =
            (&sweep.worlds[e.world], sweep.world_file(out, e))
        {
            need.insert(p, (*rows, *cols, e.seed));
        }
    }
    if need.is_empty() {
        return Ok(());
    }
    let dir = out.join(WORLDS_DIR);
    std::fs::create_dir_all(&dir).map_err(|e| file_err(&dir, e))?;
    let need: Vec<_> = need.into_iter().collect();
    need.par_iter()
        .map(|(path, (r, c, seed))| {
            let p = canopy_sim::gen::GenParams::new(*r, *c, *seed);
            let text = canopy_sim::gen::generate_yaml(&p).map_err(|errs| EvalError::File {
                path: path.clone(),
                message: format!("cannot generate the world: {}", errs.messages().join("; ")),
            })?;
            if std::fs::read_to_string(path).ok().as_deref() == Some(text.as_str()) {
                return Ok(());
            }
            canopy_nodes::files::write_atomic(path, text.as_bytes()).map_err(|e| file_err(path, e))
        })
        .collect::<Result<Vec<()>, EvalError>>()?;
    Ok(())
}

/// Runs a sweep (or its shard) into `out`, resuming what is there. Stops
/// starting episodes once `stop` is set; episodes under way finish and are
/// kept. Writes `report.json` at the end (also when stopped).
pub fn run(
    sweep: &Sweep,
    shard: Shard,
    out: &Path,
    jobs: usize,
    stop: &AtomicBool,
    progress: &dyn Progress,
) -> Result<RunResult, EvalError> {
    preflight(sweep)?;
    std::fs::create_dir_all(out).map_err(|e| file_err(out, e))?;
    let all = sweep.episodes();
    let header = SweepFile {
        sweep: sweep.clone(),
        shard,
        episodes: all.len(),
    };
    let sweep_path = out.join(SWEEP_FILE);
    match std::fs::read_to_string(&sweep_path) {
        Ok(text) => {
            let old: SweepFile =
                serde_json::from_str(&text).map_err(|e| file_err(&sweep_path, e))?;
            if old != header {
                return Err(EvalError::Mismatch(format!(
                    "{} holds a different sweep{}: rerun with the same flags to resume it, or use another --out",
                    out.display(),
                    if old.sweep == header.sweep { " shard" } else { "" }
                )));
            }
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            canopy_nodes::files::write_json_atomic(&sweep_path, &header)
                .map_err(|e| file_err(&sweep_path, e))?;
        }
        Err(e) => return Err(file_err(&sweep_path, e)),
    }
    let ep_path = out.join(EPISODES_FILE);
    let mut records = read_records(&ep_path, true)?;
    records.retain(|r| r.index < all.len() && r.id == sweep.id(&all[r.index]));
    let done: BTreeSet<usize> = records.iter().map(|r| r.index).collect();
    let mine: Vec<&Episode> = all.iter().filter(|e| shard.holds(e.index)).collect();
    let todo: Vec<Episode> = mine
        .iter()
        .filter(|e| !done.contains(&e.index))
        .map(|e| (*e).clone())
        .collect();
    write_worlds(sweep, out, &todo)?;
    let file = OpenOptions::new()
        .create(true)
        .append(true)
        .open(&ep_path)
        .map_err(|e| file_err(&ep_path, e))?;
    let writer = Mutex::new(file);
    let finished: Mutex<Vec<Record>> = Mutex::new(Vec::new());
    let failed_start: Mutex<Option<EvalError>> = Mutex::new(None);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.max(1))
        .build()
        .map_err(|e| EvalError::Mismatch(format!("cannot start {jobs} workers: {e}")))?;
    let oracles = oracle::OracleCache::default();
    let started = Instant::now();
    progress.start(mine.len(), mine.len() - todo.len());
    pool.install(|| {
        todo.par_iter().with_max_len(1).for_each(|e| {
            if stop.load(Ordering::SeqCst) {
                return;
            }
            let cfg = sweep.config(out, e);
            let outcome = match mission::run_mission(cfg, RunOptions::default()) {
                Ok(o) => o,
                Err(err) => {
                    stop.store(true, Ordering::SeqCst);
                    let mut slot = failed_start.lock().unwrap_or_else(|p| p.into_inner());
                    slot.get_or_insert(EvalError::Mismatch(format!(
                        "episode {} did not start: {err}",
                        sweep.id(e)
                    )));
                    return;
                }
            };
            let bound = oracles.bound(sweep.world_file(out, e).as_ref(), &sweep.orders[e.order]);
            let rec = Record::of(sweep, out, e, &outcome, bound);
            let line = serde_json::to_string(&rec).unwrap_or_default();
            {
                let mut w = writer.lock().unwrap_or_else(|p| p.into_inner());
                // One write per line, so a kill leaves at most one cut line.
                let _ = w.write_all(format!("{line}\n").as_bytes());
                let _ = w.flush();
            }
            progress.finished(&rec);
            finished.lock().unwrap_or_else(|p| p.into_inner()).push(rec);
        });
    });
    progress.end();
    if let Some(e) = failed_start.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(e);
    }
    let wall = started.elapsed().as_secs_f64();
    let new = finished.into_inner().unwrap_or_else(|p| p.into_inner());
    let ran = new.len();
    let resumed = records.len();
    records.extend(new);
    let complete = mine
        .iter()
        .all(|e| records.iter().any(|r| r.index == e.index));
    let mut report = Report::build(&header, &records);
    report.throughput = Some(report::Throughput {
        jobs: jobs.max(1),
        episodes: ran,
        wall_s: wall,
        episodes_per_s: if wall > 0.0 { ran as f64 / wall } else { 0.0 },
        sim_s_per_wall_s: if wall > 0.0 {
            records
                .iter()
                .filter(|r| !done.contains(&r.index))
                .map(|r| r.sim_time_s)
                .sum::<f64>()
                / wall
        } else {
            0.0
        },
    });
    let rp = out.join(REPORT_FILE);
    canopy_nodes::files::write_json_atomic(&rp, &report).map_err(|e| file_err(&rp, e))?;
    plots::write(out, &header, &records)?;
    Ok(RunResult {
        report,
        ran,
        resumed,
        complete,
    })
}

/// Joins the episodes of several directories of the same sweep (shards,
/// or partial runs) into `out`: `sweep.json` (shard 0/1), `episodes.jsonl`
/// in sweep order and `report.json`, the report one run of the whole sweep
/// writes (less its throughput).
pub fn merge(inputs: &[PathBuf], out: &Path) -> Result<Report, EvalError> {
    if inputs.is_empty() {
        return Err(EvalError::Mismatch(
            "eval merge needs at least one directory to merge".into(),
        ));
    }
    let mut header: Option<SweepFile> = None;
    let mut by_index: BTreeMap<usize, Record> = BTreeMap::new();
    for dir in inputs {
        let sp = dir.join(SWEEP_FILE);
        let text = std::fs::read_to_string(&sp)
            .map_err(|e| file_err(&sp, format!("{e} (not a `canopy eval` directory?)")))?;
        let h: SweepFile = serde_json::from_str(&text).map_err(|e| file_err(&sp, e))?;
        match &header {
            None => header = Some(h),
            Some(first) if first.sweep != h.sweep => {
                return Err(EvalError::Mismatch(format!(
                    "{} is a different sweep from {}: only shards of one sweep merge",
                    dir.display(),
                    inputs[0].display()
                )))
            }
            Some(_) => {}
        }
        for r in read_records(&dir.join(EPISODES_FILE), false)? {
            match by_index.get(&r.index) {
                Some(old) if old.id != r.id => {
                    return Err(EvalError::Mismatch(format!(
                        "{}: episode {} is `{}` here but `{}` elsewhere",
                        dir.display(),
                        r.index,
                        r.id,
                        old.id
                    )))
                }
                Some(_) => {}
                None => {
                    by_index.insert(r.index, r);
                }
            }
        }
    }
    let Some(mut header) = header else {
        return Err(EvalError::Mismatch("nothing to merge".into()));
    };
    header.shard = Shard::ALL;
    std::fs::create_dir_all(out).map_err(|e| file_err(out, e))?;
    let records: Vec<Record> = by_index.into_values().collect();
    let sp = out.join(SWEEP_FILE);
    canopy_nodes::files::write_json_atomic(&sp, &header).map_err(|e| file_err(&sp, e))?;
    let mut text = String::new();
    for r in &records {
        text.push_str(&serde_json::to_string(r).unwrap_or_default());
        text.push('\n');
    }
    let ep = out.join(EPISODES_FILE);
    canopy_nodes::files::write_atomic(&ep, text.as_bytes()).map_err(|e| file_err(&ep, e))?;
    let report = Report::build(&header, &records);
    let rp = out.join(REPORT_FILE);
    canopy_nodes::files::write_json_atomic(&rp, &report).map_err(|e| file_err(&rp, e))?;
    plots::write(out, &header, &records)?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masks_numbers_and_strips_time() {
        assert_eq!(
            mask_numbers("approach: timed out after 12.5 s at tag 31"),
            "approach: timed out after # s at tag #"
        );
        assert_eq!(strip_time("t=3.20 main/a: lost"), "main/a: lost");
    }
}
