//! World files: the YAML format, loading with located diagnostics, and the
//! validated [`World`] the simulator runs on.
//!
//! # Format (every section but `name`, `arena`, `pickup` and `start` optional)
//!
//! ```yaml
//! name: mall
//! arena: { min: [-2.75, -3.5], max: [2.75, 3.5] }   # outer walls
//! blocks:                                           # solid rectangles
//!   - { name: SW, min: [-1.25, -2.0], max: [-0.75, 0.0] }
//! walls:                                            # thin walls
//!   - { from: [0, 0], to: [1, 0] }
//! junctions:
//!   - { name: J1, pos: [-2.0, -2.75], kind: L }     # kind: L, T, X, end
//! tag_size: 0.021                                   # default AprilTag side, m
//! signboards:
//!   - name: SB01
//!     pos: [-2.0, -2.629]
//!     read_heading: S            # N, E, S, W or degrees CCW from +x
//!     junction: J1               # default: the nearest junction
//!     arrows:
//!       - { dir: left, poi: convenience_store, tag: 1 }
//! stores:
//!   - name: burger_red
//!     type: hamburger_store
//!     pos: [-1.251, -1.0]        # the store front, on a wall face
//!     facing: W                  # where the front looks
//!     entrance: [-1.75, -1.0]    # a free point in the corridor
//!     shelf: { pos: [-1.30, -1.02], width: 0.4 }
//!     inventory: { hamburger: 2 }
//! objects:                       # hand-placed items (part of the inventory)
//!   - { class: hamburger, pos: [-1.302, -1.030], store: burger_red }
//! pickup: { min: [-2.75, 2.75], max: [2.75, 3.5] }
//! start: { pos: [0.0, -2.0], heading: N }
//! robot: { ... }     # see RobotConfig
//! sensors: { ... }   # see SensorConfig
//! faults: { ... }    # see Faults
//! ```
//!
//! A store's inventory is the number of each item on its shelf. Objects
//! listed under `objects` are placed exactly; the rest of the inventory is
//! laid out along the shelf, `shelf.spacing` apart, nearest the centre first.

use canopy_diag::Diagnostic;

mod file;
mod load;
mod model;
mod text;

pub use file::*;
pub use load::*;
pub use model::*;
pub use text::*;

// ---------------------------------------------------------------------------
// Built-in worlds.

/// The text of the default world, `sim/worlds/mall.yaml`.
pub const MALL_YAML: &str = include_str!("../../worlds/mall.yaml");

/// The paper's mall (the embedded default world).
///
/// The embedded file is checked by the test suite, so a failure here is a
/// build defect; it is still returned as diagnostics rather than a panic.
pub fn builtin_world() -> Result<World, Vec<Diagnostic>> {
    load_str("<builtin>/mall.yaml", MALL_YAML)
}
