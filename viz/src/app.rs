//! `canopy view`: the viewer's UI ([`crate::viewer`]) in a window (eframe).

use crate::run::Run;
use crate::viewer::{self, ViewerState};

struct App {
    run: Run,
    st: ViewerState,
}

impl eframe::App for App {
    fn update(&mut self, ctx: &egui::Context, _frame: &mut eframe::Frame) {
        let dt = ctx.input(|i| i.stable_dt) as f64;
        viewer::ui(ctx, &self.run, &mut self.st, dt);
    }
}

/// Opens the window on `run` at tick index `k` and returns when it closes.
pub fn show(run: Run, k: usize) -> Result<(), String> {
    let title = format!("canopy view  {}", run.dir.display());
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([1600.0, 1100.0])
            .with_title(title.clone()),
        ..Default::default()
    };
    let st = ViewerState::new(k);
    eframe::run_native(
        &title,
        options,
        Box::new(move |cc| {
            cc.egui_ctx.set_visuals(egui::Visuals::light());
            Ok(Box::new(App { run, st }))
        }),
    )
    .map_err(|e| format!("cannot open the viewer window: {e}"))
}
