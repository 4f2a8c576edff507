//! Skips once, as a test without its tools would, then exits 0; used by `tests/switch.rs` to show
//! that `FACEGEN_REQUIRE_ALL=1` turns that skip into a failure.

fn main() {
    facegen_testing::skip("the probe has nothing to test");
}
