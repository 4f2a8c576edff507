// Shows the offscreen face image inside egui's render pass: one triangle covering the paint
// callback's viewport, sampling the image 1:1. The image holds sRGB-encoded values; when egui's
// target is itself an sRGB format (which encodes on write), they are decoded first.

struct Blit {
    // 1: the target encodes to sRGB on write, so decode here.
    decode_srgb: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var image: texture_2d<f32>;
@group(0) @binding(1) var image_sampler: sampler;
@group(0) @binding(2) var<uniform> blit: Blit;

struct Varyings {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
}

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> Varyings {
    // (0,0), (2,0), (0,2) in uv: a triangle that covers the unit square.
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    var out: Varyings;
    out.clip = vec4<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0, 0.0, 1.0);
    out.uv = uv;
    return out;
}

fn srgb_decode(c: vec3<f32>) -> vec3<f32> {
    let low = c / 12.92;
    let high = pow((c + 0.055) / 1.055, vec3<f32>(2.4));
    return select(high, low, c <= vec3<f32>(0.04045));
}

@fragment
fn fs_main(in: Varyings) -> @location(0) vec4<f32> {
    let c = textureSample(image, image_sampler, in.uv);
    if blit.decode_srgb == 1u {
        return vec4<f32>(srgb_decode(c.rgb), c.a);
    }
    return c;
}
