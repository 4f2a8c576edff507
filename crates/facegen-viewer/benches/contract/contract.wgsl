// The alternative way of changing the mix (measured by `cargo bench -p facegen-viewer`, not
// used by the viewer): keep the HOSVD basis F (r3 rows of D = K x 3V floats) on the GPU and contract it
// with the basis weights w = A x1 s x2 e (r3 floats, from the CPU) when the mix changes:
//
//   B[i] = sum_j w_j F[j][i]          (Eq. 8, the mode-3 product)

struct Params {
    len: u32,
    rank: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> basis_weights: array<f32>;
@group(0) @binding(2) var<storage, read> basis: array<f32>;
@group(0) @binding(3) var<storage, read_write> out: array<f32>;

// Threads per workgroup, set by the pipeline (`GROUP` in `benches/contract/mod.rs`).
override GROUP: u32;

@compute @workgroup_size(GROUP)
fn main(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = id.x + id.y * groups.x * GROUP;
    if i >= params.len {
        return;
    }
    var acc = 0.0;
    for (var j = 0u; j < params.rank; j++) {
        acc += basis_weights[j] * basis[j * params.len + i];
    }
    out[i] = acc;
}
