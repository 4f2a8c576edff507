//! glTF sequences (`.glb`, `.gltf`): a mesh with morph targets and an animation of their weights,
//! sampled into frames.
//!
//! A `.glb` or `.gltf` (external buffers beside it, or data URIs) holding a mesh with morph targets
//! and an animation of their weights, as ARKit-style captures exported from Blender or a capture
//! app, and as `facegen export --format glb` writes. The mesh is the node whose mesh has morph
//! targets (when several have, the one whose weights are animated; more than one is an error); its
//! primitives (triangles) are concatenated, and the order of their `POSITION` accessors is the
//! vertex order. The animation is the first one with a `weights` channel on that node. Frames are
//! sampled at that channel's keyframe times, or, with an fps from `dataset.toml`, from its first
//! to its last keyframe at that rate; at each time the morphed mesh is moved by the node
//! transforms of the mesh node and its ancestors, animated by the same animation's translation,
//! rotation and scale channels: that is the head motion, in world coordinates. Skinned meshes,
//! other primitive modes and required extensions the `gltf` crate does not know are errors.
//! The faces of a glTF sequence are its triangles; only its vertex count is checked against the
//! dataset's topology. Without an fps from the manifest, a file whose keyframes are evenly spaced
//! states its rate.
//!
//! # Sampling
//!
//! At time `t` a vertex is `y(t) = M(t) (p + Σ_i w_i(t) d_i)`: base `POSITION` `p`, target
//! displacements `d_i`, weights `w_i(t)` from the animation's `weights` channel, and
//! `M(t) = M_root(t) ·s M_{mesh}(t)` the local transforms (`T R S`, or a static matrix) of the
//! mesh node and its ancestors, animated by the same animation's translation / rotation / scale
//! channels. That is the head motion, in world coordinates, as for the other formats.
//! Channels are sampled as the glTF spec says: `STEP`, `LINEAR` (slerp for rotations, shortest
//! arc) and `CUBICSPLINE` (Hermite, rotations renormalized), held constant before the first and
//! after the last key.
//!
//! The file is read with the `gltf` crate (JSON, validation, buffers); accessor bytes are decoded
//! here, with every offset checked, so a damaged file is an error that names it, never a panic.

use std::path::{Path, PathBuf};

use nalgebra::Vector4;

use crate::error::{Error, Result};
use crate::mesh::Topology;

use super::format::{Open, SequenceFile};
use mesh::{MeshData, Weld, read_mesh};
use scene::{Clip, describe, pick_mesh_node, read_clip};

pub(crate) use mesh::read_morph_mesh;

mod accessors;
mod animation;
mod mesh;
mod scene;

/// How glTF takes are read: which animations, and whether their vertices are welded.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GltfOptions {
    /// Merge vertices whose base position and displacements are identical (default: on).
    pub weld: bool,
    /// Read only these animations (empty: every animation; see the module docs).
    pub animations: Vec<String>,
}

impl Default for GltfOptions {
    fn default() -> Self {
        Self {
            weld: true,
            animations: Vec::new(),
        }
    }
}

/// What reading a glTF take found, for `facegen train` to say.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GltfImport {
    /// The animations used, quoted (`'KeyAction'`), the weights animation first.
    pub animations: Vec<String>,
    /// Vertices in the file (all primitives' vertex sets).
    pub file_vertices: usize,
    /// Vertices after welding (the file's count when not welded).
    pub vertices: usize,
    /// Whether the vertices were welded.
    pub welded: bool,
    /// Where each file vertex went: takes of one dataset must agree.
    weld: Weld,
}

impl GltfImport {
    /// `'KeyAction' (weights) + 'HeadAction'; 44576 vertices welded to 11248`.
    #[must_use]
    pub fn describe(&self) -> String {
        let mut animations = self.animations.clone();
        if let Some(first) = animations.first_mut() {
            first.push_str(" (weights)");
        }
        let vertices = if !self.welded {
            format!("{} vertices, not welded", self.file_vertices)
        } else if self.file_vertices == self.vertices {
            format!("{} vertices, none to weld", self.vertices)
        } else {
            format!(
                "{} vertices welded to {}",
                self.file_vertices, self.vertices
            )
        };
        format!("animations {}; {vertices}", animations.join(" + "))
    }
}

