//! The panel's "Rig" section (only with `--rig`): the rig's weight curves over the cycle for
//! the current mix, with a marker at the phase shown; the fit residual; and every shape's
//! weight in the frame shown, in a searchable list whose checkboxes choose the curves drawn
//! (by default the [`AUTO_SHAPES`] that move most).

use egui::{Color32, Pos2, Rect, RichText, Sense, Shape, Stroke, Ui, pos2, vec2};
use facegen_core::{Model, Units};

use crate::rig::{Fitted, RigCurves};
use crate::state::ViewerState;

/// Curves drawn by default: the shapes with the largest peak weights.
pub const AUTO_SHAPES: usize = 6;

/// A shape whose weight stays below this over the cycle does not move (left out by default).
pub const MOVING: f32 = 0.01;

/// The accessible label of the curves (tests find the plot by it).
pub const CURVES_LABEL: &str = "rig weight curves";

/// Height of the plot, points.
const PLOT_HEIGHT: f32 = 130.0;

/// Curve colours, in the order the shown shapes are listed (repeating past the last).
const PALETTE: [Color32; 8] = [
    Color32::from_rgb(0x4e, 0x9a, 0xf0),
    Color32::from_rgb(0xf0, 0x8c, 0x3c),
    Color32::from_rgb(0x5c, 0xc8, 0x5c),
    Color32::from_rgb(0xe0, 0x50, 0x60),
    Color32::from_rgb(0xb0, 0x80, 0xe8),
    Color32::from_rgb(0xd8, 0xc8, 0x40),
    Color32::from_rgb(0x40, 0xd0, 0xd0),
    Color32::from_rgb(0xe8, 0x80, 0xc8),
];

/// What the section remembers between frames.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RigUi {
    /// Shows only the shapes whose names contain this (any case).
    pub filter: String,
    /// Per shape, whether its curve is drawn; `None`: the [`AUTO_SHAPES`] that move most.
    pub chosen: Option<Vec<bool>>,
    /// Where the curves were drawn in the last frame.
    pub plot: Option<Rect>,
}

impl RigUi {
    /// The shapes whose curves are drawn, in the order of their colours.
    #[must_use]
    pub fn shown(&self, fitted: &Fitted) -> Vec<usize> {
        match &self.chosen {
            Some(on) => fitted
                .by_peak
                .iter()
                .copied()
                .filter(|&i| on.get(i).copied().unwrap_or(false))
                .collect(),
            None => fitted
                .by_peak
                .iter()
                .copied()
                .take(AUTO_SHAPES)
                .filter(|&i| fitted.peaks[i] > MOVING)
                .collect(),
        }
    }
}

/// A residual (model units) in millimetres where the model knows its units.
fn residual(model: &Model, x: f64) -> String {
    match model.units() {
        Some(u) => format!("{:.3} mm", x * u.factor_to(Units::Millimetres)),
        None => format!("{x:.5} (data units)"),
    }
}

/// The section's contents.
pub fn rig_ui(ui: &mut Ui, state: &ViewerState, rig_ui: &mut RigUi) {
    let Some(curves) = &state.rig else { return };
    let model = state.model();
    let driver = &curves.rig.driver;
    let source = driver.rig.source.file_name().map_or_else(
        || driver.rig.source.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    ui.label(format!("{source}: {} shapes", driver.shape_count()))
        .on_hover_text(format!(
            "{}\nplaced on the model's mean neutral: scale {}, rotation {:.2} degrees, \
             residual {} RMS",
            driver.rig.source.display(),
            driver.placement.scale,
            driver.placement.rigid.rotation.angle().to_degrees(),
            residual(model, driver.placement.residual_rms)
        ));
    let pending = curves.is_pending(&state.animation);
    let Some(fitted) = &curves.fitted else {
        ui.horizontal(|ui| {
            ui.spinner();
            ui.label("fitting the rig...");
        });
        return;
    };
    fit_summary_ui(ui, model, curves, fitted, pending);
    let shown = rig_ui.shown(fitted);
    let tau = state.playback.tau;
    let response = curves_ui(ui, curves.rig.names(), fitted, &shown, tau);
    rig_ui.plot = Some(response.rect);
    if shown.is_empty() {
        ui.label(RichText::new("no shape moves in this mix").weak());
    }
    shapes_ui(ui, curves, fitted, &shown, tau, rig_ui);
}

/// The residual and the cost of the fit.
fn fit_summary_ui(ui: &mut Ui, model: &Model, curves: &RigCurves, fitted: &Fitted, pending: bool) {
    let track = &fitted.track;
    let worst = track.residual.iter().copied().fold(0.0, f64::max);
    ui.label(format!(
        "fit residual {} RMS, {} at worst",
        residual(model, track.residual_rms()),
        residual(model, worst)
    ))
    .on_hover_text("RMS over vertices of the facial motion the rig's shapes do not explain");
    let mut line = format!(
        "{} frames fitted in {:.1} ms",
        track.frame_count(),
        fitted.elapsed.as_secs_f64() * 1e3
    );
    if pending {
        line.push_str(" (updating)");
    }
    if curves.failed.is_some() {
        line.push_str(" (the last fit failed)");
    }
    ui.label(RichText::new(line).weak().small());
}

/// The weight curves of `shown` over the cycle, weights 0 to 1, with a marker at `tau`.
fn curves_ui(
    ui: &mut Ui,
    names: &[String],
    fitted: &Fitted,
    shown: &[usize],
    tau: f64,
) -> egui::Response {
    let width = ui.available_width().max(120.0);
    let (response, painter) = ui.allocate_painter(vec2(width, PLOT_HEIGHT), Sense::hover());
    response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Image, true, CURVES_LABEL));
    let visuals = ui.visuals();
    painter.rect_filled(response.rect, 2.0, visuals.extreme_bg_color);
    let plot = response.rect.shrink(4.0);
    let track = &fitted.track;
    let last = track.frame_count().saturating_sub(1).max(1) as f32;
    let at = |t: f32, w: f32| {
        pos2(
            plot.left() + t * plot.width(),
            plot.bottom() - w * plot.height(),
        )
    };
    let grid = Stroke::new(1.0, visuals.widgets.noninteractive.bg_stroke.color);
    for w in [0.0, 0.5, 1.0] {
        painter.line_segment([at(0.0, w), at(1.0, w)], grid);
    }
    for (k, &i) in shown.iter().enumerate() {
        let points: Vec<Pos2> = (0..track.frame_count())
            .map(|t| at(t as f32 / last, track.weights_at(t)[i]))
            .collect();
        painter.add(Shape::line(
            points,
            Stroke::new(1.5, PALETTE[k % PALETTE.len()]),
        ));
    }
    let marker = Stroke::new(1.0, visuals.strong_text_color());
    painter.line_segment([at(tau as f32, 0.0), at(tau as f32, 1.0)], marker);
    for (w, align) in [
        (1.0, egui::Align2::LEFT_TOP),
        (0.0, egui::Align2::LEFT_BOTTOM),
    ] {
        painter.text(
            at(0.0, w) + vec2(2.0, 0.0),
            align,
            if w > 0.0 { "1" } else { "0" },
            egui::FontId::proportional(10.0),
            visuals.weak_text_color(),
        );
    }
    response.on_hover_ui_at_pointer(|ui| {
        let Some(p) = ui.ctx().pointer_latest_pos() else {
            return;
        };
        let t = f64::from(((p.x - plot.left()) / plot.width()).clamp(0.0, 1.0));
        let frame = fitted.frame_at(t);
        ui.label(format!("phase {t:.3} (frame {frame})"));
        for &i in shown {
            ui.label(format!("{} {:.3}", names[i], track.weights_at(frame)[i]));
        }
    })
}

