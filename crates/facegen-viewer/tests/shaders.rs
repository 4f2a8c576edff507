//! Layer (a) of the GPU tests: every WGSL shader parses and validates with naga, the uniform
//! structs have the sizes of their `#[repr(C)]` twins and every field the offset and size of
//! its Rust twin's field, storage arrays the stride of the Rust element type, and each compute
//! shader's workgroup size comes from its one Rust constant. Needs no GPU; always runs.

#[allow(
    dead_code,
    reason = "only the shader and its parameters are checked here"
)]
#[path = "../benches/contract/mod.rs"]
mod contract;

use std::collections::BTreeMap;
use std::mem::{offset_of, size_of_val};
use std::path::Path;

use bytemuck::Zeroable;
use contract::ContractParams;
use facegen_core::Face;
use facegen_viewer::animation::FrameInputs;
use facegen_viewer::gpu::buffers::{BlitParams, DeformParams, FrameUniforms, NormalParams, Vec4};
use facegen_viewer::gpu::mesh::MeshIndices;
use facegen_viewer::gpu::pipelines::{GROUP_OVERRIDE, VERTEX_GROUP, group_constants};
use facegen_viewer::gpu::shaders;
use naga::valid::{Capabilities, ModuleInfo, ValidationFlags, Validator};

fn validate_with_info(name: &str, source: &str) -> Result<(naga::Module, ModuleInfo), String> {
    let module = naga::front::wgsl::parse_str(source)
        .map_err(|e| format!("{name}: {}", e.emit_to_string(source)))?;
    let info = Validator::new(ValidationFlags::all(), Capabilities::empty())
        .validate(&module)
        .map_err(|e| format!("{name}: {}", e.emit_to_string(source)))?;
    Ok((module, info))
}

fn validate(name: &str, source: &str) -> Result<naga::Module, String> {
    validate_with_info(name, source).map(|(module, _)| module)
}

/// Every compute shader (the viewer's and the benchmark's): name, source, and the Rust constant
/// its pipeline sets the workgroup size from.
fn compute_shaders() -> [(&'static str, &'static str, u32); 3] {
    [
        ("deform.wgsl", shaders::source("deform.wgsl"), VERTEX_GROUP),
        (
            "normals.wgsl",
            shaders::source("normals.wgsl"),
            VERTEX_GROUP,
        ),
        ("contract.wgsl", contract::SOURCE, contract::GROUP),
    ]
}

