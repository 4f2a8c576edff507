//! Benchmark of `facegen train` stages on ICT-size data, each beside the same stage in numpy
//! (`benches/baseline_train.py`, run on the same npy files after facegen's training, with the
//! Python `facegen_testing::python` finds), and numpy's HOSVD and per-frame product alone
//! (`benches/baseline.py`). Not a test: it prints numbers, ratios and both models' training
//! error, so that a reader can see the numpy reference computes the same thing.
//!
//! Data: `scripts/bench.sh` bakes the ICT-FaceKit smiles (needs `../shared` and numpy) into
//! `target/bench-data/{ict_npy,ict_obj}` and runs this; `FACEGEN_BENCH_DATA` points elsewhere.
//! The same frames are written once as binary and as ascii PLY (`ict_ply`, `ict_ply_ascii`, the
//! layout of the public 4D registrations) and read like the others. `FACEGEN_BENCH_CAPTURE`
//! names a further PLY dataset to time (e.g. one baked by `capture_bake.py`). Every read is
//! timed best of 3, so with a warm page cache. Trains on every person but `S` (the M, D,
//! K split).

use std::fmt::Write as _;
use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use rayon::prelude::*;

use facegen_core::decompose::{Rank, hosvd};
use facegen_core::read::read_dataset;
use facegen_core::{Dataset, Mix, TrainConfig, train_with};

/// Rounds of facegen's and numpy's whole training, alternating.
const ROUNDS: usize = 3;