/// The frame's weights of every shape (filtered by name), largest peak first, with the
/// checkboxes that choose the curves.
fn shapes_ui(
    ui: &mut Ui,
    curves: &RigCurves,
    fitted: &Fitted,
    shown: &[usize],
    tau: f64,
    rig_ui: &mut RigUi,
) {
    let names = curves.rig.names();
    let frame = fitted.frame_at(tau);
    let weights = fitted.track.weights_at(frame);
    ui.label(format!(
        "weights at frame {frame} of {} (phase {tau:.3}):",
        fitted.track.frame_count()
    ));
    ui.horizontal(|ui| {
        ui.add(
            egui::TextEdit::singleline(&mut rig_ui.filter)
                .hint_text("filter shapes")
                .desired_width(110.0),
        );
        if ui
            .selectable_label(rig_ui.chosen.is_none(), format!("largest {AUTO_SHAPES}"))
            .on_hover_text("draw the shapes that move most in this mix")
            .clicked()
        {
            rig_ui.chosen = None;
        }
        if ui
            .button("all moving")
            .on_hover_text(format!("draw every shape whose weight passes {MOVING}"))
            .clicked()
        {
            rig_ui.chosen = Some(fitted.peaks.iter().map(|&p| p > MOVING).collect());
        }
        if ui.button("none").clicked() {
            rig_ui.chosen = Some(vec![false; names.len()]);
        }
    });
    let filter = rig_ui.filter.trim().to_lowercase();
    let mut toggled = None;
    egui::ScrollArea::vertical()
        .id_salt("rig shapes")
        .max_height(180.0)
        .show(ui, |ui| {
            egui::Grid::new("rig weights")
                .num_columns(3)
                .striped(true)
                .show(ui, |ui| {
                    for &i in &fitted.by_peak {
                        if !filter.is_empty() && !names[i].to_lowercase().contains(&filter) {
                            continue;
                        }
                        let colour = shown
                            .iter()
                            .position(|&s| s == i)
                            .map(|k| PALETTE[k % PALETTE.len()]);
                        ui.horizontal(|ui| {
                            let (swatch, painter) =
                                ui.allocate_painter(vec2(10.0, 10.0), Sense::hover());
                            if let Some(c) = colour {
                                painter.rect_filled(swatch.rect, 2.0, c);
                            }
                            let mut on = colour.is_some();
                            if ui.checkbox(&mut on, names[i].as_str()).changed() {
                                toggled = Some((i, on));
                            }
                        });
                        ui.label(format!("{:.3}", weights[i]));
                        ui.label(RichText::new(format!("peak {:.2}", fitted.peaks[i])).weak());
                        ui.end_row();
                    }
                });
        });
    if let Some((i, on)) = toggled {
        let mut chosen = rig_ui.chosen.clone().unwrap_or_else(|| {
            let mut c = vec![false; names.len()];
            for &s in shown {
                c[s] = true;
            }
            c
        });
        chosen[i] = on;
        rig_ui.chosen = Some(chosen);
    }
}
