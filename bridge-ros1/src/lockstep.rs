//! Lockstep between a simulator and the controller, and the wake-up the
//! controller's loop sleeps on.
//!
//! Under `/use_sim_time` a simulator that publishes `/clock` as fast as it
//! can would outrun the controller; one paced at a fixed speed factor
//! wastes time whenever the controller could go faster. In lockstep each
//! side waits for the other, so a mission runs as fast as both can and sees
//! the same sequence of inputs on every run:
//!
//! - after every tick due at a period boundary, the controller publishes
//!   [`topics::TICK_DONE`]: the ROS time its next tick is due (`t`) and how
//!   many messages it has sent on each output so far (`sent`);
//! - the simulator steps while its time is before `t`, once it has received
//!   every message counted in `sent` (so the command of the tick is applied
//!   before the world moves on); on reaching `t` it publishes `/clock`, then
//!   [`topics::SIM_STEP`]: its time and the messages it has sent per topic;
//! - the controller ticks at `t` once it has received every message counted
//!   there (so the tick sees the sensor frames of that instant).
//!
//! Start-up (so that two runs of one world and seed are identical): a
//! simulator in lockstep steps once and then holds its clock without
//! publishing a sensor frame. The controller, before its first tick,
//! announces a [`Hello`] (its node name, the inputs it subscribes, whether
//! its outputs reach the simulator); once the simulator's publishers of
//! those inputs list the controller as a subscriber, it publishes the
//! frames of its instant and announces itself `synced` with that
//! controller. Only then does the controller tick, on exactly those
//! frames: nothing can have been lost or have arrived early. A handshake
//! that does not complete within [`SYNC_TIMEOUT`] falls back to counting
//! from the first announcement.
//!
//! Messages on one topic from one publisher arrive in order, so counts are
//! a complete barrier across topics. A message lost before a connection was
//! up is never received: a side that waits more than [`RESYNC_AFTER`] for
//! counts takes the missing ones as lost (once, logged) and goes on.
//! Either side that hears nothing from its peer for [`PEER_TIMEOUT`] falls
//! back to its free-running behaviour.
//! While a simulator is in lockstep the controller's
//! `/cmd_vel` watchdog holds: the world does not move between ticks, and a
//! zero Twist sent between two slow ticks would change the run.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// Topic names of the protocol.
pub mod topics {
    /// Controller → simulator: next tick due, messages sent.
    pub const TICK_DONE: &str = "/canopy/tick_done";
    /// Simulator → controller: time reached, messages sent.
    pub const SIM_STEP: &str = "/canopy_sim/step";
}

/// How long a side waits for counted messages before taking them as lost.
pub const RESYNC_AFTER: Duration = Duration::from_secs(1);
/// How long a controller waits for the start-up handshake before it ticks
/// anyway (a simulator that never syncs).
pub const SYNC_TIMEOUT: Duration = Duration::from_secs(5);
/// A peer silent this long (wall time) is taken as gone.
pub const PEER_TIMEOUT: Duration = Duration::from_secs(2);
/// Times within this of each other are equal (float seconds of ROS time).
pub const EPS: f64 = 1e-6;

/// One announcement (the payload of either topic, JSON in a String).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Announce {
    /// ROS time, s: the next tick due (controller) or the time reached (sim).
    pub t: f64,
    /// Messages sent so far per topic (the contract's default names).
    #[serde(default)]
    pub sent: BTreeMap<String, u64>,
    /// The sender's node name.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub node: String,
    /// Controller, before its first tick: the start-up handshake.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hello: Option<Hello>,
    /// Simulator: the controller it is synchronised with (its publishers
    /// reach that node, and the first frames went out after they did).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub synced: String,
    /// Simulator, with `synced`: what it had sent before the first frames
    /// (not to be waited for).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub since: Option<BTreeMap<String, u64>>,
}

/// A controller's start-up handshake ([`Announce::hello`]).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Hello {
    /// The input topics it subscribes (the contract's default names).
    pub inputs: Vec<String>,
    /// Whether its output publishers (`/cmd_vel`, the arm trigger,
    /// [`topics::TICK_DONE`]) reach the simulator that announced itself.
    pub outputs_connected: bool,
}

impl Announce {
    /// Parses a payload; `None` for anything that is not one.
    pub fn parse(s: &str) -> Option<Announce> {
        serde_json::from_str::<Announce>(s)
            .ok()
            .filter(|a| a.t.is_finite())
    }

