//! The `/cmd_vel` watchdog: a thread that publishes one zero Twist when
//! the base was last told to move and no tick has come for
//! `~watchdog_timeout` wall seconds (a stalled tree, a paused clock, a
//! node stuck in a callback). It polls every 10 ms, so the base is zeroed
//! within timeout + 10 ms of the last tick.

use crate::contract::{self, topics};
use crate::lockstep::Counts;
use crate::msgs::geometry_msgs;
use canopy_port::Twist;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

struct State {
    last_tick: Mutex<Instant>,
    moving: AtomicBool,
    /// A simulator in lockstep does not move the robot between ticks: a
    /// slow tick is no danger there, and a zero between ticks would change
    /// the run.
    held: AtomicBool,
    stop: AtomicBool,
    trips: AtomicU64,
}

/// A running watchdog; stops its thread when dropped.
pub struct Watchdog {
    state: Arc<State>,
}

impl Watchdog {
    /// Starts the thread; what it publishes is counted in `sent` (lockstep).
    pub fn start(
        publisher: rosrust::Publisher<geometry_msgs::Twist>,
        timeout: f64,
        sent: Counts,
    ) -> Watchdog {
        let state = Arc::new(State {
            last_tick: Mutex::new(Instant::now()),
            moving: AtomicBool::new(false),
            held: AtomicBool::new(false),
            stop: AtomicBool::new(false),
            trips: AtomicU64::new(0),
        });
        let s = state.clone();
        let timeout = Duration::from_secs_f64(timeout.max(0.001));
        std::thread::spawn(move || {
            while !s.stop.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(10));
                let since = s.last_tick.lock().map(|t| t.elapsed()).unwrap_or_default();
                if since > timeout
                    && !s.held.load(Ordering::SeqCst)
                    && s.moving.swap(false, Ordering::SeqCst)
                {
                    let _ = publisher.send(contract::twist_msg(Twist::ZERO));
                    sent.add(topics::CMD_VEL);
                    s.trips.fetch_add(1, Ordering::Relaxed);
                    eprintln!(
                        "warning: watchdog: no tick for {:.0} ms, /cmd_vel zeroed",
                        since.as_secs_f64() * 1e3
                    );
                }
            }
        });
        Watchdog { state }
    }

    /// A tick happened.
    pub fn tick(&self) {
        if let Ok(mut t) = self.state.last_tick.lock() {
            *t = Instant::now();
        }
    }

    /// The last command was (not) a motion.
    pub fn commanded(&self, moving: bool) {
        self.state.moving.store(moving, Ordering::SeqCst);
    }

    /// Whether a lockstep simulator holds the world between ticks (no
    /// trips while it does).
    pub fn hold(&self, held: bool) {
        self.state.held.store(held, Ordering::SeqCst);
    }

    /// Times it zeroed the base.
    pub fn trips(&self) -> u64 {
        self.state.trips.load(Ordering::Relaxed)
    }
}

impl Drop for Watchdog {
    fn drop(&mut self) {
        self.state.stop.store(true, Ordering::Relaxed);
    }
}
