//! The interactive viewer's UI: a timeline over the ticks, the snapshot's
//! map and tree panels ([`crate::scene::draw_run`]), and the trace lines of
//! the tick. Plain egui, so it runs (and is tested) headless; the window
//! around it is `canopy view` (feature `view`).
//!
//! Keys: ← / → one tick, Page Up / Page Down 100 ticks, Home / End, Space
//! plays and pauses (20 ticks per second of wall time, the tick rate), Q or
//! Escape closes the window.

use crate::run::Run;
use crate::scene;
use egui::{Key, RichText};

/// What the viewer remembers between frames.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewerState {
    /// Index into [`Run::ticks`].
    pub k: usize,
    pub playing: bool,
    /// Fractional ticks accumulated while playing.
    carry: f64,
}

impl ViewerState {
    pub fn new(k: usize) -> ViewerState {
        ViewerState {
            k,
            playing: false,
            carry: 0.0,
        }
    }

    fn step(&mut self, run: &Run, by: i64) {
        let last = run.ticks.len().saturating_sub(1) as i64;
        self.k = (self.k as i64 + by).clamp(0, last) as usize;
    }
}

/// The trace of tick index `k` as text lines: the statuses by node path,
/// the halts, the blackboard writes, the robot.
pub fn tick_lines(run: &Run, k: usize) -> Vec<String> {
    let tk = &run.ticks[k];
    let name = |id: u32| {
        run.header
            .nodes
            .get(id as usize)
            .map_or(format!("#{id}"), |n| n.path.clone())
    };
    let mut out = vec![format!("tick {}  t = {:.3} s", tk.tick, tk.t)];
    for (id, s) in &tk.nodes {
        out.push(format!("  {:<8} {}", s.word(), name(*id)));
    }
    for id in &tk.halted {
        out.push(format!("  {:<8} {}", "halted", name(*id)));
    }
    for (key, v) in &tk.bb {
        out.push(format!("  bb {key} = {v}"));
    }
    if let Some(r) = &tk.robot {
        let by = r.cmd_by.map_or("-".into(), name);
        out.push(format!(
            "  robot truth {:?} odom {:?} cmd {:?} by {by}; collisions {}{}",
            r.truth,
            r.odom,
            r.cmd,
            r.collisions,
            if r.contact { " (in contact)" } else { "" }
        ));
    }
    out
}

/// One frame of the viewer; `dt` the wall seconds since the last frame.
pub fn ui(ctx: &egui::Context, run: &Run, st: &mut ViewerState, dt: f64) {
    let (left, right, pgup, pgdn, home, end, space, quit) = ctx.input(|i| {
        (
            i.key_pressed(Key::ArrowLeft),
            i.key_pressed(Key::ArrowRight),
            i.key_pressed(Key::PageUp),
            i.key_pressed(Key::PageDown),
            i.key_pressed(Key::Home),
            i.key_pressed(Key::End),
            i.key_pressed(Key::Space),
            i.key_pressed(Key::Q) || i.key_pressed(Key::Escape),
        )
    });
    if quit {
        ctx.send_viewport_cmd(egui::ViewportCommand::Close);
    }
    if left {
        st.step(run, -1);
    }
    if right {
        st.step(run, 1);
    }
    if pgup {
        st.step(run, -100);
    }
    if pgdn {
        st.step(run, 100);
    }
    if home {
        st.k = 0;
    }
    if end {
        st.k = run.ticks.len().saturating_sub(1);
    }
    if space {
        st.playing = !st.playing;
    }
    if st.playing {
        st.carry += dt.clamp(0.0, 1.0) * run.header.rate_hz.max(1.0);
        let whole = st.carry.floor();
        st.carry -= whole;
        st.step(run, whole as i64);
        if st.k + 1 >= run.ticks.len() {
            st.playing = false;
        }
        ctx.request_repaint();
    }

    egui::TopBottomPanel::top("timeline").show(ctx, |ui| {
        ui.horizontal(|ui| {
            if ui
                .button(if st.playing { "pause" } else { "play" })
                .clicked()
            {
                st.playing = !st.playing;
            }
            if ui.button("<").clicked() {
                st.step(run, -1);
            }
            if ui.button(">").clicked() {
                st.step(run, 1);
            }
            let last = run.ticks.len().saturating_sub(1);
            ui.spacing_mut().slider_width = (ui.available_width() - 260.0).max(100.0);
            ui.add(egui::Slider::new(&mut st.k, 0..=last).show_value(false));
            let tk = &run.ticks[st.k];
            ui.label(RichText::new(format!("tick {}  t = {:.2} s", tk.tick, tk.t)).monospace());
        });
    });
    egui::TopBottomPanel::bottom("trace")
        .resizable(true)
        .default_height(170.0)
        .show(ctx, |ui| {
            ui.label(RichText::new("trace lines of this tick").strong());
            // Both ways: a node's full path is often wider than the window.
            egui::ScrollArea::both()
                .auto_shrink([false, false])
                .show(ui, |ui| {
                    for l in tick_lines(run, st.k) {
                        ui.label(RichText::new(l).monospace().size(11.0));
                    }
                });
        });
    egui::CentralPanel::default()
        .frame(egui::Frame::NONE)
        .show(ctx, |ui| {
            let rect = ui.max_rect();
            scene::draw_run(ui.painter(), rect, run, st.k);
        });
}
