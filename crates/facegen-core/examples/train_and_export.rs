//! Train on a dataset folder and write a mix as one animated glb.
//!
//! `cargo run --release -p facegen-core --example train_and_export -- [DATA] [OUT.glb]`
//! (default: the built-in demo data in `assets/demo`, and `mix.glb`).

use std::path::PathBuf;

use facegen_core::export::{ExportOptions, write};
use facegen_core::read::read_dataset;
use facegen_core::{Mix, Synthesis, TrainConfig, train};

fn main() -> Result<(), facegen_core::Error> {
    let mut args = std::env::args().skip(1);
    let data = args.next().map_or_else(demo_data, PathBuf::from);
    let out = args
        .next()
        .map_or_else(|| std::env::temp_dir().join("mix.glb"), PathBuf::from);

    // Every `<person>/<expression>` sequence of the folder, then the model (Eq. 3-13).
    let dataset = read_dataset(&data)?;
    println!("read {}", dataset.summary());
    let model = train(&dataset, &TrainConfig::default())?;

    // Half the first person, half the second, smiling the first expression type.
    let persons = model.persons();
    let style = [
        (persons[0].clone(), 0.5),
        (persons[persons.len().min(2) - 1].clone(), 0.5),
    ];
    let expression = [(model.expressions()[0].clone(), 1.0)];
    let mix = Mix::from_names(&model, &style, &expression, None)?;

    // One performance at the mix's own length and rate, as glb (metres where the data says
    // its units), with normal deltas: what `facegen export` writes.
    let request = Synthesis {
        frames: model.default_frames(&mix),
        from: mix.clone(),
        to: None,
        timing: None,
        head_motion: true,
    };
    let options = ExportOptions {
        fps: model.default_fps(&mix),
        ..ExportOptions::default()
    };
    let summary = write(&out, &model, &request, &options)?;
    println!("{summary}");
    Ok(())
}

/// `assets/demo` of this repository.
fn demo_data() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/demo")
}

#[cfg(test)]
mod tests {
    #[test]
    fn runs_on_the_demo_data() {
        super::main().unwrap();
    }
}
