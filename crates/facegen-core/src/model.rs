//! The fitted model ([`Model`]) and its file format.
//!
//! A model file is [safetensors](https://github.com/huggingface/safetensors): a JSON header
//! (whose `__metadata__` holds `format = "facegen-model"`, `version`, and `model`, a JSON
//! document with names, parameters and ranks: [`ModelInfo`]) followed by little-endian
//! tensors, so Python reads it with `safetensors.numpy.load_file`. Tensors:
//!
//! | name | dtype | shape | what |
//! |---|---|---|---|
//! | `{motion,head,geometry}.style` | F64 | P x r1 | style vectors (rows) |
//! | `{motion,head,geometry}.expression` | F64 | X x r2 | expression vectors (geometry: 1 x 1) |
//! | `{motion,head,geometry}.core` | F64 | r1 x r2 x r3 | core tensor |
//! | `{motion,head,geometry}.basis` | F32 | r3 x D | columns of F (motion D = K x 3V, head D = K x 7, geometry D = 3V) |
//! | `timing.samples` / `timing.offsets` | F32 / U32 | | per-cell timing curves, concatenated |
//! | `topology.indices` / `topology.sizes` | U32 | | polygon vertex indices and polygon sizes |

use std::borrow::Cow;
use std::collections::HashMap;
use std::io::{Read, Seek};
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::config::TrainConfig;
use crate::dataset::Units;
use crate::decompose::Tucker;
use crate::embed::TimingCurve;
use crate::kernel::KernelSpace;
use crate::mesh::Topology;
use crate::{Error, Result};

mod file;
mod header;

use file::{Data, Reader, Writer};

/// The newest model file version this build reads and the one it writes.
pub const FORMAT_VERSION: u32 = 1;
const FORMAT_NAME: &str = "facegen-model";

/// A trained model: immutable, `Send + Sync`, cheap to share behind an `Arc`.
///
/// Made by [`crate::train()`], written and read as one file ([`Model::save`], [`Model::load`]);
/// cells are indexed by person `p` and expression type `e` in the order of [`Model::persons`]
/// and [`Model::expressions`]. Synthesis ([`Model::synthesize`], [`Model::face`]) and analysis
/// ([`crate::estimate`]) take it by reference.
///
/// ```
/// use facegen_core::Model;
///
/// let model = facegen_demo::trained(); // the demo data's model, trained once per process
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("demo.facegen");
/// model.save(&path)?;
/// let loaded = Model::load(&path)?;
/// assert_eq!(&loaded, model);
/// assert_eq!(loaded.persons(), ["alice", "bruno", "chen"]);
/// # Ok::<(), facegen_core::Error>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub(crate) persons: Vec<String>,
    pub(crate) expressions: Vec<String>,
    pub(crate) topology: Topology,
    pub(crate) config: TrainConfig,
    pub(crate) kernel: KernelSpace,
    /// Facial motion coefficients, D = K x 3V.
    pub(crate) motion: Tucker,
    /// Head-pose coefficients, D = K x 7.
    pub(crate) head: Tucker,
    /// Neutral geometries, persons x 1 x 3V.
    pub(crate) geometry: Tucker,
    pub(crate) pivot: [f64; 3],
    /// Per cell (p * X + e): timing curve, frame count, training fit.
    pub(crate) timing: Vec<TimingCurve>,
    pub(crate) frame_counts: Vec<usize>,
    pub(crate) fit: Vec<FitError>,
    /// Per cell: whether training had a sequence for it (false: filled by the decomposition).
    pub(crate) observed: Vec<bool>,
    pub(crate) fps: f32,
    /// Per cell (p * X + e): frames per second of the training sequence, where it said.
    pub(crate) cell_fps: Vec<Option<f32>>,
    /// What one unit of the positions is, where the data said so.
    pub(crate) units: Option<Units>,
}

/// Mean and maximum per-vertex distance between a model's reconstruction and its data.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FitError {
    /// Mean over frames of the mean per-vertex distance, data units.
    pub mean: f64,
    /// Largest per-vertex distance in any frame, data units.
    pub max: f64,
}

