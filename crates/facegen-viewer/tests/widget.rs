//! The [`FaceView`] widget in an app's own `Ui`, rendered through `egui_kittest` and wgpu: two
//! views side by side each draw their own mix, a phase moves the face, a view keeps its own
//! camera, a transition plays, and a view whose GPU side was never installed says so. Needs an
//! adapter; says SKIPPED without one.

mod common;

use std::sync::Arc;

use common::{coverage, demo_model, difference, gpu};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable as _;
use egui_kittest::wgpu::WgpuTestRenderer;
use facegen_core::{Mix, Model};
use facegen_viewer::gpu::context::GpuContext;
use facegen_viewer::{FaceView, Shading};

/// What the app shows: two views, their mixes and phases.
struct Scene {
    model: Arc<Model>,
    left: Mix,
    right: Mix,
    phase: f64,
    to: Option<Mix>,
    rects: Vec<egui::Rect>,
}

fn scene_ui(ui: &mut egui::Ui, s: &mut Scene) {
    let size = egui::vec2(200.0, 200.0);
    s.rects.clear();
    ui.horizontal(|ui| {
        let left = ui.add(
            FaceView::of_mix(&s.model, &s.left, s.to.as_ref())
                .phase(s.phase)
                .size(size)
                .id_salt("left"),
        );
        let right = ui.add(
            FaceView::of_mix(&s.model, &s.right, None)
                .phase(s.phase)
                .shading(Shading {
                    head_motion: false,
                    ..Shading::default()
                })
                .size(size)
                .id_salt("right"),
        );
        s.rects.extend([left.rect, right.rect]);
    });
}

fn harness(ctx: GpuContext, install: bool, scene: Scene) -> Harness<'static, Scene> {
    let state = ctx.into_render_state(wgpu::TextureFormat::Rgba8Unorm);
    if install {
        FaceView::install(&state);
    }
    Harness::builder()
        .with_size(egui::vec2(420.0, 220.0))
        .with_pixels_per_point(1.0)
        .renderer(WgpuTestRenderer::from_render_state(state))
        .build_ui_state(scene_ui, scene)
}

fn crop(image: &image::RgbaImage, rect: egui::Rect) -> image::RgbaImage {
    image::imageops::crop_imm(
        image,
        rect.left() as u32,
        rect.top() as u32,
        rect.width() as u32,
        rect.height() as u32,
    )
    .to_image()
}

#[test]
fn two_views_draw_their_own_mixes_and_follow_the_phase() {
    let Some(ctx) = gpu() else { return };
    let model = demo_model();
    let cell = |p, e| Mix::cell(&model, p, e);
    let scene = Scene {
        left: cell(0, 1),
        right: cell(2, 1),
        phase: 0.0,
        to: None,
        model: Arc::clone(&model),
        rects: Vec::new(),
    };
    let mut h = harness(ctx, true, scene);
    h.run();
    let [left, right] = <[egui::Rect; 2]>::try_from(h.state().rects.clone()).unwrap();
    assert!(left.max.x <= right.min.x, "{left:?} {right:?}");
    let rest = h.render().unwrap();
    let (l0, r0) = (crop(&rest, left), crop(&rest, right));
    for (name, view) in [("left", &l0), ("right", &r0)] {
        let c = coverage(view);
        assert!(c > 0.15 && c < 0.95, "{name} view: the face covers {c:.3}");
    }
    assert!(
        difference(&l0, &r0) > 0.02,
        "two persons' faces look the same: {:.4} of the pixels differ",
        difference(&l0, &r0)
    );

    // Mid-cycle the expression is at its height: both faces move, each in its own view.
    h.state_mut().phase = 0.45;
    h.run();
    let apex = h.render().unwrap();
    let (l1, r1) = (crop(&apex, left), crop(&apex, right));
    for (name, a, b) in [("left", &l0, &l1), ("right", &r0, &r1)] {
        let d = difference(a, b);
        assert!(
            d > 0.005,
            "{name} view: only {d:.4} of its pixels moved with the phase"
        );
    }

    // A transition to another expression: at its end the left face is that expression's.
    h.state_mut().to = Some(cell(0, 2));
    h.state_mut().phase = 0.45;
    h.run();
    let moving = crop(&h.render().unwrap(), left);
    assert!(
        difference(&l1, &moving) > 0.002,
        "the transition did not change the left face ({:.4})",
        difference(&l1, &moving)
    );
    // ... and the right view, untouched, draws the same picture as before.
    let still = crop(&h.render().unwrap(), right);
    assert!(
        difference(&r1, &still) < 0.001,
        "the right view changed with the left one's mix ({:.4})",
        difference(&r1, &still)
    );
}

#[test]
fn a_view_never_installed_says_so_and_draws_no_face() {
    let Some(ctx) = gpu() else { return };
    let model = demo_model();
    let scene = Scene {
        left: Mix::cell(&model, 0, 0),
        right: Mix::cell(&model, 1, 0),
        phase: 0.3,
        to: None,
        model,
        rects: Vec::new(),
    };
    let mut h = harness(ctx, false, scene);
    h.run();
    h.render().unwrap(); // the GPU side runs (and fails) when a frame is rendered ...
    h.run(); // ... and the next frame shows why
    let image = h.render().unwrap();
    let left = h.state().rects[0];
    // The view shows only the error text over the panel's colour, no face.
    let view = crop(&image, left);
    let panel = image.get_pixel(view.width() / 2, view.height() - 2).0;
    let off = view
        .pixels()
        .filter(|p| p.0.iter().zip(panel).any(|(u, v)| u.abs_diff(v) > 8))
        .count();
    assert!(
        (off as f64) < 0.05 * f64::from(view.width() * view.height()),
        "{off} pixels of an uninstalled view are drawn"
    );
    assert_eq!(
        h.query_all_by_label_contains("FaceView::install was not called")
            .count(),
        2,
        "each view says why it is empty"
    );
}
