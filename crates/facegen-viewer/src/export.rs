//! The viewer's export button: the current mix as the same files `facegen export` writes,
//! through facegen-core's dispatch, atomically: the model's mesh ([`facegen_core::export::write`]:
//! obj frames, npy, glb or gltf by the file's extension) or, with a rig, the rig's weights
//! ([`facegen_core::export::write_rig`]: Live Link Face csv, json, or the rig animated as glb /
//! gltf), as `facegen export --rig` writes them.

use std::path::Path;

use facegen_core::export::{ExportOptions, Format, RigExportOptions, RigFormat, write_rig};
use facegen_core::{Model, Synthesis};

use crate::rig::ViewerRig;
use crate::{Error, Result};

/// What an export writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// The model's mesh, in this format.
    Mesh(Format),
    /// The rig's weights, in this format.
    Rig(RigFormat),
}

impl Target {
    /// What an export to `path` writes: the rig's weights for `.csv` and `.json` (formats of
    /// the rig's only), and for `.glb` / `.gltf` when `rig_chosen`; the model's mesh otherwise.
    /// `rig_loaded`: whether the viewer has a rig.
    pub fn of(path: &Path, rig_loaded: bool, rig_chosen: bool) -> Result<Self> {
        let rig_format = RigFormat::of_path(path);
        let rig_only = matches!(rig_format, Some(RigFormat::Csv | RigFormat::Json));
        if rig_only && !rig_loaded {
            return Err(Error::Settings(format!(
                "{}: .csv and .json exports are a rig's weights: open the viewer with --rig RIG",
                path.display()
            )));
        }
        if rig_only || (rig_loaded && rig_chosen) {
            return rig_format.map(Self::Rig).ok_or_else(|| {
                Error::Settings(format!(
                    "{}: the rig's weights are written as .csv (Live Link Face), .json, .glb or \
                     .gltf (the rig's mesh animated)",
                    path.display()
                ))
            });
        }
        Ok(Self::Mesh(Format::of_path(path)))
    }

    /// What the file will hold, for the panel (`shapes`: the rig's shape count).
    #[must_use]
    pub fn describe(self, shapes: usize) -> String {
        match self {
            Self::Mesh(Format::ObjFrames) => "the model's mesh: a folder of obj frames".into(),
            Self::Mesh(Format::Npy) => "the model's mesh: one npy array of all frames".into(),
            Self::Mesh(f) => format!("the model's mesh as morph targets ({})", f.name()),
            Self::Rig(RigFormat::Csv) => {
                format!(
                    "Live Link Face csv: the 52 ARKit columns made of the rig's {shapes} shapes"
                )
            }
            Self::Rig(RigFormat::Json) => {
                format!("json: the weights of the rig's {shapes} shapes, head pose, residual")
            }
            Self::Rig(f @ (RigFormat::Glb | RigFormat::Gltf)) => format!(
                "the rig's mesh with its {shapes} shapes animated ({})",
                if f == RigFormat::Glb { "glb" } else { "gltf" }
            ),
        }
    }
}

/// Synthesizes `request` and writes it to `path` in the format its extension implies
/// ([`facegen_core::export::Format::of_path`]); returns a one-line summary.
pub fn export(model: &Model, request: &Synthesis, path: &Path) -> Result<String> {
    let options = ExportOptions {
        fps: model.default_fps(&request.from),
        ..ExportOptions::default()
    };
    Ok(facegen_core::export::write(path, model, request, &options)?.to_string())
}

/// Fits `rig` to the synthesis of `request` and writes its weights to `path` in the rig format
/// its extension names, at the mix's frame rate, glTF with normal deltas (as `facegen export
/// --rig` does by default); returns the summary.
pub fn export_rig(
    model: &Model,
    request: &Synthesis,
    rig: &ViewerRig,
    path: &Path,
) -> Result<String> {
    let options = RigExportOptions {
        format: None,
        fps: model.default_fps(&request.from),
        normals: true,
    };
    Ok(write_rig(path, model, request, &rig.driver, &rig.arkit, &options)?.to_string())
}