/// The self-describing part of a model file: the JSON document in its header ([`Model::info`],
/// `facegen info --json`). Cells are listed person-major, index `p * X + e` for `X`
/// expression types.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelInfo {
    /// The training persons, in the model's order.
    pub persons: Vec<String>,
    /// The training expression types, in the model's order.
    pub expressions: Vec<String>,
    /// Vertices of the model's mesh.
    pub vertices: usize,
    /// Polygons of the model's mesh.
    pub faces: usize,
    /// GRBF centres N on the circle (Eq. 4).
    pub centers: usize,
    /// The kernel space every sequence was mapped in.
    pub kernel: KernelSpace,
    /// The parameters the model was trained with.
    pub config: TrainConfig,
    /// Ranks `[style, expression, coefficients]` of the motion decomposition.
    pub motion_ranks: [usize; 3],
    /// Ranks `[style, expression, coefficients]` of the head-motion decomposition.
    pub head_ranks: [usize; 3],
    /// Ranks `[style, 1, coefficients]` of the neutral-geometry decomposition.
    pub geometry_ranks: [usize; 3],
    /// Per mode `[style, expression, coefficients]`, the fraction of the motion coefficient
    /// tensor's energy the kept components hold ([`Tucker::retained_energy`]; 1 at full rank).
    /// Derived from the stored singular values: a file's value is not read back.
    #[serde(default)]
    pub motion_energy: [f64; 3],
    /// The same for the head-motion decomposition.
    #[serde(default)]
    pub head_energy: [f64; 3],
    /// The same for the neutral-geometry decomposition.
    #[serde(default)]
    pub geometry_energy: [f64; 3],
    /// Head rotation centre, canonical frame, data units.
    pub pivot: [f64; 3],
    /// The first stated frame rate of the training sequences (30 when none said): the rate of
    /// cells whose sequence did not say.
    pub fps: f32,
    /// Frame count of each training sequence, per cell (p * X + e).
    pub frame_counts: Vec<usize>,
    /// Training reconstruction error per cell, in the data's units (zero for a filled cell).
    pub fit: Vec<FitError>,
    /// What one unit of the positions is (`m`, `cm`, `mm`); `null`: unknown (the data did not
    /// say, or a model file written before units were recorded).
    #[serde(default)]
    pub units: Option<Units>,
    /// Frames per second of each training sequence where it said, per cell (p * X + e); `null`
    /// where it did not: such a cell plays at `fps`. Absent from model files written before
    /// per-cell rates, which read as `null` for every cell.
    #[serde(default)]
    pub cell_fps: Vec<Option<f32>>,
    /// Per cell (p * X + e): whether training had a sequence for it; false where the
    /// decomposition filled it. Empty in files written before missing cells were allowed,
    /// which read as all observed.
    #[serde(default)]
    pub observed: Vec<bool>,
}

impl Model {
    /// The training persons (the styles and geometries a [`crate::Mix`] weighs), in order.
    #[must_use]
    pub fn persons(&self) -> &[String] {
        &self.persons
    }

    /// The training expression types, in order.
    #[must_use]
    pub fn expressions(&self) -> &[String] {
        &self.expressions
    }

    /// The mesh every frame is on (vertex order = the training data's).
    #[must_use]
    pub fn topology(&self) -> &Topology {
        &self.topology
    }

    /// Vertices V of the mesh; a frame is 3V floats.
    #[must_use]
    pub fn vertex_count(&self) -> usize {
        self.topology.vertex_count
    }

    /// The parameters the model was trained with.
    #[must_use]
    pub fn config(&self) -> &TrainConfig {
        &self.config
    }

    /// The kernel space `ψ` of the mapping (Eq. 4), shared by every cell.
    #[must_use]
    pub fn kernel_space(&self) -> &KernelSpace {
        &self.kernel
    }

    /// The first stated frame rate of the training data (30 when it did not say); each cell's
    /// own is [`Model::cell_fps`].
    #[must_use]
    pub fn fps(&self) -> f32 {
        self.fps
    }

    /// Frames per second of the training sequence of person `p` performing expression `e`:
    /// its stated rate ([`Model::stated_fps`]), else [`Model::fps`].
    #[must_use]
    pub fn cell_fps(&self, p: usize, e: usize) -> f32 {
        self.stated_fps(p, e).unwrap_or(self.fps)
    }

    /// The frame rate the training sequence of cell `(p, e)` stated (`dataset.toml`, a glTF
    /// file's keyframes); `None` where it stated none.
    #[must_use]
    pub fn stated_fps(&self, p: usize, e: usize) -> Option<f32> {
        self.cell_fps[p * self.expressions.len() + e]
    }

