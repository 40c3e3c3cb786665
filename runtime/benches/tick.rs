//! Per-leaf cost of a canopy tick against raw bonsai-bt on the same trees,
//! in one run:
//! (a) a 1000-leaf sequence of instant leaves (ticked to completion, then
//!     restarted: bonsai's `reset_bt` in both),
//! (b) a reactive sequence of 9 conditions and a running leaf (steady state),
//! with canopy's tracing off and on (JSON Lines into `io::sink()`).
//!
//! Criterion reports each case; a summary table with ns per leaf tick and
//! the canopy/raw ratio is printed at the end (goals: <= 2x tracing off,
//! <= 5x tracing on).

use std::hint::black_box;
use std::time::{Duration, Instant};

use bonsai_bt::{Action, Behavior, Event, Sequence, UpdateArgs, BT};
use canopy_runtime::ir::{ControlKind, NodeDef, OnFinish, TreeSet};
use canopy_runtime::testing::{self, control, tree_set};
use canopy_runtime::trace::writer::JsonlWriter;
use canopy_runtime::{Ctx, Leaf, LeafCategory, NodeSpec, Registry, Status, TraceMeta, Tree};
use criterion::Criterion;

#[derive(Default)]
struct Env {
    n: u64,
}

/// Succeeds at once (counts its ticks).
struct Instant0;
impl Leaf<Env> for Instant0 {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env>) -> Status {
        ctx.env.n += 1;
        Status::Success
    }
}

/// Runs forever (counts its ticks).
struct Run;
impl Leaf<Env> for Run {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env>) -> Status {
        ctx.env.n += 1;
        Status::Running
    }
    fn on_running(&mut self, ctx: &mut Ctx<'_, Env>) -> Status {
        ctx.env.n += 1;
        Status::Running
    }
}

fn leaf(t: &str) -> NodeDef {
    testing::leaf(t, &[], &[])
}

fn set(root: NodeDef) -> TreeSet {
    tree_set(root, OnFinish::Restart)
}

fn registry() -> Registry<Env> {
    let spec = |t, category| NodeSpec {
        type_name: t,
        category,
        doc: "bench leaf",
        params: vec![],
        ports: vec![],
    };
    let mut r = Registry::new();
    r.register(
        spec("instant", LeafCategory::Action),
        Box::new(|_| Ok(Box::new(Instant0))),
    );
    r.register(
        spec("check", LeafCategory::Condition),
        Box::new(|_| Ok(Box::new(Instant0))),
    );
    r.register(
        spec("run", LeafCategory::Action),
        Box::new(|_| Ok(Box::new(Run))),
    );
    r
}

const SEQ_LEAVES: usize = 1000;
const REACTIVE_CONDS: usize = 9;

/// (a): canopy's tree and the same behaviour for raw bonsai.
fn seq_trees() -> (TreeSet, Behavior<u32>) {
    let canopy = set(control(
        ControlKind::Sequence,
        (0..SEQ_LEAVES).map(|_| leaf("instant")).collect(),
    ));
    let raw = Sequence((0..SEQ_LEAVES as u32).map(Action).collect());
    (canopy, raw)
}

/// (b): a reactive sequence of conditions guarding a running leaf.
fn reactive_trees() -> (TreeSet, Behavior<u32>) {
    let mut kids: Vec<NodeDef> = (0..REACTIVE_CONDS).map(|_| leaf("check")).collect();
    kids.push(leaf("run"));
    let canopy = set(control(ControlKind::ReactiveSequence, kids));
    let raw = Sequence((0..=REACTIVE_CONDS as u32).map(Action).collect()).memory(false);
    (canopy, raw)
}

fn canopy_tree(s: &TreeSet, traced: bool) -> Tree<Env> {
    let mut t = Tree::build(s, &registry()).expect("bench tree builds");
    if traced {
        let meta = TraceMeta {
            config: serde_json::json!({"bench": true}),
            seed: 0,
            rate_hz: 20.0,
        };
        t.set_trace(Box::new(JsonlWriter::new(std::io::sink())), &meta)
            .expect("sink accepts the header");
    }
    t
}

