//! canopy: the command line and the mission runner that wires the tree
//! runtime, the leaf library and the simulator together.
//!
//! The binary (`src/main.rs`) is a thin shell over [`cli`]; tests and
//! benches drive whole missions through [`mission`] directly.

pub mod cli;
pub mod eval;
pub mod mission;
pub mod pixels;
pub mod shipped;
pub mod status;
