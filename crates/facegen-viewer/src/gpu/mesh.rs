//! What the GPU needs of the topology, computed once on the CPU: triangles (fan
//! triangulation of each polygon, as [`facegen_core::Topology::triangles`]), each vertex's
//! incident triangles as compressed rows (for the normals pass) and the polygon edges as
//! line pairs (for the wireframe).

use facegen_core::Topology;

/// Index data of a mesh.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MeshIndices {
    /// Three vertex indices per triangle.
    pub triangles: Vec<u32>,
    /// `incident[offsets[v] .. offsets[v + 1]]` are the triangles around vertex v (V + 1 entries).
    pub offsets: Vec<u32>,
    /// Triangle indices, grouped by vertex (see `offsets`).
    pub incident: Vec<u32>,
    /// Two vertex indices per unique polygon edge.
    pub edges: Vec<u32>,
}

impl MeshIndices {
    /// The index buffers of `topology` (polygons fanned into triangles).
    #[must_use]
    pub fn new(topology: &Topology) -> Self {
        let v = topology.vertex_count;
        let triangles: Vec<u32> = topology.triangles().into_iter().flatten().collect();

        // Counting sort of (vertex, triangle) pairs by vertex.
        let mut offsets = vec![0_u32; v + 1];
        for &i in &triangles {
            offsets[i as usize + 1] += 1;
        }
        for i in 0..v {
            offsets[i + 1] += offsets[i];
        }
        let mut fill = offsets.clone();
        let mut incident = vec![0_u32; triangles.len()];
        for (t, tri) in triangles.chunks_exact(3).enumerate() {
            for &i in tri {
                let at = &mut fill[i as usize];
                incident[*at as usize] = t as u32;
                *at += 1;
            }
        }

        let mut pairs: Vec<(u32, u32)> = topology
            .faces
            .iter()
            .flat_map(|f| (0..f.len()).map(move |k| (f[k], f[(k + 1) % f.len()])))
            .filter(|(a, b)| a != b)
            .map(|(a, b)| (a.min(b), a.max(b)))
            .collect();
        pairs.sort_unstable();
        pairs.dedup();
        let edges = pairs.into_iter().flat_map(|(a, b)| [a, b]).collect();
        Self {
            triangles,
            offsets,
            incident,
            edges,
        }
    }

    /// Triangles after fanning.
    #[must_use]
    pub fn triangle_count(&self) -> usize {
        self.triangles.len() / 3
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn incident_rows_and_edges_of_a_quad_and_a_triangle() {
        // Quad 0-1-2-3 and triangle 3-2-4 sharing the edge 2-3.
        let topology = Topology {
            vertex_count: 5,
            faces: vec![vec![0, 1, 2, 3], vec![3, 2, 4]],
        };
        let m = MeshIndices::new(&topology);
        assert_eq!(m.triangles, [0, 1, 2, 0, 2, 3, 3, 2, 4]);
        assert_eq!(m.offsets, [0, 2, 3, 6, 8, 9]);
        let rows: Vec<&[u32]> = (0..5)
            .map(|v| &m.incident[m.offsets[v] as usize..m.offsets[v + 1] as usize])
            .collect();
        assert_eq!(rows, [&[0, 1][..], &[0], &[0, 1, 2], &[1, 2], &[2]]);
        // 4 quad edges + 2 new triangle edges; the shared one once; the fan diagonal 0-2 is not a polygon edge.
        assert_eq!(m.edges, [0, 1, 0, 3, 1, 2, 2, 3, 2, 4, 3, 4]);
    }
}
