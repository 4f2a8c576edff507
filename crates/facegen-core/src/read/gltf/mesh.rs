//! A glTF mesh with morph targets: its primitives gathered into one vertex set, and welded.
//!
//! Primitives are gathered in order. Primitives that share their vertex set (the same `POSITION`
//! accessor and the same target accessors, as three.js's `GLTFExporter` writes a mesh with
//! several materials) add their triangles to it once; other primitives add their vertices after
//! the ones before. A target without `POSITION` moves nothing.
//!
//! # Welding
//!
//! Exporters split a vertex wherever a face corner differs in anything (a flat-shaded normal, a
//! UV seam, a material border): Blender 3.4 writes the ICT head's 11,248 vertices as 44,576 when
//! it is flat-shaded. Welding merges the vertices whose base position and every target
//! displacement are identical (bit for bit, `-0` equal to `0`), keeping the first occurrence's
//! place: welded vertex `j` is the `j`-th distinct vertex in file order. Merged vertices move
//! together in every frame, so the welded mesh samples to exactly the same surface; triangles
//! that welding leaves with a repeated corner had zero area in every frame and are dropped.

use std::collections::HashMap;
use std::hash::{Hash, Hasher};
use std::path::Path;

use gltf::accessor::{DataType, Dimensions};

use crate::error::{Error, Result};

use super::accessors::{read_components, read_vec3};

/// A glTF mesh's vertices, targets and triangles, one vertex set for all its primitives.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct MeshData {
    /// Base positions, 3V (the mesh node's frame).
    pub base: Vec<f32>,
    /// Target displacements, 3V each.
    pub targets: Vec<Vec<f32>>,
    pub triangles: Vec<[u32; 3]>,
}

/// How welding changed a mesh: the file's vertex count and where each file vertex went.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(super) struct Weld {
    /// Welded index of each file vertex (first-occurrence order); the identity when not welded.
    pub map: Vec<u32>,
    /// Distinct vertices (`map`'s largest entry + 1).
    pub vertices: usize,
    /// Triangles dropped because welding left them with a repeated corner.
    pub dropped_triangles: usize,
}

impl Weld {
    /// The file's vertex count.
    pub fn file_vertices(&self) -> usize {
        self.map.len()
    }
}

/// A primitive's vertex set: its `POSITION` accessor and its targets' (`None`: no `POSITION`).
type SetKey = (usize, Vec<Option<usize>>);

/// Base positions, target displacements and triangles of all primitives in one vertex set.
/// `quantized`: the file uses `KHR_mesh_quantization` (integer positions and displacements).
pub(super) fn read_mesh(
    mesh: &gltf::Mesh,
    buffers: &[&[u8]],
    quantized: bool,
) -> Result<MeshData, String> {
    let name = mesh.name().map_or_else(
        || format!("mesh {}", mesh.index()),
        |n| format!("mesh '{n}'"),
    );
    let mut data = MeshData {
        base: Vec::new(),
        targets: Vec::new(),
        triangles: Vec::new(),
    };
    // Each vertex set read: its accessors, its first vertex and its vertex count.
    let mut sets: Vec<(SetKey, usize, usize)> = Vec::new();
    for (p, primitive) in mesh.primitives().enumerate() {
        let what = format!("{name} primitive {p}");
        if primitive.mode() != gltf::mesh::Mode::Triangles {
            return Err(format!(
                "{what}: mode {:?}; facegen reads triangle meshes",
                primitive.mode()
            ));
        }
        let position = primitive
            .get(&gltf::Semantic::Positions)
            .ok_or_else(|| format!("{what} has no POSITION"))?;
        let morph: Vec<_> = primitive.morph_targets().collect();
        if p == 0 {
            data.targets = vec![Vec::new(); morph.len()];
        } else if morph.len() != data.targets.len() {
            return Err(format!(
                "{what} has {} morph targets, primitive 0 has {}; glTF requires the same number",
                morph.len(),
                data.targets.len()
            ));
        }
        let key = (
            position.index(),
            morph
                .iter()
                .map(|t| t.positions().map(|a| a.index()))
                .collect::<Vec<_>>(),
        );
        let (offset, count) =
            if let Some(&(_, offset, count)) = sets.iter().find(|(k, _, _)| *k == key) {
                (offset, count)
            } else {
                {
                    let positions =
                        read_vec3(&position, buffers, &format!("{what} POSITION"), quantized)?;
                    let count = positions.len() / 3;
                    let offset = data.base.len() / 3;
                    for (i, (target, out)) in morph.iter().zip(&mut data.targets).enumerate() {
                        match target.positions() {
                            Some(a) => {
                                let d = read_vec3(
                                    &a,
                                    buffers,
                                    &format!("{what} target {i} POSITION"),
                                    quantized,
                                )?;
                                if d.len() != positions.len() {
                                    return Err(format!(
                                        "{what} target {i}: {} displacements for {count} vertices",
                                        d.len() / 3
                                    ));
                                }
                                out.extend_from_slice(&d);
                            }
                            None => out.resize(out.len() + positions.len(), 0.0),
                        }
                    }
                    data.base.extend_from_slice(&positions);
                    sets.push((key, offset, count));
                    (offset, count)
                }
            };
        let indices = read_indices(&primitive, count, buffers, &what)?;
        data.triangles.extend(
            indices
                .chunks_exact(3)
                .map(|t| [t[0], t[1], t[2]].map(|i| i + offset as u32)),
        );
    }
    if data.base.is_empty() {
        return Err(format!("{name} has no vertices"));
    }
    Ok(data)
}

