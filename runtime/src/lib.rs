//! canopy-runtime: the behavior-tree language and its runtime.
//!
//! Knows nothing of robots: leaves act on an environment type `C` that the
//! embedding program chooses.
//!
//! # Tutorial: a leaf, a tree, a run
//!
//! A leaf type is declared once: its parameters with
//! [`leaf_params!`] (name, type, default, range, doc — each written once),
//! its behaviour as a [`Leaf`], and its name and doc as a [`LeafType`]
//! that [`Registry::add`] registers. A leaf that only answers a question
//! is a [`Condition`] (a `bool`, never Running). The registry is what the
//! loader validates trees against, and what `canopy schema` and the
//! language reference are generated from. Here a kettle heats until warm
//! enough, and a condition checks it:
//!
//! ```
//! use canopy_runtime::loader::load_str;
//! use canopy_runtime::{
//!     leaf_params, BuildError, Condition, ConditionLeaf, Ctx, Leaf, LeafConfig, LeafType,
//!     ManualClock, Registry, RunEnd, Runner, Status, Tree,
//! };
//! use std::ops::ControlFlow;
//!
//! /// The environment the leaves act on.
//! #[derive(Default)]
//! struct Kettle {
//!     temp: f64,
//! }
//!
//! leaf_params! {
//!     /// Parameters of `heat`.
//!     pub struct HeatParams {
//!         /// stop heating at this temperature, °C
//!         pub target: f64 = 90.0, 0.0..=100.0;
//!         /// heating rate, °C/s
//!         pub rate: f64 = 10.0, 0.1..=50.0;
//!     }
//! }
//!
//! /// `heat`: Running while it heats, Success at the target.
//! struct Heat(HeatParams);
//!
//! impl Leaf<Kettle> for Heat {
//!     fn on_start(&mut self, ctx: &mut Ctx<'_, Kettle>) -> Status {
//!         self.on_running(ctx)
//!     }
//!     fn on_running(&mut self, ctx: &mut Ctx<'_, Kettle>) -> Status {
//!         if ctx.env.temp >= self.0.target {
//!             return Status::Success;
//!         }
//!         ctx.env.temp += self.0.rate * ctx.dt();
//!         Status::Running
//!     }
//! }
//!
//! impl LeafType<Kettle> for Heat {
//!     type Params = HeatParams;
//!     const NAME: &'static str = "heat";
//!     const DOC: &'static str = "Heat the kettle up to a target temperature";
//!     fn build(p: HeatParams, _: &LeafConfig) -> Result<Self, BuildError> {
//!         Ok(Heat(p))
//!     }
//! }
//!
//! leaf_params! {
//!     /// Parameters of `warm`.
//!     pub struct WarmParams {
//!         /// warm from this temperature on, °C
//!         pub above: f64 = 30.0, 0.0..=100.0;
//!     }
//! }
//!
//! /// `warm`: whether the kettle is warm.
//! struct Warm(WarmParams);
//!
//! impl Condition<Kettle> for Warm {
//!     type Params = WarmParams;
//!     const NAME: &'static str = "warm";
//!     const DOC: &'static str = "Success when the kettle is above a temperature";
//!     fn build(p: WarmParams, _: &LeafConfig) -> Result<Self, BuildError> {
//!         Ok(Warm(p))
//!     }
//!     fn check(&mut self, ctx: &mut Ctx<'_, Kettle>) -> bool {
//!         ctx.env.temp > self.0.above
//!     }
//! }
//!
//! let mut reg = Registry::new();
//! reg.add::<Heat>();
//! reg.add::<ConditionLeaf<Warm>>();
//!
//! // `rate` keeps its declared default.
//! let yaml = r#"
//! trees:
//!   main:
//!     on_finish: end
//!     root:
//!       sequence:
//!         - heat: { target: 40.0 }
//!         - warm: { above: 35.0 }
//! "#;
//! let set = load_str(std::path::Path::new("kettle.yaml"), yaml, &reg).expect("valid tree");
//! let mut tree = Tree::build(&set, &reg).expect("builds");
//!
//! // Ticked at 10 Hz on a manual clock: simulated time, deterministic.
//! let clock = ManualClock::new();
//! let runner = Runner::new(10.0).expect("a rate").with_max_ticks(1000);
//! let mut kettle = Kettle::default();
//! let report = runner
//!     .run(&mut tree, &mut kettle, &clock, |_, step| {
//!         clock.advance(step.period);
//!         ControlFlow::Continue(())
//!     })
//!     .expect("no tick error");
//! assert_eq!(report.end, RunEnd::Finished(Status::Success));
//! assert!(kettle.temp >= 40.0);
//!
//! // A tree the registry rejects names the file, line and parameter.
//! let bad = yaml.replace("target: 40.0", "target: 400.0");
//! let diags = load_str(std::path::Path::new("kettle.yaml"), &bad, &reg).unwrap_err();
//! assert!(diags[0].to_string().contains("target"));
//! ```
//!
//! docs/adding-a-leaf.md walks through the same steps for a robot leaf.

pub mod ir;
pub mod leaf;
pub mod params;
pub mod registry;

pub use leaf::{
    BuildError, Channel, Claim, Ctx, InPort, Leaf, LeafConfig, OutPort, Status, TickError,
};
pub use params::{Condition, ConditionLeaf, LeafType, ParamValue, Params};
pub use registry::{
    BbType, LeafCategory, NodeSpec, ParamSpec, ParamType, PortDir, PortSpec, Registry,
};
pub mod clock;
pub mod exec;
pub mod trace;
pub use clock::{Clock, ManualClock, WallClock};
pub use exec::{NodeMeta, RunEnd, RunReport, Runner, Step, TickOutcome, TraceMeta, Tree};
pub mod docs;
pub mod loader;
pub mod scenario;
pub mod schema;
#[doc(hidden)]
pub mod testing;