/// After welding every glTF take of a dataset must have one mesh: the same vertices in the file,
/// merged the same way. `takes`: each take's file and what reading it found.
pub(super) fn check_same_mesh<'a>(
    takes: impl IntoIterator<Item = (&'a Path, &'a GltfImport)>,
) -> Result<()> {
    let mut first: Option<(&Path, &GltfImport)> = None;
    for (path, import) in takes {
        let Some((first_path, reference)) = first else {
            first = Some((path, import));
            continue;
        };
        if !import.welded || !reference.welded || import.weld == reference.weld {
            continue;
        }
        let (here, there) = (&import.weld, &reference.weld);
        let why =
            if here.file_vertices() != there.file_vertices() || here.vertices != there.vertices {
                format!(
                    "it welds its {} vertices into {}, {} its {} into {}",
                    here.file_vertices(),
                    here.vertices,
                    first_path.display(),
                    there.file_vertices(),
                    there.vertices
                )
            } else {
                let v = here
                    .map
                    .iter()
                    .zip(&there.map)
                    .position(|(a, b)| a != b)
                    .unwrap_or(0);
                format!(
                    "it welds its vertices differently from {}: file vertex {v} becomes vertex {} \
                 here, {} there",
                    first_path.display(),
                    here.map.get(v).copied().unwrap_or_default(),
                    there.map.get(v).copied().unwrap_or_default()
                )
            };
        return Err(Error::format(
            path,
            format!(
                "{why}; after welding every take of a dataset must have the same mesh (another \
                 rig, or other export options? --no-weld reads the files' vertices as they are)"
            ),
        ));
    }
    Ok(())
}

/// Reads a glTF file's header: the glTF entry of the format table. `fps`: the rate to sample the
/// animation at (`None`: at its keyframes).
pub(super) fn open(path: &Path, open: &Open) -> Result<Box<dyn SequenceFile>> {
    Ok(Box::new(GltfHeader::read(path, open.fps, &open.gltf)?))
}

/// The most frames sampled from one file at a given fps (an hour at 30 fps).
const MAX_SAMPLED_FRAMES: usize = 108_000;

/// What was learnt from a glTF sequence before its frames are read.
#[derive(Debug)]
struct GltfHeader {
    path: PathBuf,
    options: GltfOptions,
    frames: usize,
    /// The fps asked for (frames sampled at that rate), or the file's keyframe rate when its
    /// keyframes are evenly spaced.
    fps: Option<f32>,
    /// The file's triangles (welded).
    topology: Topology,
    /// Sample times, seconds.
    times: Vec<f64>,
    import: GltfImport,
}

impl GltfHeader {
    /// Reads the file and decides the sample times: every keyframe of the `weights` channel, or,
    /// with `fps`, from its first to its last keyframe at that rate.
    fn read(path: &Path, fps: Option<f32>, options: &GltfOptions) -> Result<Self> {
        let scene = Animated::load(path, options)?;
        let keys = &scene.clip.weights.times;
        let (first, last) = (f64::from(keys[0]), f64::from(keys[keys.len() - 1]));
        let (times, fps): (Vec<f64>, _) = match fps {
            Some(fps) => {
                let step = 1.0 / f64::from(fps);
                let n = ((last - first) / step + 1e-6).floor() + 1.0;
                if n > MAX_SAMPLED_FRAMES as f64 {
                    return Err(Error::format(
                        path,
                        format!(
                            "sampling {:.3} s of animation at {fps} fps gives {n} frames, more than \
                             the {MAX_SAMPLED_FRAMES} facegen samples from one file",
                            last - first
                        ),
                    ));
                }
                let n = n as usize;
                ((0..n).map(|i| first + i as f64 * step).collect(), Some(fps))
            }
            None => (
                keys.iter().map(|&t| f64::from(t)).collect(),
                even_rate(keys),
            ),
        };
        let vertices = scene.mesh.base.len() / 3;
        Ok(Self {
            path: path.to_path_buf(),
            options: options.clone(),
            frames: times.len(),
            fps,
            topology: Topology {
                vertex_count: vertices,
                faces: scene.mesh.triangles.iter().map(|t| t.to_vec()).collect(),
            },
            times,
            import: GltfImport {
                animations: scene.clip.used.clone(),
                file_vertices: scene.weld.file_vertices(),
                vertices,
                welded: options.weld,
                weld: scene.weld,
            },
        })
    }
}

impl SequenceFile for GltfHeader {
    fn frame_count(&self) -> usize {
        self.frames
    }

    fn vertex_count(&self) -> usize {
        self.import.vertices
    }

