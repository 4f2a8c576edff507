//! Layer (b) of the GPU tests: the compute passes give what the CPU synthesis gives, within
//! 1e-4 relative, for several mixes and phases, for transitions, and for the alternative GPU
//! contraction (which lives with the benchmark, `benches/contract/`). Needs an adapter
//! (lavapipe will do); says SKIPPED without one.

mod common;
#[path = "../benches/contract/mod.rs"]
mod contract;

use std::sync::Arc;

use common::{demo_model, gpu, relative_error};
use contract::GpuContraction;
use facegen_core::{Mix, Model};
use facegen_viewer::animation::Animation;
use facegen_viewer::gpu::context::GpuContext;
use facegen_viewer::gpu::renderer::FaceRenderer;

const TOLERANCE: f64 = 1e-4;

/// Runs the compute passes for `animation` at `tau`; returns positions (canonical), the head
/// pose applied on the CPU (world), displacements and normals.
fn gpu_frame(
    ctx: &GpuContext,
    renderer: &mut FaceRenderer,
    animation: &Animation,
    tau: f64,
) -> (Vec<f32>, Vec<f32>, Vec<f32>, Vec<f32>) {
    renderer
        .upload(&ctx.device, &ctx.queue, animation.coefficients())
        .unwrap();
    let inputs = animation.frame(tau, true);
    let mut encoder = ctx
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
    renderer
        .encode_compute(&ctx.queue, &mut encoder, &inputs.weights)
        .unwrap();
    ctx.queue.submit([encoder.finish()]);
    let (deformed, normals) = renderer.read_vertices(&ctx.device, &ctx.queue).unwrap();
    let canonical: Vec<f32> = deformed.iter().flat_map(|v| [v[0], v[1], v[2]]).collect();
    let mut world = canonical.clone();
    inputs.pose.apply(&mut world);
    let displacement = deformed.iter().map(|v| v[3]).collect();
    let normals = normals.iter().flat_map(|n| [n[0], n[1], n[2]]).collect();
    (canonical, world, displacement, normals)
}

fn mixes(model: &Model) -> Vec<(&'static str, Mix)> {
    let named = |s: &[(&str, f32)], e: &[(&str, f32)], g: Option<&[(&str, f32)]>| {
        let own = |w: &[(&str, f32)]| {
            w.iter()
                .map(|(n, x)| ((*n).to_owned(), *x))
                .collect::<Vec<_>>()
        };
        Mix::from_names(model, &own(s), &own(e), g.map(own).as_deref()).unwrap()
    };
    vec![
        ("alice soft_affection", Mix::cell(model, 0, 0)),
        ("chen coy_flirtation", Mix::cell(model, 2, 1)),
        (
            "bruno 75/25 soft/devious",
            named(
                &[("bruno", 1.0)],
                &[("soft_affection", 0.75), ("devious_smirk", 0.25)],
                None,
            ),
        ),
        (
            "alice+chen, 25/75, bruno's geometry",
            named(
                &[("alice", 0.5), ("chen", 0.5)],
                &[("soft_affection", 0.25), ("devious_smirk", 0.75)],
                Some(&[("bruno", 1.0)]),
            ),
        ),
    ]
}

#[test]
fn compute_matches_cpu_synthesis_for_mixes_and_phases() {
    let Some(ctx) = gpu() else { return };
    let model = demo_model();
    let mut renderer = FaceRenderer::new(&ctx.device, &model, 1).unwrap();
    let topology = model.topology();
    let mut cpu = vec![0.0_f32; 3 * model.vertex_count()];
    let mut cpu_world = cpu.clone();
    let mut cpu_motion = cpu.clone();
    for (name, mix) in mixes(&model) {
        let animation = Animation::new(Arc::clone(&model), mix.clone(), None);
        // The CPU reference: the model specialised to the mix, with the timing `facegen export` uses.
        let mut face = model.face(&mix);
        face.timing = model.request_timing(&animation.synthesis(true));
        for tau in [0.0, 0.13, 0.37, 0.5, 0.81, 1.0] {
            let (canonical, world, displacement, normals) =
                gpu_frame(&ctx, &mut renderer, &animation, tau);
            face.frame_into(tau, false, &mut cpu);
            face.frame_into(tau, true, &mut cpu_world);
            let e = relative_error(&canonical, &cpu);
            assert!(
                e <= TOLERANCE,
                "{name}, tau {tau}: positions off by {e:e} relative"
            );
            let e = relative_error(&world, &cpu_world);
            assert!(
                e <= TOLERANCE,
                "{name}, tau {tau}: world positions off by {e:e} relative"
            );

            // The motion alone, B psi (small next to the face), is right too, and so is its length.
            face.motion_into(tau, &mut cpu_motion);
            let cpu_length: Vec<f32> = cpu_motion
                .chunks_exact(3)
                .map(|m| (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt())
                .collect();
            let largest = cpu_length.iter().copied().fold(0.0_f32, f32::max);
            assert!(largest > 0.0, "{name}, tau {tau}: no motion at all");
            let e = relative_error(&displacement, &cpu_length);
            assert!(
                e <= TOLERANCE,
                "{name}, tau {tau}: displacement off by {e:e} relative"
            );
            // Positions minus the neutral face carry the f32 rounding of ~10 cm coordinates
            // (about 1e-6 cm): compared only where the motion is large enough for 1e-4 to resolve.
            if largest > 0.1 {
                let gpu_motion: Vec<f32> = canonical
                    .iter()
                    .zip(&face.neutral)
                    .map(|(p, n)| p - n)
                    .collect();
                let e = relative_error(&gpu_motion, &cpu_motion);
                assert!(
                    e <= TOLERANCE,
                    "{name}, tau {tau}: motion off by {e:e} relative (largest {largest} cm)"
                );
            }

            let cpu_normals = topology.vertex_normals(&cpu);
            let worst = normals
                .iter()
                .zip(&cpu_normals)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0_f32, f32::max);
            assert!(
                worst <= 1e-3,
                "{name}, tau {tau}: a normal component is off by {worst}"
            );
        }
    }
}

