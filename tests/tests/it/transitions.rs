//! Transitions that move style, expression and geometry together, checked at every frame against
//! a direct evaluation: the mix `from.lerp(to, τ)` specialised on its own (`Model::face`) and
//! evaluated at `τ`. The CPU synthesis and the glTF morph animation both take the transition's
//! polynomial form from core's `Face`; this is the check that the form is exact in the interior,
//! where the quadratic term (style x expression) lives. The GPU side of the same check is in
//! `crates/facegen-viewer/tests/gpu_compute.rs`. Centimetres (the demo rig's unit).

use facegen_core::export::MorphAnimation;
use facegen_core::mesh::vertex_errors;
use facegen_core::{Mix, Model, Synthesis};

/// Style and expression both move (so `B` is quadratic in `τ`), the geometry follows the style.
fn quadratic_transition(model: &Model, frames: usize) -> Synthesis {
    let from = Mix::new(model, &[1.0, 0.0, 0.0], &[1.0, 0.0, 0.0], &[1.0, 0.0, 0.0]).unwrap();
    let to = Mix::new(model, &[0.0, 0.3, 0.7], &[0.0, 0.4, 0.6], &[0.0, 0.3, 0.7]).unwrap();
    Synthesis {
        from,
        to: Some(to),
        frames,
        timing: None,
        head_motion: true,
    }
}

/// Frame `t` evaluated directly: the lerped mix on its own, with the transition's timing.
fn direct_frame(model: &Model, request: &Synthesis, t: usize) -> Vec<f32> {
    let tau = t as f64 / (request.frames - 1) as f64;
    let to = request.to.as_ref().unwrap();
    let mut face = model.face(&request.from.lerp(to, tau as f32));
    face.timing = model.request_timing(request);
    let mut out = vec![0.0_f32; 3 * model.vertex_count()];
    face.frame_into(tau, request.head_motion, &mut out);
    out
}

#[test]
fn interior_frames_of_a_style_and_expression_transition_match_a_direct_evaluation() {
    let model = facegen_demo::trained();
    let frames = 25;
    let request = quadratic_transition(model, frames);
    assert_eq!(
        model.face_of(&request).blocks,
        3,
        "style x expression is quadratic in tau"
    );

    let cpu = model.synthesize(&request).unwrap();
    let morph = MorphAnimation::new(model, &request, 30.0).unwrap();
    // Every kernel term but the constant one varies, so each gets a target per power of tau.
    let varying = model.kernel_len() - 1;
    assert_eq!(varying, 28, "24 centres, cos, sin and the two drift terms");
    assert_eq!(
        morph.targets.len(),
        3 * varying + 2,
        "3 powers x {varying} kernel terms + 2 offsets"
    );
    let n = 3 * model.vertex_count();
    let (first, last) = (
        direct_frame(model, &request, 0),
        direct_frame(model, &request, frames - 1),
    );
    let mut gltf = vec![0.0_f32; n];
    let (mut worst_cpu, mut worst_gltf, mut widest_bend) = (0.0_f64, 0.0_f64, 0.0_f64);
    for t in 0..frames {
        let direct = direct_frame(model, &request, t);
        worst_cpu = worst_cpu.max(vertex_errors(cpu.frame(t), &direct).1);
        morph.frame_into(t, &mut gltf);
        worst_gltf = worst_gltf.max(vertex_errors(&gltf, &direct).1);
        // How far the direct frame is from the straight line between the end frames: what a
        // transition that only blended the ends would get wrong.
        let lambda = t as f32 / (frames - 1) as f32;
        let line: Vec<f32> = first
            .iter()
            .zip(&last)
            .map(|(a, b)| (1.0 - lambda) * a + lambda * b)
            .collect();
        widest_bend = widest_bend.max(vertex_errors(&line, &direct).1);
    }
    eprintln!(
        "transition (style + expression + geometry), {frames} frames: CPU off the direct \
         evaluation by at most {worst_cpu:.2e} cm, glTF by {worst_gltf:.2e} cm; the direct \
         frames leave the straight line between the ends by up to {widest_bend:.3} cm"
    );
    assert!(worst_cpu < 5e-5, "CPU synthesis off by {worst_cpu} cm");
    assert!(
        worst_gltf < 5e-5,
        "glTF morph animation off by {worst_gltf} cm"
    );
    assert!(
        widest_bend > 1e-2,
        "the interior frames are a straight blend of the ends ({widest_bend} cm): the test \
         would not see a wrong interior"
    );
}
