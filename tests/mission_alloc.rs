//! The zero-allocation tick, for the real mission: the default shopping
//! mission on the built-in mall, with the real leaves and the simulator
//! stepping between ticks, allocates nothing in a tick (the tree's tick
//! plus the simulator steps that follow it) unless
//!
//! - a node changes status in it: a node's `(visited, status)` differs from
//!   the previous tick's, or a node is halted (a leaf starting or ending
//!   builds its state, bonsai re-creates the nested trees it resets, a
//!   leaf's result is formatted), or
//! - a record is written: a history event, a primitive failure's reason, a
//!   decision, a junction mapped, a grasp attempted, a blackboard entry's
//!   first value (each is a new entry of a growing list or a value boxed
//!   once per run, in memory or on disk).
//!
//! A steady tick (every node returns what it returned last tick: a drive
//! still running, a guard still false) must not touch the allocator.
//!
//! Status changes come from a first, traced run; the counted run has
//! tracing off (the real hot path) and the same seed, and must match the
//! first tick for tick. Counting happens on this thread only, with a
//! counting global allocator in this test binary.
//!
//! With `CANOPY_ALLOC_BACKTRACE=1` the first forbidden allocation prints
//! its backtrace (to find the code path).

use canopy::mission::{Mission, MissionConfig, RunOptions};
use canopy_runtime::exec::TickOutcome;
use canopy_runtime::trace::writer::{TickView, TraceSink};
use canopy_runtime::trace::{EndRecord, Header};
use canopy_runtime::Status;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

struct Counting;

static ALLOCS: AtomicU64 = AtomicU64::new(0);
static BACKTRACE: AtomicBool = AtomicBool::new(false);

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

