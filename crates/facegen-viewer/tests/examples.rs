//! The viewer's examples, run as a user runs them: `offscreen_texture` writes a frame of its own
//! texture, `face_widget` opens its eframe window (under Xvfb when there is no display), draws
//! both face views and writes a screenshot, `panel_screenshot` renders the whole viewer window of
//! a model file. `cargo test` builds the examples before it runs the
//! tests; these run the built executables. Without an adapter, a built example, or (for the
//! window) `xvfb-run` or a display, they say SKIPPED (a failure under `FACEGEN_REQUIRE_ALL`).

mod common;

use std::path::PathBuf;
use std::process::Command;

use common::coverage;

/// The built example `name` (`target/<profile>/examples/<name>`, beside this test's `deps/`).
fn example(name: &str) -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    let path = exe.parent()?.parent()?.join("examples").join(name);
    facegen_testing::needs(if path.is_file() {
        Ok(path)
    } else {
        Err(format!(
            "{} is not built (`cargo test` builds it; or `cargo build -p facegen-viewer --examples`)",
            path.display()
        ))
    })
}

fn run(mut command: Command) -> String {
    let out = command.output().expect("the example starts");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{command:?} failed:\n{text}");
    text
}

#[test]
fn offscreen_texture_renders_into_its_texture() {
    let Some(_) = common::gpu() else { return };
    let Some(exe) = example("offscreen_texture") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("frame.png");
    let mut command = Command::new(exe);
    command.arg(&png);
    let text = run(command);
    assert!(text.contains("into a 512x512 texture"), "{text}");
    let image = image::open(&png).unwrap().to_rgba8();
    assert_eq!(image.dimensions(), (512, 512));
    let c = coverage(&image);
    assert!(c > 0.15 && c < 0.9, "the face covers {c:.3} of the frame");
}

#[test]
fn face_widget_opens_a_window_with_both_views() {
    let Some(_) = common::gpu() else { return };
    let Some(exe) = example("face_widget") else {
        return;
    };
    // A display of its own under Xvfb; the machine's display where there is no xvfb-run.
    let xvfb = Command::new("xvfb-run").arg("--help").output().is_ok();
    let display =
        std::env::var_os("DISPLAY").is_some() || std::env::var_os("WAYLAND_DISPLAY").is_some();
    if !xvfb && !display {
        facegen_testing::skip(
            "no xvfb-run and no display for the window (apt-get install xvfb xauth)",
        );
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("window.png");
    let mut command = if xvfb {
        let mut c = Command::new("xvfb-run");
        c.args(["-a", "-s", "-screen 0 1280x800x24"]).arg(exe);
        c
    } else {
        Command::new(exe)
    };
    command.args(["--frames", "12", "--screenshot"]).arg(&png);
    let text = run(command);
    let image = image::open(&png)
        .unwrap_or_else(|e| panic!("{}: {e}\n{text}", png.display()))
        .to_rgba8();
    // Right of the panel are the two views: lit faces, far brighter than egui's dark panels.
    let (w, h) = image.dimensions();
    let views =
        image::imageops::crop_imm(&image, w * 4 / 10, 10, w * 6 / 10 - 10, h - 20).to_image();
    let bright = views
        .pixels()
        .filter(|p| p.0[..3].iter().map(|&c| u32::from(c)).sum::<u32>() > 3 * 90)
        .count();
    let share = bright as f64 / f64::from(views.width() * views.height());
    assert!(
        share > 0.05,
        "faces cover only {share:.3} of the views' side\n{text}"
    );
}

#[test]
fn panel_screenshot_renders_the_whole_window_of_a_model_file() {
    let Some(_) = common::gpu() else { return };
    let Some(exe) = example("panel_screenshot") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("demo.facegen");
    common::demo_model().save(&model).unwrap();
    let png = dir.path().join("window.png");
    let mut command = Command::new(&exe);
    command.arg(&model).arg(&png);
    let text = run(command);
    assert!(
        text.contains("3 persons x 3 expressions") && text.contains("first frame after"),
        "{text}"
    );
    let image = image::open(&png).unwrap().to_rgba8();
    assert_eq!(image.dimensions(), (1280, 900));
    let c = coverage(&image);
    assert!(c > 0.05 && c < 0.9, "the face covers {c:.3} of the window");

    // The demo's three names have no search box: a search is an error that says so.
    let out = Command::new(&exe)
        .arg(&model)
        .arg(dir.path().join("search.png"))
        .arg("ali")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("no search box"),
        "{err}"
    );
}
