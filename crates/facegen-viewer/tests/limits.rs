//! A device smaller than the viewer hoped for: what wgpu rejects is an error naming the work,
//! not a panic in wgpu's default handler, and a transition whose coefficients are more than the
//! device binds in one storage buffer is still drawn (positions computed on the CPU), and says
//! so. The small devices are lavapipe with lowered limits. Needs an adapter; says SKIPPED
//! without one.

mod common;

use std::sync::Arc;

use common::{coverage, demo_model, difference, gpu, gpu_with_limits, relative_error};
use facegen_core::Mix;
use facegen_viewer::gpu::pipelines::VERTEX_GROUP;
use facegen_viewer::headless::Headless;
use facegen_viewer::{Error, ViewOptions, ViewerState};

const SIZE: [u32; 2] = [240, 180];

#[test]
fn pipelines_the_device_cannot_build_are_an_error_not_a_panic() {
    type Adjust = fn(&mut wgpu::Limits);
    let cases: [(&str, Adjust); 2] = [
        // `normals.wgsl` binds five storage buffers: wgpu rejects its bind group layout (caught
        // by the error scope; the default handler would panic).
        ("4 storage buffers per stage", |l| {
            l.max_storage_buffers_per_shader_stage = 4;
        }),
        // Workgroups of VERTEX_GROUP threads where half as many run: wgpu 30 does not check a
        // size set by a pipeline constant, the viewer does.
        ("half the workgroup", |l| {
            l.max_compute_workgroup_size_x = VERTEX_GROUP / 2;
        }),
    ];
    let model = demo_model();
    for (name, adjust) in cases {
        let Some(ctx) = gpu_with_limits(adjust) else {
            return;
        };
        let Err(e) = Headless::with_context(ctx, &model, SIZE, Some(1)) else {
            panic!("{name}: the device built the viewer's pipelines");
        };
        let message = e.to_string();
        eprintln!("{name}: {message}");
        assert!(matches!(e, Error::Gpu(_)), "{name}: {e:?}");
        assert!(
            message.contains("building the face pipelines") && !message.contains('\n'),
            "{name}: one line naming the work: {message}"
        );
    }
}

/// How far the positions and displacements the renderer computed last (at `tau`) are from
/// core's (relative): positions from `Face::positions_into` of what is shown, displacements
/// `|B ψ|` from the mix at `tau` specialised by core on its own (its positions minus its neutral
/// face).
fn error_from_core(headless: &Headless, state: &ViewerState, tau: f64) -> (f64, f64) {
    let model = state.model();
    let v3 = 3 * model.vertex_count();
    let (gpu, _) = headless
        .renderer
        .read_vertices(&headless.ctx.device, &headless.ctx.queue)
        .unwrap();
    let positions: Vec<f32> = gpu.iter().flat_map(|p| [p[0], p[1], p[2]]).collect();
    let face = model.face_of(&state.animation.synthesis(true));
    let mut core = vec![0.0_f32; v3];
    face.positions_into(tau, &mut core);

    let from = state.animation.from();
    let mut mix = model.face(&from.lerp(state.animation.to().unwrap_or(from), tau as f32));
    mix.timing = face.timing.clone();
    let mut at = vec![0.0_f32; v3];
    mix.positions_into(tau, &mut at);
    let displacement: Vec<f32> = gpu.iter().map(|p| p[3]).collect();
    let length: Vec<f32> = at
        .chunks_exact(3)
        .zip(mix.neutral.chunks_exact(3))
        .map(|(p, n)| {
            ((p[0] - n[0]).powi(2) + (p[1] - n[1]).powi(2) + (p[2] - n[2]).powi(2)).sqrt()
        })
        .collect();
    (
        relative_error(&positions, &core),
        relative_error(&displacement, &length),
    )
}

#[test]
fn a_transition_over_the_binding_limit_is_drawn_from_cpu_positions() {
    if gpu().is_none() {
        return;
    }
    let model = demo_model();
    let v3 = 3 * model.vertex_count();
    // Two blocks of K x 3V floats fit, three (a transition moving style and expression) do not.
    let block = 4 * (model.kernel_len() * v3) as u64;
    let limit = 2 * block;
    let Some(small) = gpu_with_limits(|l| l.max_storage_buffer_binding_size = limit) else {
        return;
    };
    assert_eq!(small.device.limits().max_storage_buffer_binding_size, limit);
    let mut headless = Headless::with_context(small, &model, SIZE, Some(1)).unwrap();
    let mut reference = Headless::new(&model, SIZE, Some(1)).unwrap();
    assert!(
        reference
            .ctx
            .device
            .limits()
            .max_storage_buffer_binding_size
            >= 3 * block,
        "the reference device binds a transition"
    );

    let mut options = ViewOptions::new(&model);
    options.playing = false;
    let mut state = ViewerState::new(Arc::clone(&model), options);
    let from = Mix::cell(&model, 0, 0);
    let to = Mix::new(&model, &[0.0, 0.4, 0.6], &[0.0, 0.3, 0.7], &[0.0, 0.4, 0.6]).unwrap();
    let steps: [(&str, Option<Mix>, usize, bool); 3] = [
        ("alice soft_affection", None, 1, false),
        (
            "transition of style, expression and geometry",
            Some(to),
            3,
            true,
        ),
        ("alice soft_affection again", None, 1, false),
    ];
    for (name, to, blocks, on_cpu) in steps {
        state.animation.set_mix(from.clone(), to);
        assert_eq!(state.animation.coefficients().face.blocks, blocks, "{name}");
        for tau in [0.3, 0.7] {
            state.playback.tau = tau;
            let image = headless.render(&state).unwrap();
            let fallback = headless.renderer.cpu_fallback().map(str::to_owned);
            assert_eq!(fallback.is_some(), on_cpu, "{name}: {fallback:?}");
            if let Some(note) = &fallback {
                assert!(
                    note.contains("CPU") && note.contains("MiB") && note.contains("transition"),
                    "{note}"
                );
            }
            // Not a blank view: the face, as the device that binds it all draws it.
            let expected = reference.render(&state).unwrap();
            let (covered, changed) = (coverage(&image), difference(&image, &expected));
            assert!(
                covered > 0.1,
                "{name}, tau {tau}: the face covers {covered:.3}"
            );
            assert!(
                changed < 0.002,
                "{name}, tau {tau}: {changed:.4} of the pixels differ from the full device's"
            );
            // And the positions and displacements are core's.
            let (e, e_displacement) = error_from_core(&headless, &state, tau);
            assert!(
                e <= 1e-4,
                "{name}, tau {tau}: positions off by {e:e} relative"
            );
            assert!(
                e_displacement <= 1e-4,
                "{name}, tau {tau}: displacement off by {e_displacement:e}"
            );
            eprintln!(
                "{name}, tau {tau}: {} (limit {limit} bytes, one block {block}); face covers \
                 {covered:.3}, {changed:.4} of the pixels differ from the full device's; positions \
                 off core's by {e:.1e}, displacements by {e_displacement:.1e}",
                fallback.as_deref().unwrap_or("positions on the GPU")
            );
        }
    }
}