/// One iteration of each contender.
struct Case {
    name: &'static str,
    leaves: usize,
    raw: Box<dyn FnMut()>,
    off: Box<dyn FnMut()>,
    on: Box<dyn FnMut()>,
}

fn raw_seq(b: Behavior<u32>) -> Box<dyn FnMut()> {
    let mut bt = BT::new(b, ());
    let ev: Event = UpdateArgs { dt: 0.05 }.into();
    let mut n = 0u64;
    Box::new(move || {
        if bt.is_finished() {
            bt.reset_bt();
        }
        let r = bt.tick(&ev, &mut |a, _| {
            n += 1;
            black_box(a.action);
            (bonsai_bt::Status::Success, a.dt)
        });
        black_box(r);
    })
}

fn raw_reactive(b: Behavior<u32>) -> Box<dyn FnMut()> {
    let mut bt = BT::new(b, ());
    let ev: Event = UpdateArgs { dt: 0.05 }.into();
    let mut n = 0u64;
    Box::new(move || {
        let r = bt.tick(&ev, &mut |a, _| {
            n += 1;
            if *black_box(a.action) < REACTIVE_CONDS as u32 {
                (bonsai_bt::Status::Success, a.dt)
            } else {
                (bonsai_bt::Status::Running, 0.0)
            }
        });
        black_box(r);
    })
}

fn canopy_iter(s: &TreeSet, traced: bool) -> Box<dyn FnMut()> {
    let mut tree = canopy_tree(s, traced);
    let mut env = Env::default();
    let mut k = 0u64;
    Box::new(move || {
        let r = tree.tick(&mut env, k as f64 * 0.05);
        k += 1;
        black_box(r.is_ok());
    })
}

fn cases() -> Vec<Case> {
    let (sa, ra) = seq_trees();
    let (sb, rb) = reactive_trees();
    vec![
        Case {
            name: "seq1000_instant",
            leaves: SEQ_LEAVES,
            raw: raw_seq(ra),
            off: canopy_iter(&sa, false),
            on: canopy_iter(&sa, true),
        },
        Case {
            name: "reactive_running",
            leaves: REACTIVE_CONDS + 1,
            raw: raw_reactive(rb),
            off: canopy_iter(&sb, false),
            on: canopy_iter(&sb, true),
        },
    ]
}

/// Median ns per iteration over a few timed batches (for the summary).
fn time_ns(f: &mut dyn FnMut(), per_batch: u32) -> f64 {
    for _ in 0..per_batch {
        f();
    }
    let mut v: Vec<f64> = (0..7)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..per_batch {
                f();
            }
            t.elapsed().as_nanos() as f64 / per_batch as f64
        })
        .collect();
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() {
    let mut c = Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1))
        .configure_from_args();
    let mut all = cases();
    for case in &mut all {
        let mut g = c.benchmark_group(case.name);
        g.bench_function("raw_bonsai", |b| b.iter(&mut case.raw));
        g.bench_function("canopy_trace_off", |b| b.iter(&mut case.off));
        g.bench_function("canopy_trace_on", |b| b.iter(&mut case.on));
        g.finish();
    }
    c.final_summary();

    println!();
    println!("per-leaf tick cost (median of 7 batches, ns per leaf):");
    println!(
        "{:<18} {:>9} {:>11} {:>7} {:>10} {:>7}",
        "tree", "raw", "trace_off", "ratio", "trace_on", "ratio"
    );
    for case in &mut all {
        let batch = (200_000 / case.leaves as u32).max(10);
        let l = case.leaves as f64;
        let raw = time_ns(&mut case.raw, batch) / l;
        let off = time_ns(&mut case.off, batch) / l;
        let on = time_ns(&mut case.on, batch) / l;
        println!(
            "{:<18} {:>9.2} {:>11.2} {:>6.2}x {:>10.2} {:>6.2}x",
            case.name,
            raw,
            off,
            off / raw,
            on,
            on / raw
        );
    }
    println!("goals: trace_off <= 2x raw bonsai-bt, trace_on <= 5x");
}