#[allow(clippy::too_many_lines)] // one report, row after row
fn main() {
    let root = std::env::var_os("FACEGEN_BENCH_DATA").map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/bench-data"),
        PathBuf::from,
    );
    let npy_dir = root.join("ict_npy");
    if !npy_dir.exists() {
        println!(
            "SKIPPED: no benchmark data at {} (run scripts/bench.sh, which bakes it)",
            npy_dir.display()
        );
        return;
    }

    let (dataset, npy_secs, npy_bytes) = timed_read(&npy_dir);
    let f32_bytes = dataset.frame_count() * dataset.topology.vertex_count * 12;
    let ply_dirs = [
        ("binary", root.join("ict_ply")),
        ("ascii", root.join("ict_ply_ascii")),
    ];
    for (encoding, dir) in &ply_dirs {
        if !dir.exists() {
            write_ply_copy(&dataset, dir, *encoding == "ascii");
        }
    }
    let mut data = dataset;
    data.sequences.retain(|s| s.person != "S");
    let train_f32 = data.frame_count() * data.topology.vertex_count * 12;
    println!(
        "data: {} ({:.1} MB float32 read, {:.1} MB used for training)",
        data.summary(),
        mb(f32_bytes),
        mb(train_f32)
    );

    let clock = thread_clock();
    let t = Instant::now();
    let (model, report) = train_with(&data, &TrainConfig::default(), &|_| {}).expect("training");
    let train_secs = t.elapsed().as_secs_f64();
    // CPU time and run-queue wait of training, summed over the process's threads.
    let train_clock = clock
        .zip(thread_clock())
        .map(|(a, b)| (b.0 - a.0, b.1 - a.1));
    let peak = peak_rss_bytes();
    let times = &report.times;

    // HOSVD alone, on the same coefficient tensor (rebuilt from the model: full rank, exact).
    let (p, x) = (model.persons().len(), model.expressions().len());
    let tucker = model.motion_decomposition();
    let cells: Vec<Vec<f32>> = (0..p * x).map(|c| tucker.cell(c / x, c % x)).collect();
    let refs: Vec<&[f32]> = cells.iter().map(Vec::as_slice).collect();
    let hosvd_secs = best_of(5, || {
        hosvd(&refs, p, x, [Rank::Full; 3]).expect("hosvd");
    });

    // One frame of synthesis for the full mesh: the product with the neutral face added (what
    // numpy does, `base + B psi`; here with the K-term kernel vector made too), and the whole
    // frame (kernel vector, product, head pose).
    let face = model.face(&Mix::cell(&model, 0, 0));
    let mut out = vec![0.0_f32; 3 * model.vertex_count()];
    let product_secs = best_of(5, || {
        for _ in 0..200 {
            face.positions_into(0.3, &mut out);
        }
    }) / 200.0;
    let frame_secs = best_of(5, || {
        for i in 0..200 {
            face.frame_into(f64::from(i) / 199.0, true, &mut out);
        }
    }) / 200.0;
    drop(cells);

    let obj_dir = root.join("ict_obj");
    let obj = obj_dir.exists().then(|| timed_read(&obj_dir));
    let ply: Vec<(String, f64, usize)> = ply_dirs
        .iter()
        .map(|(encoding, dir)| {
            let (_, secs, bytes) = timed_read(dir);
            (format!("read PLY {encoding}, same frames"), secs, bytes)
        })
        .chain(
            std::env::var_os("FACEGEN_BENCH_CAPTURE")
                .map(PathBuf::from)
                .map(|dir| {
                    let (data, secs, bytes) = timed_read(&dir);
                    println!("capture data: {} ({})", data.summary(), dir.display());
                    ("read PLY capture data".to_owned(), secs, bytes)
                }),
        )
        .collect();

    let k = model.kernel_len();
    let python = match facegen_testing::python(&["numpy"]) {
        Ok(python) => Some(python),
        Err(why) => {
            println!("numpy baselines SKIPPED: {why}");
            None
        }
    };
    let baseline = python
        .as_deref()
        .and_then(|py| numpy_baseline(py, &[p, x, tucker.dim, 3 * model.vertex_count(), k]));
    let numpy = python
        .as_deref()
        .and_then(|py| numpy_training(py, &npy_dir, &data.persons()));
    // Two more rounds, each facegen's whole training (the warm read's time, the training
    // again) and then numpy's, one after the other: on a shared machine either side's speed
    // moves by up to 2x from one minute to the next, so one round's ratio says little.
    let rounds: Vec<(f64, f64)> = numpy.as_ref().map_or_else(Vec::new, |first| {
        let mut rounds = vec![(
            npy_secs + train_secs,
            first.secs("whole").unwrap_or(f64::NAN),
        )];
        for _ in 1..ROUNDS {
            let t = Instant::now();
            drop(train_with(&data, &TrainConfig::default(), &|_| {}).expect("training"));
            let ours = npy_secs + t.elapsed().as_secs_f64();
            let theirs = python
                .as_deref()
                .and_then(|py| numpy_training(py, &npy_dir, &data.persons()))
                .and_then(|n| n.secs("whole"))
                .unwrap_or(f64::NAN);
            rounds.push((ours, theirs));
        }
        rounds
    });
    let facegen_error = report.sequences.iter().map(|s| s.error.mean).sum::<f64>()
        / report.sequences.len().max(1) as f64;

    println!();
    println!("{:<44} {:>12}  baseline / target", "stage", "this run");
    row(
        "read npy",
        npy_secs,
        &format!("{:.0} MB/s", mb(npy_bytes) / npy_secs),
    );
    if let Some((_, secs, bytes)) = &obj {
        let rate = mb(*bytes) / secs;
        row(
            "read obj",
            *secs,
            &format!(
                "{rate:.0} MB/s of input (target >= 200 MB/s: {})",
                pass(rate >= 200.0)
            ),
        );
    } else {
        println!(
            "{:<44} {:>12}  (no {} : obj read not measured)",
            "read obj",
            "-",
            obj_dir.display()
        );
    }
    for (name, secs, bytes) in &ply {
        let rate = mb(*bytes) / secs;
        let target = if name.contains("ascii") {
            String::new()
        } else {
            format!(" (target >= 1000 MB/s: {})", pass(rate >= 1000.0))
        };
        row(
            name,
            *secs,
            &format!("{rate:.0} MB/s of input{target}, {:.0} MB", mb(*bytes)),
        );
    }
    let whole = npy_secs + train_secs;
    let stages = [
        ("read npy (best of 3)", npy_secs, "read"),
        (
            "align (thread time, all sequences)",
            times.align_cpu.as_secs_f64(),
            "align",
        ),
        (
            "embed (thread time)",
            times.embed_cpu.as_secs_f64(),
            "embed",
        ),
        ("map (thread time)", times.map_cpu.as_secs_f64(), "map"),
        (
            "decompose: motion + head + geometry HOSVD",
            times.decompose.as_secs_f64(),
            "decompose",
        ),
        (
            "evaluate (training reconstruction error)",
            times.evaluate.as_secs_f64(),
            "evaluate",
        ),
        ("train wall-clock", train_secs, "train"),
        ("whole training from npy (read + train)", whole, "whole"),
    ];
    println!();
    match &numpy {
        Some(n) => println!(
            "{:<44} {:>12}  numpy {} ({}), same stages, same data, same run",
            "stage", "facegen", n.version, n.blas
        ),
        None => println!(
            "{:<44} {:>12}  numpy training baseline SKIPPED",
            "stage", "facegen"
        ),
    }
    for (name, secs, key) in stages {
        let mut note = numpy
            .as_ref()
            .and_then(|n| n.secs(key))
            .map_or_else(String::new, |b| {
                let target = if key == "whole" {
                    format!(" (target >= 10x: {})", pass(b / secs >= 10.0))
                } else {
                    String::new()
                };
                format!("{b:>8.3} s numpy, {:>5.1}x{target}", b / secs)
            });
        if key == "whole" {
            let _ = write!(note, "; target < 1 s: {}", pass(secs < 1.0));
        }
        row(name, secs, &note);
    }
    if !rounds.is_empty() {
        let mut ratios: Vec<f64> = rounds.iter().map(|(ours, theirs)| theirs / ours).collect();
        ratios.sort_by(f64::total_cmp);
        let median = ratios[ratios.len() / 2];
        let span = |side: fn(&(f64, f64)) -> f64| {
            let v: Vec<f64> = rounds.iter().map(side).collect();
            let (lo, hi) = v.iter().fold((f64::INFINITY, 0.0_f64), |(lo, hi), &x| {
                (lo.min(x), hi.max(x))
            });
            format!("{lo:.3}-{hi:.3} s")
        };
        println!(
            "{:<44} {:>12}  numpy {}, ratios {}, median {median:.1}x (target >= 10x: {})",
            format!("whole training, {} alternating rounds", rounds.len()),
            span(|r| r.0),
            span(|r| r.1),
            ratios
                .iter()
                .map(|r| format!("{r:.1}x"))
                .collect::<Vec<_>>()
                .join(" "),
            pass(median >= 10.0)
        );
    }
    if let Some((cpu, waited)) = train_clock {
        let numpy_cpu = numpy.as_ref().and_then(|n| n.cpu_secs("train"));
        row(
            "train CPU time (all threads)",
            cpu,
            &numpy_cpu.map_or_else(String::new, |b| {
                format!("{b:>8.3} s numpy, {:>5.1}x", b / cpu)
            }),
        );
        row(
            "train: threads waiting for a CPU",
            waited,
            "(the machine's other load)",
        );
    }
    if let Some(n) = &numpy {
        println!(
            // The ICT rig is in centimetres.
            "{:<44} {:>9.5} mm  numpy {:.5} mm ({:+.2} %)",
            "mean training reconstruction error",
            facegen_error * 10.0,
            n.mean_error * 10.0,
            100.0 * (n.mean_error / facegen_error - 1.0)
        );
    }
    let shape = format!("{p} x {x} x {}", tucker.dim);
    if let Some(b) = &baseline {
        row(
            &format!("HOSVD of {shape}"),
            hosvd_secs,
            &format!(
                "numpy {}: {:.4} s float64 ({:.1}x; target >= 5x: {}), {:.4} s float32 ({:.1}x)",
                b.version,
                b.hosvd64,
                b.hosvd64 / hosvd_secs,
                pass(b.hosvd64 / hosvd_secs >= 5.0),
                b.hosvd32,
                b.hosvd32 / hosvd_secs
            ),
        );
        row_ms(
            "one frame's product n + B psi (map::evaluate_into)",
            product_secs,
            &format!(
                "numpy base + B @ psi: {:.4} ms float64 ({:.2}x; target > 1x: {}), {:.4} ms float32 ({:.2}x)",
                b.frame64 * 1e3,
                b.frame64 / product_secs,
                pass(b.frame64 > product_secs),
                b.frame32 * 1e3,
                b.frame32 / product_secs
            ),
        );
    } else {
        row(
            &format!("HOSVD of {shape}"),
            hosvd_secs,
            "numpy baseline SKIPPED (python3 with numpy not found)",
        );
        row_ms(
            "one frame's product (map::evaluate_into)",
            product_secs,
            "numpy baseline SKIPPED",
        );
    }
    row_ms(
        "one whole frame with head pose (frame_into)",
        frame_secs,
        "",
    );
    let ratio = peak as f64 / f32_bytes as f64;
    println!(
        "{:<44} {:>9.1} MB  {:.2}x the dataset's float32 size {:.1} MB (target <= 2x: {})",
        "peak memory after training (VmHWM)",
        mb(peak),
        ratio,
        mb(f32_bytes),
        pass(ratio <= 2.0)
    );
}

