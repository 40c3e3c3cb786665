//! The fixed-rate tick loop.

use std::ops::ControlFlow;

use super::{TickOutcome, Tree};
use crate::clock::Clock;
use crate::leaf::{Status, TickError};

/// Ticks a tree at a fixed rate on an injected clock.
///
/// The loop reads the clock, ticks, then calls the embedding program's
/// step function, which moves time on: the simulator steps its world by
/// [`Step::period`] and advances its [`crate::clock::ManualClock`]; a robot
/// waits for the next period. Nothing in a tick sleeps or reads the wall
/// clock; `dt` comes from the clock readings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Runner {
    rate_hz: f64,
    /// Stop (halting everything) after this many ticks.
    pub max_ticks: Option<u64>,
}

impl Default for Runner {
    /// 20 Hz, no tick limit.
    fn default() -> Self {
        Runner {
            rate_hz: 20.0,
            max_ticks: None,
        }
    }
}

/// What the step function sees after each tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// Ticks done, including this one.
    pub ticks: u64,
    /// The time this tick ran at.
    pub now: f64,
    /// `1 / rate_hz`: how far to move time before the next tick.
    pub period: f64,
    pub outcome: TickOutcome,
}

/// Why a run stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RunEnd {
    /// The tree finished ([`crate::ir::OnFinish::End`]).
    Finished(Status),
    /// The step function asked to stop; everything was halted.
    Stopped,
    /// `max_ticks` reached; everything was halted.
    TickLimit,
}

/// The result of [`Runner::run`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunReport {
    pub end: RunEnd,
    /// Ticks done.
    pub ticks: u64,
    /// Clock time of the first and the last tick.
    pub t_first: f64,
    pub t_last: f64,
}

impl Runner {
    /// A runner at `rate_hz`; `None` unless it is a finite positive rate.
    pub fn new(rate_hz: f64) -> Option<Runner> {
        (rate_hz.is_finite() && rate_hz > 0.0).then_some(Runner {
            rate_hz,
            max_ticks: None,
        })
    }

    /// Sets the tick limit.
    pub fn with_max_ticks(mut self, max: u64) -> Runner {
        self.max_ticks = Some(max);
        self
    }

    pub fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// Seconds between ticks.
    pub fn period(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// Ticks `tree` until it finishes, `step` breaks, or `max_ticks`.
    /// A tick error ends the run with that error (the tree has halted
    /// everything already).
    pub fn run<C, K, F>(
        &self,
        tree: &mut Tree<C>,
        env: &mut C,
        clock: &K,
        mut step: F,
    ) -> Result<RunReport, TickError>
    where
        K: Clock + ?Sized,
        F: FnMut(&mut C, &Step) -> ControlFlow<()>,
    {
        let mut report = RunReport {
            end: RunEnd::TickLimit,
            ticks: 0,
            t_first: clock.now(),
            t_last: clock.now(),
        };
        loop {
            if self.max_ticks.is_some_and(|m| report.ticks >= m) {
                tree.halt_all(env, clock.now())?;
                report.end = RunEnd::TickLimit;
                return Ok(report);
            }
            let now = clock.now();
            if report.ticks == 0 {
                report.t_first = now;
            }
            let outcome = tree.tick(env, now)?;
            report.ticks += 1;
            report.t_last = now;
            if let TickOutcome::Finished(s) = outcome {
                report.end = RunEnd::Finished(s);
                return Ok(report);
            }
            let info = Step {
                ticks: report.ticks,
                now,
                period: self.period(),
                outcome,
            };
            if step(env, &info).is_break() {
                tree.halt_all(env, clock.now())?;
                report.end = RunEnd::Stopped;
                return Ok(report);
            }
        }
    }
}
