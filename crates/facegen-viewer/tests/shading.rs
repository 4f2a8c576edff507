//! The lighting of `shade.wgsl`, rendered: the viewer's own surface pipeline and offscreen
//! target (what `facegen view --screenshot` draws with) on a plate whose geometry, normals and
//! lights the test sets, so that each case is known exactly. Needs an adapter; says SKIPPED
//! without one.
//!
//! The face in the viewer cannot show the case below: its key light moves with the camera, 44
//! degrees from the view direction (at most about 75 at an image corner), so on a surface
//! facing away from it the half vector is at least 50 degrees from the normal and
//! `(n . h)^40` is below 1e-7. Any other light (behind the head, a rim light) can, so the
//! plate is lit from just behind its surface.

mod common;

use common::gpu;
use facegen_core::Pose;
use facegen_viewer::gpu::buffers::{FrameUniforms, Vec4};
use facegen_viewer::gpu::context::GpuContext;
use facegen_viewer::gpu::pipelines::{Pipelines, bind_buffers};
use facegen_viewer::gpu::target::RenderTarget;
use facegen_viewer::scene::{BACKGROUND, Look, View};
use glam::{Mat4, Vec3, Vec4 as G4};
use wgpu::BufferUsages as U;
use wgpu::util::DeviceExt as _;

const SIZE: [u32; 2] = [96, 64];

/// A unit vector in the x-z plane, `degrees` from +z toward +x.
fn in_xz(degrees: f32) -> Vec3 {
    let r = degrees.to_radians();
    Vec3::new(r.sin(), 0.0, r.cos())
}

/// The plate's normal: 85 degrees from the view direction (+z), so the camera sees it at a
/// grazing angle.
fn plate_normal() -> Vec3 {
    in_xz(85.0)
}

/// Renders the plate (front-facing, its vertex normals its geometric normal) lit by a key light
/// from `key`, the highlight as strong as the viewer draws it or, with `highlight: false`,
/// switched off (`surface.a = 0`). Orthographic view along -z from far away.
fn render(ctx: &GpuContext, key: Vec3, highlight: bool) -> image::RgbaImage {
    let device = &ctx.device;
    let n = plate_normal();
    let tangent = Vec3::Y.cross(n); // in the x-z plane, across the view
    let half = 0.8 / tangent.x; // spans x in [-0.8, 0.8] on screen
    let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
    let positions: Vec<Vec4> = corners
        .iter()
        .map(|&(a, b)| {
            let p = a * half * tangent + b * Vec3::Y;
            [p.x, p.y, p.z, 0.0]
        })
        .collect();
    let normals: Vec<Vec4> = vec![[n.x, n.y, n.z, 0.0]; 4];
    let triangles: [u32; 6] = [0, 1, 2, 0, 2, 3];
    // Counter-clockwise on screen, so front-facing, with the normal as its geometric normal.
    let (p0, p1, p2) = (
        Vec3::from_slice(&positions[0][..3]),
        Vec3::from_slice(&positions[1][..3]),
        Vec3::from_slice(&positions[2][..3]),
    );
    assert!((p1 - p0).cross(p2 - p0).normalize().dot(n) > 0.9999);

    // clip = (x, 0.8 y, 0.5 + z / 20, 1): the plate's depth (|z| < 9.2) stays inside 0..1.
    let clip_from_world = Mat4::from_cols(
        G4::new(1.0, 0.0, 0.0, 0.0),
        G4::new(0.0, 0.8, 0.0, 0.0),
        G4::new(0.0, 0.0, 0.05, 0.0),
        G4::new(0.0, 0.0, 0.5, 1.0),
    );
    let view = View {
        clip_from_world,
        eye: Vec3::new(0.0, 0.0, 1.0e4),
        key_light: key,
        // Behind the plate: no fill light on it, in every case.
        fill_light: -n,
        up: Vec3::Y,
    };
    let look = Look {
        colormap: false,
        colormap_max: 1.0,
    };
    let mut uniforms = FrameUniforms::new(&view, &Pose::identity([0.0; 3]), look);
    assert!(uniforms.surface[3] > 0.0, "the viewer draws a highlight");
    if !highlight {
        uniforms.surface[3] = 0.0;
    }

    let init = |label, contents: &[u8], usage| {
        device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents,
            usage,
        })
    };
    let deformed = init("plate", bytemuck::cast_slice(&positions), U::VERTEX);
    let normals = init("plate normals", bytemuck::cast_slice(&normals), U::VERTEX);
    let indices = init(
        "plate triangles",
        bytemuck::cast_slice(&triangles),
        U::INDEX,
    );
    let frame = init("frame", bytemuck::bytes_of(&uniforms), U::UNIFORM);

    let pipelines = Pipelines::new(device, 1).unwrap();
    let target = RenderTarget::new(device, SIZE, 1).unwrap();
    let group = bind_buffers(device, "frame", &pipelines.frame_layout, &[&frame]);
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
    {
        let mut pass = target.begin_pass(&mut encoder, BACKGROUND);
        pass.set_pipeline(&pipelines.surface);
        pass.set_bind_group(0, &group, &[]);
        pass.set_vertex_buffer(0, deformed.slice(..));
        pass.set_vertex_buffer(1, normals.slice(..));
        pass.set_index_buffer(indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..6, 0, 0..1);
    }
    ctx.queue.submit([encoder.finish()]);
    target.read_image(device, &ctx.queue).unwrap()
}