#[test]
fn transitions_and_geometry_morphs_match_cpu_synthesis() {
    let Some(ctx) = gpu() else { return };
    let model = demo_model();
    let mut renderer = FaceRenderer::new(&ctx.device, &model, 1).unwrap();
    let from = Mix::cell(&model, 1, 0);
    let transition = Mix {
        expression: vec![0.0, 0.0, 1.0],
        ..from.clone()
    };
    let morph = Mix {
        expression: vec![0.0, 1.0, 0.0],
        geometry: vec![0.0, 0.0, 1.0],
        ..from.clone()
    };
    for (name, to) in [
        ("transition soft -> devious", transition),
        ("transition + geometry morph to chen", morph),
    ] {
        let animation = Animation::new(Arc::clone(&model), from.clone(), Some(to));
        assert_eq!(
            animation.coefficients().face.blocks,
            2,
            "{name}: one moving part of style and expression is linear in tau: two blocks"
        );
        let cpu = model.synthesize(&animation.synthesis(true)).unwrap();
        let last = cpu.count - 1;
        for t in [0, last / 4, last / 2, 2 * last / 3, last] {
            let tau = t as f64 / last as f64;
            let (_, world, _, _) = gpu_frame(&ctx, &mut renderer, &animation, tau);
            let e = relative_error(&world, cpu.frame(t));
            assert!(
                e <= TOLERANCE,
                "{name}, frame {t} of {}: off by {e:e} relative",
                cpu.count
            );
        }
    }
}

/// Style and expression move together (the quadratic block is exercised on the GPU), geometry
/// follows the style: every frame against the lerped mix evaluated on its own by core.
#[test]
fn compute_matches_a_direct_evaluation_inside_a_style_and_expression_transition() {
    let Some(ctx) = gpu() else { return };
    let model = demo_model();
    let mut renderer = FaceRenderer::new(&ctx.device, &model, 1).unwrap();
    let from = Mix::new(&model, &[1.0, 0.0, 0.0], &[1.0, 0.0, 0.0], &[1.0, 0.0, 0.0]).unwrap();
    let to = Mix::new(&model, &[0.0, 0.3, 0.7], &[0.0, 0.4, 0.6], &[0.0, 0.3, 0.7]).unwrap();
    let animation = Animation::new(Arc::clone(&model), from.clone(), Some(to.clone()));
    assert_eq!(
        animation.coefficients().face.blocks,
        3,
        "style x expression: three blocks"
    );
    let request = animation.synthesis(true);
    let mut direct = vec![0.0_f32; 3 * model.vertex_count()];
    let last = request.frames - 1;
    for t in 0..=last {
        let tau = t as f64 / last as f64;
        let mut face = model.face(&from.lerp(&to, tau as f32));
        face.timing = model.request_timing(&request);
        face.frame_into(tau, true, &mut direct);
        let (_, world, _, _) = gpu_frame(&ctx, &mut renderer, &animation, tau);
        let e = relative_error(&world, &direct);
        assert!(
            e <= TOLERANCE,
            "frame {t} of {}: GPU off the direct evaluation by {e:e} relative",
            request.frames
        );
    }
}

