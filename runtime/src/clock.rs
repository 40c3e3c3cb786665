//! Clocks: where a tree's time comes from.
//!
//! A tick never reads time itself: the tick loop reads an injected [`Clock`]
//! between ticks and passes `now` to [`crate::exec::Tree::tick`], which
//! derives `dt`. The simulator drives a [`ManualClock`]; a robot uses
//! [`WallClock`] (or ROS time through its own `Clock`).

use std::cell::Cell;
use std::time::Instant;

/// A source of time, in seconds, that never goes backwards.
pub trait Clock {
    /// The current time, seconds.
    fn now(&self) -> f64;
}

/// A clock that moves only when told to: simulated time, tests.
///
/// Time is kept as whole nanoseconds, so stepping it by a fixed period any
/// number of times gives exactly `n * period` with no floating-point drift
/// (determinism: the same run gives the same times, bit for bit).
/// Interior mutability lets the tick loop read it while the step function
/// that shares it advances it.
#[derive(Debug, Default, Clone)]
pub struct ManualClock {
    nanos: Cell<u64>,
}

impl ManualClock {
    /// A clock at time zero.
    pub fn new() -> Self {
        Self::default()
    }

    /// A clock at `seconds` (negative or non-finite values clamp to zero).
    pub fn at(seconds: f64) -> Self {
        let c = Self::new();
        c.set(seconds);
        c
    }

    /// Moves the clock forward by `seconds`, rounded to the nanosecond;
    /// negative or non-finite steps are ignored (the clock never goes back).
    pub fn advance(&self, seconds: f64) {
        self.nanos
            .set(self.nanos.get().saturating_add(to_nanos(seconds)));
    }

    /// Sets the time; a time before the current one is ignored.
    pub fn set(&self, seconds: f64) {
        let n = to_nanos(seconds);
        if n > self.nanos.get() {
            self.nanos.set(n);
        }
    }

    /// The current time in whole nanoseconds.
    pub fn nanos(&self) -> u64 {
        self.nanos.get()
    }
}

fn to_nanos(seconds: f64) -> u64 {
    if seconds.is_finite() && seconds > 0.0 {
        // `as` saturates at u64::MAX for huge values.
        (seconds * 1e9).round() as u64
    } else {
        0
    }
}

impl Clock for ManualClock {
    fn now(&self) -> f64 {
        // Division of two exact integers rounds once: 500_000_000 ns is 0.5 s exactly.
        self.nanos.get() as f64 / 1e9
    }
}

/// Monotonic wall time since the clock was created. Read it only between
/// ticks (the tick loop does); leaves see the time the loop passed in.
#[derive(Debug, Clone, Copy)]
pub struct WallClock {
    start: Instant,
}

impl WallClock {
    /// A clock reading zero now.
    pub fn new() -> Self {
        WallClock {
            start: Instant::now(),
        }
    }
}

impl Default for WallClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for WallClock {
    fn now(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }
}

impl<K: Clock + ?Sized> Clock for &K {
    fn now(&self) -> f64 {
        (**self).now()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn manual_clock_steps_without_drift() {
        let c = ManualClock::new();
        for _ in 0..20 {
            c.advance(0.05);
        }
        assert_eq!(c.now(), 1.0);
        c.advance(-1.0);
        c.set(0.5);
        assert_eq!(c.now(), 1.0, "the clock never goes back");
        c.set(2.25);
        assert_eq!(c.now(), 2.25);
        assert_eq!(ManualClock::at(f64::NAN).now(), 0.0);
    }
}
