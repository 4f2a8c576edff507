//! The control panel: mix sliders (shown normalized), transition and geometry morph,
//! playback, display options, the rig's weight curves ([`super::rig`], with `--rig`), export,
//! and timings.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, channel};

use egui::{RichText, Slider, Ui};

use super::FrameStats;
use super::rig::{RigUi, rig_ui};
use super::weights::{LONG_LIST, map_ui, weights_ui};
use crate::export::Target;
use crate::state::ViewerState;

/// The export box: where to write, what, and the result of the last export.
pub struct ExportUi {
    /// Where to write (a folder of obj frames, .npy, .glb, .gltf, or with a rig .csv / .json).
    pub path: String,
    /// With a rig: write the rig's weights (for glb / gltf: the rig's mesh animated) rather
    /// than the model's mesh. A .csv or .json path is the rig's either way.
    pub rig: bool,
    /// What the last export said.
    pub status: Option<String>,
    running: Option<Receiver<String>>,
}

impl Default for ExportUi {
    fn default() -> Self {
        Self {
            path: "viewer-export".into(),
            rig: false,
            status: None,
            running: None,
        }
    }
}

/// The whole panel. `adapter` names the GPU.
pub fn panel_ui(
    ui: &mut Ui,
    state: &mut ViewerState,
    export: &mut ExportUi,
    rig: &mut RigUi,
    stats: &FrameStats,
    adapter: &str,
) {
    let model = Arc::clone(state.model());
    ui.heading("facegen viewer");
    ui.label(format!(
        "{} persons x {} expressions, {} vertices",
        model.persons().len(),
        model.expressions().len(),
        model.vertex_count()
    ));
    ui.separator();
    mix_ui(ui, state);
    ui.separator();
    playback_ui(ui, state);
    ui.separator();
    display_ui(ui, state);
    ui.separator();
    ui.horizontal(|ui| {
        if ui
            .button("Reset")
            .on_hover_text("mix, playback, display and camera as on open")
            .clicked()
        {
            state.reset();
        }
        if ui.button("Reset camera").clicked() {
            state.camera.reset();
        }
    });
    ui.separator();
    if state.rig.is_some() {
        egui::CollapsingHeader::new("Rig")
            .default_open(true)
            .show(ui, |ui| rig_ui(ui, state, rig));
        ui.separator();
    }
    export_ui(ui, state, export);
    ui.separator();
    egui::CollapsingHeader::new("Timings")
        .default_open(true)
        .show(ui, |ui| stats_ui(ui, state, stats, adapter));
}

/// Style, expression and geometry weights, transition and geometry morph.
pub fn mix_ui(ui: &mut Ui, state: &mut ViewerState) {
    let model = Arc::clone(state.model());
    let c = &mut state.controls;
    let mut changed = false;
    ui.label(RichText::new("Style (person)").strong());
    changed |= weights_ui(ui, "style", model.persons(), &mut c.style);
    let (persons, expressions) = (model.persons(), model.expressions());
    egui::CollapsingHeader::new("Style map")
        .default_open(persons.len() > LONG_LIST)
        .show(ui, |ui| {
            ui.label(
                RichText::new("the style vectors' two main axes: click or drag to mix").weak(),
            );
            changed |= map_ui(ui, persons, &state.style_map, &mut c.style);
        });
    ui.label(RichText::new("Expression").strong());
    changed |= weights_ui(ui, "expression", expressions, &mut c.expression);
    egui::CollapsingHeader::new("Expression map")
        .default_open(expressions.len() > LONG_LIST)
        .show(ui, |ui| {
            changed |= map_ui(ui, expressions, &state.expression_map, &mut c.expression);
        });
    ui.label(RichText::new("Geometry (neutral face)").strong());
    changed |= ui
        .checkbox(&mut c.geometry_follows_style, "same as style")
        .changed();
    if !c.geometry_follows_style {
        changed |= weights_ui(ui, "geometry", model.persons(), &mut c.geometry);
    }
    changed |= ui
        .checkbox(&mut c.transition, "Transition within the cycle (Fig. 6)")
        .on_hover_text("the expression weights move from the ones above to these over one cycle")
        .changed();
    if c.transition {
        changed |= weights_ui(
            ui,
            "to expression",
            model.expressions(),
            &mut c.to_expression,
        );
        changed |= ui
            .checkbox(&mut c.style_transition, "the style moves too")
            .on_hover_text("the style weights move to these over the same cycle")
            .changed();
        if c.style_transition {
            changed |= weights_ui(ui, "to style", model.persons(), &mut c.to_style);
        }
    }
    changed |= ui
        .checkbox(&mut c.morph, "Geometry morph (Eq. 18)")
        .on_hover_text("the geometry weights move to these over one cycle")
        .changed();
    if c.morph {
        changed |= weights_ui(ui, "to geometry", model.persons(), &mut c.to_geometry);
    }
    if changed {
        state.apply_controls();
    }
    if let Some(e) = &state.mix_error {
        ui.colored_label(ui.visuals().error_fg_color, e);
    }
}

