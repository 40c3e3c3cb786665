//! The default mission, end to end, in release mode: wall time and the
//! real-time factor (simulated seconds per wall second).
//!
//! `cargo bench --bench mission`. Goal (issue 4): >= 300x real time,
//! aiming for 1000x. Tracing and files are off, as in a batch of runs.

use canopy::mission::{run_mission, MissionConfig, RunOptions};
use criterion::{criterion_group, criterion_main, Criterion};
use std::time::Instant;

fn default_mission(c: &mut Criterion) {
    // One run first, to print the figures the issue asks for.
    let t0 = Instant::now();
    let out = run_mission(MissionConfig::default(), RunOptions::default());
    let wall = t0.elapsed().as_secs_f64();
    match &out {
        Ok(o) => println!(
            "default mission: success {}, {:.1} s simulated in {:.3} s wall = {:.0}x real time ({} ticks)",
            o.summary.success,
            o.summary.sim_time_s,
            wall,
            o.summary.sim_time_s / wall,
            o.summary.ticks
        ),
        Err(e) => {
            eprintln!("the default mission cannot start: {e}");
            return;
        }
    }
    let mut g = c.benchmark_group("mission");
    g.sample_size(10);
    g.measurement_time(std::time::Duration::from_secs(8));
    g.bench_function("default_mission_seed1", |b| {
        b.iter(|| {
            run_mission(MissionConfig::default(), RunOptions::default())
                .map(|o| o.summary.sim_time_s)
        })
    });
    g.finish();
}

criterion_group!(benches, default_mission);
criterion_main!(benches);
