//! `dataset.toml`: an optional manifest at a dataset's root that names the sequences explicitly.
//!
//! ```toml
//! fps = 30                    # optional: frame rate of every sequence (frames per second)
//! topology = "topology.obj"   # optional: faces file (.obj or .ply), relative to the root
//!                             #   (default: <root>/topology.obj or topology.ply where it exists)
//!
//! [[sequence]]
//! person = "alice"
//! expression = "smile"
//! path = "alice/smile"        # a folder of obj or PLY frames, an .npy or a .glb/.gltf file, relative to the root
//! fps = 60                    # optional: overrides the top-level fps for this sequence
//!                             #   (a glTF animation is then sampled at this rate)
//! ```
//!
//! When it exists it is the whole dataset: exactly its sequences are read, in its order, and the
//! rest of the tree is not looked at. Unknown keys, duplicate (person, expression) pairs, empty
//! labels, a non-positive fps and a missing path are errors. Without a manifest, `fps` is `None`
//! (except for a glTF file with evenly spaced keyframes: their rate).
//!
//! This module reads and checks the manifest itself; what each path holds is read by the
//! format that its extension names, as for a walked folder.

use std::fs;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::{Error, Result};

/// Name of the optional manifest at a dataset's root.
pub const MANIFEST_FILE: &str = "dataset.toml";

/// `dataset.toml` as written (format in the module docs).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ManifestFile {
    fps: Option<f32>,
    topology: Option<PathBuf>,
    #[serde(rename = "sequence", default)]
    sequences: Vec<ManifestSequence>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ManifestSequence {
    person: String,
    expression: String,
    path: PathBuf,
    fps: Option<f32>,
}

/// A checked manifest: paths resolved against the root, fps resolved per sequence.
#[derive(Debug)]
pub(super) struct Manifest {
    pub sequences: Vec<SequenceEntry>,
    /// The topology file the manifest names (it exists); `None` when it names none.
    pub topology: Option<PathBuf>,
}

/// One `[[sequence]]` table.
#[derive(Debug)]
pub(super) struct SequenceEntry {
    pub person: String,
    pub expression: String,
    /// The root joined with the path (it exists).
    pub path: PathBuf,
    pub is_dir: bool,
    /// Its own fps, or else the top-level one.
    pub fps: Option<f32>,
    /// `sequence 2 (alice/smile): `, how messages about it begin.
    pub what: String,
}

/// Reads and checks the manifest at `manifest_path` of the dataset at `root`; every message
/// names the manifest.
pub(super) fn read_manifest(root: &Path, manifest_path: &Path) -> Result<Manifest> {
    let text = fs::read_to_string(manifest_path).map_err(|e| Error::io(manifest_path, e))?;
    let manifest: ManifestFile =
        toml::from_str(&text).map_err(|e| Error::format(manifest_path, e.to_string()))?;
    let bad = |message: String| Error::format(manifest_path, message);
    let check_fps = |fps: Option<f32>, what: &str| match fps {
        Some(f) if !(f.is_finite() && f > 0.0) => Err(bad(format!(
            "{what}fps must be a positive number, found {f}"
        ))),
        _ => Ok(()),
    };
    check_fps(manifest.fps, "")?;
    if manifest.sequences.is_empty() {
        return Err(bad("no [[sequence]] tables".to_owned()));
    }

    let mut sequences: Vec<SequenceEntry> = Vec::with_capacity(manifest.sequences.len());
    for (i, seq) in manifest.sequences.into_iter().enumerate() {
        let what = format!("sequence {} ({}/{}): ", i + 1, seq.person, seq.expression);
        if seq.person.trim().is_empty() || seq.expression.trim().is_empty() {
            return Err(bad(format!(
                "{what}person and expression must not be empty"
            )));
        }
        check_fps(seq.fps, &what)?;
        if sequences
            .iter()
            .any(|p| p.person == seq.person && p.expression == seq.expression)
        {
            return Err(bad(format!(
                "{what}a second sequence of this person and expression"
            )));
        }
        let path = root.join(&seq.path);
        let meta = fs::metadata(&path)
            .map_err(|e| bad(format!("{what}cannot read {}: {e}", path.display())))?;
        sequences.push(SequenceEntry {
            person: seq.person,
            expression: seq.expression,
            path,
            is_dir: meta.is_dir(),
            fps: seq.fps.or(manifest.fps),
            what,
        });
    }

    let topology = match manifest.topology {
        Some(t) => {
            let path = root.join(t);
            if !path.is_file() {
                return Err(bad(format!(
                    "topology file {} does not exist",
                    path.display()
                )));
            }
            Some(path)
        }
        None => None,
    };
    Ok(Manifest {
        sequences,
        topology,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::read::fixtures::{err_text, obj_folder, write};
    use crate::read::read_dataset;

    #[test]
    fn manifest_labels_fps_and_order() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        obj_folder(&root.join("raw/take1"), 3, 4);
        obj_folder(&root.join("raw/take2"), 4, 4);
        write(
            &root.join("faces.obj"),
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n",
        );
        // Data the manifest does not name is not looked at.
        write(&root.join("raw/notes.txt"), "take 2 was better");
        write(
            &root.join(MANIFEST_FILE),
            r#"
fps = 30
topology = "faces.obj"

[[sequence]]
person = "zoe"
expression = "smile"
path = "raw/take2"
fps = 60

[[sequence]]
person = "adam"
expression = "smile"
path = "raw/take1"
"#,
        );
        let data = read_dataset(root).unwrap();
        assert_eq!(data.persons(), ["zoe", "adam"]);
        assert_eq!(data.sequences[0].fps, Some(60.0));
        assert_eq!(data.sequences[1].fps, Some(30.0));
        assert_eq!(data.sequences[0].frames.count, 4);
        assert_eq!(data.sequences[0].source, root.join("raw/take2"));
        assert_eq!(data.topology.faces, vec![vec![0, 1, 2], vec![0, 2, 3]]);
    }

    #[test]
    fn manifest_errors() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        obj_folder(&root.join("A/smile"), 3, 4);
        let manifest = |text: &str| {
            write(&root.join(MANIFEST_FILE), text);
            err_text(read_dataset(root))
        };
        let e = manifest(
            "[[sequence]]\nperson = \"A\"\nexpression = \"s\"\npath = \"A/smile\"\ncolour = 1\n",
        );
        assert!(e.contains(MANIFEST_FILE) && e.contains("colour"), "{e}");
        let e = manifest("frames_per_second = 30\n");
        assert!(e.contains("frames_per_second"), "{e}");
        let e = manifest(
            "fps = -1\n[[sequence]]\nperson = \"A\"\nexpression = \"s\"\npath = \"A/smile\"\n",
        );
        assert!(e.contains("positive"), "{e}");
        let e = manifest("[[sequence]]\nperson = \"A\"\nexpression = \"s\"\npath = \"A/gone\"\n");
        assert!(e.contains("gone"), "{e}");
        let twice = "[[sequence]]\nperson = \"A\"\nexpression = \"s\"\npath = \"A/smile\"\n";
        let e = manifest(&format!("{twice}{twice}"));
        assert!(e.contains("second sequence"), "{e}");
    }
}
