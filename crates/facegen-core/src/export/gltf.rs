//! glTF 2.0 export: a synthesized sequence as one morph-target animation, nothing baked per frame.
//!
//! # The math
//!
//! A frame of a fixed mix is `y_t = T_t (n + B \psi(x_t))` (Eq. 9, 14): the neutral face `n`, the
//! motion coefficients `B` (K x 3V, row `k` = the motion of kernel term `k`), the kernel vector
//! `\psi` at the facial phase `u_t = u(\tau_t)` and the head pose `T_t` at normalized time
//! `\tau_t = t / (T - 1)`. That is linear in `\psi`, so it is exactly a glTF morph animation:
//! `POSITION = base + \sum_i w_i\, target_i`.
//!
//! Weights must lie in [0, 1] to play back as written (Blender clamps them), and kernel terms are
//! signed. Each term `\psi_k` ranges over a known interval `[lo_k, hi_k]` on the circle
//! (Gaussian: `(0, 1]`; thin-plate `r^2 \ln r` over chords `r \in [0, 2]`:
//! `[-1/(2e), 4 \ln 2]`; the constant 1; `\cos`, `\sin`: `[-1, 1]`), so with
//! `w_k = (\psi_k - lo_k) / (hi_k - lo_k) \in [0, 1]`,
//! `B_k \psi_k = lo_k B_k + w_k (hi_k - lo_k) B_k`: the base takes `lo_k B_k`, target `k` is
//! `(hi_k - lo_k) B_k`, and the constant term (`lo = hi = 1`) folds into the base.
//!
//! With a transition (`Synthesis::to`), the mix moves linearly in `\lambda = t / (T - 1)`. The
//! style and expression vectors are then affine in `\lambda` and `B(s, e)` is bilinear in them
//! (Eq. 8), so `B(\lambda) = C_0 + \lambda C_1 + \lambda^2 C_2` with `C_2 = 0` unless both style
//! and expression move. The `C_j` come exactly from `B` at `\lambda = 0, 1/2, 1`:
//! `C_1 = 4 B_{1/2} - 3 B_0 - B_1`, `C_2 = 2 B_0 + 2 B_1 - 4 B_{1/2}` (one move:
//! `C_1 = B_1 - B_0`). The neutral face is linear in the geometry weights (Eq. 18):
//! `n(\lambda) = n_0 + \lambda (n_1 - n_0)`. So, before head motion,
//!
//! ```text
//! y = n_0 + sum_k lo_k C_0k                                          base
//!   + sum_{j >= 1} lambda^j (sum_k lo_k C_jk + [j = 1] (n_1 - n_0))    offset target j, weight lambda^j
//!   + sum_{j, k} (lambda^j w_k) (hi_k - lo_k) C_jk                     term target (j, k), weight lambda^j w_k
//! ```
//!
//! with one term target per power `j` and non-constant term `k`. Every weight is a product of
//! numbers in [0, 1].
//!
//! # The file
//!
//! - One mesh, one primitive: `POSITION` (the base), `NORMAL` (unit normals of the first frame's
//!   shape: normals are not linear in the weights, so targets carry `POSITION` only and
//!   shading keeps the neutral face's normals), `indices` (the model's polygons, fan-triangulated),
//!   one morph target per column above, named in `mesh.extras.targetNames` (`rbf07`,
//!   `lambda*cos`, `lambda^2`, ...), initial `mesh.weights` = frame 0.
//! - Two nodes: `head` (translation `c + r_t`, rotation `R_t`) above `face` (the mesh,
//!   translation `-c`), so `world = R_t (x - c) + c + r_t`: the model's head pose about its pivot
//!   `c` ([`crate::head`]). Without head motion `head` stays at translation `c`: the identity.
//! - One animation, keyframe times `t / fps` seconds, LINEAR: a `weights` channel on `face` and,
//!   with head motion, `translation` and `rotation` channels on `head` (rotation LINEAR is slerp;
//!   quaternions are kept on one hemisphere).
//! - Units are the training data's (the ICT data: centimetres, y up, as glTF), not rescaled.
//! - `asset.extras.facegen`: persons, expressions, the weights used, frames, fps, kernel, pivot.
//! - `.glb`: binary container. `.gltf`: JSON with the buffer embedded as a base64 data URI, so
//!   either output is one self-contained file, written atomically.
//!
//! At each keyframe the file reproduces [`Model::synthesize`] (what `facegen export --format npy`
//! writes) up to float rounding; between keyframes viewers interpolate the weights linearly.