/// A primitive's triangle corners (its vertices in order without indices), each checked to lie
/// within its `count` vertices.
fn read_indices(
    primitive: &gltf::Primitive,
    count: usize,
    buffers: &[&[u8]],
    what: &str,
) -> Result<Vec<u32>, String> {
    let indices: Vec<u32> = match primitive.indices() {
        Some(a) => {
            if !matches!(a.dimensions(), Dimensions::Scalar)
                || !matches!(a.data_type(), DataType::U8 | DataType::U16 | DataType::U32)
            {
                return Err(format!("{what}: indices must be unsigned integer scalars"));
            }
            let values =
                read_components(&a, buffers).map_err(|e| format!("{what} indices: {e}"))?;
            values.iter().map(|&i| i as u32).collect()
        }
        None => (0..count as u32).collect(),
    };
    if !indices.len().is_multiple_of(3) {
        return Err(format!(
            "{what}: {} indices do not form triangles",
            indices.len()
        ));
    }
    if let Some(&bad) = indices.iter().find(|&&i| i as usize >= count) {
        return Err(format!(
            "{what}: index {bad} refers beyond its {count} vertices"
        ));
    }
    Ok(indices)
}

/// The bits of a coordinate, with `-0` and `0` one value.
fn bits(x: f32) -> u32 {
    if x == 0.0 { 0 } else { x.to_bits() }
}

impl MeshData {
    /// Merges vertices whose base position and every displacement are identical (module docs),
    /// in first-occurrence order, and returns what it did.
    pub fn weld(&mut self) -> Weld {
        let n = self.base.len() / 3;
        let row = |v: usize| {
            self.base[3 * v..3 * v + 3]
                .iter()
                .chain(self.targets.iter().flat_map(move |t| &t[3 * v..3 * v + 3]))
                .map(|&x| bits(x))
        };
        let hash = |v: usize| {
            let mut h = std::collections::hash_map::DefaultHasher::new();
            for b in row(v) {
                b.hash(&mut h);
            }
            h.finish()
        };
        // Distinct vertices by hash; each bucket holds (file vertex, welded index).
        let mut buckets: HashMap<u64, Vec<(usize, u32)>> = HashMap::with_capacity(n);
        let mut map = Vec::with_capacity(n);
        let mut kept: Vec<usize> = Vec::new();
        for v in 0..n {
            let bucket = buckets.entry(hash(v)).or_default();
            let same = bucket
                .iter()
                .find(|&&(u, _)| row(u).eq(row(v)))
                .map(|&(_, j)| j);
            let j = same.unwrap_or_else(|| {
                let j = kept.len() as u32;
                kept.push(v);
                bucket.push((v, j));
                j
            });
            map.push(j);
        }
        let gather = |values: &[f32]| -> Vec<f32> {
            kept.iter()
                .flat_map(|&v| values[3 * v..3 * v + 3].iter().copied())
                .collect()
        };
        self.base = gather(&self.base);
        for t in &mut self.targets {
            *t = gather(t);
        }
        let before = self.triangles.len();
        self.triangles = self
            .triangles
            .iter()
            .map(|t| t.map(|i| map[i as usize]))
            .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
            .collect();
        Weld {
            vertices: kept.len(),
            dropped_triangles: before - self.triangles.len(),
            map,
        }
    }

