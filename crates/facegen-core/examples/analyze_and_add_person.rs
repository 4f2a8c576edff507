//! Analyze a take (which expression type, whose style: Eq. 17) and add its performer to the
//! model as a new person, whose other expression types are then predicted.
//!
//! `cargo run --release -p facegen-core --example analyze_and_add_person`
//! Here the "new" take is one of the demo data's, left out of training: chen's soft affection.

use std::path::Path;

use facegen_core::estimate::{Estimator, StyleEstimate, add_person, observe};
use facegen_core::read::read_dataset;
use facegen_core::{Mix, TrainConfig, train};

fn main() -> Result<(), facegen_core::Error> {
    let mut data = read_dataset(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/demo"))?;
    // chen's takes play the new person: train on alice and bruno only.
    let (new, known): (Vec<_>, Vec<_>) = data.sequences.drain(..).partition(|s| s.person == "chen");
    data.sequences = known;
    let model = train(&data, &TrainConfig::default())?;
    let take = new
        .iter()
        .find(|s| s.expression == "soft_affection")
        .expect("the demo has it");

    // Analysis: the take through the training stages, then the closest type and style.
    let estimator = Estimator::new(&model)?;
    let observed = observe(&model, &[take])?;
    let analysis = estimator.analyze(&observed.sequences[0]);
    println!(
        "{}: classified as {}; style weights {:?} over {:?}",
        take.source.display(),
        model.expressions()[analysis.expression],
        analysis.style_weights,
        model.persons()
    );

    // Add the performer as "sam": the type they performed is their own take, the others are
    // predicted from their style.
    let (with_sam, added) = add_person(&model, "sam", &[take], &[None], StyleEstimate::default())?;
    println!(
        "added sam: style {:?}, residual {:.4}",
        added.style.weights, added.residual
    );
    let sam = with_sam.person_index("sam").expect("just added");
    let smirk = with_sam
        .expression_index("devious_smirk")
        .expect("a demo type");
    let frames = with_sam.synthesize(&facegen_core::Synthesis {
        from: Mix::cell(&with_sam, sam, smirk),
        to: None,
        frames: 30,
        timing: None,
        head_motion: true,
    })?;
    println!(
        "sam's predicted devious_smirk: {} frames of {} vertices",
        frames.count, frames.vertex_count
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
