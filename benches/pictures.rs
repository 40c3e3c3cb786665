//! Pictures, in release mode: `canopy snapshot` of the default run (read
//! the run directory, draw, encode the PNG) and `canopy tree render` of
//! the shipped mission tree. Goals (issue 15): the whole snapshot process
//! <= 1 s, the tree render <= 0.5 s; the process adds start-up only.
//!
//! `cargo bench --bench pictures`.

use canopy::mission::{run_mission, MissionConfig, RunOptions};
use canopy_viz::{Moment, Run};
use criterion::{criterion_group, criterion_main, Criterion};
use std::path::Path;

fn pictures(c: &mut Criterion) {
    let tmp = match tempfile::tempdir() {
        Ok(t) => t,
        Err(e) => return eprintln!("no temporary directory: {e}"),
    };
    let dir = tmp.path().join("run");
    let opts = RunOptions {
        out: Some(dir.clone()),
        trace: true,
        progress: false,
        ..RunOptions::default()
    };
    if let Err(e) = run_mission(MissionConfig::default(), opts) {
        return eprintln!("the default mission cannot start: {e}");
    }
    let mut g = c.benchmark_group("pictures");
    g.sample_size(10);
    g.bench_function("snapshot_default_run_end_1600x1000", |b| {
        b.iter(|| {
            let run = Run::load(&dir).map_err(|e| e.to_string())?;
            let k = run.index_of(Moment::End).map_err(|e| e.to_string())?;
            canopy_viz::snapshot(&run, k, 1600, 1000)
                .to_png()
                .map_err(|e| e.to_string())
        })
    });
    let run = Run::load(&dir).ok();
    if let Some(run) = &run {
        let k = run.ticks.len() - 1;
        g.bench_function("snapshot_draw_only", |b| {
            b.iter(|| canopy_viz::snapshot(run, k, 1600, 1000))
        });
    }
    let reg = canopy::cli::registry();
    let tree = Path::new(env!("CARGO_MANIFEST_DIR")).join("trees/shopping_mission.yaml");
    g.bench_function("tree_render_shopping_mission", |b| {
        b.iter(|| {
            let set = canopy_runtime::loader::load_file(&tree, &reg).map_err(|d| d.len())?;
            let items = canopy_viz::tree::items(&set, &reg, None);
            canopy_viz::tree::render("shopping_mission", &items, 1100)
                .to_png()
                .map_err(|_| 0)
        })
    });
    g.finish();
}

criterion_group!(benches, pictures);
criterion_main!(benches);
