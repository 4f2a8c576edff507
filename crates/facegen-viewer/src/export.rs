//! The viewer's export button: the current mix as the same files `facegen export` writes,
//! through facegen-core's one format dispatch ([`facegen_core::export::write`], atomically):
//! obj frames, npy, glb or gltf by the file's extension.

use std::path::Path;

use facegen_core::export::ExportOptions;
use facegen_core::{Model, Synthesis};

use crate::Result;

/// Synthesizes `request` and writes it to `path` in the format its extension implies
/// ([`facegen_core::export::Format::of_path`]); returns a one-line summary.
pub fn export(model: &Model, request: &Synthesis, path: &Path) -> Result<String> {
    let options = ExportOptions {
        fps: model.default_fps(&request.from),
        ..ExportOptions::default()
    };
    Ok(facegen_core::export::write(path, model, request, &options)?.to_string())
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
}
