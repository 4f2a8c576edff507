//! Shared by the GPU tests: an adapter (or a loud skip, a failure under `FACEGEN_REQUIRE_ALL`)
//! and the demo model.

use std::sync::Arc;

use facegen_core::Model;
use facegen_viewer::gpu::context::GpuContext;

/// A headless device, or `None` after [`facegen_testing::skip`] (which fails the test under
/// `FACEGEN_REQUIRE_ALL`, as in CI).
pub fn gpu() -> Option<GpuContext> {
    let ctx = facegen_testing::needs(
        GpuContext::headless()
            .map_err(|e| format!("no GPU adapter (install mesa-vulkan-drivers): {e}")),
    )?;
    eprintln!("GPU adapter: {}", ctx.adapter_summary());
    Some(ctx)
}

/// The model trained on the built-in demo data (3 persons x 3 smiles, 2,278 vertices), trained
/// once per test binary ([`facegen_demo::trained`]).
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
