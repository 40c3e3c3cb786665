//! canopy-sim: the built-in simulator of the corridor mall.