/// Play / pause, phase scrub, speed, loop, head motion.
pub fn playback_ui(ui: &mut Ui, state: &mut ViewerState) {
    let p = &mut state.playback;
    ui.horizontal(|ui| {
        let label = if p.playing { "Pause" } else { "Play" };
        if ui.button(label).clicked() {
            p.playing = !p.playing;
            if p.playing && p.tau >= 1.0 && !p.looping {
                p.tau = 0.0;
            }
        }
        ui.checkbox(&mut p.looping, "loop");
        ui.checkbox(&mut state.display.head_motion, "head motion");
    });
    ui.add(
        Slider::new(&mut p.tau, 0.0..=1.0)
            .text("phase")
            .fixed_decimals(3),
    )
    .on_hover_text("normalized time over one performance, neutral (0) to neutral (1)");
    ui.add(
        Slider::new(&mut p.speed, 0.1..=4.0)
            .logarithmic(true)
            .text("speed"),
    );
    ui.label(format!(
        "facial phase u = {:.3}; cycle {:.2} s ({} frames)",
        state.animation.frame(p.tau, false).phase,
        state.animation.duration_secs(),
        state.animation.frames()
    ));
}

/// Colour map of displacement and wireframe.
pub fn display_ui(ui: &mut Ui, state: &mut ViewerState) {
    let d = &mut state.display;
    ui.horizontal(|ui| {
        ui.checkbox(&mut d.colormap, "displacement colours");
        ui.checkbox(&mut d.wireframe, "wireframe");
    });
    if d.colormap {
        let top = (3.0 * state.max_displacement).max(1e-6);
        ui.add(
            Slider::new(&mut d.colormap_max, top * 1e-3..=top)
                .logarithmic(true)
                .text("red at"),
        )
        .on_hover_text("displacement from neutral shown in red, data units");
    }
}

/// Export of the current mix, as `facegen export` writes it (obj folder, .npy, .glb or .gltf;
/// with a rig, its weights as .csv, .json, or the rig animated as .glb / .gltf).
pub fn export_ui(ui: &mut Ui, state: &ViewerState, export: &mut ExportUi) {
    ui.label(RichText::new("Export the current mix").strong());
    let rig = state.rig.as_ref().map(|r| r.rig.clone());
    let hint = if rig.is_some() {
        "a folder (obj frames) or a file ending in .npy, .glb or .gltf; the rig's weights: .csv \
         (Live Link Face), .json, or .glb / .gltf with \"the rig's weights\" chosen"
    } else {
        "a folder (obj frames) or a file ending in .npy, .glb or .gltf"
    };
    ui.horizontal(|ui| {
        ui.text_edit_singleline(&mut export.path)
            .on_hover_text(hint);
    });
    let path = PathBuf::from(export.path.trim());
    if rig.is_some() {
        // .csv and .json hold a rig's weights only.
        let rig_only = matches!(Target::of(&path, true, false), Ok(Target::Rig(_)));
        export.rig |= rig_only;
        ui.horizontal(|ui| {
            ui.add_enabled_ui(!rig_only, |ui| {
                ui.radio_value(&mut export.rig, false, "the model's mesh");
            });
            ui.radio_value(&mut export.rig, true, "the rig's weights")
                .on_hover_text("glb / gltf: the rig's mesh with its shapes, animated");
        });
    }
    let target = Target::of(&path, rig.is_some(), export.rig);
    let shapes = rig.as_ref().map_or(0, |r| r.driver.shape_count());
    match &target {
        Ok(t) => ui.label(RichText::new(format!("writes {}", t.describe(shapes))).weak()),
        Err(e) => ui.colored_label(ui.visuals().error_fg_color, e.to_string()),
    };
    if let Some(rx) = &export.running {
        if let Ok(message) = rx.try_recv() {
            export.status = Some(message);
            export.running = None;
        } else {
            ui.ctx()
                .request_repaint_after(std::time::Duration::from_millis(50));
        }
    }
    let idle = export.running.is_none() && target.is_ok();
    if ui.add_enabled(idle, egui::Button::new("Export")).clicked() {
        let (tx, rx) = channel();
        let model = Arc::clone(state.model());
        let request = state.animation.synthesis(state.display.head_motion);
        let chosen = export.rig;
        std::thread::spawn(move || {
            let written = crate::export::export_to(&model, &request, rig.as_ref(), chosen, &path);
            let message = match written {
                Ok(summary) => summary,
                Err(e) => format!("Error: {e}"),
            };
            let _ = tx.send(message);
        });
        export.running = Some(rx);
        export.status = Some("exporting...".into());
    }
    if let Some(s) = &export.status {
        ui.label(s);
    }
}

/// Frame time, fps, cost of the last mix change.
pub fn stats_ui(ui: &mut Ui, state: &ViewerState, stats: &FrameStats, adapter: &str) {
    ui.label(format!(
        "frame {:.1} ms, {:.0} fps",
        stats.frame_ms,
        stats.fps()
    ));
    ui.label(format!(
        "last mix change: {:.1} ms on the CPU ({})",
        state.animation.last_update.as_secs_f64() * 1e3,
        match state.animation.coefficients().face.blocks {
            1 => "one coefficient block".to_owned(),
            j => format!("{j} blocks: transition"),
        }
    ));
    ui.label(RichText::new(adapter).weak().small());
    ui.label(RichText::new("drag: orbit, right/middle drag or shift: pan, scroll: zoom, double-click: reset camera").weak().small());
}
