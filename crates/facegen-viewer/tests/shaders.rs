//! Layer (a) of the GPU tests: every WGSL shader parses and validates with naga, and the
//! uniform structs have the sizes of their `#[repr(C)]` twins. Needs no GPU; always runs.

use std::path::Path;

use facegen_viewer::gpu::buffers::{
    BlitParams, ContractParams, DeformParams, FrameUniforms, NormalParams,
};
use facegen_viewer::gpu::shaders;
use naga::valid::{Capabilities, ValidationFlags, Validator};

fn validate(name: &str, source: &str) -> Result<naga::Module, String> {
    let module = naga::front::wgsl::parse_str(source)
        .map_err(|e| format!("{name}: {}", e.emit_to_string(source)))?;
    Validator::new(ValidationFlags::all(), Capabilities::empty())
        .validate(&module)
        .map_err(|e| format!("{name}: {}", e.emit_to_string(source)))?;
    Ok(module)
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
        ("contract.wgsl", &["main"]),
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
        wgsl_size(shaders::source("contract.wgsl"), "Params"),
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
