//! Motion primitives: stateful leaves that command the base.
//!
//! # The base channel
//! Every leaf that commands velocity claims [`BASE`] on each tick before it
//! calls `robot.command_velocity(..)`; the runtime halts a preempted holder
//! (whose `on_halted` commands zero) before the new holder's claim returns.
//! A primitive also commands zero when it finishes, so the base never keeps
//! a stale command.
//!
//! # Closed loop
//! Turns and advances are closed-loop on odometry ([`Turn`], [`Advance`]):
//! yaw changes are accumulated tick by tick with wrapped differences, so a
//! turn of any size (even > π) ends where it should whatever the base's
//! real speed; every motion also has a timeout.
//!
//! # One lifecycle
//! A primitive implements [`Primitive`]: its parameters (declared once with
//! [`leaf_params!`](canopy_runtime::leaf_params)), `start`, one control
//! step on a claimed base, and the ports it writes. [`MotionLeaf`] is the
//! tree leaf of every primitive: it claims the base on each tick, stops it
//! when the primitive finishes, halts or fails, and records why it failed
//! (docs/adding-a-leaf.md).

pub mod backup;
pub mod enter_store;
pub mod escape;
pub mod grasp;
pub mod pickup;
pub mod post_grasp_turn;
pub mod pre_enter;
pub mod tag_approach;
pub mod wall_avoid;

pub use crate::env::BaseClaim;
use crate::env::Env;
use canopy_port::{Costmap, Pose2D, Robot, Twist};
use canopy_runtime::{leaf_spec, BuildError, Channel, Ctx, Leaf, LeafConfig, LeafType, Status};
use nalgebra::{UnitComplex, Vector2};
use std::f64::consts::PI;

/// The base: the one exclusive actuator channel.
pub const BASE: Channel = Channel("base");

/// Wraps an angle into (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w <= -PI {
        w + 2.0 * PI
    } else {
        w
    }
}

/// Saturates `v` to ±`max` (`max` ≥ 0).
pub fn sat(v: f64, max: f64) -> f64 {
    v.clamp(-max.abs(), max.abs())
}

/// Claims the base for this tick; `None` when the runtime refused (an
/// exclusivity violation it reports itself). The claim is what
/// `env.robot.command_velocity` asks for.
pub fn claim_base<'t, R: Robot>(ctx: &mut Ctx<'t, Env<R>>) -> Option<BaseClaim<'t>> {
    ctx.claim(BASE).ok().and_then(BaseClaim::new)
}

/// Stops the base (when a primitive finishes).
pub fn stop<R: Robot>(env: &mut Env<R>, base: &BaseClaim<'_>) {
    env.robot.command_velocity(base, Twist::ZERO);
}

/// Stops the base from `on_halted` (a halted leaf's claim always succeeds:
/// it is stopping, not taking over).
pub fn halt_stop<R: Robot>(ctx: &mut Ctx<'_, Env<R>>) {
    if let Some(base) = claim_base(ctx) {
        stop(ctx.env, &base);
    }
}