/// The quadratic block on the GPU, at phases between the frames: a transition that moves style
/// and expression together (and geometry) has `B(τ) = B_0 + τ B_1 + τ² B_2`. Canonical positions
/// and displacements `|B ψ|` from the compute pass against core's `Face::positions_into`, of the
/// transition itself and of the mix `from.lerp(to, τ)` specialised on its own, and the motion
/// (positions minus `n(τ)`) against `B ψ`; the `τ²` block moves the motion by 100 to 3,000 times
/// the tolerance, so a GPU that dropped it would fail (in world positions, as the test above
/// compares them, it shows at only 1.4 to 49 times the tolerance: the face is 10 cm, the
/// quadratic part of its motion tenths of a millimetre).
#[test]
fn quadratic_transition_positions_and_displacements_match_core_between_frames() {
    let Some(ctx) = gpu() else { return };
    let model = demo_model();
    let mut renderer = FaceRenderer::new(&ctx.device, &model, 1).unwrap();
    let from = Mix::new(&model, &[0.7, 0.3, 0.0], &[0.0, 1.0, 0.0], &[1.0, 0.0, 0.0]).unwrap();
    let to = Mix::new(&model, &[0.0, 0.2, 0.8], &[0.6, 0.0, 0.4], &[0.0, 1.0, 0.0]).unwrap();
    let animation = Animation::new(Arc::clone(&model), from.clone(), Some(to.clone()));
    let request = animation.synthesis(false);
    // Core's own specialisation of the request (what `facegen export` evaluates).
    let transition = model.face_of(&request);
    assert_eq!(transition.blocks, 3, "style x expression: three blocks");
    assert_eq!(animation.coefficients().face, transition);

    let n3 = 3 * model.vertex_count();
    let k = model.kernel_len();
    // The same transition without its τ² block: what a GPU ignoring it would show.
    let mut linear = transition.clone();
    linear.blocks = 2;
    linear.motion.truncate(2 * k * n3);
    linear.neutral.truncate(2 * n3);
    linear.head.truncate(2 * k * 7);

    let mut core = vec![0.0_f32; n3];
    let mut lerped = vec![0.0_f32; n3];
    let mut without_square = vec![0.0_f32; n3];
    let mut motion = vec![0.0_f32; n3];
    let mut worst = [0.0_f64; 4];
    for tau in [0.11, 0.29, 0.46, 0.63, 0.87] {
        let (canonical, _, displacement, _) = gpu_frame(&ctx, &mut renderer, &animation, tau);
        transition.positions_into(tau, &mut core);
        let e = relative_error(&canonical, &core);
        assert!(
            e <= TOLERANCE,
            "tau {tau}: positions off the transition's by {e:e} relative"
        );
        worst[0] = worst[0].max(e);

        let mut face = model.face(&from.lerp(&to, tau as f32));
        face.timing = model.request_timing(&request);
        face.positions_into(tau, &mut lerped);
        let e = relative_error(&canonical, &lerped);
        assert!(
            e <= TOLERANCE,
            "tau {tau}: positions off the lerped mix's by {e:e} relative"
        );
        worst[1] = worst[1].max(e);

        // |B(s(τ), e(τ)) ψ(x(u(τ)))| of the lerped mix, vertex by vertex.
        face.motion_into(tau, &mut motion);
        let length: Vec<f32> = motion
            .chunks_exact(3)
            .map(|m| (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt())
            .collect();
        let e = relative_error(&displacement, &length);
        assert!(
            e <= TOLERANCE,
            "tau {tau}: displacements off by {e:e} relative"
        );
        worst[2] = worst[2].max(e);

        // The motion alone, positions minus the neutral face n(τ) (the f32 rounding of ~10 cm
        // coordinates, about 1e-6 cm, is far below 1e-4 of the motion here).
        let gpu_motion: Vec<f32> = canonical
            .iter()
            .zip(&face.neutral)
            .map(|(p, n)| p - n)
            .collect();
        let e_motion = relative_error(&gpu_motion, &motion);
        assert!(
            e_motion <= TOLERANCE,
            "tau {tau}: motion off by {e_motion:e} relative"
        );
        worst[3] = worst[3].max(e_motion);

        linear.positions_into(tau, &mut without_square);
        let square_motion: Vec<f32> = without_square
            .iter()
            .zip(&face.neutral)
            .map(|(p, n)| p - n)
            .collect();
        let dropped = relative_error(&square_motion, &motion);
        assert!(
            dropped > 10.0 * TOLERANCE,
            "tau {tau}: without the τ² block the motion is off by only {dropped:e}: the test could not see it dropped"
        );
        eprintln!(
            "tau {tau}: GPU vs transition {:.1e}, vs lerped mix {:.1e}, displacement {:.1e}, \
             motion {e_motion:.1e}; without the τ² block the motion is off by {dropped:.1e}, positions by {:.1e}",
            relative_error(&canonical, &core),
            relative_error(&canonical, &lerped),
            relative_error(&displacement, &length),
            relative_error(&without_square, &core),
        );
    }
    eprintln!(
        "worst (relative): positions vs transition {:.1e}, vs lerped mix {:.1e}, displacements {:.1e}, motion {:.1e}",
        worst[0], worst[1], worst[2], worst[3]
    );
}

#[test]
fn gpu_contraction_matches_cpu_coefficients() {
    let Some(ctx) = gpu() else { return };
    let model = demo_model();
    let contraction = GpuContraction::new(&ctx.device, &model).unwrap();
    for (name, mix) in mixes(&model) {
        contraction
            .run(&ctx.device, &ctx.queue, &model, &mix)
            .unwrap();
        let gpu = contraction.read(&ctx.device, &ctx.queue).unwrap();
        let e = relative_error(&gpu, &model.face(&mix).motion);
        assert!(
            e <= TOLERANCE,
            "{name}: contracted coefficients off by {e:e} relative"
        );
    }
}
