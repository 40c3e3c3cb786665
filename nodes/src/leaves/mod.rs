//! Mission leaves that are not motions: semantic mapping, order parsing,
//! the junction decision, and small bookkeeping leaves the trees use.

pub mod bookkeeping;
pub mod decide_next_action;
pub mod parse_order;
pub mod semantic_mapping;
