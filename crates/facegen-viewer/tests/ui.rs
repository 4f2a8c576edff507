//! Layer (c) of the GPU tests: the egui app, driven through its accessibility tree with
//! `egui_kittest` and rendered with wgpu. Moving a slider must change the rendered face; one
//! small snapshot (threshold in `kittest.toml`, the one place for it). Needs an adapter;
//! says SKIPPED without one.

mod common;

use std::sync::Arc;

use common::{demo_model, gpu};
use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable as _;
use egui_kittest::wgpu::WgpuTestRenderer;
use facegen_viewer::gpu::context::GpuContext;
use facegen_viewer::{ViewOptions, ViewerApp};

fn render_state(ctx: GpuContext) -> egui_wgpu::RenderState {
    ctx.into_render_state(wgpu::TextureFormat::Rgba8Unorm)
}

/// Pixels inside `rect` (points, 1 pixel per point) that differ by more than 8/255 in a channel.
fn changed_pixels(a: &image::RgbaImage, b: &image::RgbaImage, rect: egui::Rect) -> (usize, usize) {
    let (mut changed, mut total) = (0, 0);
    for y in rect.top() as u32..(rect.bottom() as u32).min(a.height()) {
        for x in rect.left() as u32..(rect.right() as u32).min(a.width()) {
            total += 1;
            let (p, q) = (a.get_pixel(x, y), b.get_pixel(x, y));
            if p.0.iter().zip(q.0).any(|(u, v)| u.abs_diff(v) > 8) {
                changed += 1;
            }
        }
    }
    (changed, total)
}

#[test]
fn moving_an_expression_slider_changes_the_rendered_face() {
    let Some(ctx) = gpu() else { return };
    let model = demo_model();
    let state = render_state(ctx);
    let mut options = ViewOptions::new(&model);
    options.playing = false;
    options.phase = 0.45;
    let app = ViewerApp::new(&state, Arc::clone(&model), options);
    let mut harness = Harness::builder()
        .with_size(egui::Vec2::new(640.0, 440.0))
        .with_pixels_per_point(1.0)
        .renderer(WgpuTestRenderer::from_render_state(state))
        .build_ui_state(|ui, app: &mut ViewerApp| app.ui(ui), app);
    harness.run();
    // Timings and the adapter's name differ between runs and machines: fold them away.
    harness.get_by_label("Timings").click();
    harness.run();
    let before = harness.render().unwrap();
    let view = harness
        .state()
        .viewport
        .expect("the face view was laid out");
    assert!(
        view.width() > 200.0 && view.height() > 200.0,
        "face view {view:?}"
    );

    harness
        .get_by_role_and_label(Role::Slider, "expression devious_smirk")
        .set_value_accesskit(1.0);
    harness.run();
    let mix = harness.state().state.animation.from().clone();
    assert_eq!(
        mix.expression,
        vec![0.5, 0.0, 0.5],
        "the slider set devious_smirk to 1 next to soft_affection's 1"
    );
    let after = harness.render().unwrap();
    let (changed, total) = changed_pixels(&before, &after, view);
    assert!(
        changed * 200 > total,
        "only {changed} of {total} face-view pixels changed"
    );

    // Turning the style to another person (geometry follows) changes it too.
    harness
        .get_by_role_and_label(Role::Slider, "style alice")
        .set_value_accesskit(0.0);
    harness
        .get_by_role_and_label(Role::Slider, "style chen")
        .set_value_accesskit(1.0);
    harness.run();
    assert_eq!(
        harness.state().state.animation.from().geometry,
        vec![0.0, 0.0, 1.0]
    );
    let chen = harness.render().unwrap();
    let (changed_person, _) = changed_pixels(&after, &chen, view);
    assert!(
        changed_person * 200 > total,
        "another person changed only {changed_person} of {total} face-view pixels"
    );
    // Outside the face view only the panel changed: the face is drawn inside its rectangle.
    let outside = changed_pixels(
        &after,
        &chen,
        egui::Rect::from_min_max(
            egui::pos2(0.0, 0.0),
            egui::pos2(view.left() - 1.0, view.bottom()),
        ),
    );
    assert!(
        outside.0 < outside.1 / 10,
        "{} of {} panel pixels changed",
        outside.0,
        outside.1
    );

    harness.snapshot("viewer_chen_mix");
}

#[test]
fn the_rig_curves_redraw_when_the_mix_changes() {
    let Some(ctx) = gpu() else { return };
    let model = demo_model();
    let state = render_state(ctx);
    let mut options = ViewOptions::new(&model);
    options.playing = false;
    options.phase = 0.45;
    options.rig = Some(common::demo_rig(&model));
    let app = ViewerApp::new(&state, Arc::clone(&model), options);
    let mut harness = Harness::builder()
        .with_size(egui::Vec2::new(640.0, 1400.0))
        .with_pixels_per_point(1.0)
        .renderer(WgpuTestRenderer::from_render_state(state))
        .build_ui_state(|ui, app: &mut ViewerApp| app.ui(ui), app);
    harness.state_mut().state.wait_for_rig();
    harness.run();
    harness.get_by_label("Timings").click();
    harness.run();
    let before = harness.render().unwrap();
    let plot = harness.state().rig.plot.expect("the curves were drawn");

    harness
        .get_by_role_and_label(Role::Slider, "expression soft_affection")
        .set_value_accesskit(0.0);
    harness
        .get_by_role_and_label(Role::Slider, "expression devious_smirk")
        .set_value_accesskit(1.0);
    harness.run();
    harness.state_mut().state.wait_for_rig();
    harness.run();
    let after = harness.render().unwrap();
    assert_eq!(harness.state().rig.plot, Some(plot), "the plot stayed put");
    let (changed, total) = changed_pixels(&before, &after, plot);
    assert!(
        changed * 50 > total,
        "only {changed} of {total} pixels of the curves changed"
    );
}