/// Reads `dir` three times; the fastest time (warm page cache) and the last dataset.
fn timed_read(dir: &Path) -> (Dataset, f64, usize) {
    let bytes = folder_bytes(dir);
    let mut best = f64::INFINITY;
    let mut data = None;
    for _ in 0..3 {
        drop(data.take());
        let t = Instant::now();
        data = Some(read_dataset(dir).unwrap_or_else(|e| panic!("{e}")));
        best = best.min(t.elapsed().as_secs_f64());
    }
    (data.expect("three reads"), best, bytes)
}

/// Writes `data` as one PLY file per frame, `<person>/<expression>/<expression>.000001.ply`,
/// `x y z` floats and `vertex_indices` faces, through a temporary folder renamed into place.
fn write_ply_copy(data: &Dataset, dir: &Path, ascii: bool) {
    let tmp = dir.with_extension("partial");
    let _ = fs::remove_dir_all(&tmp);
    let topology = &data.topology;
    let format = if ascii {
        "ascii"
    } else {
        "binary_little_endian"
    };
    let header = format!(
        "ply\nformat {format} 1.0\ncomment facegen bench copy\nelement vertex {}\n\
         property float x\nproperty float y\nproperty float z\nelement face {}\n\
         property list uchar int vertex_indices\nend_header\n",
        topology.vertex_count,
        topology.faces.len()
    );
    let mut faces = Vec::new();
    let mut faces_text = String::new();
    for face in &topology.faces {
        faces.push(u8::try_from(face.len()).expect("a face of at most 255 corners"));
        let _ = write!(faces_text, "{}", face.len());
        for &i in face {
            faces.extend_from_slice(&i32::try_from(i).expect("an index below 2^31").to_le_bytes());
            let _ = write!(faces_text, " {i}");
        }
        faces_text.push('\n');
    }
    data.sequences.par_iter().for_each(|seq| {
        let folder = tmp.join(&seq.person).join(&seq.expression);
        fs::create_dir_all(&folder).expect("bench data folder");
        for t in 0..seq.frames.count {
            let mut bytes = header.clone().into_bytes();
            if ascii {
                let mut text = String::new();
                for p in seq.frames.frame(t).chunks_exact(3) {
                    let _ = writeln!(text, "{} {} {}", p[0], p[1], p[2]);
                }
                text.push_str(&faces_text);
                bytes.extend_from_slice(text.as_bytes());
            } else {
                for v in seq.frames.frame(t) {
                    bytes.extend_from_slice(&v.to_le_bytes());
                }
                bytes.extend_from_slice(&faces);
            }
            let path = folder.join(format!("{}.{:06}.ply", seq.expression, t + 1));
            fs::File::create(&path)
                .and_then(|mut f| f.write_all(&bytes))
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        }
    });
    fs::rename(&tmp, dir).expect("bench data folder");
}

