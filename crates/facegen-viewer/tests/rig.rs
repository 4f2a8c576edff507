//! The panel's rig section and rig exports (`facegen view --rig`), driven through the panel's
//! accessibility tree with `egui_kittest`. The panel needs no GPU (only the face view does), so
//! these run everywhere.

mod common;

use std::time::{Duration, Instant};

use common::{demo_model, demo_rig};
use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable as _;
use facegen_core::export::{RigExportOptions, write_rig};
use facegen_viewer::ui::FrameStats;
use facegen_viewer::ui::panel::{ExportUi, panel_ui};
use facegen_viewer::ui::rig::{CURVES_LABEL, RigUi};
use facegen_viewer::{ViewOptions, ViewerState};

/// What the panel edits.
struct Panel {
    state: ViewerState,
    export: ExportUi,
    rig: RigUi,
}

/// The panel alone, as the window lays it out, on a state at rest at phase 0.5, with `rig`.
fn panel(rig: bool) -> Harness<'static, Panel> {
    let model = demo_model();
    let mut options = ViewOptions::new(&model);
    options.playing = false;
    options.phase = 0.5;
    options.rig = rig.then(|| demo_rig(&model));
    let mut state = ViewerState::new(model, options);
    state.wait_for_rig();
    let panel = Panel {
        state,
        export: ExportUi::default(),
        rig: RigUi::default(),
    };
    let mut harness = Harness::builder()
        .with_size(egui::Vec2::new(420.0, 1800.0))
        .with_pixels_per_point(1.0)
        .build_ui_state(
            |ui, p: &mut Panel| {
                // What the window does every frame before the panel.
                p.state.update_rig();
                panel_ui(
                    ui,
                    &mut p.state,
                    &mut p.export,
                    &mut p.rig,
                    &FrameStats::default(),
                    "test adapter",
                );
            },
            panel,
        );
    harness.run();
    harness
}

/// Steps the panel until `done` holds (an export or fit on its worker thread), at most 60 s.
fn step_until(harness: &mut Harness<'_, Panel>, done: impl Fn(&Panel) -> bool) {
    let start = Instant::now();
    while !done(harness.state()) {
        assert!(
            start.elapsed() < Duration::from_mins(1),
            "timed out waiting"
        );
        std::thread::sleep(Duration::from_millis(20));
        harness.step();
    }
    harness.run();
}

/// The rig's weights of shape `name` over the cycle shown.
fn curve(panel: &Panel, name: &str) -> Vec<f32> {
    let rig = panel.state.rig.as_ref().unwrap();
    let i = rig.rig.names().iter().position(|n| n == name).unwrap();
    let track = &rig.fitted.as_ref().unwrap().track;
    (0..track.frame_count())
        .map(|t| track.weights_at(t)[i])
        .collect()
}

fn peak(curve: &[f32]) -> f32 {
    curve.iter().copied().fold(0.0, f32::max)
}

#[test]
fn the_rig_section_shows_only_with_a_rig() {
    let plain = panel(false);
    assert!(plain.query_by_label("Rig").is_none());
    assert!(plain.query_by_label(CURVES_LABEL).is_none());
    // Without a rig the export box offers no rig weights.
    assert!(plain.query_by_label("the rig's weights").is_none());

    let rigged = panel(true);
    rigged.get_by_label("Rig");
    let plot = rigged.get_by_label(CURVES_LABEL).rect();
    assert!(
        plot.width() > 200.0 && plot.height() > 100.0,
        "curves drawn in {plot:?}"
    );
    for shape in ["mouthSmile_L", "browInnerUp_L", "jawOpen"] {
        rigged.get_by_role_and_label(Role::CheckBox, shape);
    }
    // In mm where the model knows its units (the demo model, trained in memory, does not).
    let units = if rigged.state().state.model().units().is_some() {
        "mm RMS, "
    } else {
        "(data units) RMS, "
    };
    rigged.get_by_label_contains(units);
    rigged.get_by_label_contains("weights at frame");
    rigged.get_by_role_and_label(Role::RadioButton, "the rig's weights");
}

