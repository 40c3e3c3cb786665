//! Cost of the simulator: one physics step, one full sensor frame, and one
//! simulated minute of the default world (100 Hz physics, every sensor at
//! its rate) with the robot driving. Goal: a simulated minute < 50 ms.

use canopy_port::{Pose2D, Robot, Twist};
use canopy_sim::{Sim, SimConfig};
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use std::time::Duration;

fn mall_sim() -> Sim {
    let w = match canopy_sim::builtin_world() {
        Ok(w) => w,
        Err(d) => panic!("{}", canopy_diag::render_all(&d)),
    };
    let cfg = SimConfig::for_world(&w).with_seed(1);
    Sim::new(w, cfg)
}

/// A lap of the x = 0 corridor: north, turn, south, turn.
fn lap_command(t: f64) -> Twist {
    match (t % 20.0) as u32 {
        0..=7 => Twist::new(0.3, 0.0, 0.0),
        8..=9 => Twist::new(0.0, 0.0, std::f64::consts::PI / 2.0 / 2.0),
        10..=17 => Twist::new(0.3, 0.0, 0.0),
        _ => Twist::new(0.0, 0.0, std::f64::consts::PI / 2.0 / 2.0),
    }
}

fn benches(c: &mut Criterion) {
    let mut sim = mall_sim();
    // Physics only: rates off so no sensor is due.
    let w = sim.world().clone();
    let mut cfg = SimConfig::for_world(&w);
    cfg.sensors.odometry_rate = 0.0;
    cfg.sensors.costmap.rate = 0.0;
    cfg.sensors.tags.rate = 0.0;
    cfg.sensors.signs.rate = 0.0;
    cfg.sensors.objects.rate = 0.0;
    let mut phys = Sim::new(w.clone(), cfg);
    c.bench_function("physics_step", |b| {
        b.iter(|| {
            phys.command_velocity(Twist::new(0.0, 0.0, 0.3));
            phys.step();
        })
    });

    // Every sensor due every step: one full frame per step.
    let mut cfg = SimConfig::for_world(&w);
    let r = cfg.robot.physics_rate;
    cfg.sensors.odometry_rate = r;
    cfg.sensors.costmap.rate = r;
    cfg.sensors.tags.rate = r;
    cfg.sensors.signs.rate = r;
    cfg.sensors.objects.rate = r;
    let mut full = Sim::new(w.clone(), cfg);
    // At the first junction, where tags, boards and a store are in view.
    full.set_pose(Pose2D {
        x: 0.0,
        y: 0.129,
        yaw: std::f64::consts::FRAC_PI_2,
    });
    c.bench_function("full_sensor_frame", |b| {
        b.iter(|| {
            full.step();
            black_box(full.sign_detections());
        })
    });

    c.bench_function("simulated_minute", |b| {
        b.iter(|| {
            let mut s = mall_sim();
            for _ in 0..6000 {
                let cmd = lap_command(s.time());
                s.command_velocity(cmd);
                s.step();
            }
            black_box(s.ground_truth().distance)
        })
    });
    // The same minute measured in this thread's CPU time, which a busy
    // shared machine inflates far less than wall time.
    c.bench_function("simulated_minute_cpu_time", |b| {
        b.iter_custom(|iters| {
            let start = thread_cpu_time();
            for _ in 0..iters {
                let mut s = mall_sim();
                for _ in 0..6000 {
                    let cmd = lap_command(s.time());
                    s.command_velocity(cmd);
                    s.step();
                }
                black_box(s.ground_truth().distance);
            }
            thread_cpu_time().saturating_sub(start)
        })
    });
    black_box(&mut sim);
}

/// A generated mall of `rows` x `cols` blocks with every sensor at its own
/// rate, the robot at the start.
fn grid_sim(rows: usize, cols: usize) -> Sim {
    let p = canopy_sim::gen::GenParams::new(rows, cols, 1);
    let text = canopy_sim::gen::generate_yaml(&p).unwrap_or_else(|e| panic!("{e:?}"));
    let w = canopy_sim::world::load_str("grid", &text)
        .unwrap_or_else(|d| panic!("{}", canopy_diag::render_all(&d)));
    let cfg = SimConfig::for_world(&w).with_seed(1);
    Sim::new(w, cfg)
}

/// Cost per physics step (every sensor at its rate) by mall size: the
/// spatial index keeps it flat (goal: 40x40 at most 1.5x 8x8).
fn by_size(c: &mut Criterion) {
    let mut g = c.benchmark_group("step_by_mall_size");
    for (r, k) in [(8, 8), (20, 20), (40, 40)] {
        let mut sim = grid_sim(r, k);
        g.bench_function(format!("{r}x{k}"), |b| {
            b.iter(|| {
                let cmd = lap_command(sim.time());
                sim.command_velocity(cmd);
                sim.step();
                black_box(sim.ground_truth().distance)
            })
        });
    }
    g.finish();
}

/// CPU time consumed by the calling thread.
fn thread_cpu_time() -> Duration {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the clock id is a constant.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return Duration::ZERO;
    }
    Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32)
}

criterion_group! {
    name = sim;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(20);
    targets = benches, by_size
}
criterion_main!(sim);