    fn fps(&self) -> Option<f32> {
        self.fps
    }

    fn topology(&self) -> Option<&Topology> {
        Some(&self.topology)
    }

    fn gltf_import(&self) -> Option<&GltfImport> {
        Some(&self.import)
    }

    /// Samples every frame into `out` (frames x 3V, world coordinates). Reads the file again:
    /// the header keeps only the sample times and the topology, not the buffers.
    fn read_into(&self, out: &mut [f32], _scratch: &mut Vec<u8>) -> Result<()> {
        let Animated { mesh, weld, clip } = Animated::load(&self.path, &self.options)?;
        let v3 = mesh.base.len();
        if weld != self.import.weld || out.len() != self.times.len() * v3 {
            return Err(Error::format(
                &self.path,
                "the file changed while the dataset was being read",
            ));
        }
        let mut weights = vec![0.0_f32; mesh.targets.len()];
        let mut local = vec![0.0_f64; v3];
        for (frame, (&t, dest)) in self.times.iter().zip(out.chunks_exact_mut(v3)).enumerate() {
            clip.weights.sample(t, &mut weights);
            for (l, &p) in local.iter_mut().zip(&mesh.base) {
                *l = f64::from(p);
            }
            for (target, &w) in mesh.targets.iter().zip(&weights) {
                if w != 0.0 {
                    for (l, &d) in local.iter_mut().zip(target) {
                        *l += f64::from(w) * f64::from(d);
                    }
                }
            }
            let m = clip.world_from_mesh(t);
            for (v, (o, p)) in dest
                .chunks_exact_mut(3)
                .zip(local.chunks_exact(3))
                .enumerate()
            {
                let y = m * Vector4::new(p[0], p[1], p[2], 1.0);
                for (k, slot) in o.iter_mut().enumerate() {
                    let value = y[k] as f32;
                    if !value.is_finite() {
                        return Err(Error::format(
                            &self.path,
                            format!(
                                "frame {frame} (t = {t:.4} s), vertex {v}: the {} coordinate is not finite",
                                ["x", "y", "z"][k]
                            ),
                        ));
                    }
                    *slot = value;
                }
            }
        }
        Ok(())
    }
}

/// `Some(fps)` when keyframes are evenly spaced (within 0.1 % of the step), rounded to 1e-3.
fn even_rate(times: &[f32]) -> Option<f32> {
    let n = times.len();
    if n < 2 {
        return None;
    }
    let step = (f64::from(times[n - 1]) - f64::from(times[0])) / (n - 1) as f64;
    let even = step > 0.0
        && times
            .windows(2)
            .all(|w| (f64::from(w[1]) - f64::from(w[0]) - step).abs() <= 1e-3 * step);
    even.then(|| ((1000.0 / step).round() / 1000.0) as f32)
}

/// The parts of a glTF file a sequence is made of.
struct Animated {
    mesh: MeshData,
    weld: Weld,
    clip: Clip,
}

impl Animated {
    fn load(path: &Path, options: &GltfOptions) -> Result<Self> {
        let bad = |m: String| Error::format(path, m);
        let (doc, buffers) = parse(path)?;
        let buffers: Vec<&[u8]> = buffers.iter().map(|b| &b.0[..]).collect();

        let node = pick_mesh_node(&doc).map_err(bad)?;
        let mesh = node
            .mesh()
            .ok_or_else(|| bad("internal: the chosen node has no mesh".into()))?;
        let targets = mesh
            .primitives()
            .next()
            .map_or(0, |p| p.morph_targets().len());
        let clip = read_clip(&doc, &node, targets, &options.animations, &buffers).map_err(bad)?;
        if node.skin().is_some() {
            return Err(bad(format!(
                "{} is skinned; facegen reads morph targets and node transforms, not skeletons",
                describe(&node)
            )));
        }
        let mut mesh = read_mesh(&mesh, &buffers, quantized(&doc)).map_err(bad)?;
        let weld = if options.weld {
            mesh.weld()
        } else {
            mesh.unwelded()
        };
        Ok(Self { mesh, weld, clip })
    }
}

const QUANTIZATION: &str = "KHR_mesh_quantization";

/// Whether the file uses `KHR_mesh_quantization` (integer positions and displacements).
fn quantized(doc: &gltf::Document) -> bool {
    doc.extensions_used().any(|e| e == QUANTIZATION)
}

