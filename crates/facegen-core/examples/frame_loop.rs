//! A per-frame loop, the way a game or a renderer drives facegen: the model specialised to a mix
//! once ([`Model::face`]), then every frame written into your own buffer
//! ([`Face::frame_into`], no allocation), here at 60 frames per second for one performance.
//!
//! `cargo run --release -p facegen-core --example frame_loop`

use std::time::{Duration, Instant};

use facegen_core::{Face, Mix, Model, TrainConfig, train};

fn main() -> Result<(), facegen_core::Error> {
    let data = facegen_core::read::read_dataset(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/demo"),
    )?;
    let model: Model = train(&data, &TrainConfig::default())?;
    let mix = Mix::cell(&model, 0, 0);
    let face: Face = model.face(&mix);

    // Your vertex buffer (x, y, z per vertex), e.g. mapped GPU memory.
    let mut vertices = vec![0.0_f32; 3 * model.vertex_count()];
    let seconds = model.default_seconds(&mix);
    let frames = (seconds * 60.0).round() as usize + 1;
    let start = Instant::now();
    let mut busy = Duration::ZERO;
    for t in 0..frames {
        let tau = t as f64 / (frames - 1) as f64; // normalized time over the performance
        let began = Instant::now();
        face.frame_into(tau, true, &mut vertices); // head motion included
        busy += began.elapsed();
        // ... upload `vertices` and draw; here: wait for the next 60 Hz tick.
        let next = start + Duration::from_secs_f64((t + 1) as f64 / 60.0);
        std::thread::sleep(next.saturating_duration_since(Instant::now()));
    }
    println!(
        "{frames} frames of {} vertices at 60 fps over {seconds:.2} s; {:.3} ms of work per frame",
        model.vertex_count(),
        busy.as_secs_f64() * 1e3 / frames as f64
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn runs_on_the_demo_data() {
        super::main().unwrap();
    }
}