/// A motion primitive's behaviour; [`MotionLeaf`] makes it a tree leaf.
pub trait Primitive: Send + Sized + 'static {
    leaf_spec! { declare }
    /// Starts a run (reads the ports, resets the state); `Err(reason)`
    /// fails the leaf before it moves. By default: [`Primitive::reset`] at
    /// the current time.
    fn start<R: Robot>(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Result<(), &'static str> {
        self.reset(ctx.now());
        Ok(())
    }
    /// Forgets the last run, starting over at `now` (what the default
    /// `start` does; nothing by default).
    fn reset(&mut self, _now: f64) {}
    /// One control step on the claimed base.
    fn tick<R: Robot>(&mut self, env: &mut Env<R>, base: &BaseClaim<'_>, now: f64) -> Status;
    /// Why the last step failed.
    fn failure(&self) -> Option<&'static str>;
    /// After every step (ports, history), with its status.
    fn after<R: Robot>(&mut self, _ctx: &mut Ctx<'_, Env<R>>, _status: Status) {}
    /// After the base was stopped on a halt.
    fn halted<R: Robot>(&mut self, _ctx: &mut Ctx<'_, Env<R>>) {}
}

/// The tree leaf of a [`Primitive`]: claims the base on each tick, stops
/// it when the primitive finishes or is halted, and records why it failed
/// (trace reason and the run's failure list).
pub struct MotionLeaf<P>(pub P);

impl<R: Robot, P: Primitive> Leaf<Env<R>> for MotionLeaf<P> {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        if let Err(why) = self.0.start(ctx) {
            crate::env::leaf_failed(ctx, why);
            return Status::Failure;
        }
        self.on_running(ctx)
    }

    fn on_running(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        let Some(base) = claim_base(ctx) else {
            return Status::Failure;
        };
        let now = ctx.now();
        let s = self.0.tick(ctx.env, &base, now);
        if s != Status::Running {
            stop(ctx.env, &base);
        }
        if s == Status::Failure {
            crate::env::leaf_failed(ctx, self.0.failure().unwrap_or("failed"));
        }
        self.0.after(ctx, s);
        s
    }

    fn on_halted(&mut self, ctx: &mut Ctx<'_, Env<R>>) {
        halt_stop(ctx);
        self.0.halted(ctx);
    }
}

impl<R: Robot + 'static, P: Primitive> LeafType<Env<R>> for MotionLeaf<P> {
    leaf_spec! { forward P }
    fn build(params: P::Params, cfg: &LeafConfig) -> Result<Self, BuildError> {
        Ok(MotionLeaf(P::build(params, cfg)?))
    }
}

/// A primitive that is a fixed [`MotionSeq`] planned when it starts
/// (back up, turn away, pre-enter): it writes only the plan; [`Planned`]
/// runs it.
pub trait Maneuver: Send + Sized + 'static {
    leaf_spec! { declare }
    /// The motion for this run; `Err(reason)` fails before moving.
    fn plan<R: Robot>(&self, ctx: &mut Ctx<'_, Env<R>>) -> Result<MotionSeq, &'static str>;
}

/// The [`Primitive`] of a [`Maneuver`]: registered as
/// `MotionLeaf<Planned<M>>`.
pub struct Planned<M> {
    maneuver: M,
    seq: MotionSeq,
}

impl<M: Maneuver> Primitive for Planned<M> {
    leaf_spec! { forward M }
    fn build(params: M::Params, cfg: &LeafConfig) -> Result<Self, BuildError> {
        Ok(Planned {
            maneuver: M::build(params, cfg)?,
            seq: MotionSeq::default(),
        })
    }
    fn start<R: Robot>(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Result<(), &'static str> {
        self.seq = self.maneuver.plan(ctx)?;
        Ok(())
    }
    fn tick<R: Robot>(&mut self, env: &mut Env<R>, base: &BaseClaim<'_>, now: f64) -> Status {
        self.seq.tick(env, base, now)
    }
    fn failure(&self) -> Option<&'static str> {
        self.seq.failure
    }
}

/// Where one motion step left the base.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Drive {
    /// Commanded: still moving.
    Moving,
    /// Reached the goal; the base is stopped.
    Done,
    /// Could not finish (the reason); the base is stopped.
    Failed(&'static str),
}

/// Applies one [`Motion`] to the base: a command goes out, `Done` and
/// `Failed` stop it. The caller picks the next phase from the result.
pub fn drive<R: Robot>(env: &mut Env<R>, base: &BaseClaim<'_>, m: Motion) -> Drive {
    match m {
        Motion::Cmd(c) => {
            env.robot.command_velocity(base, c);
            Drive::Moving
        }
        Motion::Done => {
            stop(env, base);
            Drive::Done
        }
        Motion::Failed(r) => {
            stop(env, base);
            Drive::Failed(r)
        }
    }
}

/// What a closed-loop motion wants this tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Motion {
    /// Keep going with this command.
    Cmd(Twist),
    /// Reached the goal (command zero).
    Done,
    /// Could not finish: the reason.
    Failed(&'static str),
}