    /// Whether any training sequence stated its frame rate: then lengths in seconds are known
    /// and a performance can be resampled to another rate ([`Model::frames_at`]).
    #[must_use]
    pub fn has_stated_fps(&self) -> bool {
        self.cell_fps.iter().any(Option::is_some)
    }

    /// What one unit of the model's positions is, where the training data said so.
    #[must_use]
    pub fn units(&self) -> Option<Units> {
        self.units
    }

    /// Head rotation centre (canonical = world frame, data units).
    #[must_use]
    pub fn pivot(&self) -> [f64; 3] {
        self.pivot
    }

    /// Index of a person by name (`None`: not a training person).
    #[must_use]
    pub fn person_index(&self, name: &str) -> Option<usize> {
        self.persons.iter().position(|p| p == name)
    }

    /// Index of an expression type by name (`None`: not a training type).
    #[must_use]
    pub fn expression_index(&self, name: &str) -> Option<usize> {
        self.expressions.iter().position(|e| e == name)
    }

    /// Training timing curve of person `p` performing expression `e`.
    #[must_use]
    pub fn timing(&self, p: usize, e: usize) -> &TimingCurve {
        &self.timing[p * self.expressions.len() + e]
    }

    /// Training frame count of person `p` performing expression `e`.
    #[must_use]
    pub fn frame_count(&self, p: usize, e: usize) -> usize {
        self.frame_counts[p * self.expressions.len() + e]
    }

    /// Training reconstruction error of person `p` performing expression `e` (zero where the
    /// cell was filled: see [`Model::observed`]).
    #[must_use]
    pub fn fit_error(&self, p: usize, e: usize) -> FitError {
        self.fit[p * self.expressions.len() + e]
    }

    /// Whether training had a sequence of person `p` performing expression `e` (false: the
    /// decomposition filled the cell from the others).
    #[must_use]
    pub fn observed(&self, p: usize, e: usize) -> bool {
        self.observed[p * self.expressions.len() + e]
    }

    /// The motion decomposition (style vectors = rows of `style`, expression vectors = rows of
    /// `expression`).
    #[must_use]
    pub fn motion_decomposition(&self) -> &Tucker {
        &self.motion
    }

    /// The head-motion decomposition (Eq. 10-11): cells are the GRBF coefficients of the
    /// head-pose track, K x 7 (translation and quaternion, see [`crate::Pose`]).
    #[must_use]
    pub fn head_decomposition(&self) -> &Tucker {
        &self.head
    }

    /// The neutral-geometry decomposition (Eq. 12-13): persons x 1 x 3V, one neutral face per
    /// person (canonical frame, data units).
    #[must_use]
    pub fn geometry_decomposition(&self) -> &Tucker {
        &self.geometry
    }

    /// Names, sizes and parameters.
    #[must_use]
    pub fn info(&self) -> ModelInfo {
        ModelInfo {
            persons: self.persons.clone(),
            expressions: self.expressions.clone(),
            vertices: self.topology.vertex_count,
            faces: self.topology.faces.len(),
            centers: self.kernel.centers,
            kernel: self.kernel.clone(),
            config: self.config.clone(),
            motion_ranks: self.motion.ranks,
            head_ranks: self.head.ranks,
            geometry_ranks: self.geometry.ranks,
            motion_energy: self.motion.retained_energy(),
            head_energy: self.head.retained_energy(),
            geometry_energy: self.geometry.retained_energy(),
            pivot: self.pivot,
            fps: self.fps,
            frame_counts: self.frame_counts.clone(),
            fit: self.fit.clone(),
            units: self.units,
            cell_fps: self.cell_fps.clone(),
            observed: self.observed.clone(),
        }
    }

    /// Writes the model (temporary file + rename: never half-written), tensor by tensor: no
    /// second copy of the model is made in memory.
    pub fn save(&self, path: &Path) -> Result<()> {
        let writer = self.writer()?;
        crate::fs::write_atomically(path, |w| writer.write(w))
    }

    /// Reads a model file tensor by tensor (the memory of one model, not of the file and the
    /// model); a damaged file or one of a newer version is a clear error
    /// ([`Error::Format`], [`Error::ModelVersion`], both naming the file).
    pub fn load(path: &Path) -> Result<Self> {
        let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        Self::read_from(&mut std::io::BufReader::new(file), path)
    }