#[test]
fn every_shader_file_is_listed_and_validates() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/shaders");
    let mut on_disk: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| Path::new(n).extension().is_some_and(|e| e == "wgsl"))
        .collect();
    on_disk.sort();
    let mut listed: Vec<String> = shaders::ALL.iter().map(|(n, _)| (*n).to_owned()).collect();
    listed.sort();
    assert_eq!(
        on_disk, listed,
        "every file in src/shaders is in gpu::shaders::ALL and the other way round"
    );

    let expected_entry_points = [
        ("deform.wgsl", &["main"][..]),
        ("normals.wgsl", &["main"]),
        (
            "shade.wgsl",
            &["vs_surface", "fs_surface", "vs_wire", "fs_wire"],
        ),
        ("blit.wgsl", &["vs_main", "fs_main"]),
    ];
    for (name, source) in shaders::ALL {
        let module = validate(name, source).unwrap_or_else(|e| panic!("{e}"));
        let mut found: Vec<&str> = module
            .entry_points
            .iter()
            .map(|e| e.name.as_str())
            .collect();
        found.sort_unstable();
        let mut want = expected_entry_points
            .iter()
            .find(|(n, _)| *n == name)
            .unwrap()
            .1
            .to_vec();
        want.sort_unstable();
        assert_eq!(found, want, "{name}: entry points");
    }
    // The benchmark's shader (`benches/contract/`) validates too.
    validate("contract.wgsl", contract::SOURCE).unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn each_workgroup_size_is_written_once_in_rust() {
    // Every compute entry point of the viewer is in the list below.
    let listed: Vec<&str> = compute_shaders().iter().map(|(n, _, _)| *n).collect();
    for (name, source) in shaders::ALL {
        let module = validate(name, source).unwrap();
        let computes = module
            .entry_points
            .iter()
            .any(|e| e.stage == naga::ShaderStage::Compute);
        assert_eq!(computes, listed.contains(&name), "{name}: compute or not");
    }

    for (name, source, threads) in compute_shaders() {
        let (module, info) = validate_with_info(name, source).unwrap();
        let entry = &module.entry_points[0];
        assert_eq!(entry.stage, naga::ShaderStage::Compute, "{name}");
        // `@workgroup_size(GROUP)` with `override GROUP: u32;`: no number in the WGSL.
        let [Some(x), None, None] = entry.workgroup_size_overrides.unwrap_or_else(|| {
            panic!("{name}: the workgroup size is a literal, not the override {GROUP_OVERRIDE}")
        }) else {
            panic!("{name}: the workgroup is not one-dimensional");
        };
        let naga::Expression::Override(o) = module.global_expressions[x] else {
            panic!("{name}: the workgroup size is not a plain override");
        };
        let group = &module.overrides[o];
        assert_eq!(group.name.as_deref(), Some(GROUP_OVERRIDE), "{name}");
        assert!(
            group.init.is_none(),
            "{name}: {GROUP_OVERRIDE} has a default in the WGSL; the pipeline sets it"
        );

        // With the constants the pipeline passes, the workgroup is `threads` wide (what the
        // dispatch divides by); without them the shader cannot be compiled at all.
        let constants: naga::back::PipelineConstants = group_constants(threads)
            .iter()
            .map(|&(k, v)| (k.to_owned(), v))
            .collect();
        let stage = Some((naga::ShaderStage::Compute, "main"));
        let (resolved, _) =
            naga::back::pipeline_constants::process_overrides(&module, &info, stage, &constants)
                .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(
            resolved.entry_points[0].workgroup_size,
            [threads, 1, 1],
            "{name}"
        );
        let none = naga::back::PipelineConstants::default();
        assert!(
            naga::back::pipeline_constants::process_overrides(&module, &info, stage, &none)
                .is_err(),
            "{name}: compiles without the pipeline's constant"
        );
    }
}

#[test]
fn a_broken_shader_is_reported() {
    // The validator is not a formality: a type error and a syntax error are caught, and named.
    let deform = shaders::source("deform.wgsl");
    let type_error = deform.replace("length(moved)", "moved");
    assert!(
        validate("deform.wgsl", &type_error)
            .unwrap_err()
            .contains("deform.wgsl")
    );
    let syntax_error = deform.replace("fn main(", "fn main((");
    assert!(validate("deform.wgsl", &syntax_error).is_err());
}

/// The size of the struct `name` in `source`, as WGSL lays it out.
fn wgsl_size(source: &str, name: &str) -> u32 {
    let module = naga::front::wgsl::parse_str(source).unwrap();
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).unwrap();
    let (handle, _) = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no struct {name}"));
    layouter[handle].size
}

#[test]
fn uniform_structs_match_their_rust_types() {
    let size = |n: usize| u32::try_from(n).unwrap();
    assert_eq!(
        wgsl_size(shaders::source("deform.wgsl"), "Params"),
        size(size_of::<DeformParams>())
    );
    assert_eq!(
        wgsl_size(shaders::source("normals.wgsl"), "Params"),
        size(size_of::<NormalParams>())
    );
    assert_eq!(
        wgsl_size(contract::SOURCE, "Params"),
        size(size_of::<ContractParams>())
    );
    assert_eq!(
        wgsl_size(shaders::source("shade.wgsl"), "Frame"),
        size(size_of::<FrameUniforms>())
    );
    assert_eq!(
        wgsl_size(shaders::source("blit.wgsl"), "Blit"),
        size(size_of::<BlitParams>())
    );
}

/// One field of a struct: name, byte offset, byte size.
type Field = (String, u32, u32);

/// How a uniform or storage variable of a shader is laid out.
#[derive(Clone, Debug, PartialEq)]
enum Shape {
    /// A struct's size and fields in order, runs of `_pad0, _pad1, ..` merged into one `pad`
    /// (the Rust twin's `pad: [u32; N]`: a uniform array would have a 16-byte stride).
    Struct { size: u32, fields: Vec<Field> },
    /// A runtime-sized array's element stride.
    Array { stride: u32 },
}

