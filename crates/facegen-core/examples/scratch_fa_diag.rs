use facegen_core::*;
use facegen_core::crossval::*;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let noise: f32 = a[1].parse().unwrap();
    let d = demo::demo_dataset(&demo::DemoConfig { noise_cm: noise, ..Default::default() });
    for (c, s) in [(24, 1e-3), (12, 1e-3), (24, 1e-2), (16, 1e-2), (24, 1e-1)] {
        let mut cfg = CrossvalConfig::default();
        cfg.train = TrainConfig::default().with_centers(c).with_smoothing(s);
        let r = crossval(&d, &cfg, &|_| {}).unwrap();
        let mut line = format!("noise {noise} centers {c} smoothing {s}: acc {:?}", r.accuracy());
        for f in &r.folds { let e = f.errors(); line += &format!(" | {} m {:.5} mean {:.5} lin {:.5} fl {:.5}", f.person, e.model, e.mean, e.linear, e.floor); }
        println!("{line}");
    }
}
