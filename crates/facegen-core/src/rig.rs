//! Driving a user's blendshape rig: named shapes on the model's mesh, fitted to the synthesized
//! facial motion frame by frame, so that any mix plays on an avatar built on that rig (ARKit,
//! ICT-FaceKit, a Live Link Face CSV).
//!
//! - [`Rig::read`] reads a rig: a folder with `neutral.obj` (or `neutral.ply`) and one mesh per
//!   shape named by its file stem; ICT-FaceKit's layout (`neutral.obj`, `expressions.npy` of
//!   deltas and `expressions.txt` of names); or a `.glb` / `.gltf` whose mesh has named morph
//!   targets (`mesh.extras.targetNames`; the base mesh in its node's own frame, welded as takes
//!   are).
//! - [`Placement`]: the rig's neutral need not sit in the model's frame or units. It is moved
//!   rigidly (Kabsch) onto the model's mean neutral, and scaled by a power of ten where its size
//!   says its units differ; the residual of that alignment is reported.
//! - [`RigDriver`]: per frame, weights in [0, 1] on the placed shape deltas, by bounded
//!   least squares with a precomputed Gram, optionally smoothed over time and sparse.
//! - [`arkit`]: the 52 ARKit names in Live Link Face's column order, and the map from a rig's
//!   names to them.

use std::fs;
use std::path::{Path, PathBuf};

use nalgebra::{UnitQuaternion, Vector3};

use crate::align::{Points, Rigid, weighted_kabsch};
use crate::error::{Error, Result};
use crate::mesh::Topology;
use crate::read::{natural_cmp, read_obj, read_ply};

pub mod arkit;
pub(crate) mod fit;

pub use fit::{FaceRig, RigDriver, RigOptions, RigTrack};

/// A blendshape rig: a neutral mesh and named shapes as displacements from it, in the rig's own
/// frame and units.
#[derive(Clone, Debug, PartialEq)]
pub struct Rig {
    /// Where the rig was read from.
    pub source: PathBuf,
    /// One name per shape.
    pub names: Vec<String>,
    /// The neutral mesh (3V).
    pub neutral: Vec<f32>,
    /// Shape-major deltas, S x 3V: shape `i` is `neutral + deltas[i]`.
    pub deltas: Vec<f32>,
    /// The neutral mesh's faces.
    pub topology: Topology,
}

/// ICT-FaceKit's layout: the neutral mesh, the shape deltas and their names.
const ICT_FILES: [&str; 3] = ["neutral.obj", "expressions.npy", "expressions.txt"];