    /// The JSON payload.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// Per-topic message counters shared with publishing code and callbacks.
#[derive(Clone, Debug, Default)]
pub struct Counts(Arc<Mutex<BTreeMap<String, u64>>>);

impl Counts {
    /// Starts counting `topic` (at 0); only tracked topics take part in a barrier.
    pub fn track(&self, topic: &str) {
        lock(&self.0).entry(topic.to_string()).or_insert(0);
    }

    /// One more message on `topic`.
    pub fn add(&self, topic: &str) {
        *lock(&self.0).entry(topic.to_string()).or_insert(0) += 1;
    }

    /// The counts now.
    pub fn snapshot(&self) -> BTreeMap<String, u64> {
        lock(&self.0).clone()
    }
}

/// The receiving side of a barrier: what the peer announced against what
/// arrived here, with the messages taken as lost.
///
/// The first announcement sets the baseline: what the peer sent before
/// this side was connected never arrives, and is neither waited for nor
/// counted as lost.
#[derive(Debug, Default)]
pub struct Barrier {
    started: bool,
    lost: BTreeMap<String, u64>,
    /// Topics that lost messages twice: no longer waited for (a topic
    /// remapped on one side only would stall every step).
    dropped: std::collections::BTreeSet<String>,
    /// Topics that lost messages once.
    lossy: std::collections::BTreeSet<String>,
    /// Wall time since which the current barrier has been waited for.
    waiting_since: Option<Instant>,
    /// Messages taken as lost in all.
    pub lost_total: u64,
}

impl Barrier {
    /// Whether every message counted in `sent` on a tracked topic has been
    /// received. After [`RESYNC_AFTER`] of waiting, the missing ones are
    /// taken as lost and it is.
    pub fn ready(
        &mut self,
        sent: &BTreeMap<String, u64>,
        received: &BTreeMap<String, u64>,
    ) -> bool {
        if !self.started {
            self.started = true;
            for (k, &n) in sent {
                if let Some(&got) = received.get(k) {
                    self.lost.insert(k.clone(), n.saturating_sub(got));
                }
            }
            return true;
        }
        let missing: Vec<(&String, u64)> = sent
            .iter()
            .filter_map(|(k, &n)| {
                if self.dropped.contains(k) {
                    return None;
                }
                let got = *received.get(k)?;
                let lost = self.lost.get(k).copied().unwrap_or(0);
                let want = n.saturating_sub(lost);
                (got < want).then(|| (k, want - got))
            })
            .collect();
        if missing.is_empty() {
            self.waiting_since = None;
            return true;
        }
        let since = *self.waiting_since.get_or_insert_with(Instant::now);
        if since.elapsed() < RESYNC_AFTER {
            return false;
        }
        for (k, n) in missing {
            let again = self.lossy.contains(k);
            self.lossy.insert(k.clone());
            let l = self.lost.entry(k.clone()).or_insert(0);
            *l += n;
            self.lost_total += n;
            if again {
                self.dropped.insert(k.clone());
                eprintln!("warning: lockstep: {k} keeps losing messages; no longer waited for");
            } else {
                eprintln!(
                    "warning: lockstep: {n} message(s) on {k} never arrived; going on without them"
                );
            }
        }
        self.waiting_since = None;
        true
    }
}

/// What woke a sleeper.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Events {
    /// Input messages that may change what the tree does.
    pub inputs: u64,
    /// Anything else: a clock step, a peer's announcement.
    pub other: u64,
}

/// A condition variable the controller's loop sleeps on; subscriber
/// callbacks notify it, so a tick can follow a message at once.
#[derive(Debug, Default)]
pub struct Wake {
    state: Mutex<Events>,
    cv: Condvar,
}

impl Wake {
    /// A new one, shared.
    pub fn new() -> Arc<Wake> {
        Arc::new(Wake::default())
    }

    /// An input arrived.
    pub fn input(&self) {
        lock(&self.state).inputs += 1;
        self.cv.notify_all();
    }

    /// Something else happened (clock, announcement).
    pub fn other(&self) {
        lock(&self.state).other += 1;
        self.cv.notify_all();
    }

    /// The events so far.
    pub fn events(&self) -> Events {
        *lock(&self.state)
    }

    /// Sleeps until the events differ from `seen` or `timeout` has passed;
    /// returns the events then.
    pub fn wait(&self, seen: Events, timeout: Duration) -> Events {
        let g = lock(&self.state);
        let (g, _) = self
            .cv
            .wait_timeout_while(g, timeout, |e| *e == seen)
            .unwrap_or_else(|p| p.into_inner());
        *g
    }

