//! glTF 2.0 export: a synthesized sequence as one morph-target animation, nothing baked per frame.
//!
//! The morph targets, their weights and the head keys come from [`MorphAnimation`]
//! ([`super::morph`]); this module lays them out as a glTF document.
//!
//! # The file
//!
//! - One mesh, one primitive: `POSITION` (the base), `NORMAL` ([`MorphAnimation::normals`]),
//!   `indices` (the model's polygons, fan-triangulated), one morph target per column above, named
//!   in `mesh.extras.targetNames` (`rbf07`, `lambda*cos`, `lambda²`, ...), each with `NORMAL`
//!   deltas where the animation has them
//!   ([`MorphAnimation::fit_normal_deltas`]), initial `mesh.weights` = frame 0.
//! - Two nodes: `head` (translation `c + r_t`, rotation `R_t`) above `face` (the mesh,
//!   translation `-c`), so `world = R_t (x - c) + c + r_t`: the model's head pose about its pivot
//!   `c` ([`crate::Pose`]). Without head motion `head` stays at translation `c`: the identity.
//! - One animation, keyframe times `t / fps` seconds, LINEAR: a `weights` channel on `face` and,
//!   with head motion, `translation` and `rotation` channels on `head` (rotation LINEAR is slerp;
//!   quaternions are kept on one hemisphere).
//! - Units are the animation's: [`crate::export::write`] writes metres (glTF's unit) where the
//!   model knows its units ([`crate::export::ExportOptions::units`]).
//!   `asset.extras.facegen.units` records the units written (`m`, `cm`, `mm`) where known, and
//!   `source_units` the training data's.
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
use serde_json::{Value, json as value};

use super::morph::MorphAnimation;
use crate::model::Model;
use crate::synthesize::Synthesis;
use crate::{Error, Result};

/// Which glTF container to write.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GltfFormat {
    /// Binary glTF (`.glb`): JSON chunk plus binary chunk.
    Glb,
    /// glTF JSON (`.gltf`) with the buffer embedded as a base64 data URI.
    Gltf,
}

/// How to write a glTF export.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GltfOptions {
    /// `.glb` or `.gltf`.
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

/// What [`write_gltf`] wrote.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GltfSummary {
    /// Keyframes.
    pub frames: usize,
    /// Morph targets.
    pub targets: usize,
    /// Vertices of the mesh.
    pub vertices: usize,
    /// Size of the file.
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
    write_animation(path, &animation, options.format)
}

/// Writes a morph animation (e.g. one [`MorphAnimation::rescale`]d to other units) to `path` in
/// `format` (temporary file + rename: never half-written).
pub fn write_animation(
    path: &Path,
    animation: &MorphAnimation,
    format: GltfFormat,
) -> Result<GltfSummary> {
    let bytes = animation.to_bytes(format)?;
    crate::fs::write_atomically(path, |w| w.write_all(&bytes))?;
    Ok(GltfSummary {
        frames: animation.frame_count(),
        targets: animation.targets.len(),
        vertices: animation.vertex_count,
        bytes: bytes.len(),
    })
}

impl MorphAnimation {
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
                normals: t
                    .normals
                    .as_ref()
                    .map(|n| b.vec3(n, Some(json::buffer::Target::ArrayBuffer), false)),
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

/// `v` as glTF extras.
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
}
