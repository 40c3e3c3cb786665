//! A steady-state tick allocates nothing (tracing off), shown with a
//! counting global allocator in this test binary only.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};

use canopy_runtime::ir::{ControlKind, NodeDef, OnFinish, PortBinding, TreeSet};
use canopy_runtime::testing::{self, control, tree_set};
use canopy_runtime::{
    bb_type, Channel, Ctx, Leaf, LeafCategory, NodeSpec, OutPort, PortDir, PortSpec, Registry,
    Status, TickOutcome, Tree,
};

struct Counting;

static ALLOCS: AtomicU64 = AtomicU64::new(0);
static BYTES: AtomicU64 = AtomicU64::new(0);

thread_local! {
    // Only the measuring thread counts (the test harness allocates on others).
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

fn note(size: usize) {
    if COUNTING.with(|c| c.get()) {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        BYTES.fetch_add(size as u64, Ordering::Relaxed);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        System.alloc(layout)
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        System.alloc_zeroed(layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note(new_size);
        System.realloc(ptr, layout, new_size)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

const BASE: Channel = Channel("base");

#[derive(Default)]
struct Env {
    ok: bool,
    commands: u64,
}

/// Succeeds while `env.ok`.
struct Flag;
impl Leaf<Env> for Flag {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env>) -> Status {
        if ctx.env.ok {
            Status::Success
        } else {
            Status::Failure
        }
    }
}

/// Runs forever, commanding the base and writing a blackboard entry.
struct Spin {
    out: OutPort<f64>,
}
impl Leaf<Env> for Spin {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env>) -> Status {
        self.on_running(ctx)
    }
    fn on_running(&mut self, ctx: &mut Ctx<'_, Env>) -> Status {
        if ctx.claim(BASE).is_err() {
            return Status::Failure;
        }
        ctx.env.commands += 1;
        let v = ctx.now();
        ctx.set(&self.out, v);
        Status::Running
    }
}

fn registry() -> Registry<Env> {
    let mut r = Registry::new();
    r.register(
        NodeSpec {
            type_name: "flag",
            category: LeafCategory::Condition,
            doc: "env.ok",
            params: vec![],
            ports: vec![],
        },
        Box::new(|_| Ok(Box::new(Flag))),
    );
    r.register(
        NodeSpec {
            type_name: "spin",
            category: LeafCategory::Action,
            doc: "runs forever",
            params: vec![],
            ports: vec![PortSpec {
                name: "out",
                dir: PortDir::Out,
                ty: bb_type!(f64),
                required: true,
                default_key: None,
                doc: "time",
                choices: &[],
            }],
        },
        Box::new(|cfg| {
            Ok(Box::new(Spin {
                out: cfg.output("out")?,
            }))
        }),
    );
    r
}

fn leaf(t: &str, ports: &[(&str, &str)]) -> NodeDef {
    let ports: Vec<(&str, PortBinding)> = ports
        .iter()
        .map(|(p, k)| (*p, PortBinding::Key(k.to_string())))
        .collect();
    testing::leaf(t, &[], &ports)
}

/// A reactive tree whose steady state has a running leaf under a memory
/// sequence, a timeout, a parallel and a wait, below two reactive nodes.
fn tree() -> TreeSet {
    let work = control(
        ControlKind::Sequence,
        vec![
            leaf("flag", &[]),
            control(
                ControlKind::Timeout { seconds: 1e6 },
                vec![control(
                    ControlKind::Parallel {
                        success_threshold: 2,
                        failure_threshold: 1,
                    },
                    vec![
                        leaf("spin", &[("out", "t")]),
                        control(ControlKind::Wait { seconds: 1e6 }, vec![]),
                    ],
                )],
            ),
        ],
    );
    let root = control(
        ControlKind::ReactiveFallback,
        vec![
            // A guard of conditions, re-evaluated (and failing) every tick.
            control(
                ControlKind::Fallback,
                vec![
                    control(ControlKind::Inverter, vec![leaf("flag", &[])]),
                    control(ControlKind::ForceFailure, vec![leaf("flag", &[])]),
                ],
            ),
            control(ControlKind::ReactiveSequence, vec![leaf("flag", &[]), work]),
        ],
    );
    tree_set(root, OnFinish::Restart)
}

#[test]
fn steady_state_tick_allocates_nothing() {
    let mut tree = Tree::build(&tree(), &registry()).unwrap();
    let mut env = Env {
        ok: true,
        commands: 0,
    };
    let mut k = 0u64;
    let mut tick = |tree: &mut Tree<Env>, env: &mut Env| {
        let out = tree.tick(env, k as f64 * 0.05);
        k += 1;
        out
    };
    for _ in 0..10 {
        assert_eq!(tick(&mut tree, &mut env), Ok(TickOutcome::Running));
    }
    ALLOCS.store(0, Ordering::Relaxed);
    BYTES.store(0, Ordering::Relaxed);
    COUNTING.with(|c| c.set(true));
    let mut all_running = true;
    for _ in 0..1000 {
        all_running &= tick(&mut tree, &mut env) == Ok(TickOutcome::Running);
    }
    COUNTING.with(|c| c.set(false));
    let (allocs, bytes) = (
        ALLOCS.load(Ordering::Relaxed),
        BYTES.load(Ordering::Relaxed),
    );
    assert!(all_running);
    assert_eq!(env.commands, 1010, "the leaf really ran every tick");
    assert_eq!(
        tree.blackboard().get_by_key::<f64>("t"),
        Some(&(1009.0 * 0.05))
    );
    assert_eq!(
        (allocs, bytes),
        (0, 0),
        "1000 steady-state ticks allocated {allocs} times, {bytes} bytes"
    );

    // The counter does count: a tick that restarts the work allocates.
    env.ok = false;
    COUNTING.with(|c| c.set(true));
    let _ = tick(&mut tree, &mut env);
    env.ok = true;
    let _ = tick(&mut tree, &mut env);
    COUNTING.with(|c| c.set(false));
    assert!(
        ALLOCS.load(Ordering::Relaxed) > 0,
        "restarting the nested trees allocates (bonsai re-creates their state)"
    );
}