/// Every uniform and storage variable of `source`, by name, as naga lays it out.
fn wgsl_shapes(source: &str) -> BTreeMap<String, Shape> {
    let module = naga::front::wgsl::parse_str(source).unwrap();
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).unwrap();
    let mut shapes = BTreeMap::new();
    for (_, global) in module.global_variables.iter() {
        if !matches!(
            global.space,
            naga::AddressSpace::Uniform | naga::AddressSpace::Storage { .. }
        ) {
            continue;
        }
        let shape = match &module.types[global.ty].inner {
            naga::TypeInner::Struct { members, span } => {
                let mut fields: Vec<Field> = Vec::new();
                for m in members {
                    let name = m.name.clone().unwrap_or_default();
                    let size = layouter[m.ty].size;
                    match fields.last_mut() {
                        Some((last, offset, len))
                            if name.starts_with("_pad")
                                && last == "pad"
                                && *offset + *len == m.offset =>
                        {
                            *len += size;
                        }
                        _ => {
                            let name = if name.starts_with("_pad") {
                                "pad".into()
                            } else {
                                name
                            };
                            fields.push((name, m.offset, size));
                        }
                    }
                }
                Shape::Struct {
                    size: *span,
                    fields,
                }
            }
            naga::TypeInner::Array { stride, .. } => Shape::Array { stride: *stride },
            other => panic!(
                "{:?}: a {other:?} binding, not a struct or array",
                global.name
            ),
        };
        shapes.insert(global.name.clone().unwrap_or_default(), shape);
    }
    shapes
}

/// The layout of a `#[repr(C)]` struct from `offset_of!` and the fields' own sizes, in order of
/// offset: `rust_struct!(Type { a, b, .. })`. Checks that the listed fields tile the struct
/// without gaps, so that a field left out of the list cannot go unnoticed.
macro_rules! rust_struct {
    ($t:ty { $($f:ident),+ $(,)? }) => {{
        let zero = <$t as Zeroable>::zeroed();
        let mut fields: Vec<Field> = vec![$((
            stringify!($f).to_owned(),
            u32::try_from(offset_of!($t, $f)).unwrap(),
            u32::try_from(size_of_val(&zero.$f)).unwrap(),
        )),+];
        fields.sort_by_key(|f| f.1);
        let size = u32::try_from(size_of::<$t>()).unwrap();
        let mut end = 0;
        for (name, offset, len) in &fields {
            assert_eq!(*offset, end, "{}: a gap or an unlisted field before {name}", stringify!($t));
            end = offset + len;
        }
        assert_eq!(end, size, "{}: unlisted fields at the end", stringify!($t));
        Shape::Struct { size, fields }
    }};
}

/// The stride of a Rust buffer's element type, named by the field that holds the buffer.
fn rust_array<T, E>(_field: fn(&T) -> &Vec<E>) -> Shape {
    Shape::Array {
        stride: u32::try_from(size_of::<E>()).unwrap(),
    }
}