    /// What not welding a mesh of `n` vertices records: every vertex its own.
    pub fn unwelded(&self) -> Weld {
        let n = self.base.len() / 3;
        Weld {
            map: (0..n as u32).collect(),
            vertices: n,
            dropped_triangles: 0,
        }
    }
}

/// A glTF file's face mesh with its named morph targets, welded as takes are: rig input.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct MorphMesh {
    /// Base `POSITION`, 3V, in the mesh node's own frame (no node transform applied).
    pub positions: Vec<f32>,
    /// Target displacements, 3V each, in the order of the file's targets.
    pub targets: Vec<Vec<f32>>,
    /// `mesh.extras.targetNames` where the file has them, else `target_0`, `target_1`, ...
    pub names: Vec<String>,
    /// The faces, welded vertex indices.
    pub triangles: Vec<[u32; 3]>,
}

/// Reads the face mesh of a glTF file (the node whose mesh has morph targets, chosen as for a
/// take) with its morph targets and their names, welded; no animation is needed.
pub(crate) fn read_morph_mesh(path: &Path) -> Result<MorphMesh> {
    let bad = |m: String| Error::format(path, m);
    let (doc, buffers) = super::parse(path)?;
    let buffers: Vec<&[u8]> = buffers.iter().map(|b| &b.0[..]).collect();
    let node = super::scene::pick_mesh_node(&doc).map_err(bad)?;
    let mesh = node
        .mesh()
        .ok_or_else(|| bad("internal: the chosen node has no mesh".into()))?;
    let mut data = read_mesh(&mesh, &buffers, super::quantized(&doc)).map_err(bad)?;
    data.weld();
    let names = target_names(&mesh, data.targets.len()).map_err(bad)?;
    Ok(MorphMesh {
        positions: data.base,
        targets: data.targets,
        names,
        triangles: data.triangles,
    })
}

