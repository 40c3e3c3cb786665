//! canopy-runtime: the behavior-tree language and its runtime.
//!
//! Knows nothing of robots: leaves act on an environment type `C` that the
//! embedding program chooses.

pub mod ir;
pub mod leaf;
pub mod registry;

pub use leaf::{
    BuildError, Channel, Claim, Ctx, InPort, Leaf, LeafConfig, OutPort, Status, TickError,
};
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