impl Rig {
    /// Reads a rig from a folder (shape meshes, or ICT-FaceKit's npy layout) or a glTF file
    /// with named morph targets (module docs).
    pub fn read(path: &Path) -> Result<Self> {
        if path.is_dir() {
            if ICT_FILES.iter().all(|f| path.join(f).is_file()) {
                Self::read_ict(path)
            } else {
                Self::read_shapes(path)
            }
        } else if path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("glb") || e.eq_ignore_ascii_case("gltf"))
        {
            Self::read_gltf(path)
        } else {
            Err(Error::format(
                path,
                "a rig is a folder (neutral.obj and one obj or ply per shape, or ICT-FaceKit's \
                 neutral.obj + expressions.npy + expressions.txt) or a .glb / .gltf with named \
                 morph targets",
            ))
        }
    }

    /// The mesh with morph targets of a glTF file: its base as the neutral, its targets (named
    /// by `targetNames`) as the shapes, welded as a take is.
    fn read_gltf(path: &Path) -> Result<Self> {
        let mesh = crate::read::gltf_morph_mesh(path)?;
        let vertex_count = mesh.positions.len() / 3;
        let topology = Topology {
            vertex_count,
            faces: mesh.triangles.iter().map(|t| t.to_vec()).collect(),
        };
        let deltas = mesh.targets.concat();
        Self::new(path, mesh.names, mesh.positions, deltas, topology)
    }

    /// Number of shapes.
    #[must_use]
    pub fn shape_count(&self) -> usize {
        self.names.len()
    }

    /// Number of vertices.
    #[must_use]
    pub fn vertex_count(&self) -> usize {
        self.neutral.len() / 3
    }

    /// The deltas of shape `i` (3V).
    #[must_use]
    pub fn delta(&self, i: usize) -> &[f32] {
        let n = self.neutral.len();
        &self.deltas[i * n..(i + 1) * n]
    }

    fn read_ict(dir: &Path) -> Result<Self> {
        let (topology, neutral) = read_obj(&dir.join(ICT_FILES[0]))?;
        let npy = dir.join(ICT_FILES[1]);
        let shapes = crate::read::npy::read_meshes(&npy)?;
        let txt = dir.join(ICT_FILES[2]);
        let text = fs::read_to_string(&txt).map_err(|e| Error::io(&txt, e))?;
        let names: Vec<String> = text.split_whitespace().map(str::to_owned).collect();
        if names.len() != shapes.count {
            return Err(Error::format(
                &txt,
                format!(
                    "names {} shapes, but {} holds {}",
                    names.len(),
                    npy.display(),
                    shapes.count
                ),
            ));
        }
        if shapes.vertex_count != topology.vertex_count {
            return Err(Error::format(
                &npy,
                format!(
                    "shapes have {} vertices, but {} has {}",
                    shapes.vertex_count,
                    dir.join(ICT_FILES[0]).display(),
                    topology.vertex_count
                ),
            ));
        }
        Self::new(dir, names, neutral, shapes.positions, topology)
    }

    /// `neutral.obj` (or `neutral.ply`) and every other obj / ply in the folder as a shape named
    /// by its stem, in natural order.
    fn read_shapes(dir: &Path) -> Result<Self> {
        let io = |e| Error::io(dir, e);
        let mut files: Vec<(String, PathBuf)> = Vec::new();
        for entry in fs::read_dir(dir).map_err(io)? {
            let path = entry.map_err(io)?.path();
            let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
            let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("");
            if path.is_file()
                && (ext.eq_ignore_ascii_case("obj") || ext.eq_ignore_ascii_case("ply"))
            {
                files.push((stem.to_owned(), path));
            }
        }
        files.sort_by(|a, b| natural_cmp(&a.0, &b.0));
        let neutrals = files.iter().filter(|(stem, _)| stem == "neutral").count();
        if neutrals > 1 {
            return Err(Error::format(
                dir,
                "holds both neutral.obj and neutral.ply: keep one neutral",
            ));
        }
        let Some(at) = files.iter().position(|(stem, _)| stem == "neutral") else {
            return Err(Error::format(
                dir,
                "a rig folder needs neutral.obj (or neutral.ply) beside one obj or ply per shape",
            ));
        };
        let (_, neutral_path) = files.remove(at);
        let mesh = |path: &Path| {
            if path
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("ply"))
            {
                read_ply(path)
            } else {
                read_obj(path)
            }
        };
        let (topology, neutral) = mesh(&neutral_path)?;
        if files.is_empty() {
            return Err(Error::format(
                dir,
                "the rig folder holds no shapes beside its neutral",
            ));
        }
        let mut names = Vec::with_capacity(files.len());
        let mut deltas = Vec::with_capacity(files.len() * neutral.len());
        for (name, path) in files {
            let (t, shape) = mesh(&path)?;
            if t.vertex_count != topology.vertex_count {
                return Err(Error::format(
                    &path,
                    format!(
                        "has {} vertices, but the rig's neutral {} has {}",
                        t.vertex_count,
                        neutral_path.display(),
                        topology.vertex_count
                    ),
                ));
            }
            deltas.extend(shape.iter().zip(&neutral).map(|(s, n)| s - n));
            names.push(name);
        }
        Self::new(dir, names, neutral, deltas, topology)
    }

    fn new(
        source: &Path,
        names: Vec<String>,
        neutral: Vec<f32>,
        deltas: Vec<f32>,
        topology: Topology,
    ) -> Result<Self> {
        if names.is_empty() {
            return Err(Error::format(source, "the rig has no shapes"));
        }
        let mut seen = std::collections::HashSet::new();
        if let Some(twice) = names.iter().find(|n| !seen.insert(n.as_str())) {
            return Err(Error::format(
                source,
                format!("shape '{twice}' is named twice"),
            ));
        }
        if let Some(i) = deltas.iter().position(|x| !x.is_finite()) {
            let n = neutral.len();
            return Err(Error::format(
                source,
                format!(
                    "shape '{}' has a value that is not finite (vertex {})",
                    names[i / n],
                    (i % n) / 3
                ),
            ));
        }
        Ok(Self {
            source: source.to_owned(),
            names,
            neutral,
            deltas,
            topology,
        })
    }
}

