//! Fuzz target: bytes through facegen's obj reader ([`facegen_fuzz::obj`]); errors are fine,
//! a panic or abort is a finding.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| facegen_fuzz::obj(data));
