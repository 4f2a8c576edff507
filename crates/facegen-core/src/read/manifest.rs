//! `dataset.toml`: an optional manifest at a dataset's root. It sets the data's units and frame
//! rates, and may name the sequences explicitly.
//!
//! ```toml
//! units = "m"                 # optional: "m", "cm" or "mm", what one unit of the positions is
//!                             #   (never rescaled on reading; the model records it)
//! fps = 30                    # optional: frame rate of every sequence (frames per second)
//! topology = "topology.obj"   # optional: faces file (.obj or .ply), relative to the root
//!                             #   (default: <root>/topology.obj or topology.ply where it exists)
//!
//! animation = "KeyAction"     # optional: the glTF animation(s) to read, a name or a list
//!                             #   (default: all; see crate::read::gltf)
//! weld = false                # optional: keep a glTF file's split vertices (default: weld)
//!
//! [person.alice]              # optional: settings of one person's sequences
//! fps = 60                    #   overrides the top-level fps for this person
//! animation = "smile"         #   and the top-level animation
//!
//! [[sequence]]                # optional: when given, exactly these sequences are read
//! person = "alice"
//! expression = "smile"
//! path = "alice/smile"        # a folder of obj or PLY frames, an .npy or a .glb/.gltf file, relative to the root
//! fps = 60                    # optional: overrides the person's and the top-level fps
//!                             #   (a glTF animation is then sampled at this rate)
//! animation = ["face", "head"] # optional: overrides the person's and the top-level animation
//! ```
//!
//! The manifest's `animation` (the sequence's, else its person's, else the top-level one) wins
//! over `facegen train --animation`; `weld = false` and `--no-weld` each turn welding off.
//!
//! With `[[sequence]]` tables the manifest is the whole dataset: exactly its sequences are read,
//! in its order, and the rest of the tree is not looked at. Without any, the folder is walked as
//! it would be without a manifest (see [`crate::read`]) and the manifest's settings apply to what
//! is found: `fps = 60` alone gives every sequence of the tree 60 fps, a `[person.D]` table gives
//! D's sequences theirs. A sequence's fps is the first of: its `[[sequence]]` fps, its person's
//! fps, the top-level fps, the rate of a glTF file with evenly spaced keyframes; else `None`.
//!
//! Unknown keys, duplicate (person, expression) pairs, empty labels, a non-positive fps, units
//! other than `m`, `cm`, `mm`, a `[person.X]` table for a person the dataset does not have and a
//! missing path are errors that name the manifest.
//!
//! This module reads and checks the manifest itself; what each path holds is read by the
//! format that its extension names, as for a walked folder.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::dataset::Units;
use crate::error::{Error, Result};

use super::gltf::GltfOptions;

/// Name of the optional manifest at a dataset's root.
pub const MANIFEST_FILE: &str = "dataset.toml";

/// `dataset.toml` as written (format in the module docs).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ManifestFile {
    units: Option<String>,
    fps: Option<f32>,
    topology: Option<PathBuf>,
    animation: Option<Names>,
    weld: Option<bool>,
    #[serde(default)]
    person: BTreeMap<String, PersonSettings>,
    #[serde(rename = "sequence")]
    sequences: Option<Vec<ManifestSequence>>,
}

/// A `[person.NAME]` table.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PersonSettings {
    fps: Option<f32>,
    animation: Option<Names>,
}

/// One animation name or a list of them.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum Names {
    One(String),
    Many(Vec<String>),
}