fn folder_bytes(dir: &Path) -> usize {
    let mut total = 0;
    for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let path = entry.path();
        if path.is_dir() {
            total += folder_bytes(&path);
        } else if matches!(
            path.extension().and_then(|e| e.to_str()),
            Some("obj" | "npy" | "ply")
        ) {
            total += entry.metadata().map_or(0, |m| m.len() as usize);
        }
    }
    total
}

fn best_of(n: usize, mut f: impl FnMut()) -> f64 {
    (0..n)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

struct Baseline {
    version: String,
    hosvd64: f64,
    hosvd32: f64,
    frame64: f64,
    frame32: f64,
}

/// `benches/baseline.py`: numpy's HOSVD and per-frame product on random data of `shape`.
fn numpy_baseline(python: &Path, shape: &[usize]) -> Option<Baseline> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/baseline.py");
    let v = run_json(
        Command::new(python)
            .arg(script)
            .args(shape.iter().map(ToString::to_string)),
    )?;
    Some(Baseline {
        version: v["numpy"].as_str()?.to_owned(),
        hosvd64: v["hosvd_secs_float64"].as_f64()?,
        hosvd32: v["hosvd_secs_float32"].as_f64()?,
        frame64: v["frame_secs_float64"].as_f64()?,
        frame32: v["frame_secs_float32"].as_f64()?,
    })
}