use std::borrow::Cow;
use std::path::Path;

use gltf_json as json;
use json::validation::{Checked::Valid, USize64};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde_json::{Value, json as value};

use crate::config::Kernel;
use crate::map::KernelSpace;
use crate::model::Model;
use crate::synthesize::{Mix, Synthesis};
use crate::{Error, Result};

/// Which glTF container to write.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GltfFormat {
    /// Binary glTF (`.glb`): JSON chunk plus binary chunk.
    Glb,
    /// glTF JSON (`.gltf`) with the buffer embedded as a base64 data URI.
    Gltf,
}

impl GltfFormat {
    /// The format a file name implies (`.glb` / `.gltf`, any case).
    #[must_use]
    pub fn of_path(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "glb" => Some(Self::Glb),
            "gltf" => Some(Self::Gltf),
            _ => None,
        }
    }
}

/// How to write a glTF export.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GltfOptions {
    pub format: GltfFormat,
    /// Keyframes per second: frame `t` plays at `t / fps` seconds.
    pub fps: f32,
}

impl Default for GltfOptions {
    fn default() -> Self {
        Self {
            format: GltfFormat::Glb,
            fps: 30.0,
        }
    }
}

/// One morph target: a displacement per vertex (3V, the mesh's frame, data units).
#[derive(Clone, Debug, PartialEq)]
pub struct MorphTarget {
    pub name: String,
    pub displacement: Vec<f32>,
}

/// The head node's transform at one keyframe.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeadKey {
    /// Unit quaternion `x, y, z, w`: `R_t`.
    pub rotation: [f32; 4],
    /// `c + r_t` (pivot plus the pose's translation), data units.
    pub translation: [f32; 3],
}

/// A synthesized sequence as base mesh + morph targets + per-keyframe weights + head keys:
/// everything a glTF export holds, before it is serialized.
#[derive(Clone, Debug, PartialEq)]
pub struct MorphAnimation {
    pub vertex_count: usize,
    pub triangles: Vec<[u32; 3]>,
    /// Base positions (3V, the mesh node's frame: the model's canonical frame).
    pub base: Vec<f32>,
    /// Unit vertex normals of the first frame's shape (3V).
    pub normals: Vec<f32>,
    pub targets: Vec<MorphTarget>,
    /// Keyframe times in seconds, `t / fps`.
    pub times_secs: Vec<f32>,
    /// Keyframes x targets, frame-major; every value in [0, 1].
    pub weights: Vec<f32>,
    /// Head rotation centre `c` (the mesh node is translated by `-c`).
    pub pivot: [f32; 3],
    /// Per keyframe, with head motion; `None` leaves the head at rest.
    pub head: Option<Vec<HeadKey>>,
    /// What the file is (`asset.extras.facegen`).
    pub metadata: Value,
}

/// What [`write_gltf`] wrote.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GltfSummary {
    pub frames: usize,
    pub targets: usize,
    pub vertices: usize,
    pub bytes: usize,
}

/// Synthesizes `request` as a morph-target animation and writes it to `path` (temporary file +
/// rename: never half-written).
pub fn write_gltf(
    path: &Path,
    model: &Model,
    request: &Synthesis,
    options: &GltfOptions,
) -> Result<GltfSummary> {
    let animation = MorphAnimation::new(model, request, options.fps)?;
    let bytes = animation.to_bytes(options.format)?;
    crate::export::write_atomically(path, |w| w.write_all(&bytes))?;
    Ok(GltfSummary {
        frames: animation.frame_count(),
        targets: animation.targets.len(),
        vertices: animation.vertex_count,
        bytes: bytes.len(),
    })
}

/// `[lo, hi]` that kernel term `k` takes over the circle (module docs).
#[must_use]
pub fn term_range(space: &KernelSpace, k: usize) -> (f64, f64) {
    match (k.cmp(&space.centers), space.kernel) {
        (std::cmp::Ordering::Less, Kernel::Gaussian) => (0.0, 1.0),
        // r^2 ln r over r in [0, 2]: minimum at r = e^{-1/2}, maximum at r = 2.
        (std::cmp::Ordering::Less, Kernel::ThinPlate) => {
            (-0.5 / std::f64::consts::E, 4.0 * std::f64::consts::LN_2)
        }
        (std::cmp::Ordering::Equal, _) => (1.0, 1.0),
        (std::cmp::Ordering::Greater, _) => (-1.0, 1.0),
    }
}