    /// The model file's bytes (what [`Model::save`] writes).
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let writer = self.writer()?;
        let mut bytes = Vec::with_capacity(writer.len());
        writer
            .write(&mut bytes)
            .map_err(|e| Error::Numeric(format!("serializing the model: {e}")))?;
        Ok(bytes)
    }

    /// Parses a model file's bytes (errors carry an empty path; [`Model::load`] names the file).
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        Self::read_from(&mut std::io::Cursor::new(bytes), Path::new(""))
    }

    /// The file laid out: its header, and its tensors borrowed from the model where it holds
    /// them as stored.
    fn writer(&self) -> Result<Writer<'_>> {
        let info =
            serde_json::to_string(&self.info()).map_err(|e| Error::Numeric(e.to_string()))?;
        let metadata = HashMap::from([
            ("format".to_owned(), FORMAT_NAME.to_owned()),
            ("version".to_owned(), FORMAT_VERSION.to_string()),
            ("model".to_owned(), info),
        ]);
        let mut tensors: Vec<(String, Vec<usize>, Data<'_>)> = Vec::new();
        for (name, t) in [
            ("motion", &self.motion),
            ("head", &self.head),
            ("geometry", &self.geometry),
        ] {
            let [r1, r2, r3] = t.ranks;
            tensors.push((
                format!("{name}.style"),
                vec![t.persons(), r1],
                Data::F64(Cow::Borrowed(&t.style)),
            ));
            tensors.push((
                format!("{name}.expression"),
                vec![t.expressions(), r2],
                Data::F64(Cow::Borrowed(&t.expression)),
            ));
            tensors.push((
                format!("{name}.core"),
                vec![r1, r2, r3],
                Data::F64(Cow::Borrowed(&t.core)),
            ));
            tensors.push((
                format!("{name}.basis"),
                vec![r3, t.dim],
                Data::F32(Cow::Borrowed(&t.basis)),
            ));
            let sv: Vec<f64> = t.singular_values.iter().flatten().copied().collect();
            let sizes: Vec<u32> = t.singular_values.iter().map(|v| v.len() as u32).collect();
            tensors.push((
                format!("{name}.singular_values"),
                vec![sv.len()],
                Data::F64(Cow::Owned(sv)),
            ));
            tensors.push((
                format!("{name}.singular_value_counts"),
                vec![3],
                Data::U32(sizes),
            ));
        }
        let samples: Vec<f32> = self
            .timing
            .iter()
            .flat_map(|c| c.samples.iter().copied())
            .collect();
        let mut offsets = vec![0_u32];
        for c in &self.timing {
            offsets.push(offsets[offsets.len() - 1] + c.samples.len() as u32);
        }
        tensors.push((
            "timing.samples".into(),
            vec![samples.len()],
            Data::F32(Cow::Owned(samples)),
        ));
        tensors.push((
            "timing.offsets".into(),
            vec![offsets.len()],
            Data::U32(offsets),
        ));
        let indices: Vec<u32> = self.topology.faces.iter().flatten().copied().collect();
        let sizes: Vec<u32> = self.topology.faces.iter().map(|f| f.len() as u32).collect();
        tensors.push((
            "topology.indices".into(),
            vec![indices.len()],
            Data::U32(indices),
        ));
        tensors.push(("topology.sizes".into(), vec![sizes.len()], Data::U32(sizes)));
        Writer::new(tensors, metadata)
    }

    /// Reads a model file from `reader`, tensor by tensor (`path` names it in errors).
    /// Every header field is checked first (the `model::header` checks), then every tensor's
    /// dtype and exact shape against what the header implies, before it is read.
    #[allow(clippy::too_many_lines)] // one linear walk over the file's tensors, checked as read
    pub fn read_from<R: Read + Seek>(reader: &mut R, path: &Path) -> Result<Self> {
        let bad = |m: String| Error::format(path, m);
        let mut file = Reader::open(reader, path)?;
        let meta = file.metadata();
        if meta.get("format").map(String::as_str) != Some(FORMAT_NAME) {
            return Err(bad(
                "not a facegen model file (no 'format: facegen-model' in its header)".into(),
            ));
        }
        let version: u32 = meta
            .get("version")
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| bad("model file has no readable format version".into()))?;
        if version > FORMAT_VERSION {
            return Err(Error::ModelVersion {
                path: path.into(),
                found: version,
                supported: FORMAT_VERSION,
            });
        }
        let info: ModelInfo = serde_json::from_str(meta.get("model").map_or("", String::as_str))
            .map_err(|e| bad(format!("model description in the header is damaged: {e}")))?;
        let shapes = header::check(&info).map_err(bad)?;
        let mut tucker = |name: &str, shape: header::TuckerShape| -> Result<Tucker> {
            let counts: Vec<u32> = file.tensor(&format!("{name}.singular_value_counts"), &[3])?;
            let total = counts.iter().map(|&c| c as usize).sum::<usize>();
            let sv: Vec<f64> = file.tensor(&format!("{name}.singular_values"), &[total])?;
            let mut singular_values: [Vec<f64>; 3] = Default::default();
            let mut at = 0;
            for (m, &c) in counts.iter().enumerate() {
                let c = c as usize;
                if c < shape.ranks[m] {
                    return Err(bad(format!(
                        "tensor '{name}.singular_value_counts'[{m}]: expected at least the rank {}, found {c}",
                        shape.ranks[m]
                    )));
                }
                singular_values[m] = sv[at..at + c].to_vec();
                at += c;
            }
            Ok(Tucker {
                ranks: shape.ranks,
                dim: shape.dim,
                style: file.tensor(&format!("{name}.style"), &shape.style())?,
                expression: file.tensor(&format!("{name}.expression"), &shape.expression())?,
                core: file.tensor(&format!("{name}.core"), &shape.core())?,
                basis: file.tensor(&format!("{name}.basis"), &shape.basis())?,
                singular_values,
            })
        };
        let motion = tucker("motion", shapes.motion)?;
        let head = tucker("head", shapes.head)?;
        let geometry = tucker("geometry", shapes.geometry)?;
        let cells = shapes.cells;

        let offsets: Vec<u32> = file.tensor("timing.offsets", &[cells + 1])?;
        let total = offsets.last().copied().unwrap_or(0) as usize;
        let samples: Vec<f32> = file.tensor("timing.samples", &[total])?;
        if offsets[0] != 0 || offsets.windows(2).any(|w| w[1] < w[0]) {
            return Err(bad(
                "tensor 'timing.offsets': expected offsets rising from 0, found others".into(),
            ));
        }
        let mut timing = Vec::with_capacity(cells);
        for (c, w) in offsets.windows(2).enumerate() {
            let s = &samples[w[0] as usize..w[1] as usize];
            let monotone = s.windows(2).all(|p| p[0] <= p[1]);
            if s.len() < 2 || !monotone || s.iter().any(|u| !(0.0..=1.0).contains(u)) {
                return Err(bad(format!(
                    "tensor 'timing.samples', cell {c}: expected at least 2 phases rising in [0, 1], found {s:?}"
                )));
            }
            timing.push(TimingCurve {
                samples: s.to_vec(),
            });
        }
        let sizes: Vec<u32> = file.tensor("topology.sizes", &[info.faces])?;
        let corners = sizes.iter().map(|&s| s as usize).sum::<usize>();
        if let Some((f, s)) = sizes.iter().enumerate().find(|&(_, &s)| s < 3) {
            return Err(bad(format!(
                "tensor 'topology.sizes'[{f}]: expected a polygon of at least 3 vertices, found {s}"
            )));
        }
        let indices: Vec<u32> = file.tensor("topology.indices", &[corners])?;
        if let Some(i) = indices.iter().find(|&&i| i as usize >= info.vertices) {
            return Err(bad(format!(
                "topology refers to vertex {i}, beyond the vertex count {}",
                info.vertices
            )));
        }
        let mut faces = Vec::with_capacity(sizes.len());
        let mut at = 0;
        for &s in &sizes {
            faces.push(indices[at..at + s as usize].to_vec());
            at += s as usize;
        }

        Ok(Self {
            persons: info.persons,
            expressions: info.expressions,
            topology: Topology {
                vertex_count: info.vertices,
                faces,
            },
            config: info.config,
            kernel: info.kernel,
            motion,
            head,
            geometry,
            pivot: info.pivot,
            timing,
            frame_counts: info.frame_counts,
            fit: info.fit,
            observed: if info.observed.is_empty() {
                vec![true; cells]
            } else {
                info.observed
            },
            fps: info.fps,
            cell_fps: if info.cell_fps.is_empty() {
                vec![None; cells]
            } else {
                info.cell_fps
            },
            units: info.units,
        })
    }
}