/// `mesh.extras.targetNames` (one string per target), or `target_i` without it.
fn target_names(mesh: &gltf::Mesh, count: usize) -> Result<Vec<String>, String> {
    let fallback = || (0..count).map(|i| format!("target_{i}")).collect();
    let Some(extras) = mesh.extras().as_ref() else {
        return Ok(fallback());
    };
    let value: serde_json::Value = serde_json::from_str(extras.get())
        .map_err(|e| format!("mesh {}: extras are not JSON: {e}", mesh.index()))?;
    match value.get("targetNames") {
        None => Ok(fallback()),
        Some(serde_json::Value::Array(names)) if names.len() == count => names
            .iter()
            .map(|n| {
                n.as_str().map(str::to_owned).ok_or_else(|| {
                    format!(
                        "mesh {}: extras.targetNames holds a non-string",
                        mesh.index()
                    )
                })
            })
            .collect(),
        Some(other) => Err(format!(
            "mesh {}: extras.targetNames must be {count} strings (one per target), found {other}",
            mesh.index()
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    /// A unit square as two triangles written flat-shaded: every corner its own vertex (6),
    /// plus one vertex of its own that a target moves apart from its twin. Two targets:
    /// `lift` moves every vertex up by 1, `pinch` moves vertex 0 (and its copies) by (0.5, 0, 0)
    /// and the seventh vertex, a copy of corner 2's position, by 0.25 in z: it stays apart.
    fn split_square(dir: &Path, names: Option<serde_json::Value>) -> std::path::PathBuf {
        let f = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let corners = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ];
        // Triangles (0 1 2) and (0 2 3), corner by corner, then a twin of corner 2.
        let order = [0, 1, 2, 0, 2, 3, 2];
        let positions: Vec<f32> = order.iter().flat_map(|&c| corners[c]).collect();
        let lift: Vec<f32> = order.iter().flat_map(|_| [0.0, 0.0, 1.0]).collect();
        let pinch: Vec<f32> = order
            .iter()
            .enumerate()
            .flat_map(|(i, &c)| match (i, c) {
                (6, _) => [0.0, 0.0, 0.25],
                (_, 0) => [0.5, 0.0, -0.0],
                _ => [0.0, 0.0, 0.0],
            })
            .collect();
        let indices: Vec<u8> = [0_u16, 1, 2, 3, 4, 5, 4, 6, 6]
            .iter()
            .flat_map(|i| i.to_le_bytes())
            .collect();
        let mut bin = Vec::new();
        let mut views = Vec::new();
        for part in [f(&positions), f(&lift), f(&pinch), indices] {
            views.push(json!({ "buffer": 0, "byteOffset": bin.len(), "byteLength": part.len() }));
            bin.extend_from_slice(&part);
            while bin.len() % 4 != 0 {
                bin.push(0);
            }
        }
        let vec3 = |view: usize| json!({ "bufferView": view, "componentType": 5126, "count": 7, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 1] });
        let mut mesh = json!({ "primitives": [{ "attributes": { "POSITION": 0 }, "indices": 3, "targets": [{ "POSITION": 1 }, { "POSITION": 2 }] }] });
        if let Some(names) = names {
            mesh["extras"] = json!({ "targetNames": names });
        }
        let doc = json!({
            "asset": { "version": "2.0" },
            "buffers": [{ "uri": "square.bin", "byteLength": bin.len() }],
            "bufferViews": views,
            "accessors": [vec3(0), vec3(1), vec3(2), { "bufferView": 3, "componentType": 5123, "count": 9, "type": "SCALAR" }],
            "meshes": [mesh],
            "nodes": [{ "name": "face", "mesh": 0 }],
            "scenes": [{ "nodes": [0] }],
        });
        std::fs::write(dir.join("square.bin"), bin).unwrap();
        let path = dir.join("square.gltf");
        std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
        path
    }

    #[test]
    fn read_morph_mesh_welds_split_corners_and_names_the_targets() {
        let dir = tempfile::tempdir().unwrap();
        let path = split_square(dir.path(), Some(json!(["lift", "pinch"])));
        let mesh = read_morph_mesh(&path).unwrap();
        // Corners 0, 1, 2, 3 in first-occurrence order, then the seventh vertex (its own pinch);
        // the last triangle (4 6 6) of the file is degenerate and dropped.
        assert_eq!(mesh.names, ["lift", "pinch"]);
        assert_eq!(
            mesh.positions,
            [
                0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0
            ]
        );
        assert_eq!(mesh.triangles, [[0, 1, 2], [0, 2, 3]]);
        assert_eq!(mesh.targets[0], [0.0, 0.0, 1.0].repeat(5));
        assert_eq!(
            mesh.targets[1],
            [
                0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.25
            ]
        );
        let unnamed = split_square(dir.path(), None);
        assert_eq!(
            read_morph_mesh(&unnamed).unwrap().names,
            ["target_0", "target_1"]
        );
        let wrong = split_square(dir.path(), Some(json!(["lift"])));
        let e = read_morph_mesh(&wrong).unwrap_err().to_string();
        assert!(
            e.contains("square.gltf") && e.contains("targetNames must be 2 strings"),
            "{e}"
        );
    }

    #[test]
    fn unwelded_keeps_every_file_vertex() {
        let dir = tempfile::tempdir().unwrap();
        let path = split_square(dir.path(), None);
        let (doc, buffers) = super::super::parse(&path).unwrap();
        let buffers: Vec<&[u8]> = buffers.iter().map(|b| &b.0[..]).collect();
        let mut data = read_mesh(&doc.meshes().next().unwrap(), &buffers, false).unwrap();
        assert_eq!(data.unwelded().vertices, 7);
        let weld = data.weld();
        assert_eq!(weld.map, [0, 1, 2, 0, 2, 3, 4]);
        assert_eq!(
            (weld.vertices, weld.file_vertices(), weld.dropped_triangles),
            (5, 7, 1)
        );
    }
}