/// One shader's uniform and storage variables with their Rust twins: (variable, layout).
type Twins = Vec<(&'static str, Shape)>;

/// Every shader (the viewer's and the benchmark's) with the Rust twin of each of its uniform
/// and storage variables.
fn rust_twins() -> Vec<(&'static str, &'static str, Twins)> {
    let vec4 = || Shape::Array {
        stride: u32::try_from(size_of::<Vec4>()).unwrap(),
    };
    let floats = || rust_array(|v: &Vec<f32>| v);
    let deform = rust_struct!(DeformParams {
        vertex_count,
        blocks,
        terms,
        row_len
    });
    let frame = rust_struct!(FrameUniforms {
        clip_from_world,
        world_from_canonical,
        eye,
        key_light,
        fill_light,
        up,
        surface,
        wire,
        map,
    });
    vec![
        (
            "deform.wgsl",
            shaders::source("deform.wgsl"),
            vec![
                ("params", deform),
                ("weights", rust_array(|f: &FrameInputs| &f.weights)),
                ("neutral", rust_array(|f: &Face| &f.neutral)),
                ("motion", rust_array(|f: &Face| &f.motion)),
                ("deformed", vec4()),
            ],
        ),
        (
            "normals.wgsl",
            shaders::source("normals.wgsl"),
            vec![
                ("params", rust_struct!(NormalParams { vertex_count, pad })),
                ("deformed", vec4()),
                ("triangles", rust_array(|m: &MeshIndices| &m.triangles)),
                ("offsets", rust_array(|m: &MeshIndices| &m.offsets)),
                ("incident", rust_array(|m: &MeshIndices| &m.incident)),
                ("normals", vec4()),
            ],
        ),
        (
            "shade.wgsl",
            shaders::source("shade.wgsl"),
            vec![("frame", frame)],
        ),
        (
            "blit.wgsl",
            shaders::source("blit.wgsl"),
            vec![("blit", rust_struct!(BlitParams { decode_srgb, pad }))],
        ),
        (
            "contract.wgsl",
            contract::SOURCE,
            vec![
                ("params", rust_struct!(ContractParams { len, rank, pad })),
                ("basis_weights", floats()),
                ("basis", floats()),
                ("out", floats()),
            ],
        ),
    ]
}

/// Where the variables of `source` differ from their Rust twins `twins` (variable, layout).
fn layout_mismatches(name: &str, source: &str, twins: &[(&str, Shape)]) -> Vec<String> {
    let wgsl = wgsl_shapes(source);
    let mut problems = Vec::new();
    for (variable, shape) in &wgsl {
        match twins.iter().find(|(v, _)| v == variable) {
            None => problems.push(format!(
                "{name}: `{variable}` has no Rust twin in this test"
            )),
            Some((_, rust)) if rust != shape => {
                problems.push(format!(
                    "{name}: `{variable}` is {shape:?} in WGSL, {rust:?} in Rust"
                ));
            }
            Some(_) => {}
        }
    }
    for (variable, _) in twins {
        if !wgsl.contains_key(*variable) {
            problems.push(format!("{name}: no `{variable}` in the shader"));
        }
    }
    problems
}

#[test]
fn every_uniform_and_storage_field_has_the_offset_of_its_rust_twin() {
    let twins = rust_twins();
    // Every shader of the viewer and the benchmark's has its variables listed.
    let mut all: Vec<&str> = shaders::ALL.iter().map(|(n, _)| *n).collect();
    all.push("contract.wgsl");
    let mut listed: Vec<&str> = twins.iter().map(|(n, _, _)| *n).collect();
    listed.sort_unstable();
    all.sort_unstable();
    assert_eq!(listed, all, "every shader's variables are listed");
    let mut fields = 0;
    for (name, source, of_shader) in &twins {
        let problems = layout_mismatches(name, source, of_shader);
        assert!(problems.is_empty(), "{}", problems.join("\n"));
        for (variable, shape) in of_shader {
            if let Shape::Struct { size, fields: f } = shape {
                fields += f.len();
                eprintln!(
                    "{name} `{variable}`: {} fields, {size} bytes, offsets {:?}",
                    f.len(),
                    f.iter().map(|x| x.1).collect::<Vec<_>>()
                );
            }
        }
    }
    eprintln!("{fields} struct fields compared by name, offset and size");
}

#[test]
fn a_reordered_or_narrowed_field_is_caught() {
    // The sizes alone would not see these: the struct keeps its size.
    let shade = shaders::source("shade.wgsl");
    let twins = rust_twins();
    let frame = &twins.iter().find(|(n, _, _)| *n == "shade.wgsl").unwrap().2;
    let swapped = shade
        .replacen("key_light: vec4<f32>,", "@@,", 1)
        .replacen("fill_light: vec4<f32>,", "key_light: vec4<f32>,", 1)
        .replacen("@@,", "fill_light: vec4<f32>,", 1);
    assert_ne!(swapped, shade);
    let problems = layout_mismatches("shade.wgsl", &swapped, frame);
    assert!(
        problems.iter().any(|p| p.contains("key_light")),
        "{problems:?}"
    );
    // Same size and offsets, a narrower field: `eye` as a vec3 (16-byte aligned, so the next
    // field stays where it was) would leave the Rust struct's fourth float unread.
    let narrowed = shade.replacen("eye: vec4<f32>,", "eye: vec3<f32>,", 1);
    assert_ne!(narrowed, shade);
    assert_eq!(
        wgsl_size(&narrowed, "Frame"),
        wgsl_size(shade, "Frame"),
        "the size test alone cannot see this"
    );
    let problems = layout_mismatches("shade.wgsl", &narrowed, frame);
    assert!(problems.iter().any(|p| p.contains("eye")), "{problems:?}");
}