#[test]
fn the_curves_follow_the_mix_and_the_checkboxes() {
    let mut harness = panel(true);
    // The opening mix is alice's soft_affection, whose apex frame is the rig's mouthSmile_L.
    let smile = curve(harness.state(), "mouthSmile_L");
    let jaw = curve(harness.state(), "jawOpen");
    assert!(
        peak(&smile) > 0.9 && peak(&jaw) < 0.1,
        "smile {smile:?}, jaw {jaw:?}"
    );
    let fitted = harness.state().state.rig.as_ref().unwrap().fitted.clone();
    let shown = harness.state().rig.shown(fitted.as_ref().unwrap());
    assert_eq!(shown.first(), Some(&0), "mouthSmile_L is drawn first");

    // The frame's weights are shown as numbers: at phase 0.5 the smile is at its apex.
    let frame = fitted.as_ref().unwrap().frame_at(0.5);
    let value = format!("{:.3}", smile[frame]);
    assert!(
        value.starts_with("0.9") || value.starts_with("1.0"),
        "{value}"
    );
    harness.get_by_label(&value);

    // Another expression: a fit starts on its worker thread, the curves follow.
    harness
        .get_by_role_and_label(Role::Slider, "expression soft_affection")
        .set_value_accesskit(0.0);
    harness
        .get_by_role_and_label(Role::Slider, "expression devious_smirk")
        .set_value_accesskit(1.0);
    harness.run();
    step_until(&mut harness, |p| {
        p.state
            .rig
            .as_ref()
            .is_some_and(|r| r.is_current(&p.state.animation))
    });
    let smirk_jaw = curve(harness.state(), "jawOpen");
    assert!(
        peak(&smirk_jaw) > 0.9 && peak(&curve(harness.state(), "mouthSmile_L")) < 0.1,
        "after the slider: jaw {smirk_jaw:?}"
    );
    assert_ne!(smirk_jaw, jaw, "the curves changed with the mix");
    let fitted = harness.state().state.rig.as_ref().unwrap().fitted.clone();
    let shown = harness.state().rig.shown(fitted.as_ref().unwrap());
    assert_eq!(shown.first(), Some(&2), "jawOpen is drawn first now");

    // Unticking a shape's checkbox takes its curve off; "largest 6" brings it back.
    harness
        .get_by_role_and_label(Role::CheckBox, "jawOpen")
        .click();
    harness.run();
    let shown = harness.state().rig.shown(fitted.as_ref().unwrap());
    assert!(!shown.contains(&2), "{shown:?}");
    harness.get_by_label("largest 6").click();
    harness.run();
    assert!(harness.state().rig.chosen.is_none());
}

#[test]
fn the_curves_are_the_weights_facegen_export_writes() {
    let harness = panel(true);
    let p = harness.state();
    let rig = p.state.rig.as_ref().unwrap();
    let model = p.state.model();
    let request = p.state.animation.synthesis(true);
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("take.json");
    let options = RigExportOptions {
        format: None,
        fps: model.default_fps(&request.from),
        normals: true,
    };
    write_rig(
        &json,
        model,
        &request,
        &rig.rig.driver,
        &rig.rig.arkit,
        &options,
    )
    .unwrap();
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let track = &rig.fitted.as_ref().unwrap().track;
    let written = doc["weights"].as_array().unwrap();
    assert_eq!(written.len(), track.frame_count());
    for (t, row) in written.iter().enumerate() {
        for (i, w) in row.as_array().unwrap().iter().enumerate() {
            let w = w.as_f64().unwrap();
            let shown = f64::from(track.weights_at(t)[i]);
            assert!(
                (w - shown).abs() < 1e-6,
                "frame {t} shape {i}: {w} written, {shown} shown"
            );
        }
    }
}

#[test]
fn export_writes_the_rigs_live_link_face_csv_and_glb() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = panel(true);
    let csv = dir.path().join("take.csv");
    harness.state_mut().export.path = csv.display().to_string();
    harness.run();
    // A .csv is the rig's weights whatever is chosen; the panel says what it writes.
    assert!(harness.state().export.rig);
    harness.get_by_label_contains("Live Link Face csv");
    harness.get_by_label("Export").click();
    step_until(&mut harness, |p| {
        p.export
            .status
            .as_ref()
            .is_some_and(|s| s != "exporting...")
    });
    let status = harness.state().export.status.clone().unwrap();
    assert!(
        status.contains("rig weights") && status.contains("take.csv"),
        "{status}"
    );
    harness.get_by_label(&status);
    let text = std::fs::read_to_string(&csv).unwrap();
    let frames = harness.state().state.animation.frames();
    assert!(
        text.starts_with("Timecode,BlendShapeCount,EyeBlinkLeft,"),
        "{}",
        &text[..80]
    );
    assert_eq!(
        text.lines().count(),
        1 + frames,
        "a header and one row per frame"
    );

    // A glb with "the rig's weights" chosen: the rig's mesh with its three shapes.
    let glb = dir.path().join("take.glb");
    harness.state_mut().export.path = glb.display().to_string();
    harness.run();
    harness
        .get_by_role_and_label(Role::RadioButton, "the rig's weights")
        .click();
    harness.run();
    harness.get_by_label_contains("the rig's mesh with its 3 shapes");
    harness.get_by_label("Export").click();
    step_until(&mut harness, |p| {
        p.export
            .status
            .as_ref()
            .is_some_and(|s| s.contains("take.glb"))
    });
    let (document, _, _) = gltf::import(&glb).unwrap();
    let mesh = document.meshes().next().unwrap();
    let targets = mesh.primitives().next().unwrap().morph_targets().count();
    assert_eq!(targets, 3, "one morph target per rig shape");
    let names = mesh.extras().as_ref().map(|e| e.get().to_owned());
    assert!(
        names.is_some_and(|n| n.contains("mouthSmile_L") && n.contains("jawOpen")),
        "target names"
    );
}

#[test]
fn without_a_rig_a_csv_export_says_what_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = panel(false);
    let csv = dir.path().join("take.csv");
    harness.state_mut().export.path = csv.display().to_string();
    harness.run();
    harness.get_by_label_contains("open the viewer with --rig RIG");
    harness.get_by_label("Export").click();
    harness.run();
    assert!(harness.state().export.status.is_none(), "nothing started");
    assert!(!csv.exists(), "nothing written");
    assert!(harness.state().state.rig.is_none(), "no rig, no fit");
}