/// Angle tolerance of closed-loop turns, radians (0.57°).
pub const TURN_TOLERANCE: f64 = 0.01;
/// Gain of the turn's slow-down near the goal, 1/s.
const TURN_GAIN: f64 = 3.0;
/// Slowest turn rate commanded near the goal, rad/s (never above the speed).
const TURN_MIN_RATE: f64 = 0.12;
/// Distance tolerance of closed-loop advances, metres.
pub const ADVANCE_TOLERANCE: f64 = 0.005;
/// Gain of the advance's slow-down near the goal, 1/s.
const ADVANCE_GAIN: f64 = 3.0;
/// Slowest advance speed commanded near the goal, m/s.
const ADVANCE_MIN_SPEED: f64 = 0.03;

/// A closed-loop motion on odometry toward a signed goal: a [`Turn`] or an
/// [`Advance`]. Both share the goal, the progress toward it, the speed
/// limit, the deadline, the end test and the slow-down near the goal; `S`
/// is the reading each keeps (the last yaw, the start pose).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Closed<S> {
    goal: f64,
    progress: f64,
    speed: f64,
    deadline: f64,
    kept: Option<S>,
}

/// A relative in-place turn (radians, CCW +), closed-loop on odometry yaw.
pub type Turn = Closed<f64>;

/// A straight advance (metres, backward when negative) along the heading
/// at its start, closed-loop on odometry position.
pub type Advance = Closed<Pose2D>;

impl<S> Closed<S> {
    /// A motion by `goal` at up to `speed` (rad/s or m/s), failing after
    /// `timeout` seconds from `now`.
    pub fn new(goal: f64, speed: f64, now: f64, timeout: f64) -> Self {
        Closed {
            goal,
            progress: 0.0,
            speed: speed.abs(),
            deadline: now + timeout,
            kept: None,
        }
    }

    /// With the default timeout: three times the nominal duration plus 2 s.
    pub fn with_default_timeout(goal: f64, speed: f64, now: f64) -> Self {
        Closed::new(goal, speed, now, motion_timeout(goal, speed))
    }

    /// What is still to go (same sign as the goal when not yet reached).
    pub fn remaining(&self) -> f64 {
        self.goal - self.progress
    }

    /// The signed speed to command now, or how the motion ended: reached or
    /// overshot (the sign of the remaining part flipped), or `timed_out`.
    fn rate(
        &self,
        now: f64,
        tol: f64,
        gain: f64,
        min: f64,
        timed_out: &'static str,
    ) -> Result<f64, Motion> {
        let rem = self.remaining();
        if rem.abs() <= tol || rem * self.goal.signum() < 0.0 || self.speed <= 0.0 {
            return Err(Motion::Done);
        }
        if now > self.deadline {
            return Err(Motion::Failed(timed_out));
        }
        Ok((gain * rem.abs()).clamp(min.min(self.speed), self.speed) * rem.signum())
    }
}

impl Turn {
    /// One control step from the current odometry yaw.
    pub fn step(&mut self, yaw: Option<f64>, now: f64) -> Motion {
        let Some(yaw) = yaw else {
            return Motion::Failed("no odometry");
        };
        if let Some(last) = self.kept {
            self.progress += wrap_angle(yaw - last);
        }
        self.kept = Some(yaw);
        match self.rate(
            now,
            TURN_TOLERANCE,
            TURN_GAIN,
            TURN_MIN_RATE,
            "turn timed out",
        ) {
            Ok(rate) => Motion::Cmd(Twist::new(0.0, 0.0, rate)),
            Err(end) => end,
        }
    }
}

impl Advance {
    /// One control step from the current odometry pose.
    pub fn step(&mut self, pose: Option<Pose2D>, now: f64) -> Motion {
        let Some(p) = pose else {
            return Motion::Failed("no odometry");
        };
        let s = *self.kept.get_or_insert(p);
        self.progress = in_heading_frame(s.yaw, p.x - s.x, p.y - s.y).x;
        match self.rate(
            now,
            ADVANCE_TOLERANCE,
            ADVANCE_GAIN,
            ADVANCE_MIN_SPEED,
            "advance timed out",
        ) {
            // Hold the start heading: a small yaw correction keeps the line straight.
            Ok(v) => Motion::Cmd(Twist::new(
                v,
                0.0,
                sat(2.0 * wrap_angle(s.yaw - p.yaw), 0.3),
            )),
            Err(end) => end,
        }
    }
}