/// Where a rig sits in the model's frame: `x_model = scale · R x_rig + t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// The unit factor from the rig's units to the model's: a power of ten, 1 when the sizes
    /// agree.
    pub scale: f64,
    /// `R` and `t` of the rigid part (applied after the scale).
    pub rigid: Rigid,
    /// The size ratio the scale was rounded from (model's mean radius over the rig's).
    pub size_ratio: f64,
    /// RMS distance (model units) from the placed rig neutral to the model's mean neutral.
    pub residual_rms: f64,
}

impl Placement {
    /// Places `rig_neutral` onto `target` (both 3V, same vertex order).
    #[must_use]
    pub fn fit(rig_neutral: &[f32], target: &[f32]) -> Self {
        let points = |p: &[f32]| -> Vec<Vector3<f64>> {
            p.chunks_exact(3)
                .map(|v| Vector3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2])))
                .collect()
        };
        let (src, dst) = (points(rig_neutral), points(target));
        let radius = |p: &[Vector3<f64>]| {
            let c = p.iter().sum::<Vector3<f64>>() / p.len().max(1) as f64;
            (p.iter().map(|x| (x - c).norm_squared()).sum::<f64>() / p.len().max(1) as f64).sqrt()
        };
        let size_ratio = radius(&dst) / radius(&src).max(f64::MIN_POSITIVE);
        let scale = if size_ratio.is_finite() && size_ratio > 0.0 {
            10f64.powi(size_ratio.log10().round() as i32)
        } else {
            1.0
        };
        let scaled: Vec<Vector3<f64>> = src.iter().map(|p| p * scale).collect();
        let rigid = weighted_kabsch(
            &Points::from_vectors(&scaled),
            &Points::from_vectors(&dst),
            &vec![1.0; src.len()],
        );
        let residual = scaled
            .iter()
            .zip(&dst)
            .map(|(s, d)| (rigid.rotation * s + rigid.translation - d).norm_squared())
            .sum::<f64>()
            / src.len().max(1) as f64;
        Self {
            scale,
            rigid,
            size_ratio,
            residual_rms: residual.sqrt(),
        }
    }

    /// `scale · R`, applied to a displacement (3V) in the rig's frame.
    #[must_use]
    pub fn displacement(&self, d: &[f32]) -> Vec<f32> {
        let m = self.rigid.rotation.to_rotation_matrix().into_inner() * self.scale;
        d.chunks_exact(3)
            .flat_map(|v| {
                let x = m * Vector3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2]));
                [x.x as f32, x.y as f32, x.z as f32]
            })
            .collect()
    }

    /// A point of the model's frame in the rig's frame (the inverse placement).
    #[must_use]
    pub fn to_rig(&self, p: Vector3<f64>) -> Vector3<f64> {
        self.rigid.rotation.inverse() * (p - self.rigid.translation) / self.scale
    }

    /// A rotation of the model's frame expressed in the rig's frame: `Rᵀ Q R`.
    #[must_use]
    pub fn rotation_to_rig(&self, q: UnitQuaternion<f64>) -> UnitQuaternion<f64> {
        self.rigid.rotation.inverse() * q * self.rigid.rotation
    }
}
