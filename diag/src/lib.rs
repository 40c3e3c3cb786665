//! Source-located diagnostics shared by the tree loader and the world loader.
