//! canopy-nodes: the leaf library.

pub mod domain;
