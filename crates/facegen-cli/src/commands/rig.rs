//! `--rig` (`export` and `view`): the rig read, placed on the model and mapped to ARKit's
//! columns, with the placement printed.

use std::path::Path;

use anyhow::{Context, Result};
use facegen_core::rig::arkit::{ArkitMap, read_user_map};
use facegen_core::rig::{Rig, RigDriver, RigOptions};
use facegen_core::{Model, Units};

use crate::cli::RigArgs;

/// Reads the rig at `path` (`args.path`), places it on `model` and makes its ARKit map (the
/// default one, or `--rig-map`'s); prints where it was placed. A rig that cannot be read, or
/// is not on the model's mesh, is an error naming the file.
pub fn load(path: &Path, args: &RigArgs, model: &Model) -> Result<(RigDriver, ArkitMap)> {
    let rig = Rig::read(path).with_context(|| format!("cannot read the rig {}", path.display()))?;
    let options = RigOptions {
        smoothing: args.smoothing,
        sparsity: args.sparsity,
    };
    let driver = RigDriver::new(rig, model, options)?;
    let user = match &args.map {
        Some(map) => read_user_map(map)?,
        None => std::collections::BTreeMap::default(),
    };
    let arkit = ArkitMap::new(&driver.rig.names, &user)?;
    let p = &driver.placement;
    println!(
        "rig {}: {} shapes; placed on the model's mean neutral with scale {} (size ratio {:.3}), rotation {:.2} degrees, residual {} RMS",
        path.display(),
        driver.shape_count(),
        p.scale,
        p.size_ratio,
        p.rigid.rotation.angle().to_degrees(),
        distance(model, p.residual_rms)
    );
    Ok((driver, arkit))
}

/// A distance (model units) in millimetres where the model knows its units.
fn distance(model: &Model, x: f64) -> String {
    match model.units() {
        Some(u) => format!("{:.3} mm", x * u.factor_to(Units::Millimetres)),
        None => format!("{x:.5} (data units)"),
    }
}