/// Name of kernel term `k`: `rbf07` (centre 7 of N), `const`, `cos`, `sin`.
fn term_name(space: &KernelSpace, k: usize) -> String {
    let n = space.centers;
    match k.checked_sub(n) {
        None => format!("rbf{k:0width$}", width = (n - 1).to_string().len().max(2)),
        Some(0) => "const".to_owned(),
        Some(1) => "cos".to_owned(),
        Some(_) => "sin".to_owned(),
    }
}

/// What a target's weight is at a keyframe.
#[derive(Clone, Copy, Debug)]
enum Weight {
    /// `\lambda^power w_k`.
    Term { power: i32, k: usize },
    /// `\lambda^power`.
    Offset { power: i32 },
}

/// `B`, the head coefficients and `n` of a request as polynomials in `\lambda` (module docs).
struct Polynomials {
    /// Degree of `B` and of the head coefficients: how many of style and expression move.
    degree: usize,
    /// `C_j` of the motion, K x 3V each, `j = 0..=degree`.
    motion: Vec<Vec<f32>>,
    /// The same for the head coefficients, K x 7 each.
    head: Vec<Vec<f32>>,
    /// `n_0`.
    neutral: Vec<f32>,
    /// `n_1 - n_0` when the geometry moves.
    neutral_step: Option<Vec<f64>>,
}

impl Polynomials {
    /// From `B`, the head coefficients and `n` at `\lambda = 0, 1/2, 1` (only those needed);
    /// `face` is the model specialised to `request.from` and is overwritten.
    fn new(model: &Model, request: &Synthesis, face: &mut crate::synthesize::Face) -> Self {
        let from = &request.from;
        let moves = |part: fn(&Mix) -> &Vec<f32>| {
            request.to.as_ref().is_some_and(|to| part(to) != part(from))
        };
        let degree = usize::from(moves(|m| &m.style)) + usize::from(moves(|m| &m.expression));
        let geometry_moves = moves(|m| &m.geometry);
        let mix_at = |lambda: f32| {
            request
                .to
                .as_ref()
                .map_or_else(|| from.clone(), |to| from.lerp(to, lambda))
        };

        let (b0, h0, n0) = (face.motion.clone(), face.head.clone(), face.neutral.clone());
        if degree == 0 && !geometry_moves {
            return Self {
                degree,
                motion: vec![b0],
                head: vec![h0],
                neutral: n0,
                neutral_step: None,
            };
        }
        model.coefficients_into(&mix_at(1.0), face);
        let (b1, h1) = (face.motion.clone(), face.head.clone());
        let neutral_step = geometry_moves.then(|| {
            n0.iter()
                .zip(&face.neutral)
                .map(|(a, b)| f64::from(*b) - f64::from(*a))
                .collect()
        });
        let (motion, head) = match degree {
            0 => (vec![b0], vec![h0]),
            1 => {
                let (db, dh) = (
                    combine(&[(1.0, &b1), (-1.0, &b0)]),
                    combine(&[(1.0, &h1), (-1.0, &h0)]),
                );
                (vec![b0, db], vec![h0, dh])
            }
            _ => {
                model.coefficients_into(&mix_at(0.5), face);
                let quadratic = |c0: &[f32], mid: &[f32], c1: &[f32]| {
                    vec![
                        c0.to_vec(),
                        combine(&[(4.0, mid), (-3.0, c0), (-1.0, c1)]),
                        combine(&[(2.0, c0), (2.0, c1), (-4.0, mid)]),
                    ]
                };
                (
                    quadratic(&b0, &face.motion, &b1),
                    quadratic(&h0, &face.head, &h1),
                )
            }
        };
        Self {
            degree,
            motion,
            head,
            neutral: n0,
            neutral_step,
        }
    }
}

/// The base, the targets and what each target's weight is.
struct MorphSet {
    base: Vec<f32>,
    targets: Vec<MorphTarget>,
    weights: Vec<Weight>,
}

/// Powers of `\lambda` with their target-name prefixes.
const POWERS: [(i32, &str); 3] = [(0, ""), (1, "lambda*"), (2, "lambda^2*")];