/// One step of a fixed motion sequence.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Segment {
    /// Turn by `angle` (CCW +) at up to `speed`.
    Turn { angle: f64, speed: f64 },
    /// Drive `distance` (backward when negative) at up to `speed`.
    Advance { distance: f64, speed: f64 },
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Active {
    Turn(Turn),
    Advance(Advance),
}

/// Runs up to [`MotionSeq::MAX`] segments one after the other, each
/// closed-loop on odometry with its default timeout.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionSeq {
    segs: [Option<Segment>; MotionSeq::MAX],
    idx: usize,
    active: Option<Active>,
    /// Why it failed, when it did.
    pub failure: Option<&'static str>,
}

impl Default for MotionSeq {
    fn default() -> Self {
        MotionSeq::new(&[])
    }
}

impl MotionSeq {
    /// The most segments a sequence holds.
    pub const MAX: usize = 4;

    /// A sequence of `segs` (extra segments beyond [`MotionSeq::MAX`] are dropped).
    pub fn new(segs: &[Segment]) -> Self {
        let mut a = [None; MotionSeq::MAX];
        for (slot, s) in a.iter_mut().zip(segs) {
            *slot = Some(*s);
        }
        MotionSeq {
            segs: a,
            idx: 0,
            active: None,
            failure: None,
        }
    }

    /// One tick: commands the base (the caller has claimed it); Success
    /// once every segment is done.
    pub fn tick<R: Robot>(&mut self, env: &mut Env<R>, base: &BaseClaim<'_>, now: f64) -> Status {
        loop {
            if self.active.is_none() {
                let Some(Some(seg)) = self.segs.get(self.idx).copied() else {
                    stop(env, base);
                    return Status::Success;
                };
                self.active = Some(match seg {
                    Segment::Turn { angle, speed } => {
                        Active::Turn(Turn::with_default_timeout(angle, speed, now))
                    }
                    Segment::Advance { distance, speed } => {
                        Active::Advance(Advance::with_default_timeout(distance, speed, now))
                    }
                });
            }
            let m = match self.active.as_mut() {
                Some(Active::Turn(t)) => t.step(odom(env).map(|o| o.yaw), now),
                Some(Active::Advance(a)) => a.step(odom(env), now),
                None => Motion::Done,
            };
            match m {
                Motion::Cmd(c) => {
                    env.robot.command_velocity(base, c);
                    return Status::Running;
                }
                Motion::Done => {
                    // Next segment starts in the same tick.
                    self.active = None;
                    self.idx += 1;
                }
                Motion::Failed(r) => {
                    stop(env, base);
                    self.failure = Some(r);
                    return Status::Failure;
                }
            }
        }
    }
}

/// The detector class of a store type's icon.
pub fn store_class(s: crate::domain::StoreType) -> canopy_port::DetClass {
    use crate::domain::StoreType as S;
    use canopy_port::DetClass as D;
    match s {
        S::ConvenienceStore => D::ConvenienceStore,
        S::HamburgerStore => D::HamburgerStore,
        S::Pharmacy => D::Pharmacy,
        S::Cafe => D::Cafe,
    }
}

/// The detector class of an item.
pub fn item_class(i: crate::domain::Item) -> canopy_port::DetClass {
    use crate::domain::Item as I;
    use canopy_port::DetClass as D;
    match i {
        I::Hamburger => D::Hamburger,
        I::IcedCoffee => D::IcedCoffee,
        I::HotCoffee => D::HotCoffee,
        I::Medicine => D::Medicine,
    }
}

/// The item a detector class is, if it is one.
pub fn class_item(c: canopy_port::DetClass) -> Option<crate::domain::Item> {
    crate::domain::Item::ALL
        .iter()
        .copied()
        .find(|&i| item_class(i) == c)
}