/// Writes what [`Target::of`] says for `path`: the mesh, or the rig's weights.
pub fn export_to(
    model: &Model,
    request: &Synthesis,
    rig: Option<&ViewerRig>,
    rig_chosen: bool,
    path: &Path,
) -> Result<String> {
    match (Target::of(path, rig.is_some(), rig_chosen)?, rig) {
        (Target::Rig(_), Some(rig)) => export_rig(model, request, rig, path),
        _ => export(model, request, path),
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use facegen_core::{Mix, TrainConfig};
    use facegen_demo::{DemoConfig, demo_dataset};

    use super::*;
    use crate::animation::Animation;

    #[test]
    fn export_writes_what_facegen_export_writes() {
        let model = Arc::new(
            facegen_core::train(
                &demo_dataset(&DemoConfig::default()),
                &TrainConfig::default(),
            )
            .unwrap(),
        );
        let from = Mix::cell(&model, 0, 0);
        let to = Mix {
            expression: vec![0.0, 0.0, 1.0],
            ..from.clone()
        };
        let animation = Animation::new(Arc::clone(&model), from, Some(to));
        let request = animation.synthesis(true);
        let dir = tempfile::tempdir().unwrap();

        let folder = dir.path().join("transition");
        let summary = export(&model, &request, &folder).unwrap();
        assert!(summary.contains("obj frames"), "{summary}");
        let (topology, frames) = facegen_core::read::read_sequence(&folder).unwrap();
        let expected = model.synthesize(&request).unwrap();
        assert_eq!(
            (frames.count, &topology),
            (animation.frames(), model.topology())
        );
        // obj keeps 6 decimals.
        let worst = frames
            .positions
            .iter()
            .zip(&expected.positions)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max);
        assert!(
            worst < 1e-5,
            "obj frames differ from the synthesis by {worst}"
        );

        let npy = dir.path().join("transition.npy");
        assert!(export(&model, &request, &npy).unwrap().contains("npy"));
        let neutral = &animation.coefficients().face.neutral[..3 * model.vertex_count()];
        facegen_core::export::write_topology_obj(
            &dir.path().join("topology.obj"),
            model.topology(),
            neutral,
        )
        .unwrap();
        let (_, read) = facegen_core::read::read_sequence(&npy).unwrap();
        assert_eq!(read, expected, "npy holds the synthesis exactly");

        // glTF from the same dispatch as `facegen export`: the exact morph-target form.
        let glb = dir.path().join("transition.glb");
        let summary = export(&model, &request, &glb).unwrap();
        assert!(summary.contains("morph targets (glb"), "{summary}");
        let (document, _, _) = gltf::import(&glb).unwrap();
        assert_eq!(document.meshes().count(), 1);

        // A folder that cannot be created: an error naming it, nothing left behind.
        let e = export(&model, &request, &dir.path().join("no/such/dir.npy"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("dir.npy"), "{e}");
    }

    #[test]
    fn csv_and_json_are_rig_exports_and_glb_is_the_rig_when_chosen() {
        let p = Path::new;
        let cases = [
            // (path, rig loaded, rig chosen, target)
            ("out", false, false, Some(Target::Mesh(Format::ObjFrames))),
            ("out.npy", true, false, Some(Target::Mesh(Format::Npy))),
            ("out.glb", true, false, Some(Target::Mesh(Format::Glb))),
            ("out.glb", false, true, Some(Target::Mesh(Format::Glb))),
            ("out.glb", true, true, Some(Target::Rig(RigFormat::Glb))),
            ("out.GLTF", true, true, Some(Target::Rig(RigFormat::Gltf))),
            ("out.csv", true, false, Some(Target::Rig(RigFormat::Csv))),
            ("out.json", true, true, Some(Target::Rig(RigFormat::Json))),
            ("out.csv", false, false, None),
            ("out.json", false, true, None),
            ("out.npy", true, true, None),
            ("folder", true, true, None),
        ];
        for (path, loaded, chosen, expected) in cases {
            let got = Target::of(p(path), loaded, chosen);
            match (expected, got) {
                (Some(e), Ok(g)) => assert_eq!(g, e, "{path} {loaded} {chosen}"),
                (None, Err(e)) => {
                    let e = e.to_string();
                    assert!(
                        e.contains(path) && (e.contains("--rig") || e.contains(".csv")),
                        "{path}: {e}"
                    );
                }
                (e, g) => panic!("{path} {loaded} {chosen}: expected {e:?}, got {g:?}"),
            }
        }
    }
}
