//! Fuzz target: bytes through facegen's npy reader ([`facegen_fuzz::npy`]); errors are fine,
//! a panic or abort is a finding.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| facegen_fuzz::npy(data));
