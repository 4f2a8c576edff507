//! Fuzz target: bytes through facegen's model reader ([`facegen_fuzz::model`]); errors are fine,
//! a panic or abort is a finding.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| facegen_fuzz::model(data));
