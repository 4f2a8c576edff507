//! Headless rendering (the path of `facegen view --screenshot` and `--bench`): the face is
//! drawn where the camera looks, mixes and display options change the image, and a screenshot
//! file is a PNG of the requested size. Needs an adapter; says SKIPPED without one.

mod common;

use std::sync::Arc;

use common::{coverage, demo_model, difference, gpu};
use facegen_core::Mix;
use facegen_viewer::headless::Headless;
use facegen_viewer::{ViewOptions, ViewerState};

#[test]
fn headless_frames_show_the_face_and_follow_the_settings() {
    if gpu().is_none() {
        return;
    }
    let model = demo_model();
    let mut headless = Headless::new(&model, [320, 240], Some(4)).unwrap();
    let mut options = ViewOptions::new(&model);
    options.phase = 0.5;
    let mut state = ViewerState::new(Arc::clone(&model), options);
    let plain = headless.render(&state).unwrap();
    let covered = coverage(&plain);
    assert!(
        (0.1..0.9).contains(&covered),
        "the framed face covers {covered:.2} of the image"
    );

    state.display.colormap = true;
    let colours = headless.render(&state).unwrap();
    assert!(
        difference(&plain, &colours) > 0.05,
        "the colour map changes the image"
    );
    state.display.colormap = false;
    state.display.wireframe = true;
    let wire = headless.render(&state).unwrap();
    assert!(difference(&plain, &wire) > 0.02, "the wireframe shows");
    state.display.wireframe = false;

    state.animation.set_mix(Mix::cell(&model, 0, 2), None);
    let smirk = headless.render(&state).unwrap();
    assert!(
        difference(&plain, &smirk) > 0.002,
        "another expression changes the image"
    );
    state.playback.tau = 0.0;
    let neutral = headless.render(&state).unwrap();
    assert!(
        difference(&smirk, &neutral) > 0.002,
        "the apex differs from the neutral face"
    );
}

#[test]
fn screenshot_writes_a_png_of_the_requested_size() {
    if gpu().is_none() {
        return;
    }
    let model = demo_model();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("face.png");
    let adapter = facegen_viewer::screenshot(
        Arc::clone(&model),
        ViewOptions::new(&model),
        [200, 150],
        &path,
    )
    .unwrap();
    assert!(!adapter.is_empty());
    let image = image::open(&path).unwrap();
    assert_eq!((image.width(), image.height()), (200, 150));
    // A folder that does not exist: a clear error naming it, nothing written.
    let bad = dir.path().join("missing").join("face.png");
    let e = facegen_viewer::screenshot(
        model,
        ViewOptions::new(&Arc::clone(&demo_model())),
        [20, 20],
        &bad,
    )
    .unwrap_err();
    assert!(e.to_string().contains("missing"), "{e}");
}