/// The file's document (validated) and buffers.
pub(super) fn parse(path: &Path) -> Result<(gltf::Document, Vec<gltf::buffer::Data>)> {
    let bad = |m: String| Error::format(path, m);
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let (json_bytes, blob) = if bytes.starts_with(b"glTF") {
        // The gltf crate subtracts the 12-byte header from the announced length unchecked.
        let announced = bytes
            .get(8..12)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]));
        if announced.is_none_or(|n| n < 12) {
            return Err(bad("not a readable .glb file: the 12-byte header is truncated or announces too short a file".into()));
        }
        let glb = gltf::binary::Glb::from_slice(&bytes)
            .map_err(|e| bad(format!("not a readable .glb file: {e}")))?;
        (
            glb.json.into_owned(),
            glb.bin.map(std::borrow::Cow::into_owned),
        )
    } else {
        (bytes, None)
    };
    let root = gltf::json::Root::from_slice(&json_bytes)
        .map_err(|e| bad(format!("not a readable glTF file: {e}")))?;
    let required = root.extensions_required.len();
    // The gltf crate's validation indexes POSITION accessors unchecked.
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            for (semantic, index) in &primitive.attributes {
                if index.value() >= root.accessors.len() {
                    return Err(bad(format!(
                        "mesh {m} primitive {p}: attribute {semantic:?} refers to accessor {}, but the file has {}",
                        index.value(),
                        root.accessors.len()
                    )));
                }
            }
        }
    }
    check_channels(&root).map_err(bad)?;
    // The gltf crate (1.4.1) does not know KHR_mesh_quantization and refuses a file that requires
    // it; facegen decodes its integer accessors itself (accessors.rs), so it is taken off the
    // list the crate checks and kept in `extensionsUsed`, where `quantized` finds it.
    let mut root = root;
    root.extensions_required.retain(|e| e != QUANTIZATION);
    if !root.extensions_used.iter().any(|e| e == QUANTIZATION)
        && root.extensions_required.len() < required
    {
        root.extensions_used.push(QUANTIZATION.to_owned());
    }
    let doc =
        gltf::Document::from_json(root).map_err(|e| bad(format!("not a valid glTF file: {e}")))?;
    let base_dir = path.parent().unwrap_or(Path::new("."));
    let buffers = gltf::import_buffers(&doc, Some(base_dir), blob)
        .map_err(|e| bad(format!("cannot load its buffers: {e}")))?;
    Ok((doc, buffers))
}

