//! Fuzz target: bytes through facegen's ply reader ([`facegen_fuzz::ply`]); errors are fine,
//! a panic or abort is a finding.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| facegen_fuzz::ply(data));
