//! Fuzz target: bytes through facegen's gltf reader ([`facegen_fuzz::gltf`]); errors are fine,
//! a panic or abort is a finding.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| facegen_fuzz::gltf(data));