impl MorphSet {
    /// Re-expresses `\sum_j \lambda^j C_j \psi + n(\lambda)` with weights in [0, 1] (module docs).
    fn new(space: &KernelSpace, p: &Polynomials) -> Self {
        let v3 = p.neutral.len();
        let mut base: Vec<f64> = p.neutral.iter().map(|&x| f64::from(x)).collect();
        let mut offsets: Vec<Vec<f64>> = vec![vec![0.0; v3]; p.motion.len()];
        let mut targets = Vec::new();
        let mut weights = Vec::new();
        for ((c, (power, prefix)), offset) in p.motion.iter().zip(POWERS).zip(&mut offsets) {
            for k in 0..space.len() {
                let row = &c[k * v3..(k + 1) * v3];
                let (lo, hi) = term_range(space, k);
                let sink = if power == 0 { &mut base } else { &mut *offset };
                if lo != 0.0 {
                    for (s, &x) in sink.iter_mut().zip(row) {
                        *s += lo * f64::from(x);
                    }
                }
                if hi > lo {
                    targets.push(MorphTarget {
                        name: format!("{prefix}{}", term_name(space, k)),
                        displacement: row
                            .iter()
                            .map(|&x| ((hi - lo) * f64::from(x)) as f32)
                            .collect(),
                    });
                    weights.push(Weight::Term { power, k });
                }
            }
        }
        if let Some(step) = &p.neutral_step {
            if offsets.len() < 2 {
                offsets.push(vec![0.0; v3]);
            }
            for (o, s) in offsets[1].iter_mut().zip(step) {
                *o += s;
            }
        }
        for (offset, (power, _)) in offsets.iter().zip(POWERS).skip(1) {
            targets.push(MorphTarget {
                name: if power == 1 {
                    "lambda".to_owned()
                } else {
                    format!("lambda^{power}")
                },
                displacement: offset.iter().map(|&x| x as f32).collect(),
            });
            weights.push(Weight::Offset { power });
        }
        Self {
            base: base.iter().map(|&x| x as f32).collect(),
            targets,
            weights,
        }
    }

    /// The weights of keyframe `tau` (normalized time = `\lambda`), into `out`.
    fn weights_into(&self, space: &KernelSpace, psi: &[f32], tau: f64, out: &mut Vec<f32>) {
        for m in &self.weights {
            out.push(match *m {
                Weight::Term { power, k } => {
                    let (lo, hi) = term_range(space, k);
                    let w = ((f64::from(psi[k]) - lo) / (hi - lo)).clamp(0.0, 1.0);
                    (tau.powi(power) * w) as f32
                }
                Weight::Offset { power } => tau.powi(power) as f32,
            });
        }
    }
}

impl MorphAnimation {
    /// The morph animation of `request` at `fps` keyframes per second (module docs).
    pub fn new(model: &Model, request: &Synthesis, fps: f32) -> Result<Self> {
        if request.frames < 2 {
            return Err(Error::Config(format!(
                "at least 2 frames are needed, got {}",
                request.frames
            )));
        }
        if !(fps.is_finite() && fps > 0.0) {
            return Err(Error::Config(format!(
                "fps must be a positive number, got {fps}"
            )));
        }
        let frames = request.frames;
        let space = model.kernel_space();
        let mut face = model.face(&request.from);
        face.timing = model.request_timing(request);
        let polynomials = Polynomials::new(model, request, &mut face);
        let target_set = MorphSet::new(space, &polynomials);

        // Per keyframe: weights at the facial phase, head pose at normalized time.
        let last = (frames - 1) as f64;
        let mut weights = Vec::with_capacity(frames * target_set.targets.len());
        let mut psi = vec![0.0_f32; space.len()];
        let mut head_keys: Vec<HeadKey> = Vec::with_capacity(frames);
        for t in 0..frames {
            let tau = t as f64 / last;
            space.psi_into(face.phase_at(tau), &mut psi);
            target_set.weights_into(space, &psi, tau, &mut weights);
            if request.head_motion {
                face.head = evaluate_polynomial(&polynomials.head, tau);
                let pose = face.pose_at(tau);
                // One hemisphere, so that slerp between keys takes the short way.
                let mut rotation = pose.rotation;
                if head_keys.last().is_some_and(|k| {
                    k.rotation
                        .iter()
                        .zip(&rotation)
                        .map(|(a, b)| a * b)
                        .sum::<f32>()
                        < 0.0
                }) {
                    rotation = rotation.map(|x| -x);
                }
                let translation = [0, 1, 2].map(|i| pose.pivot[i] + pose.translation[i]);
                head_keys.push(HeadKey {
                    rotation,
                    translation,
                });
            }
        }

        let v3 = target_set.base.len();
        let mut animation = Self {
            vertex_count: model.vertex_count(),
            triangles: model.topology().triangles(),
            base: target_set.base,
            normals: Vec::new(),
            times_secs: (0..frames)
                .map(|t| (t as f64 / f64::from(fps)) as f32)
                .collect(),
            weights,
            targets: target_set.targets,
            pivot: face.pivot,
            head: request.head_motion.then_some(head_keys),
            metadata: metadata(
                model,
                request,
                fps,
                polynomials.degree,
                polynomials.neutral_step.is_some(),
            ),
        };
        let mut first = vec![0.0_f32; v3];
        animation.local_frame_into(0, &mut first);
        animation.normals = model.topology().vertex_normals(&first);
        Ok(animation)
    }