fn note() {
    COUNTING.with(|c| {
        if c.get() {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
            if BACKTRACE.swap(false, Ordering::Relaxed) {
                // The capture allocates: stop counting while it runs.
                c.set(false);
                eprintln!("{}", std::backtrace::Backtrace::force_capture());
                c.set(true);
            }
        }
    })
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        System.alloc(layout)
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        System.alloc_zeroed(layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        System.realloc(ptr, layout, new_size)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn config() -> MissionConfig {
    MissionConfig {
        tree: PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("trees/shopping_mission.yaml"),
        seed: 1,
        ..MissionConfig::default()
    }
}

/// Per tick: whether some node changed status (see the module docs).
#[derive(Default)]
struct Changes {
    prev: Vec<(u32, Status)>,
    changed: Vec<bool>,
    /// Every tick's visits, to name the nodes of a failing tick.
    visits: Vec<Vec<(u32, Status)>>,
}

struct ChangeSink(Arc<Mutex<Changes>>);

impl TraceSink for ChangeSink {
    fn header(&mut self, _: &Header) -> std::io::Result<()> {
        Ok(())
    }
    fn tick(&mut self, t: &TickView<'_>) -> std::io::Result<()> {
        let mut c = self.0.lock().unwrap();
        let changed = c.prev.as_slice() != t.nodes || !t.halted.is_empty();
        c.changed.push(changed);
        c.prev = t.nodes.to_vec();
        c.visits.push(t.nodes.to_vec());
        Ok(())
    }
    fn end(&mut self, _: &EndRecord) -> std::io::Result<()> {
        Ok(())
    }
}

/// What a tick may have recorded, read between ticks.
type Records = (u32, u32, u32, u32, u32, u32, usize, usize, usize);

fn records(m: &Mission) -> Records {
    let c = &m.env.record.counters;
    (
        c.history_events,
        c.primitive_failures,
        c.decisions,
        c.junctions_mapped,
        c.mapping_failures,
        c.grasp_attempts,
        m.env.mission.map.len(),
        m.env.record.io_errors.len(),
        m.tree.blackboard().entries_set(),
    )
}

#[test]
fn a_default_mission_allocates_only_in_ticks_that_change_a_status_or_write_a_record() {
    // Run 1, traced: which ticks change a node's status.
    let changes = Arc::new(Mutex::new(Changes::default()));
    let mut m = Mission::prepare(config(), RunOptions::default()).expect("mission starts");
    let meta = canopy_runtime::exec::TraceMeta {
        config: serde_json::Value::Null,
        seed: 1,
        rate_hz: 20.0,
    };
    m.tree
        .set_trace(Box::new(ChangeSink(changes.clone())), &meta)
        .unwrap();
    let steps = m.steps_per_tick();
    let max_ticks = (m.config.max_time * 20.0) as u64;
    let mut ticks = 0u64;
    let end1 = loop {
        let out = m.step(steps).expect("no tick error");
        ticks += 1;
        if matches!(out, TickOutcome::Finished(_)) || ticks >= max_ticks {
            break out;
        }
    };
    assert_eq!(
        end1,
        TickOutcome::Finished(Status::Success),
        "the mission succeeds"
    );
    let changed = std::mem::take(&mut changes.lock().unwrap().changed);
    let visits = std::mem::take(&mut changes.lock().unwrap().visits);
    let paths: Vec<String> = m.tree.nodes().iter().map(|n| n.path.clone()).collect();
    assert_eq!(changed.len() as u64, ticks);

    // Run 2, tracing off, counted.
    let mut m = Mission::prepare(config(), RunOptions::default()).expect("mission starts");
    let mut want_backtrace = std::env::var_os("CANOPY_ALLOC_BACKTRACE").is_some();
    let mut forbidden: Vec<(u64, u64)> = Vec::new();
    let mut allowed_allocating = 0u64;
    let mut steady = 0u64;
    let mut k = 0u64;
    let end2 = loop {
        let before = records(&m);
        let allowed_by_status = changed.get(k as usize).copied().unwrap_or(true);
        // Only a tick that may not allocate arms the backtrace.
        BACKTRACE.store(want_backtrace && !allowed_by_status, Ordering::Relaxed);
        ALLOCS.store(0, Ordering::Relaxed);
        COUNTING.with(|c| c.set(true));
        let out = m.step(steps);
        COUNTING.with(|c| c.set(false));
        let n = ALLOCS.load(Ordering::Relaxed);
        let out = out.expect("no tick error");
        let allowed = allowed_by_status || records(&m) != before;
        if n > 0 && !allowed {
            // One backtrace, of the first forbidden allocation.
            want_backtrace = false;
        }
        if !allowed {
            steady += 1;
            if n > 0 {
                forbidden.push((k, n));
            }
        } else if n > 0 {
            allowed_allocating += 1;
        }
        k += 1;
        if matches!(out, TickOutcome::Finished(_)) || k >= max_ticks {
            break out;
        }
    };
    assert_eq!(end2, end1, "both runs end alike");
    assert_eq!(k, ticks, "both runs take the same ticks (deterministic)");
    assert!(
        steady > ticks / 2,
        "most ticks are steady ({steady} of {ticks})"
    );
    // The counter does count: ticks that start and end leaves allocate.
    assert!(
        allowed_allocating > 0,
        "no tick allocated at all: the counting allocator is not counting"
    );
    let leaves_of = |k: u64| -> Vec<String> {
        visits[k as usize]
            .iter()
            .filter(|(id, _)| m.tree.nodes()[*id as usize].leaf_type.is_some())
            .map(|(id, s)| format!("{} {s:?}", paths[*id as usize]))
            .collect()
    };
    assert!(
        forbidden.is_empty(),
        "{} of {steady} steady ticks allocated (tick, allocations): {:?}\n\
         leaves visited in the first one: {:#?}",
        forbidden.len(),
        &forbidden[..forbidden.len().min(40)],
        forbidden
            .first()
            .map(|f| leaves_of(f.0))
            .unwrap_or_default()
    );
}
