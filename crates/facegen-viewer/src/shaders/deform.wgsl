// Positions of every vertex for one frame, in the canonical (head-still) frame, data units.
//
// The coefficients are core's `Face` blocks (J = 1 for a fixed mix, up to 3 for a transition):
// a neutral face n_j (3V floats) and a K x 3V motion matrix B_j (row k = motion of kernel term
// k) each. The CPU sends one weight per neutral face and one per motion row
// (`Face::weights_into`):
//
//   p_v = sum_j a_j n_j[v] + sum_j sum_k b_jk B_j[k][v]          (Eq. 9 and 14, no head pose)
//
// For a fixed mix a_0 = 1 and b_0k = psi_k(x_t). For a transition the coefficients are
// polynomials in normalized time t (B is bilinear in style and expression, each linear in t),
// B(t) = sum_j t^j B_j, so a_j = t^j and b_jk = t^j psi_k(x_t).
//
// Output: xyz = position, w = |sum b_jk B_j[k][v]|, the vertex's distance from its neutral
// position (the displacement the colour map shows).

struct Params {
    vertex_count: u32,
    blocks: u32,
    terms: u32,
    // 3V: floats per row of `neutral` and `motion`.
    row_len: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
// [a_0 .. a_{J-1}, b_00 .. b_0(K-1), b_10 ..]
@group(0) @binding(1) var<storage, read> weights: array<f32>;
@group(0) @binding(2) var<storage, read> neutral: array<f32>;
@group(0) @binding(3) var<storage, read> motion: array<f32>;
@group(0) @binding(4) var<storage, read_write> deformed: array<vec4<f32>>;

// Threads per workgroup, set by the pipeline (`gpu::pipelines::VERTEX_GROUP`).
override GROUP: u32;

@compute @workgroup_size(GROUP)
fn main(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    // Large meshes are dispatched as a 2-D grid of workgroups.
    let v = id.x + id.y * groups.x * GROUP;
    if v >= params.vertex_count {
        return;
    }
    let i = 3u * v;
    var base = vec3<f32>(0.0);
    for (var j = 0u; j < params.blocks; j++) {
        let o = j * params.row_len + i;
        base += weights[j] * vec3<f32>(neutral[o], neutral[o + 1u], neutral[o + 2u]);
    }
    var moved = vec3<f32>(0.0);
    let rows = params.blocks * params.terms;
    for (var r = 0u; r < rows; r++) {
        let b = weights[params.blocks + r];
        let o = r * params.row_len + i;
        moved += b * vec3<f32>(motion[o], motion[o + 1u], motion[o + 2u]);
    }
    deformed[v] = vec4<f32>(base + moved, length(moved));
}
