//! Fuzz target: bytes through facegen's manifest reader ([`facegen_fuzz::manifest`]); errors are fine,
//! a panic or abort is a finding.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| facegen_fuzz::manifest(data));