/// The world-frame offset `(dx, dy)` in the frame of a pose heading `yaw`
/// (x forward, y left).
pub fn in_heading_frame(yaw: f64, dx: f64, dy: f64) -> Vector2<f64> {
    UnitComplex::new(yaw).inverse_transform_vector(&Vector2::new(dx, dy))
}

/// The latest odometry pose, if any.
pub fn odom<R: Robot>(env: &Env<R>) -> Option<Pose2D> {
    env.robot.odometry().map(|o| o.data)
}

/// The latest costmap, when it is at most `max_age` old at `now`.
pub fn fresh_costmap<R: Robot>(env: &Env<R>, now: f64, max_age: f64) -> Option<&Costmap> {
    env.robot
        .costmap()
        .filter(|m| now - m.stamp <= max_age)
        .map(|m| &m.data)
}

/// The default bound on a motion of `goal` (m or rad) at `speed`: three
/// times its nominal duration plus 2 s, s.
pub fn motion_timeout(goal: f64, speed: f64) -> f64 {
    let nominal = if speed.abs() > 1e-9 {
        goal.abs() / speed.abs()
    } else {
        0.0
    };
    3.0 * nominal + 2.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_stays_in_range() {
        for k in -20..=20 {
            let a = k as f64 * 0.7;
            let w = wrap_angle(a);
            assert!(w > -PI - 1e-12 && w <= PI + 1e-12, "{a} -> {w}");
            assert!((w.sin() - a.sin()).abs() < 1e-9 && (w.cos() - a.cos()).abs() < 1e-9);
        }
        assert!((wrap_angle(PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
    }

    /// Integrates a perfect base to check the loop closes across ±π.
    fn run_turn(start_yaw: f64, angle: f64) -> f64 {
        let mut t = Turn::new(angle, 0.5, 0.0, 30.0);
        let mut yaw = start_yaw;
        let mut now = 0.0;
        loop {
            match t.step(Some(wrap_angle(yaw)), now) {
                Motion::Cmd(c) => {
                    yaw += c.wz * 0.05;
                    now += 0.05;
                }
                Motion::Done => return yaw - start_yaw,
                Motion::Failed(r) => panic!("{r}"),
            }
        }
    }

    #[test]
    fn turns_close_the_loop_across_the_wrap() {
        for (y0, a) in [(3.0, 1.5), (-3.0, -1.6), (0.2, PI), (2.9, -3.8), (0.0, 0.0)] {
            let turned = run_turn(y0, a);
            assert!(
                (turned - a).abs() <= 0.02,
                "start {y0} goal {a} turned {turned}"
            );
        }
    }

    #[test]
    fn turn_fails_without_odometry_and_after_its_deadline() {
        let mut t = Turn::new(1.0, 0.5, 0.0, 1.0);
        assert_eq!(t.step(None, 0.0), Motion::Failed("no odometry"));
        assert!(matches!(t.step(Some(0.0), 0.5), Motion::Cmd(_)));
        assert_eq!(t.step(Some(0.0), 1.5), Motion::Failed("turn timed out"));
    }

    #[test]
    fn advance_measures_along_the_start_heading() {
        let mut a = Advance::new(-0.5, 0.25, 0.0, 30.0);
        let yaw = 2.0f64;
        let (mut x, mut y, mut now) = (1.0, 1.0, 0.0);
        loop {
            match a.step(Some(Pose2D { x, y, yaw }), now) {
                Motion::Cmd(c) => {
                    assert!(c.vx < 0.0);
                    x += c.vx * yaw.cos() * 0.05;
                    y += c.vx * yaw.sin() * 0.05;
                    now += 0.05;
                }
                Motion::Done => break,
                Motion::Failed(r) => panic!("{r}"),
            }
        }
        let d = ((x - 1.0f64).powi(2) + (y - 1.0f64).powi(2)).sqrt();
        assert!((d - 0.5).abs() <= 0.01, "{d}");
    }
}