    /// Number of keyframes.
    #[must_use]
    pub fn frame_count(&self) -> usize {
        self.times_secs.len()
    }

    /// The weights of keyframe `t` (one per target).
    #[must_use]
    pub fn weights_at(&self, t: usize) -> &[f32] {
        let n = self.targets.len();
        &self.weights[t * n..(t + 1) * n]
    }

    /// Keyframe `t` in the mesh node's frame: `base + \sum_i w_i target_i` (3V).
    pub fn local_frame_into(&self, t: usize, out: &mut [f32]) {
        out.copy_from_slice(&self.base);
        for (target, &w) in self.targets.iter().zip(self.weights_at(t)) {
            if w != 0.0 {
                for (o, &d) in out.iter_mut().zip(&target.displacement) {
                    *o += w * d;
                }
            }
        }
    }

    /// Keyframe `t` in world coordinates, as a glTF viewer computes it (3V).
    pub fn frame_into(&self, t: usize, out: &mut [f32]) {
        self.local_frame_into(t, out);
        if let Some(head) = &self.head {
            let key = head[t];
            let [x, y, z, w] = key.rotation;
            let r = UnitQuaternion::new_normalize(Quaternion::new(w, x, y, z));
            let c = Vector3::from(self.pivot);
            let shift = Vector3::from(key.translation);
            for p in out.chunks_exact_mut(3) {
                let v = r * (Vector3::new(p[0], p[1], p[2]) - c) + shift;
                p.copy_from_slice(v.as_slice());
            }
        }
    }

    /// The file's bytes in `format`.
    pub fn to_bytes(&self, format: GltfFormat) -> Result<Vec<u8>> {
        let (mut root, bin) = self.document()?;
        let failed = |e: &dyn std::fmt::Display| {
            Error::Numeric(format!("serializing the glTF document: {e}"))
        };
        match format {
            GltfFormat::Glb => {
                let json_bytes = root.to_vec().map_err(|e| failed(&e))?;
                let total = 12
                    + 8
                    + json_bytes.len().next_multiple_of(4)
                    + 8
                    + bin.len().next_multiple_of(4);
                if u32::try_from(total).is_err() {
                    return Err(Error::Config(format!(
                        "the export would be {total} bytes, more than a .glb can hold (4 GiB); use fewer frames"
                    )));
                }
                let glb = ::gltf::binary::Glb {
                    header: ::gltf::binary::Header {
                        magic: *b"glTF",
                        version: 2,
                        length: total as u32,
                    },
                    json: Cow::Owned(json_bytes),
                    bin: Some(Cow::Owned(bin)),
                };
                glb.to_vec().map_err(|e| failed(&e))
            }
            GltfFormat::Gltf => {
                root.buffers[0].uri = Some(format!(
                    "data:application/octet-stream;base64,{}",
                    base64(&bin)
                ));
                root.to_vec_pretty().map_err(|e| failed(&e))
            }
        }
    }