    /// Sleeps until the wall-clock `deadline` or an event newer than
    /// `seen`, whichever comes first; returns the events then.
    ///
    /// The condition variable sleeps until [`SPIN`] before the deadline and
    /// the rest is spent yielding: a thread woken by a timer starts late by
    /// the scheduler's wake-up latency (a few hundred µs on a busy machine),
    /// so a periodic tick woken by one would start late by that much. The
    /// deadline is absolute: the lateness of one tick never delays the
    /// next.
    pub fn wait_until(&self, seen: Events, deadline: Instant) -> Events {
        loop {
            let now = Instant::now();
            if now >= deadline {
                return self.events();
            }
            let left = deadline - now;
            let e = if left > SPIN {
                self.wait(seen, left - SPIN)
            } else {
                std::thread::yield_now();
                self.events()
            };
            if e != seen {
                return e;
            }
        }
    }
}

/// How long before a periodic deadline [`Wake::wait_until`] stops sleeping
/// and yields instead: 3% of a 100 Hz period, above a loaded machine's
/// typical wake-up latency.
pub const SPIN: Duration = Duration::from_micros(300);

#[cfg(test)]
mod tests {
    use super::*;

    fn m(kv: &[(&str, u64)]) -> BTreeMap<String, u64> {
        kv.iter().map(|(k, v)| (k.to_string(), *v)).collect()
    }

    #[test]
    fn a_barrier_waits_for_counted_messages_on_tracked_topics_only() {
        let mut b = Barrier::default();
        // The baseline: 2 of /a were sent before this side was connected.
        assert!(b.ready(&m(&[("/a", 2)]), &m(&[("/a", 0)])));
        let sent = m(&[("/a", 3), ("/untracked", 9)]);
        assert!(!b.ready(&sent, &m(&[("/a", 0)])));
        assert!(b.ready(&sent, &m(&[("/a", 1)])));
        assert!(b.ready(&sent, &m(&[("/a", 2)])));
        assert_eq!(b.lost_total, 0);
    }

    #[test]
    fn messages_that_never_arrive_are_taken_as_lost_once() {
        let mut b = Barrier::default();
        assert!(b.ready(&m(&[("/a", 0)]), &m(&[("/a", 0)])));
        let sent = m(&[("/a", 5)]);
        assert!(!b.ready(&sent, &m(&[("/a", 3)])));
        std::thread::sleep(RESYNC_AFTER + Duration::from_millis(20));
        assert!(b.ready(&sent, &m(&[("/a", 3)])));
        assert_eq!(b.lost_total, 2);
        // From then on the two are not waited for.
        assert!(b.ready(&m(&[("/a", 6)]), &m(&[("/a", 4)])));
        assert!(!b.ready(&m(&[("/a", 7)]), &m(&[("/a", 4)])));
        // A second loss on the topic: it leaves the barrier.
        std::thread::sleep(RESYNC_AFTER + Duration::from_millis(20));
        assert!(b.ready(&m(&[("/a", 7)]), &m(&[("/a", 4)])));
        assert!(b.ready(&m(&[("/a", 99)]), &m(&[("/a", 4)])));
    }

    #[test]
    fn announcements_round_trip_and_bad_ones_are_refused() {
        let a = Announce {
            t: 12.5,
            sent: m(&[("/cmd_vel", 7)]),
            ..Announce::default()
        };
        assert_eq!(Announce::parse(&a.to_json()), Some(a));
        assert_eq!(Announce::parse("{\"t\": 1}").map(|a| a.t), Some(1.0));
        assert!(Announce::parse("nope").is_none());
    }

    #[test]
    fn a_wake_returns_on_an_event_or_the_timeout() {
        let w = Wake::new();
        let seen = w.events();
        let w2 = w.clone();
        let h = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(20));
            w2.input();
        });
        let e = w.wait(seen, Duration::from_secs(5));
        assert_eq!(e.inputs, 1);
        let _ = h.join();
        let t = Instant::now();
        assert_eq!(w.wait(e, Duration::from_millis(30)), e);
        assert!(t.elapsed() >= Duration::from_millis(25));
    }

    #[test]
    fn wait_until_returns_at_the_deadline_not_before_or_on_an_event() {
        let w = Wake::new();
        let seen = w.events();
        let deadline = Instant::now() + Duration::from_millis(20);
        assert_eq!(w.wait_until(seen, deadline), seen);
        assert!(Instant::now() >= deadline);
        let w2 = w.clone();
        let h = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(20));
            w2.other();
        });
        let e = w.wait_until(seen, Instant::now() + Duration::from_secs(5));
        assert_eq!(e.other, 1);
        let _ = h.join();
    }
}