/// Pixels that are not the background, and the largest channel difference between `a` and `b`.
fn plate_and_difference(a: &image::RgbaImage, b: &image::RgbaImage) -> (f64, u8) {
    let bg = BACKGROUND.map(|c| (c * 255.0).round() as i32);
    let plate = a
        .pixels()
        .filter(|p| (0..3).any(|i| (i32::from(p.0[i]) - bg[i]).abs() > 3))
        .count();
    let worst = a
        .pixels()
        .zip(b.pixels())
        .flat_map(|(p, q)| (0..3).map(move |i| p.0[i].abs_diff(q.0[i])))
        .max()
        .unwrap_or(0);
    (plate as f64 / f64::from(a.width() * a.height()), worst)
}

#[test]
fn no_highlight_where_the_key_light_is_behind_the_surface() {
    let Some(ctx) = gpu() else { return };
    let n = plate_normal();
    // Key lights 1 degree in front of the plate's tangent plane and 1 degree behind it, both on
    // the far side of the normal from the camera: the half vector between light and view is
    // 2 and 3 degrees from the normal, (n . h)^40 = 0.98 and 0.95.
    for (name, degrees_from_normal, lit_from_front) in
        [("in front of", 89.0_f32, true), ("behind", 91.0, false)]
    {
        let key = in_xz(85.0 + degrees_from_normal);
        assert_eq!(key.dot(n) > 0.0, lit_from_front, "{name}");
        let half_vector = (key + Vec3::Z).normalize();
        let peak = half_vector.dot(n).powi(40);
        assert!(peak > 0.9, "{name}: (n . h)^40 = {peak}");

        let with = render(&ctx, key, true);
        let without = render(&ctx, key, false);
        let (plate, worst) = plate_and_difference(&with, &without);
        eprintln!(
            "key light {name} the surface (n . l = {:+.4}, (n . h)^40 = {peak:.3}): plate covers \
             {plate:.2} of the image, highlight changes a channel by up to {worst} of 255",
            key.dot(n)
        );
        assert!(
            plate > 0.3,
            "{name}: the plate covers {plate:.2} of the image"
        );
        if lit_from_front {
            assert!(
                worst >= 10,
                "{name}: the highlight should show (a channel changes by {worst} of 255)"
            );
        } else {
            assert_eq!(
                worst, 0,
                "{name}: a highlight on a surface lit from behind (a channel changes by {worst} of 255)"
            );
        }
    }
}