    /// The glTF document and its binary buffer.
    fn document(&self) -> Result<(json::Root, Vec<u8>)> {
        let mut b = Builder::default();
        let mesh = self.add_mesh(&mut b)?;
        let face = b.root.push(json::Node {
            mesh: Some(mesh),
            name: Some("face".into()),
            translation: Some(self.pivot.map(|c| -c)),
            ..Default::default()
        });
        let (rotation, translation) = match &self.head {
            Some(keys) => (keys[0].rotation, keys[0].translation),
            None => ([0.0, 0.0, 0.0, 1.0], self.pivot),
        };
        let head = b.root.push(json::Node {
            children: Some(vec![face]),
            name: Some("head".into()),
            rotation: Some(json::scene::UnitQuaternion(rotation)),
            translation: Some(translation),
            ..Default::default()
        });
        let scene = b.root.push(json::Scene {
            extensions: None,
            extras: None,
            name: Some("facegen".into()),
            nodes: vec![head],
        });
        b.root.scene = Some(scene);
        self.add_animation(&mut b, face, head);

        b.root.asset = json::Asset {
            generator: Some(format!("facegen {}", env!("CARGO_PKG_VERSION"))),
            extras: raw(&value!({ "facegen": self.metadata }))?,
            ..Default::default()
        };
        let bin = std::mem::take(&mut b.bin);
        b.root.push(json::Buffer {
            byte_length: USize64::from(bin.len()),
            name: None,
            uri: None,
            extensions: None,
            extras: None,
        });
        Ok((b.root, bin))
    }

    /// The mesh: base positions and normals, triangles, material, morph targets and their names.
    fn add_mesh(&self, b: &mut Builder) -> Result<json::Index<json::Mesh>> {
        let n_targets = self.targets.len();
        let positions = b.vec3(&self.base, Some(json::buffer::Target::ArrayBuffer), true);
        let normals = b.vec3(
            &self.normals,
            Some(json::buffer::Target::ArrayBuffer),
            false,
        );
        let flat: Vec<u32> = self.triangles.iter().flatten().copied().collect();
        let indices = b.indices(&flat);
        let targets = self
            .targets
            .iter()
            .map(|t| json::mesh::MorphTarget {
                positions: Some(b.vec3(
                    &t.displacement,
                    Some(json::buffer::Target::ArrayBuffer),
                    true,
                )),
                normals: None,
                tangents: None,
            })
            .collect::<Vec<_>>();

        let material = b.root.push(json::Material {
            name: Some("skin".into()),
            double_sided: true,
            pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                base_color_factor: json::material::PbrBaseColorFactor([0.8, 0.62, 0.52, 1.0]),
                metallic_factor: json::material::StrengthFactor(0.0),
                roughness_factor: json::material::StrengthFactor(0.6),
                ..Default::default()
            },
            ..Default::default()
        });
        let target_names = value!({ "targetNames": self.targets.iter().map(|t| t.name.as_str()).collect::<Vec<_>>() });
        Ok(b.root.push(json::Mesh {
            extensions: None,
            extras: raw(&target_names)?,
            name: Some("face".into()),
            primitives: vec![json::mesh::Primitive {
                attributes: [
                    (Valid(json::mesh::Semantic::Positions), positions),
                    (Valid(json::mesh::Semantic::Normals), normals),
                ]
                .into_iter()
                .collect(),
                extensions: None,
                extras: None,
                indices: Some(indices),
                material: Some(material),
                mode: Valid(json::mesh::Mode::Triangles),
                targets: (n_targets > 0).then_some(targets),
            }],
            weights: (n_targets > 0).then(|| self.weights_at(0).to_vec()),
        }))
    }

    /// The animation: weights of `face`, translation and rotation of `head`, at every keyframe.
    fn add_animation(
        &self,
        b: &mut Builder,
        face: json::Index<json::Node>,
        head: json::Index<json::Node>,
    ) {
        let n_targets = self.targets.len();
        let times = b.floats(&self.times_secs, json::accessor::Type::Scalar, 1, true);
        let weights = b.floats(&self.weights, json::accessor::Type::Scalar, 1, false);
        let mut samplers = Vec::new();
        let mut channels = Vec::new();
        let mut channel = |output, node, property| {
            let sampler = json::Index::push(
                &mut samplers,
                json::animation::Sampler {
                    extensions: None,
                    extras: None,
                    input: times,
                    interpolation: Valid(json::animation::Interpolation::Linear),
                    output,
                },
            );
            channels.push(json::animation::Channel {
                sampler,
                target: json::animation::Target {
                    extensions: None,
                    extras: None,
                    node,
                    path: Valid(property),
                },
                extensions: None,
                extras: None,
            });
        };
        if n_targets > 0 {
            channel(weights, face, json::animation::Property::MorphTargetWeights);
        }
        if let Some(keys) = &self.head {
            let t: Vec<f32> = keys.iter().flat_map(|k| k.translation).collect();
            let r: Vec<f32> = keys.iter().flat_map(|k| k.rotation).collect();
            let t = b.floats(&t, json::accessor::Type::Vec3, 3, false);
            let r = b.floats(&r, json::accessor::Type::Vec4, 4, false);
            channel(t, head, json::animation::Property::Translation);
            channel(r, head, json::animation::Property::Rotation);
        }
        if !channels.is_empty() {
            b.root.push(json::Animation {
                extensions: None,
                extras: None,
                channels,
                name: Some("facegen".into()),
                samplers,
            });
        }
    }
}

