// Draws the deformed face. Vertex inputs come straight from the compute passes' output
// buffers (position + displacement, normal), in the canonical frame; the head pose is the model
// matrix `world_from_canonical` (a rigid motion, so it also turns the normals).
//
// Shading, in linear RGB, written to an 8-bit target in sRGB encoding (done here, so the
// target can be a plain Rgba8Unorm texture that egui and PNG files take as it is):
// - a key light and a fill light (Lambert + a weak Blinn-Phong highlight) and a sky/ground
//   ambient term, so the small shape changes of an expression show in the shading;
// - optionally the base colour replaced by a colour map of the vertex's displacement from its
//   neutral position, |m|, with `map.y` (data units) at the top of the scale;
// - optionally the polygon edges as lines (`vs_wire` / `fs_wire`).

struct Frame {
    clip_from_world: mat4x4<f32>,
    world_from_canonical: mat4x4<f32>,
    // Camera position (world).
    eye: vec4<f32>,
    // Unit directions toward the key and fill lights (world).
    key_light: vec4<f32>,
    fill_light: vec4<f32>,
    // World up, for the ambient sky/ground blend.
    up: vec4<f32>,
    // Base colour (linear RGB); a = strength of the highlight.
    surface: vec4<f32>,
    // Wireframe colour (linear RGB); a = opacity.
    wire: vec4<f32>,
    // x: 1 = colour map of displacement on; y: displacement at the top of the map (data units).
    map: vec4<f32>,
}

@group(0) @binding(0) var<uniform> frame: Frame;

struct VertexIn {
    // xyz: position (canonical frame), w: displacement from the neutral position.
    @location(0) position: vec4<f32>,
    @location(1) normal: vec4<f32>,
}

struct Varyings {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) displacement: f32,
}

// A canonical position in the world: the head pose as the model matrix.
fn world_position(canonical: vec3<f32>) -> vec4<f32> {
    return frame.world_from_canonical * vec4<f32>(canonical, 1.0);
}

// What the vertex stage computes for each vertex of the surface (also read back, vertex by
// vertex, by tests/gpu_pose.rs).
fn surface_vertex(v: VertexIn) -> Varyings {
    let world = world_position(v.position.xyz);
    var out: Varyings;
    out.clip = frame.clip_from_world * world;
    out.world = world.xyz;
    out.normal = (frame.world_from_canonical * vec4<f32>(v.normal.xyz, 0.0)).xyz;
    out.displacement = v.position.w;
    return out;
}

@vertex
fn vs_surface(v: VertexIn) -> Varyings {
    return surface_vertex(v);
}

// Displacement colour map: dark blue (still) -> teal -> yellow-green -> orange -> red (the most
// motion). Piecewise linear through five stops, in linear RGB.
fn displacement_colour(x: f32) -> vec3<f32> {
    let stops = array<vec3<f32>, 5>(
        vec3<f32>(0.02, 0.05, 0.30),
        vec3<f32>(0.00, 0.35, 0.40),
        vec3<f32>(0.35, 0.65, 0.08),
        vec3<f32>(0.95, 0.40, 0.02),
        vec3<f32>(0.75, 0.02, 0.02),
    );
    let s = clamp(x, 0.0, 1.0) * 4.0;
    let i = min(u32(floor(s)), 3u);
    return mix(stops[i], stops[i + 1u], s - f32(i));
}

fn srgb_encode(c: vec3<f32>) -> vec3<f32> {
    let x = clamp(c, vec3<f32>(0.0), vec3<f32>(1.0));
    let low = x * 12.92;
    let high = 1.055 * pow(x, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(high, low, x <= vec3<f32>(0.0031308));
}

@fragment
fn fs_surface(in: Varyings, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    var n = normalize(in.normal);
    if !front {
        n = -n;
    }
    let view = normalize(frame.eye.xyz - in.world);
    var base = frame.surface.rgb;
    if frame.map.x > 0.5 {
        base = displacement_colour(in.displacement / max(frame.map.y, 1e-12));
    }
    if !front {
        // Inside of the mesh (mouth, eye sockets, cut edges): darker, so it reads as inside.
        base *= 0.45;
    }
    let sky = mix(vec3<f32>(0.20, 0.19, 0.18), vec3<f32>(0.38, 0.40, 0.44), 0.5 + 0.5 * dot(n, frame.up.xyz));
    let toward_key = dot(n, frame.key_light.xyz);
    let key = max(toward_key, 0.0);
    let fill = max(dot(n, frame.fill_light.xyz), 0.0);
    let half_vector = normalize(frame.key_light.xyz + view);
    // (n . h)^40 by repeated squaring: x^32 x^8 (cheaper than pow on a software rasterizer).
    let x = max(dot(n, half_vector), 0.0);
    let x2 = x * x;
    let x8 = x2 * x2 * x2 * x2;
    let x32 = x8 * x8 * x8 * x8;
    // No highlight where the key light is behind the surface (n . l <= 0): seen at a grazing
    // angle, the half vector still leans toward n there (tests/shading.rs).
    let highlight = select(0.0, frame.surface.a * x32 * x8, toward_key > 0.0);
    let lit = base * (sky + 0.85 * key * vec3<f32>(1.0, 0.97, 0.92) + 0.30 * fill * vec3<f32>(0.85, 0.9, 1.0))
        + vec3<f32>(highlight);
    return vec4<f32>(srgb_encode(lit), 1.0);
}

@vertex
fn vs_wire(v: VertexIn) -> @builtin(position) vec4<f32> {
    return frame.clip_from_world * world_position(v.position.xyz);
}

@fragment
fn fs_wire() -> @location(0) vec4<f32> {
    return vec4<f32>(srgb_encode(frame.wire.rgb), frame.wire.a);
}
