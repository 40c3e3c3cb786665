//! canopy-nodes: the leaf library.

pub mod domain;
pub mod files;
pub mod history;
pub mod policy;
pub mod semantic_map;
pub mod order;
pub mod signboard;
pub mod llm;
pub mod conditions;
pub mod env;
pub mod primitives;
pub mod registry;
pub mod types;
pub mod leaves;