/// `out = \sum_i a_i x_i`, accumulated in f64.
fn combine(terms: &[(f64, &[f32])]) -> Vec<f32> {
    let n = terms[0].1.len();
    (0..n)
        .map(|i| terms.iter().map(|(a, x)| a * f64::from(x[i])).sum::<f64>() as f32)
        .collect()
}

/// `\sum_j \lambda^j c_j`.
fn evaluate_polynomial(c: &[Vec<f32>], lambda: f64) -> Vec<f32> {
    let mut power = 1.0;
    let mut terms: Vec<(f64, &[f32])> = Vec::with_capacity(c.len());
    for cj in c {
        terms.push((power, cj));
        power *= lambda;
    }
    combine(&terms)
}

/// The weights of a mix by name.
fn named(names: &[String], weights: &[f32]) -> Value {
    Value::Object(
        names
            .iter()
            .cloned()
            .zip(weights.iter().map(|&w| value!(w)))
            .collect(),
    )
}

fn mix_json(model: &Model, mix: &Mix) -> Value {
    value!({
        "style": named(model.persons(), &mix.style),
        "expression": named(model.expressions(), &mix.expression),
        "geometry": named(model.persons(), &mix.geometry),
    })
}

fn metadata(
    model: &Model,
    request: &Synthesis,
    fps: f32,
    degree: usize,
    geometry_moves: bool,
) -> Value {
    value!({
        "version": env!("CARGO_PKG_VERSION"),
        "persons": model.persons(),
        "expressions": model.expressions(),
        "from": mix_json(model, &request.from),
        "to": request.to.as_ref().map(|to| mix_json(model, to)),
        "frames": request.frames,
        "fps": fps,
        "head_motion": request.head_motion,
        "kernel": model.kernel_space(),
        "pivot": model.pivot(),
        "units": "the training data's units (not rescaled)",
        "morph": {
            "lambda_degree": degree,
            "geometry_moves": geometry_moves,
            "weights": "target 'P*term' has weight lambda^P (psi_term - lo) / (hi - lo), target 'lambda^P' has weight lambda^P, lambda = t / (frames - 1); see facegen_core::export::gltf",
        },
    })
}

fn raw(v: &Value) -> Result<json::Extras> {
    serde_json::value::to_raw_value(v)
        .map(Some)
        .map_err(|e| Error::Numeric(format!("glTF extras: {e}")))
}

/// Accumulates buffer views and accessors over one binary buffer (buffer 0).
#[derive(Default)]
struct Builder {
    root: json::Root,
    bin: Vec<u8>,
}

impl Builder {
    /// A buffer view over `bytes` (4-byte aligned).
    fn view(
        &mut self,
        bytes: &[u8],
        target: Option<json::buffer::Target>,
    ) -> json::Index<json::buffer::View> {
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.bin.resize(self.bin.len().next_multiple_of(4), 0);
        self.root.push(json::buffer::View {
            buffer: json::Index::new(0),
            byte_length: USize64::from(bytes.len()),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            name: None,
            target: target.map(Valid),
            extensions: None,
            extras: None,
        })
    }

    /// A float accessor of `count = data.len() / dims` elements, with min/max when `bounds`.
    fn floats(
        &mut self,
        data: &[f32],
        type_: json::accessor::Type,
        dims: usize,
        bounds: bool,
    ) -> json::Index<json::Accessor> {
        self.float_accessor(data, type_, dims, bounds, None)
    }