/// Checks what the gltf crate's validation (1.4.1) skips in animation channels and its accessors
/// then unwrap: each channel's target path must be one glTF defines and its node must exist
/// (found by fuzzing: `"path": "weight|"` panicked in `Channel::property`).
fn check_channels(root: &gltf::json::Root) -> Result<(), String> {
    for (a, animation) in root.animations.iter().enumerate() {
        for (c, channel) in animation.channels.iter().enumerate() {
            let target = &channel.target;
            if matches!(target.path, gltf::json::validation::Checked::Invalid) {
                return Err(format!(
                    "animation {a} channel {c}: the target path is not one of translation, rotation, scale, weights"
                ));
            }
            if target.node.value() >= root.nodes.len() {
                return Err(format!(
                    "animation {a} channel {c}: targets node {}, but the file has {}",
                    target.node.value(),
                    root.nodes.len()
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::read::{read_dataset, read_sequence};
    use serde_json::json;

    /// A triangle with two morph targets under two nodes, written as `.gltf` + `.bin`:
    /// `head` (static scale 2, translation animated (0,0,0) -> (2,0,0) over 2 s) above
    /// `face` (static rotation of 90 degrees about z, the mesh). Weights keys at 0, 1, 2 s:
    /// (0, 0), (1, 0.5), (0, 1), with `interpolation`.
    fn triangle(dir: &Path, interpolation: &str) -> PathBuf {
        let f = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let positions = f(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
        let lift = f(&[0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0]);
        let push = f(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let times = f(&[0.0, 1.0, 2.0]);
        let weights = f(&[0.0, 0.0, 1.0, 0.5, 0.0, 1.0]);
        let move_times = f(&[0.0, 2.0]);
        let moves = f(&[0.0, 0.0, 0.0, 2.0, 0.0, 0.0]);
        let mut bin = Vec::new();
        let mut views = Vec::new();
        for part in [
            &positions,
            &lift,
            &push,
            &times,
            &weights,
            &move_times,
            &moves,
        ] {
            views.push(json!({ "buffer": 0, "byteOffset": bin.len(), "byteLength": part.len() }));
            bin.extend_from_slice(part);
        }
        let accessor = |view: usize, count: usize, ty: &str| json!({ "bufferView": view, "componentType": 5126, "count": count, "type": ty });
        let mut position = accessor(0, 3, "VEC3");
        position["min"] = json!([0.0, 0.0, 0.0]);
        position["max"] = json!([1.0, 1.0, 0.0]);
        let mut lift_accessor = accessor(1, 3, "VEC3");
        lift_accessor["min"] = json!([0.0, 0.0, 1.0]);
        lift_accessor["max"] = json!([0.0, 0.0, 1.0]);
        let mut push_accessor = accessor(2, 3, "VEC3");
        push_accessor["min"] = json!([0.0, 0.0, 0.0]);
        push_accessor["max"] = json!([1.0, 0.0, 0.0]);
        let mut time_accessor = accessor(3, 3, "SCALAR");
        time_accessor["min"] = json!([0.0]);
        time_accessor["max"] = json!([2.0]);
        let mut move_time_accessor = accessor(5, 2, "SCALAR");
        move_time_accessor["min"] = json!([0.0]);
        move_time_accessor["max"] = json!([2.0]);
        let s = std::f32::consts::FRAC_1_SQRT_2;
        let doc = json!({
            "asset": { "version": "2.0" },
            "buffers": [{ "uri": "triangle.bin", "byteLength": bin.len() }],
            "bufferViews": views,
            "accessors": [position, lift_accessor, push_accessor, time_accessor, accessor(4, 6, "SCALAR"), move_time_accessor, accessor(6, 2, "VEC3")],
            "meshes": [{ "primitives": [{ "attributes": { "POSITION": 0 }, "targets": [{ "POSITION": 1 }, { "POSITION": 2 }] }] }],
            "nodes": [
                { "name": "head", "children": [1], "scale": [2.0, 2.0, 2.0] },
                { "name": "face", "mesh": 0, "rotation": [0.0, 0.0, s, s] }
            ],
            "scenes": [{ "nodes": [0] }],
            "scene": 0,
            "animations": [{
                "samplers": [
                    { "input": 3, "output": 4, "interpolation": interpolation },
                    { "input": 5, "output": 6 }
                ],
                "channels": [
                    { "sampler": 0, "target": { "node": 1, "path": "weights" } },
                    { "sampler": 1, "target": { "node": 0, "path": "translation" } }
                ]
            }]
        });
        std::fs::write(dir.join("triangle.bin"), bin).unwrap();
        let path = dir.join("triangle.gltf");
        std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
        path
    }

    /// World position of a local point at time `t` in [`triangle`], by hand:
    /// `T(t) S R p` with `T(t) = (t, 0, 0)`, `S = 2`, `R` = 90 degrees about z.
    fn by_hand(p: [f32; 3], t: f32) -> [f32; 3] {
        let r = [-p[1], p[0], p[2]];
        [2.0 * r[0] + t, 2.0 * r[1], 2.0 * r[2]]
    }

    fn close(a: &[f32], b: &[f32]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5)
    }

    #[test]
    fn morph_weights_and_ancestor_transforms_are_applied_at_each_keyframe() {
        let dir = tempfile::tempdir().unwrap();
        let path = triangle(dir.path(), "LINEAR");
        let (topology, frames) = read_sequence(&path).unwrap();
        assert_eq!(
            topology,
            Topology {
                vertex_count: 3,
                faces: vec![vec![0, 1, 2]]
            }
        );
        assert_eq!(frames.count, 3);
        // t = 1 s: weights (1, 0.5): vertex 0 = (0,0,0) + (0,0,1) + 0.5 (1,0,0).
        let expected = |t: f32, w: [f32; 2]| -> Vec<f32> {
            let local = [[w[1], 0.0, w[0]], [1.0, 0.0, w[0]], [0.0, 1.0, w[0]]];
            local.iter().flat_map(|&p| by_hand(p, t)).collect()
        };
        assert!(
            close(frames.frame(0), &expected(0.0, [0.0, 0.0])),
            "{:?}",
            frames.frame(0)
        );
        assert!(
            close(frames.frame(1), &expected(1.0, [1.0, 0.5])),
            "{:?}",
            frames.frame(1)
        );
        assert!(
            close(frames.frame(2), &expected(2.0, [0.0, 1.0])),
            "{:?}",
            frames.frame(2)
        );
        assert!(
            close(&frames.frame(1)[..3], &[1.0, 1.0, 2.0]),
            "{:?}",
            &frames.frame(1)[..3]
        );
    }

    #[test]
    fn an_fps_from_the_manifest_resamples_between_keyframes() {
        let dir = tempfile::tempdir().unwrap();
        let seq = dir.path().join("data");
        std::fs::create_dir(&seq).unwrap();
        triangle(&seq, "LINEAR");
        std::fs::write(
            dir.path().join("dataset.toml"),
            "fps = 4\n[[sequence]]\nperson = \"p\"\nexpression = \"e\"\npath = \"data/triangle.gltf\"\n",
        )
        .unwrap();
        let data = read_dataset(dir.path()).unwrap();
        let s = &data.sequences[0];
        assert_eq!((s.frames.count, s.fps), (9, Some(4.0)));
        // t = 0.5 s: weights (0.5, 0.25), head at (0.5, 0, 0): vertex 0 local (0.25, 0, 0.5).
        assert!(
            close(&s.frames.frame(2)[..3], &by_hand([0.25, 0.0, 0.5], 0.5)),
            "{:?}",
            &s.frames.frame(2)[..3]
        );
        // Without a manifest fps the evenly spaced keys give the rate.
        let (_, frames) = read_sequence(&seq.join("triangle.gltf")).unwrap();
        assert_eq!(frames.count, 3);
        assert_eq!(
            GltfHeader::read(&seq.join("triangle.gltf"), None, &GltfOptions::default())
                .unwrap()
                .fps,
            Some(1.0)
        );
    }

    type Damage = Box<dyn Fn(&mut serde_json::Value)>;

    #[test]
    fn damaged_files_are_errors_that_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = triangle(dir.path(), "LINEAR");
        let text = std::fs::read_to_string(&path).unwrap();
        let mut doc: serde_json::Value = serde_json::from_str(&text).unwrap();
        let cases: Vec<(&str, Damage)> = vec![
            (
                "accessor 99",
                Box::new(|d| d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(99)),
            ),
            (
                "no mesh with morph targets",
                Box::new(|d| {
                    d["meshes"][0]["primitives"][0]
                        .as_object_mut()
                        .unwrap()
                        .retain(|k, _| k != "targets");
                }),
            ),
            (
                "no animation of their weights",
                Box::new(|d| d.as_object_mut().unwrap().retain(|k, _| k != "animations")),
            ),
            (
                "do not fit in its buffer view",
                Box::new(|d| d["bufferViews"][0]["byteLength"] = json!(4)),
            ),
            (
                "lies beyond its buffer",
                Box::new(|d| d["bufferViews"][0]["byteOffset"] = json!(1000)),
            ),
            (
                "keyframe times must increase",
                Box::new(|d| {
                    d["bufferViews"][3]["byteOffset"] = d["bufferViews"][4]["byteOffset"].clone();
                }),
            ),
            (
                "values for 3 keyframes",
                Box::new(|d| d["accessors"][4]["count"] = json!(5)),
            ),
            (
                "two parents",
                Box::new(|d| d["nodes"][1]["children"] = json!([1])),
            ),
            (
                "skinned",
                Box::new(|d| {
                    d["nodes"][1]["skin"] = json!(0);
                    d["skins"] = json!([{ "joints": [0] }]);
                }),
            ),
            (
                "not a valid glTF file",
                Box::new(|d| d["animations"][0]["samplers"][0]["interpolation"] = json!("SMOOTH")),
            ),
            (
                "cannot load its buffers",
                Box::new(|d| d["buffers"][0]["uri"] = json!("missing.bin")),
            ),
        ];
        for (expected, damage) in cases {
            let original = doc.clone();
            damage(&mut doc);
            std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
            let e = read_sequence(&path).unwrap_err().to_string();
            assert!(
                e.contains("triangle.gltf") && e.contains(expected),
                "expected '{expected}', got: {e}"
            );
            doc = original;
        }
        std::fs::write(&path, "{ not json").unwrap();
        assert!(
            read_sequence(&path)
                .unwrap_err()
                .to_string()
                .contains("not a readable glTF file")
        );
    }

    #[test]
    fn an_accessor_may_not_ask_for_more_than_its_buffers_hold() {
        let dir = tempfile::tempdir().unwrap();
        let path = triangle(dir.path(), "LINEAR");
        let text = std::fs::read_to_string(&path).unwrap();
        let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
        let position = doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
            .as_u64()
            .unwrap() as usize;
        let cases: Vec<(&str, Damage)> = vec![
            // Without a buffer view an accessor is zeros (and its sparse values): 30 million
            // elements from a few bytes of JSON would be 720 MB of f64.
            (
                "without a buffer view: more than the file's buffers hold",
                Box::new(move |d| {
                    let a = d["accessors"][position].as_object_mut().unwrap();
                    a.remove("bufferView");
                    a.remove("byteOffset");
                    a.insert("count".into(), json!(30_000_000));
                    // Valid glTF: zeros with one sparse value.
                    a.insert(
                        "sparse".into(),
                        json!({
                            "count": 1,
                            "indices": {"bufferView": 0, "componentType": 5125},
                            "values": {"bufferView": 0},
                        }),
                    );
                }),
            ),
            // Offsets near the top of usize: checked arithmetic, not an overflow.
            (
                "do not fit in its buffer view",
                Box::new(move |d| {
                    d["accessors"][position]["byteOffset"] = json!(u64::MAX - 4);
                }),
            ),
            (
                "sparse indices lie beyond their buffer view",
                Box::new(move |d| {
                    d["accessors"][position]["sparse"] = json!({
                        "count": 1,
                        "indices": {"bufferView": 0, "byteOffset": u64::MAX - 2, "componentType": 5125},
                        "values": {"bufferView": 0},
                    });
                }),
            ),
        ];
        for (expected, damage) in cases {
            let mut damaged = doc.clone();
            damage(&mut damaged);
            std::fs::write(&path, serde_json::to_vec(&damaged).unwrap()).unwrap();
            let e = read_sequence(&path).unwrap_err().to_string();
            assert!(
                e.contains("triangle.gltf") && e.contains(expected),
                "expected '{expected}', got: {e}"
            );
        }
    }

    /// [`triangle`] with its head motion moved to a second animation, as Blender writes one
    /// animation per object: `face` (weights) and `head` (translation).
    fn split_clips(path: &Path, edit: impl Fn(&mut serde_json::Value)) {
        let mut doc: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        let both = doc["animations"][0].clone();
        doc["animations"] = json!([
            { "name": "face", "samplers": [both["samplers"][0]], "channels": [both["channels"][0]] },
            { "name": "head", "samplers": [both["samplers"][1]],
              "channels": [{ "sampler": 0, "target": both["channels"][1]["target"] }] }
        ]);
        edit(&mut doc);
        std::fs::write(path, serde_json::to_vec(&doc).unwrap()).unwrap();
    }

    #[test]
    fn head_motion_in_another_animation_over_the_same_time_range_is_applied() {
        let dir = tempfile::tempdir().unwrap();
        let path = triangle(dir.path(), "LINEAR");
        let (_, together) = read_sequence(&path).unwrap();
        split_clips(&path, |_| {});
        let (_, split) = read_sequence(&path).unwrap();
        assert_eq!(together, split);
        let header = GltfHeader::read(&path, None, &GltfOptions::default()).unwrap();
        assert_eq!(header.import.animations, ["'face'", "'head'"]);
        assert_eq!(
            header.import.describe(),
            "animations 'face' (weights) + 'head'; 3 vertices, none to weld"
        );
        // Naming the weights' clip still finds its head motion.
        let named = GltfOptions {
            animations: vec!["face".into()],
            ..GltfOptions::default()
        };
        let header = GltfHeader::read(&path, None, &named).unwrap();
        assert_eq!(header.import.animations, ["'face'", "'head'"]);
    }

    /// The animations a read of `path` uses with `--animation` names `names`, or its error.
    fn animations_used(path: &Path, names: &[&str]) -> std::result::Result<Vec<String>, String> {
        let options = GltfOptions {
            animations: names.iter().map(|&n| n.to_owned()).collect(),
            ..GltfOptions::default()
        };
        GltfHeader::read(path, None, &options)
            .map(|h| h.import.animations)
            .map_err(|e| e.to_string())
    }

    #[test]
    fn node_motion_that_does_not_match_the_weights_is_an_error_that_says_so() {
        let dir = tempfile::tempdir().unwrap();
        let path = triangle(dir.path(), "LINEAR");
        let text = std::fs::read_to_string(&path).unwrap();
        let read = |names: &[&str]| animations_used(&path, names);
        // The head clip runs 0-4 s (its time accessor's second key moved), the weights 0-2 s.
        split_clips(&path, |d| {
            d["bufferViews"][5]["byteOffset"] = d["bufferViews"][3]["byteOffset"].clone();
            d["accessors"][5]["max"] = json!([1.0]);
        });
        // Accessor 5 now holds the weights' first two times (0, 1): inside the range, fine.
        assert_eq!(read(&[]).unwrap(), ["'face'", "'head'"]);
        std::fs::write(&path, &text).unwrap();
        split_clips(&path, |d| {
            // A head clip of its own length: keys 0..2 of the weights' times scaled by 2.
            d["accessors"].as_array_mut().unwrap().push(json!({
                "bufferView": 3, "componentType": 5126, "count": 2, "type": "SCALAR",
                "byteOffset": 4, "min": [1.0], "max": [2.0]
            }));
            d["animations"][1]["samplers"][0]["input"] = json!(7);
            d["animations"][0]["samplers"][0]["input"] = json!(3);
            // The weights run 0-2 s; make them run 0-1 s by keeping two keys.
            d["accessors"][3]["count"] = json!(2);
            d["accessors"][3]["max"] = json!([1.0]);
            d["accessors"][4]["count"] = json!(4);
        });
        let e = read(&[]).unwrap_err();
        assert!(
            e.contains("triangle.gltf")
                && e.contains(
                    "node 0 'head' translation cannot be matched to the weights' time range"
                )
                && e.contains("'head' runs 1.000-2.000 s")
                && e.contains("run 0.000-1.000 s"),
            "{e}"
        );
        for names in [&["face", "head"][..], &["face"]] {
            let e = read(names).unwrap_err();
            assert!(e.contains("cannot be matched"), "{e}");
        }
        let e = read(&["tail"]).unwrap_err();
        assert!(
            e.contains("no animation named 'tail' (the file's animations: 'face', 'head')"),
            "{e}"
        );
    }

    #[test]
    fn two_clips_are_an_error_unless_one_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let path = triangle(dir.path(), "LINEAR");
        split_clips(&path, |d| {
            let mut other = d["animations"][0].clone();
            other["name"] = json!("frown");
            d["animations"].as_array_mut().unwrap().push(other);
            let mut head = d["animations"][1].clone();
            head["name"] = json!("frown_head");
            d["animations"].as_array_mut().unwrap().push(head);
        });
        let read = |names: &[&str]| animations_used(&path, names);
        let e = read(&[]).unwrap_err();
        assert!(
            e.contains("2 animations animate the weights of node 1 'face' ('face', 'frown')")
                && e.contains("--animation"),
            "{e}"
        );
        // Naming the weights' clip alone leaves two head clips over its range; with its head
        // clip named too, both.
        let e = read(&["face"]).unwrap_err();
        assert!(
            e.contains("node 0 'head' translation is animated by 'head' and 'frown_head'"),
            "{e}"
        );
        assert_eq!(read(&["face", "head"]).unwrap(), ["'face'", "'head'"]);
        // Both head clips over the range: ambiguous.
        let e = read(&["face", "head", "frown_head"]).unwrap_err();
        assert!(
            e.contains("node 0 'head' translation is animated by 'head' and 'frown_head'"),
            "{e}"
        );
    }

    #[test]
    fn a_take_that_welds_differently_is_an_error_naming_it() {
        let import = |map: Vec<u32>| {
            let vertices = map.iter().max().map_or(0, |&m| m as usize + 1);
            GltfImport {
                animations: vec!["'face'".into()],
                file_vertices: map.len(),
                vertices,
                welded: true,
                weld: Weld {
                    map,
                    vertices,
                    dropped_triangles: 0,
                },
            }
        };
        let (a, b) = (Path::new("p/smile.glb"), Path::new("q/smile.glb"));
        let first = import(vec![0, 1, 0, 2]);
        assert!(check_same_mesh([(a, &first), (b, &import(vec![0, 1, 0, 2]))]).is_ok());
        let e = check_same_mesh([(a, &first), (b, &import(vec![0, 1, 2, 3]))])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("q/smile.glb")
                && e.contains("welds its 4 vertices into 4, p/smile.glb its 4 into 3"),
            "{e}"
        );
        let e = check_same_mesh([(a, &first), (b, &import(vec![0, 1, 2, 0]))])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("welds its vertices differently from p/smile.glb: file vertex 2"),
            "{e}"
        );
    }
}
