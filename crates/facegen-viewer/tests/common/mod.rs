//! Shared by the GPU tests: an adapter (or a loud skip, a failure under `FACEGEN_REQUIRE_ALL`)
//! and the demo model.

use std::sync::Arc;

use facegen_core::Model;
use facegen_viewer::gpu::context::GpuContext;

/// A headless device, or `None` after [`facegen_testing::skip`] (which fails the test under
/// `FACEGEN_REQUIRE_ALL`, as in CI).
#[allow(dead_code)] // not every test binary uses every helper
pub fn gpu() -> Option<GpuContext> {
    let ctx = facegen_testing::needs(
        GpuContext::headless()
            .map_err(|e| format!("no GPU adapter (install mesa-vulkan-drivers): {e}")),
    )?;
    eprintln!("GPU adapter: {}", ctx.adapter_summary());
    Some(ctx)
}

/// A headless device whose limits `adjust` changes (a smaller GPU), or `None` after a skip as
/// [`gpu`].
#[allow(dead_code)] // not every test binary uses every helper
pub fn gpu_with_limits(adjust: impl FnOnce(&mut wgpu::Limits)) -> Option<GpuContext> {
    facegen_testing::needs(
        GpuContext::headless_with_limits(adjust)
            .map_err(|e| format!("no GPU adapter (install mesa-vulkan-drivers): {e}")),
    )
}

/// The model trained on the built-in demo data (3 persons x 3 smiles, 2,278 vertices), trained
/// once per test binary ([`facegen_demo::trained`]).
#[allow(dead_code)] // not every test binary uses every helper
pub fn demo_model() -> Arc<Model> {
    Arc::new(facegen_demo::trained().clone())
}

/// `max |a - b| / max |b|` over all values.
#[allow(dead_code)] // not every test binary uses every helper
pub fn relative_error(a: &[f32], b: &[f32]) -> f64 {
    assert_eq!(a.len(), b.len());
    let diff = a
        .iter()
        .zip(b)
        .map(|(x, y)| f64::from((x - y).abs()))
        .fold(0.0, f64::max);
    let scale = b
        .iter()
        .map(|y| f64::from(y.abs()))
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    diff / scale
}

/// A rig on the demo model's mesh: alice's neutral and three shapes, each the apex frame
/// (τ = ½, no head motion) of one of her cells, named as ICT-FaceKit names them (so that the
/// Live Link Face map finds their columns).
#[allow(dead_code)] // not every test binary uses every helper
pub fn demo_rig(model: &Model) -> facegen_viewer::ViewerRig {
    use facegen_core::Mix;
    use facegen_core::rig::arkit::ArkitMap;
    use facegen_core::rig::{Rig, RigDriver, RigOptions};

    let shapes = [
        ("mouthSmile_L", "soft_affection"),
        ("browInnerUp_L", "coy_flirtation"),
        ("jawOpen", "devious_smirk"),
    ];
    let v3 = 3 * model.vertex_count();
    let neutral = model.face(&Mix::cell(model, 0, 0)).neutral[..v3].to_vec();
    let mut deltas = Vec::new();
    for (_, expression) in shapes {
        let e = model
            .expressions()
            .iter()
            .position(|x| x == expression)
            .unwrap();
        let face = model.face(&Mix::cell(model, 0, e));
        let mut apex = vec![0.0; v3];
        face.positions_into(0.5, &mut apex);
        deltas.extend(apex.iter().zip(&face.neutral[..v3]).map(|(a, n)| a - n));
    }
    let rig = Rig {
        source: "demo-rig".into(),
        names: shapes.iter().map(|(n, _)| (*n).to_owned()).collect(),
        neutral,
        deltas,
        topology: model.topology().clone(),
    };
    let arkit = ArkitMap::new(&rig.names, &std::collections::BTreeMap::new()).unwrap();
    let driver = RigDriver::new(rig, model, RigOptions::default()).unwrap();
    facegen_viewer::ViewerRig::new(driver, arkit)
}

/// Fraction of an image's pixels that are not the background.
#[allow(dead_code)] // not every test binary uses every helper
pub fn coverage(image: &image::RgbaImage) -> f64 {
    let bg = facegen_viewer::scene::BACKGROUND.map(|c| (c * 255.0).round() as i32);
    let face = image
        .pixels()
        .filter(|p| (0..3).any(|i| (i32::from(p.0[i]) - bg[i]).abs() > 3))
        .count();
    face as f64 / f64::from(image.width() * image.height())
}

/// Fraction of pixels where a channel differs by more than 8 of 255.
#[allow(dead_code)] // not every test binary uses every helper
pub fn difference(a: &image::RgbaImage, b: &image::RgbaImage) -> f64 {
    let changed = a
        .pixels()
        .zip(b.pixels())
        .filter(|(p, q)| p.0.iter().zip(q.0).any(|(u, v)| u.abs_diff(v) > 8))
        .count();
    changed as f64 / f64::from(a.width() * a.height())
}
