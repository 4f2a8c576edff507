// Per-vertex normals of the deformed mesh: the sum of the (area-weighted) normals
// cross(b - a, c - a) of the triangles around each vertex, normalized; (0, 0, 1) where the sum
// vanishes (as `Topology::vertex_normals` on the CPU).
//
// Each vertex gathers from its own list of triangles (compressed rows precomputed once on the
// CPU: `incident[offsets[v] .. offsets[v + 1]]`), so no thread writes another's output and no
// atomics are needed.

struct Params {
    vertex_count: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> deformed: array<vec4<f32>>;
// Three vertex indices per triangle.
@group(0) @binding(2) var<storage, read> triangles: array<u32>;
@group(0) @binding(3) var<storage, read> offsets: array<u32>;
@group(0) @binding(4) var<storage, read> incident: array<u32>;
@group(0) @binding(5) var<storage, read_write> normals: array<vec4<f32>>;

// Threads per workgroup, set by the pipeline (`gpu::pipelines::VERTEX_GROUP`).
override GROUP: u32;

@compute @workgroup_size(GROUP)
fn main(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let v = id.x + id.y * groups.x * GROUP;
    if v >= params.vertex_count {
        return;
    }
    var sum = vec3<f32>(0.0);
    for (var f = offsets[v]; f < offsets[v + 1u]; f++) {
        let t = 3u * incident[f];
        let a = deformed[triangles[t]].xyz;
        let b = deformed[triangles[t + 1u]].xyz;
        let c = deformed[triangles[t + 2u]].xyz;
        sum += cross(b - a, c - a);
    }
    let len = length(sum);
    var n = vec3<f32>(0.0, 0.0, 1.0);
    if len > 0.0 {
        n = sum / len;
    }
    normals[v] = vec4<f32>(n, 0.0);
}
