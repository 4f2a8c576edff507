//! Mesh topology shared by every sequence of a dataset and by the model.
//!
//! Vertices are identified by their order in the source file (tracked-mesh correspondence).
//! Positions everywhere in facegen are flat `f32` slices, `x, y, z` interleaved, vertex-major,
//! in the data's units (the ICT data: centimetres, y up).
//!
//! Public for what an application compares and draws: [`vertex_errors`], the per-vertex
//! distance every error in facegen is made of, and [`vertex_normals`]. [`Topology`] is also at
//! the crate root.

/// Polygonal faces over `vertex_count` vertices, kept as they were in the file.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Topology {
    /// Number of vertices.
    pub vertex_count: usize,
    /// Each face lists zero-based vertex indices, counter-clockwise seen from outside.
    pub faces: Vec<Vec<u32>>,
}

/// A running 64-bit hash of a face list (each face's size, then its indices, in order): two
/// files hold the same faces when their hashes agree. Readers feed it face by face while they
/// parse, so a frame's faces are compared with the topology's without being stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct FaceHash {
    state: u64,
    faces: usize,
}

impl Default for FaceHash {
    fn default() -> Self {
        Self::new()
    }
}

impl FaceHash {
    #[must_use]
    /// The hash of no faces.
    pub fn new() -> Self {
        Self {
            state: 0x9e37_79b9_7f4a_7c15,
            faces: 0,
        }
    }

    /// Adds one face.
    pub fn push(&mut self, face: &[u32]) {
        self.push_indices(face.len(), face.iter().copied());
    }

    /// Adds one face of `len` vertices, its indices as they are decoded (no buffer).
    pub fn push_indices(&mut self, len: usize, indices: impl IntoIterator<Item = u32>) {
        self.mix(len as u64 | 1 << 63);
        for i in indices {
            self.mix(u64::from(i));
        }
        self.faces += 1;
    }

    /// How many faces were added.
    #[must_use]
    pub fn faces(&self) -> usize {
        self.faces
    }

    /// One step of a multiply-rotate mix (order-sensitive: `[0, 1, 2]` and `[1, 2, 0]` differ).
    fn mix(&mut self, value: u64) {
        self.state = (self.state ^ value)
            .wrapping_mul(0xff51_afd7_ed55_8ccd)
            .rotate_left(29);
    }
}

impl Topology {
    /// The hash of the face list ([`FaceHash`]).
    #[must_use]
    pub(crate) fn face_hash(&self) -> FaceHash {
        let mut hash = FaceHash::new();
        for face in &self.faces {
            hash.push(face);
        }
        hash
    }

    /// Triangles by fan triangulation of each polygon.
    #[must_use]
    pub fn triangles(&self) -> Vec<[u32; 3]> {
        let mut out = Vec::with_capacity(self.faces.len() * 2);
        for face in &self.faces {
            for k in 1..face.len().saturating_sub(1) {
                out.push([face[0], face[k], face[k + 1]]);
            }
        }
        out
    }

    /// Each vertex's neighbours along polygon edges, sorted and without repeats.
    #[must_use]
    pub(crate) fn neighbours(&self) -> Neighbours {
        let mut pairs: Vec<(u32, u32)> = Vec::new();
        for face in &self.faces {
            for (k, &a) in face.iter().enumerate() {
                let b = face[(k + 1) % face.len()];
                if a != b && (a as usize) < self.vertex_count && (b as usize) < self.vertex_count {
                    pairs.extend([(a, b), (b, a)]);
                }
            }
        }
        pairs.sort_unstable();
        pairs.dedup();
        let mut offsets = vec![0_usize; self.vertex_count + 1];
        for &(a, _) in &pairs {
            offsets[a as usize + 1] += 1;
        }
        for v in 0..self.vertex_count {
            offsets[v + 1] += offsets[v];
        }
        Neighbours {
            offsets,
            indices: pairs.into_iter().map(|(_, b)| b).collect(),
        }
    }

    /// Per-vertex normals (area-weighted, unit length) of `positions` (`3 * vertex_count` floats).
    #[must_use]
    pub fn vertex_normals(&self, positions: &[f32]) -> Vec<f32> {
        vertex_normals(&self.triangles(), positions)
    }
}

/// Per-vertex normals (area-weighted, unit length) of `positions` over `triangles`; a vertex on
/// no triangle (or only degenerate ones) gets `+z`.
#[must_use]
pub fn vertex_normals(triangles: &[[u32; 3]], positions: &[f32]) -> Vec<f32> {
    let mut normals = vec![0.0_f32; positions.len()];
    let p = |i: u32| {
        let i = i as usize * 3;
        [positions[i], positions[i + 1], positions[i + 2]]
    };
    for &[a, b, c] in triangles {
        let (pa, pb, pc) = (p(a), p(b), p(c));
        let u = [pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]];
        let v = [pc[0] - pa[0], pc[1] - pa[1], pc[2] - pa[2]];
        let n = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        for i in [a, b, c] {
            let i = i as usize * 3;
            for k in 0..3 {
                normals[i + k] += n[k];
            }
        }
    }
    for n in normals.chunks_exact_mut(3) {
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if len > 0.0 {
            for x in n.iter_mut() {
                *x /= len;
            }
        } else {
            n.copy_from_slice(&[0.0, 0.0, 1.0]);
        }
    }
    normals
}

/// Vertex adjacency in compressed rows: the neighbours of `v` are
/// `indices[offsets[v]..offsets[v + 1]]`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct Neighbours {
    /// Where each vertex's neighbours start in `indices` (V + 1 entries).
    pub offsets: Vec<usize>,
    /// Every vertex's neighbours, one after the other.
    pub indices: Vec<u32>,
}

impl Neighbours {
    #[must_use]
    /// The neighbours of vertex `v`.
    pub fn of(&self, v: usize) -> &[u32] {
        &self.indices[self.offsets[v]..self.offsets[v + 1]]
    }
}

/// Mean and maximum Euclidean distance between corresponding vertices of two position slices.
/// The distances are f32 (the difference of two nearby f32 coordinates is exact, and a
/// distance is within f32's rounding of the f64 one), summed in f64 per block of vertices.
#[must_use]
pub fn vertex_errors(a: &[f32], b: &[f32]) -> (f64, f64) {
    const BLOCK: usize = 256;
    assert_eq!(a.len(), b.len(), "position slices of different length");
    let (mut sum, mut max) = (0.0_f64, 0.0_f32);
    let mut distances = [0.0_f32; BLOCK];
    for (p, q) in a.chunks(3 * BLOCK).zip(b.chunks(3 * BLOCK)) {
        let block = &mut distances[..p.len() / 3];
        for (d, (p, q)) in block
            .iter_mut()
            .zip(p.chunks_exact(3).zip(q.chunks_exact(3)))
        {
            let (x, y, z) = (p[0] - q[0], p[1] - q[1], p[2] - q[2]);
            *d = (x * x + y * y + z * z).sqrt();
        }
        sum += block.iter().map(|&d| f64::from(d)).sum::<f64>();
        max = block.iter().copied().fold(max, f32::max);
    }
    let n = (a.len() / 3).max(1);
    (sum / n as f64, f64::from(max))
}
