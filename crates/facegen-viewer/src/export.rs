//! The viewer's export button: the current mix as the same files `facegen export` writes
//! (through facegen-core's writers, atomically).

use std::path::Path;

use facegen_core::{Model, Synthesis};

use crate::Result;

/// Output format, as `facegen export --format`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExportFormat {
    /// A folder of `frame_0000.obj, ...`.
    Obj,
    /// One float32 array (frames, vertices, 3).
    Npy,
}

impl ExportFormat {
    /// Npy for a `.npy` path, obj frames otherwise (as `facegen export`).
    #[must_use]
    pub fn for_path(path: &Path) -> Self {
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("npy") => Self::Npy,
            _ => Self::Obj,
        }
    }
}

/// Synthesizes `request` and writes it to `path`; returns a one-line summary.
pub fn export(model: &Model, request: &Synthesis, path: &Path) -> Result<String> {
    let frames = model.synthesize(request)?;
    let format = ExportFormat::for_path(path);
    match format {
        ExportFormat::Obj => {
            facegen_core::export::write_obj_frames(path, model.topology(), &frames)
        }
        ExportFormat::Npy => facegen_core::export::write_npy(path, &frames),
    }?;
    let what = if format == ExportFormat::Obj {
        "obj frames"
    } else {
        "npy"
    };
    Ok(format!(
        "wrote {} frames of {} vertices ({what}) to {}",
        frames.count,
        frames.vertex_count,
        path.display()
    ))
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
        let neutral = &animation.coefficients().neutral[..3 * model.vertex_count()];
        facegen_core::export::write_topology_obj(
            &dir.path().join("topology.obj"),
            model.topology(),
            neutral,
        )
        .unwrap();
        let (_, read) = facegen_core::read::read_sequence(&npy).unwrap();
        assert_eq!(read, expected, "npy holds the synthesis exactly");

        // A folder that cannot be created: an error naming it, nothing left behind.
        let e = export(&model, &request, &dir.path().join("no/such/dir.npy"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("dir.npy"), "{e}");
    }
}
