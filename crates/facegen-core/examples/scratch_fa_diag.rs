use facegen_core::*;
use facegen_core::estimate::*;
use std::path::Path;
fn seq(p: &str) -> Sequence { let (_, f) = read::read_sequence(Path::new(p)).unwrap(); Sequence { person: "".into(), expression: "".into(), fps: None, source: p.into(), frames: f } }
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let model = Model::load(Path::new(&a[1])).unwrap(); // ict3.facegen
    let est = Estimator::new(&model).unwrap();
    let dir = &a[2]; // /work/data/ict_npy/S
    let names = ["soft_affection", "coy_flirtation", "devious_smirk"];
    let seqs: Vec<Sequence> = names.iter().map(|n| seq(&format!("{dir}/{n}.npy"))).collect();
    let refs: Vec<&Sequence> = seqs.iter().collect();
    let shared = observe(&model, &refs).unwrap();
    let an = est.analyze(&shared.sequences[1]);
    let alpha = an.candidate_styles[an.expression].clone();
    println!("alpha {:?}", alpha);
    for (j, n) in names.iter().enumerate() {
        let k = model.expression_index(n).unwrap();
        let b = est.predict(&alpha, k);
        let alone = observe(&model, &[&seqs[j]]).unwrap();
        let e_shared = error_at_phases(&shared.sequences[j], |u, o| model_motion(&model, &b, u, o));
        let e_alone = error_at_phases(&alone.sequences[0], |u, o| model_motion(&model, &b, u, o));
        let mut line = format!("{n}: shared {e_shared:.5} alone {e_alone:.5}");
        if let Some(x) = a.get(3) {
            let ex = seq(&format!("{x}_{n}"));
            let oe = observe(&model, &[&ex]).unwrap();
            let e3 = error_at_equal_phase(&model, &oe.sequences[0], &alone.sequences[0]);
            let e4 = error_at_equal_phase(&model, &oe.sequences[0], &shared.sequences[j]);
            // export vs its own prediction
            let e5 = error_at_phases(&oe.sequences[0], |u, o| model_motion(&model, &b, u, o));
            line += &format!(" export-vs-alone {e3:.5} export-vs-shared {e4:.5} export-vs-pred {e5:.5}");
        }
        println!("{line}");
    }
}
