//! Pictures of canopy runs and trees.
//!
//! All drawing is egui painter code ([`scene`], [`tree`], [`plot`]); a
//! picture is one egui frame rendered on the CPU ([`raster`]), so snapshots
//! need no display or GPU and are byte-identical across machines. The
//! optional viewer (feature `view`) runs the same drawing code in a window.

pub mod outline;
pub mod plot;
pub mod raster;
pub mod run;
pub mod scene;
pub mod tree;

pub use egui;
pub use raster::Image;
pub use run::{Moment, Run, RunError};

/// The picture of `run` at tick index `k`, `width` × `height` pixels.
pub fn snapshot(run: &Run, k: usize, width: u32, height: u32) -> Image {
    raster::render(width, height, 1.0, egui::Color32::WHITE, |ctx| {
        let painter = ctx.layer_painter(egui::LayerId::background());
        scene::draw_run(&painter, ctx.content_rect(), run, k);
    })
}
pub mod viewer;

#[cfg(feature = "view")]
pub mod app;
