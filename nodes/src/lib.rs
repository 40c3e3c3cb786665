//! canopy-nodes: the leaf library.

pub mod conditions;
pub mod domain;
pub mod env;
pub mod files;
pub mod history;
pub mod leaves;
pub mod llm;
pub mod order;
pub mod policy;
pub mod primitives;
pub mod registry;
pub mod semantic_map;
pub mod signboard;
pub mod topo_map;
pub mod types;