    /// A VEC3 float accessor for vertex data.
    fn vec3(
        &mut self,
        data: &[f32],
        target: Option<json::buffer::Target>,
        bounds: bool,
    ) -> json::Index<json::Accessor> {
        self.float_accessor(data, json::accessor::Type::Vec3, 3, bounds, target)
    }

    fn float_accessor(
        &mut self,
        data: &[f32],
        type_: json::accessor::Type,
        dims: usize,
        bounds: bool,
        target: Option<json::buffer::Target>,
    ) -> json::Index<json::Accessor> {
        let bytes: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.view(&bytes, target);
        let (min, max) = if bounds {
            let mut lo = vec![f32::INFINITY; dims];
            let mut hi = vec![f32::NEG_INFINITY; dims];
            for e in data.chunks_exact(dims) {
                for i in 0..dims {
                    lo[i] = lo[i].min(e[i]);
                    hi[i] = hi[i].max(e[i]);
                }
            }
            // f64 of the f32: the decimal the JSON holds is exactly the value in the buffer.
            let json_of =
                |v: Vec<f32>| Value::from(v.into_iter().map(f64::from).collect::<Vec<f64>>());
            (Some(json_of(lo)), Some(json_of(hi)))
        } else {
            (None, None)
        };
        self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(data.len() / dims),
            component_type: Valid(json::accessor::GenericComponentType(
                json::accessor::ComponentType::F32,
            )),
            extensions: None,
            extras: None,
            type_: Valid(type_),
            min,
            max,
            name: None,
            normalized: false,
            sparse: None,
        })
    }

    /// A triangle index accessor (u16 when every index fits, else u32).
    fn indices(&mut self, flat: &[u32]) -> json::Index<json::Accessor> {
        let wide = flat.iter().any(|&i| i > u32::from(u16::MAX - 1));
        let (bytes, component): (Vec<u8>, _) = if wide {
            (
                flat.iter().flat_map(|i| i.to_le_bytes()).collect(),
                json::accessor::ComponentType::U32,
            )
        } else {
            (
                flat.iter()
                    .flat_map(|&i| (i as u16).to_le_bytes())
                    .collect(),
                json::accessor::ComponentType::U16,
            )
        };
        let view = self.view(&bytes, Some(json::buffer::Target::ElementArrayBuffer));
        self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(flat.len()),
            component_type: Valid(json::accessor::GenericComponentType(component)),
            extensions: None,
            extras: None,
            type_: Valid(json::accessor::Type::Scalar),
            min: None,
            max: None,
            name: None,
            normalized: false,
            sparse: None,
        })
    }
}

/// Standard base64 with padding (RFC 4648), for the `.gltf` data URI.
fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(char::from(ALPHABET[(n >> (18 - 6 * i)) as usize & 63]));
            } else {
                out.push('=');
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc_4648_vectors() {
        // RFC 4648 section 10.
        for (plain, encoded) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(plain.as_bytes()), encoded, "{plain}");
        }
    }

    #[test]
    fn term_ranges_contain_every_kernel_value() {
        for kernel in [Kernel::Gaussian, Kernel::ThinPlate] {
            let space = KernelSpace::new(kernel, 12, 1.0);
            let mut seen = vec![(f64::INFINITY, f64::NEG_INFINITY); space.len()];
            for i in 0..=4000 {
                let psi = space.psi(f64::from(i) / 4000.0);
                for (k, &p) in psi.iter().enumerate() {
                    let (lo, hi) = term_range(&space, k);
                    let p = f64::from(p);
                    assert!(
                        p >= lo - 1e-6 && p <= hi + 1e-6,
                        "{kernel} term {k}: {p} outside [{lo}, {hi}]"
                    );
                    seen[k] = (seen[k].0.min(p), seen[k].1.max(p));
                }
            }
            // The ranges are tight where the kernel reaches them (so targets are not inflated).
            for (k, (lo_seen, hi_seen)) in seen.iter().enumerate() {
                let (lo, hi) = term_range(&space, k);
                assert!(
                    (hi - hi_seen).abs() < 1e-3,
                    "{kernel} term {k}: max {hi_seen} vs {hi}"
                );
                if kernel == Kernel::ThinPlate || k >= space.centers {
                    assert!(
                        (lo - lo_seen).abs() < 1e-3,
                        "{kernel} term {k}: min {lo_seen} vs {lo}"
                    );
                }
            }
        }
    }
}