/// What `benches/baseline_train.py` measured: numpy's version and BLAS, seconds per stage
/// (keys `read`, `align`, `embed`, `map`, `decompose`, `evaluate`, `train`, `whole`) and the
/// mean training reconstruction error (data units).
struct TrainBaseline {
    version: String,
    blas: String,
    secs: serde_json::Value,
    cpu_secs: serde_json::Value,
    mean_error: f64,
}

impl TrainBaseline {
    fn secs(&self, stage: &str) -> Option<f64> {
        self.secs[stage].as_f64()
    }

    /// CPU time of the process (all threads) for `read`, `train` or `whole`.
    fn cpu_secs(&self, part: &str) -> Option<f64> {
        self.cpu_secs[part].as_f64()
    }
}

/// `benches/baseline_train.py`: facegen's training stages written in numpy, on the npy dataset
/// `dir`, trained on `persons`.
fn numpy_training(python: &Path, dir: &Path, persons: &[String]) -> Option<TrainBaseline> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/baseline_train.py");
    let v = run_json(Command::new(python).arg(script).arg(dir).args(persons))?;
    Some(TrainBaseline {
        version: v["numpy"].as_str()?.to_owned(),
        blas: v["blas"].as_str()?.to_owned(),
        secs: v["secs"].clone(),
        cpu_secs: v["cpu_secs"].clone(),
        mean_error: v["mean_error"].as_f64()?,
    })
}

/// Runs `command` and parses its stdout as one JSON value; `None` (with the reason on stderr)
/// where it fails.
fn run_json(command: &mut Command) -> Option<serde_json::Value> {
    let out = match command.output() {
        Ok(out) => out,
        Err(e) => {
            eprintln!("numpy baseline did not start: {e}");
            return None;
        }
    };
    if !out.status.success() {
        eprintln!(
            "numpy baseline failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        return None;
    }
    serde_json::from_slice(&out.stdout)
        .map_err(|e| eprintln!("numpy baseline printed no JSON: {e}"))
        .ok()
}

/// Seconds on a CPU and seconds runnable but waiting for one, summed over this process's
/// threads (`/proc/self/task/*/schedstat`, Linux); `None` where the system does not say.
fn thread_clock() -> Option<(f64, f64)> {
    let mut total = (0.0, 0.0);
    for task in fs::read_dir("/proc/self/task").ok()?.flatten() {
        let text = fs::read_to_string(task.path().join("schedstat")).ok()?;
        let mut fields = text.split_whitespace().map(|f| f.parse::<f64>().ok());
        total.0 += fields.next()?? / 1e9;
        total.1 += fields.next()?? / 1e9;
    }
    Some(total)
}

fn peak_rss_bytes() -> usize {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<usize>().ok())
        })
        .map_or(0, |kb| kb * 1024)
}

fn row(name: &str, secs: f64, note: &str) {
    println!("{name:<44} {secs:>10.4} s  {note}");
}

fn row_ms(name: &str, secs: f64, note: &str) {
    println!("{name:<44} {:>9.4} ms  {note}", secs * 1e3);
}

fn mb(bytes: usize) -> f64 {
    bytes as f64 / 1e6
}

fn pass(ok: bool) -> &'static str {
    if ok { "met" } else { "MISSED" }
}
