//! `FACEGEN_REQUIRE_ALL` end to end: a process that skips passes loudly without the switch and
//! fails, with the same message, with it.

use std::process::{Command, Output};

use facegen_testing::REQUIRE_ALL;

fn probe(switch: Option<&str>) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_skip-probe"));
    match switch {
        Some(value) => cmd.env(REQUIRE_ALL, value),
        None => cmd.env_remove(REQUIRE_ALL),
    };
    cmd.output().unwrap()
}

#[test]
fn a_skip_passes_loudly_without_the_switch() {
    for switch in [None, Some(""), Some("0")] {
        let out = probe(switch);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{switch:?}: {stderr}");
        assert!(
            stderr.contains("SKIPPED main: the probe has nothing to test"),
            "{switch:?}: {stderr}"
        );
    }
}

#[test]
fn a_skip_fails_under_the_switch() {
    for switch in ["1", "yes"] {
        let out = probe(Some(switch));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{switch}: the skip passed: {stderr}");
        assert!(
            stderr.contains("SKIPPED main: the probe has nothing to test")
                && stderr.contains("FACEGEN_REQUIRE_ALL is set, so a skip is a failure"),
            "{switch}: {stderr}"
        );
    }
}