impl Names {
    fn into_vec(self) -> Vec<String> {
        match self {
            Names::One(n) => vec![n],
            Names::Many(n) => n,
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ManifestSequence {
    person: String,
    expression: String,
    path: PathBuf,
    fps: Option<f32>,
    animation: Option<Names>,
}

/// A checked manifest: paths resolved against the root, fps resolved per sequence.
#[derive(Debug)]
pub(super) struct Manifest {
    /// The `[[sequence]]` tables; `None`: walk the tree and apply [`Manifest::fps_of`].
    pub sequences: Option<Vec<SequenceEntry>>,
    /// The topology file the manifest names (it exists); `None` when it names none.
    pub topology: Option<PathBuf>,
    pub units: Option<Units>,
    /// The top-level fps.
    fps: Option<f32>,
    /// Per-person fps (`[person.X]` tables that set one).
    person_fps: BTreeMap<String, f32>,
    /// Every `[person.X]` table's name, for [`Manifest::check_persons`].
    persons: Vec<String>,
    /// The top-level `animation` and `weld`.
    animations: Option<Vec<String>>,
    weld: Option<bool>,
    /// Per-person `animation`.
    person_animations: BTreeMap<String, Vec<String>>,
    path: PathBuf,
}

/// One `[[sequence]]` table.
#[derive(Debug)]
pub(super) struct SequenceEntry {
    pub person: String,
    pub expression: String,
    /// The root joined with the path (it exists).
    pub path: PathBuf,
    pub is_dir: bool,
    /// Its own fps, or else its person's, or else the top-level one.
    pub fps: Option<f32>,
    /// Its own `animation` (its person's and the top-level one are in [`Manifest::gltf_of`]).
    pub animations: Option<Vec<String>>,
    /// `sequence 2 (alice/smile): `, how messages about it begin.
    pub what: String,
}

impl Manifest {
    /// The fps a sequence of `person` gets when no `[[sequence]]` table names it: the person's,
    /// or else the top-level one.
    pub fn fps_of(&self, person: &str) -> Option<f32> {
        self.person_fps.get(person).copied().or(self.fps)
    }

    /// How `person`'s glTF takes are read: `base` (the command line's) with the person's or else
    /// the top-level `animation`, and welding off where either says so.
    pub fn gltf_of(&self, person: &str, base: &GltfOptions) -> GltfOptions {
        let mut options = base.clone();
        if let Some(names) = self
            .person_animations
            .get(person)
            .or(self.animations.as_ref())
        {
            options.animations.clone_from(names);
        }
        options.weld = options.weld && self.weld != Some(false);
        options
    }

    /// An error naming the manifest when a `[person.X]` table names a person that `persons`
    /// (the dataset's, in any order, repeats allowed) does not hold: a misspelt name would
    /// otherwise be silently ignored.
    pub fn check_persons<'a>(&self, persons: impl Iterator<Item = &'a str>) -> Result<()> {
        let mut found: Vec<&str> = Vec::new();
        for p in persons {
            if !found.contains(&p) {
                found.push(p);
            }
        }
        match self
            .persons
            .iter()
            .find(|name| !found.contains(&name.as_str()))
        {
            None => Ok(()),
            Some(name) => Err(Error::format(
                &self.path,
                format!(
                    "[person.{name}]: the dataset has no person {name} (its persons: {})",
                    found.join(", ")
                ),
            )),
        }
    }
}

/// An `animation` value as a list: at least one name, none empty; `what` begins the message.
fn checked_names(names: Option<Names>, what: &str) -> Result<Option<Vec<String>>, String> {
    let names = names.map(Names::into_vec);
    if names
        .as_ref()
        .is_some_and(|n| n.is_empty() || n.iter().any(|n| n.trim().is_empty()))
    {
        return Err(format!(
            "{what}animation must name at least one animation, and no empty name"
        ));
    }
    Ok(names)
}

/// Reads and checks the manifest at `manifest_path` of the dataset at `root`; every message
/// names the manifest.
#[allow(
    clippy::too_many_lines,
    reason = "one check per key, in the order the module docs list them"
)]
pub(super) fn read_manifest(root: &Path, manifest_path: &Path) -> Result<Manifest> {
    let text = fs::read_to_string(manifest_path).map_err(|e| Error::io(manifest_path, e))?;
    let mut manifest: ManifestFile =
        toml::from_str(&text).map_err(|e| Error::format(manifest_path, e.to_string()))?;
    let bad = |message: String| Error::format(manifest_path, message);
    let check_fps = |fps: Option<f32>, what: &str| match fps {
        Some(f) if !(f.is_finite() && f > 0.0) => Err(bad(format!(
            "{what}fps must be a positive number, found {f}"
        ))),
        _ => Ok(()),
    };
    check_fps(manifest.fps, "")?;
    let units = manifest
        .units
        .as_deref()
        .map(str::parse::<Units>)
        .transpose()
        .map_err(|e| bad(e.to_string()))?;
    let check_names = |names: Option<Names>, what: &str| checked_names(names, what).map_err(bad);
    let animations = check_names(manifest.animation, "")?;
    let mut person_animations = BTreeMap::new();
    let mut person_fps = BTreeMap::new();
    for (name, settings) in &mut manifest.person {
        if name.trim().is_empty() {
            return Err(bad("[person.\"\"]: the person's name is empty".to_owned()));
        }
        check_fps(settings.fps, &format!("[person.{name}]: "))?;
        if let Some(names) = check_names(settings.animation.take(), &format!("[person.{name}]: "))?
        {
            person_animations.insert(name.clone(), names);
        }
        if let Some(f) = settings.fps {
            person_fps.insert(name.clone(), f);
        }
    }

    let sequences = match manifest.sequences {
        None => None,
        Some(tables) if tables.is_empty() => {
            return Err(bad(
                "an empty sequence list: leave the key out to read the whole folder".to_owned(),
            ));
        }
        Some(tables) => {
            let mut sequences: Vec<SequenceEntry> = Vec::with_capacity(tables.len());
            for (i, seq) in tables.into_iter().enumerate() {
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
                let fps = seq
                    .fps
                    .or_else(|| person_fps.get(&seq.person).copied())
                    .or(manifest.fps);
                let animations = check_names(seq.animation, &what)?;
                sequences.push(SequenceEntry {
                    person: seq.person,
                    expression: seq.expression,
                    path,
                    is_dir: meta.is_dir(),
                    fps,
                    animations,
                    what,
                });
            }
            Some(sequences)
        }
    };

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
    let checked = Manifest {
        sequences,
        topology,
        units,
        fps: manifest.fps,
        person_fps,
        persons: manifest.person.into_keys().collect(),
        animations,
        weld: manifest.weld,
        person_animations,
        path: manifest_path.to_path_buf(),
    };
    if let Some(sequences) = &checked.sequences {
        checked.check_persons(sequences.iter().map(|s| s.person.as_str()))?;
    }
    Ok(checked)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::Units;
    use crate::read::fixtures::{err_text, obj_folder, write};
    use crate::read::read_dataset;

    #[test]
    fn manifest_labels_fps_and_order() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        obj_folder(&root.join("raw/take1"), 3, 4);
        obj_folder(&root.join("raw/take2"), 4, 4);
        // The frames' own quad is not the topology's two triangles (another mesh, an error
        // since issue 12): frames of `v` lines only, which take the topology's faces.
        for (take, frames) in [("take1", 3), ("take2", 4)] {
            for t in 0..frames {
                let path = root.join(format!("raw/{take}/frame_{t}.obj"));
                let text = std::fs::read_to_string(&path).unwrap();
                write(&path, &text.replace("f 1 2 3 4\n", ""));
            }
        }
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

    #[test]
    fn manifest_without_sequences_applies_units_and_fps_to_the_walked_tree() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        for person in ["B", "A", "C"] {
            for expression in ["smile", "frown"] {
                obj_folder(&root.join(person).join(expression), 3, 4);
            }
        }
        // No manifest: unknown units and rates.
        let data = read_dataset(root).unwrap();
        assert_eq!(data.units, None);
        assert!(data.sequences.iter().all(|s| s.fps.is_none()));

        // Settings only: the tree is walked as without a manifest, and they apply.
        write(
            &root.join(MANIFEST_FILE),
            "units = \"m\"\nfps = 60\n\n[person.B]\nfps = 30\n\n[person.C]\n",
        );
        let walked = read_dataset(root).unwrap();
        assert_eq!(walked.units, Some(Units::Metres));
        let got: Vec<(&str, &str, Option<f32>)> = walked
            .sequences
            .iter()
            .map(|s| (s.person.as_str(), s.expression.as_str(), s.fps))
            .collect();
        assert_eq!(
            got,
            [
                ("A", "frown", Some(60.0)),
                ("A", "smile", Some(60.0)),
                ("B", "frown", Some(30.0)),
                ("B", "smile", Some(30.0)),
                ("C", "frown", Some(60.0)),
                ("C", "smile", Some(60.0)),
            ]
        );
        // The same frames as without the manifest.
        for (a, b) in data.sequences.iter().zip(&walked.sequences) {
            assert_eq!((&a.frames, &a.source), (&b.frames, &b.source));
        }

        // Per-person fps alone, no units: the others stay unknown.
        write(&root.join(MANIFEST_FILE), "[person.A]\nfps = 24\n");
        let data = read_dataset(root).unwrap();
        assert_eq!(data.units, None);
        let fps: Vec<Option<f32>> = data.sequences.iter().map(|s| s.fps).collect();
        assert_eq!(fps, [Some(24.0), Some(24.0), None, None, None, None]);

        // A person the tree does not have is a misspelling, not silently ignored.
        write(
            &root.join(MANIFEST_FILE),
            "fps = 30\n[person.Bob]\nfps = 60\n",
        );
        let e = err_text(read_dataset(root));
        assert!(
            e.contains(MANIFEST_FILE) && e.contains("person.Bob") && e.contains("A, B, C"),
            "{e}"
        );
    }

    #[test]
    fn manifest_units_and_person_fps_with_named_sequences() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        obj_folder(&root.join("raw/1"), 3, 4);
        obj_folder(&root.join("raw/2"), 3, 4);
        obj_folder(&root.join("raw/3"), 3, 4);
        let tables = "[[sequence]]\nperson = \"zoe\"\nexpression = \"smile\"\npath = \"raw/1\"\n\
                      [[sequence]]\nperson = \"zoe\"\nexpression = \"frown\"\npath = \"raw/2\"\nfps = 50\n\
                      [[sequence]]\nperson = \"adam\"\nexpression = \"smile\"\npath = \"raw/3\"\n";
        write(
            &root.join(MANIFEST_FILE),
            &format!("units = \"cm\"\nfps = 30\n[person.zoe]\nfps = 60\n{tables}"),
        );
        let data = read_dataset(root).unwrap();
        assert_eq!(data.units, Some(Units::Centimetres));
        let fps: Vec<Option<f32>> = data.sequences.iter().map(|s| s.fps).collect();
        assert_eq!(fps, [Some(60.0), Some(50.0), Some(30.0)]);

        let manifest = |text: &str| {
            write(&root.join(MANIFEST_FILE), text);
            err_text(read_dataset(root))
        };
        // Units other than m, cm, mm, and units that are no string.
        let e = manifest(&format!("units = \"inch\"\n{tables}"));
        assert!(
            e.contains(MANIFEST_FILE) && e.contains("\"inch\"") && e.contains("\"mm\""),
            "{e}"
        );
        let e = manifest("units = 10\n");
        assert!(e.contains(MANIFEST_FILE) && e.contains("units"), "{e}");
        let e = manifest(&format!("[person.adam]\nfps = 0\n{tables}"));
        assert!(e.contains("[person.adam]") && e.contains("positive"), "{e}");
        let e = manifest(&format!("[person.adam]\nframes = 3\n{tables}"));
        assert!(e.contains("frames"), "{e}");
        let e = manifest(&format!("[person.eve]\nfps = 30\n{tables}"));
        assert!(e.contains("person.eve") && e.contains("zoe, adam"), "{e}");
        let e = manifest("sequence = []\n");
        assert!(e.contains("empty sequence list"), "{e}");
    }
}
