//! Layer (a) of the GPU tests: every WGSL shader parses and validates with naga, the uniform
//! structs have the sizes of their `#[repr(C)]` twins, and each compute shader's workgroup size
//! comes from its one Rust constant. Needs no GPU; always runs.

#[allow(
    dead_code,
    reason = "only the shader and its parameters are checked here"
)]
#[path = "../benches/contract/mod.rs"]
mod contract;

use std::path::Path;

use contract::ContractParams;
use facegen_viewer::gpu::buffers::{BlitParams, DeformParams, FrameUniforms, NormalParams};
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
