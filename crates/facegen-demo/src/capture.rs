//! Capture-like data at FaMoS scale (95 subjects x 28 sequences) from the ICT-FaceKit rig,
//! streamed to disk: what `facegen demo-data --rig` writes.
//!
//! A [`Capture`] is the plan of a bake, drawn from a seed: persons, expression types and takes
//! with their frame counts (cheap: nothing is baked yet). [`Capture::bake_take`] fills one take,
//! [`Capture::write`] bakes them all, in parallel, one take in memory per worker, each written to
//! a temporary file and renamed into place.
//!
//! # What a take is
//!
//! Positions in centimetres (the rig's units, stated in `dataset.toml`), y up, the face looking
//! along +z. Person `p`'s neutral face is the rig's neutral plus identity modes,
//! `n_p = n + sum_k c_{pk} I_k` with `c_{pk} ~ N(0, 1)` on the first [`IDENTITY_MODES`] modes
//! (the scale ICT-FaceKit's modes are built for). Expression type `e` (of [`EXPRESSION_TYPES`])
//! sets apex weights `a_{es}` on a few shapes; person `p` scales each shape by a gain
//! `g_{ps}` (amplitude x per-shape gain x (1 +- asymmetry) on `_L` / `_R` shapes) and adds one
//! idiosyncratic shape of their own. At `tau = t / (T - 1)` the local face is
//!
//! `x_local(t) = n_p + sum_s g_{ps} a_{es} env(tau) D_s + blink(tau) + sum_k z_k(t) F_k`
//!
//! with `env` the demo rig's envelope (0 at `tau = 0`, rising over the person's and type's onset
//! after a lag for eye and brow shapes, an apex hold, falling to a small residual at `tau = 1`:
//! a capture need not return exactly), weights clamped to `[0, 1]`, a blink at a random time in
//! most takes, and `z_k` an AR(1) process on smooth deformation fields `F_k` (identity modes
//! 40-47, unit RMS: tracking error that is smooth over the face and correlated over time). The
//! world positions are
//!
//! `x_world(t) = x_local(t) + (R(t) - I)(x_local(t) - c) + p_p + d(t) + w(t)`
//!
//! with `c` the neck pivot [`CAPTURE_NECK_PIVOT_CM`], `R = R_y(yaw) R_x(pitch) R_z(roll)` from
//! the type's head gesture (a few degrees, scaled per person) plus a per-person sway and a
//! smoothed random walk of about 1-2.5 degrees, `p_p` the person's place in the capture volume
//! (up to 1.5 cm), `d(t)` a drifting translation of a few millimetres, `w` white tracking noise
//! of `noise_cm` per coordinate, and on one frame of the middle three fifths of every take 25
//! vertices thrown off the surface by N(0, 3 mm) per coordinate (a tracker glitch; training
//! repairs them). At
//! `t = 0` the pose is the identity and the weights are 0: the first frame is the person's
//! neutral face at their place, plus noise.
//!
//! A take lasts `seconds x pace x U(0.95, 1.05)` with the person's pace in `[0.8, 1.25]`.
//!
//! # Determinism
//!
//! Every random draw comes from a splitmix64 stream seeded from `(seed, person)`,
//! `(seed, expression)` or `(seed, person, expression)`, and the arithmetic is IEEE-exact
//! element-wise `f32` / `f64` with the crate's own `sin`, `cos`, `exp` and `ln`: a take's bytes
//! depend on the seed and its cell only, not on the number of threads or the order the takes are
//! written in. The white noise is an Irwin-Hall sum of four uniforms (variance-matched, bounded
//! at 3.5 sigma) because a Box-Muller draw per coordinate would cost more than everything else.
//!
//! # Files
//!
//! ```text
//! OUT/topology.obj          the rig's faces (and its neutral as vertices)
//! OUT/dataset.toml          units = "cm", fps
//! OUT/p000/e00_happiness.npy float32 (frames, vertices, 3), a 128-byte header
//! OUT/truth.json            written last: per person identity weights, pace, gains, timing,
//!                           head style; per type the shape weights, timing, head gesture; per
//!                           take the frame count
//! ```

mod types;

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

use facegen_core::rig::Rig;
use facegen_core::{Error, Frames, Result};

pub use types::{EXPRESSION_TYPES, ExpressionType};

use crate::det::{SplitMix64, bump, quat_from_degrees, rotation_minus_identity, sin_cos_turns};
use crate::performances::envelope;

/// How many identity modes shape a person's neutral face.
pub const IDENTITY_MODES: usize = 30;
/// The identity modes used as smooth tracking-noise fields.
const NOISE_MODES: std::ops::Range<usize> = 40..48;
/// RMS of the smooth (AR(1)) tracking noise, centimetres.
const SMOOTH_NOISE_CM: f32 = 0.006;
/// Frame-to-frame correlation of the smooth tracking noise.
const NOISE_RHO: f64 = 0.9;
/// The point the head rotates about (centimetres): low in the ICT head's neck.
pub const CAPTURE_NECK_PIVOT_CM: [f32; 3] = [0.0, -12.0, -3.0];
/// The fewest frames a take has, so that it has an onset, an apex and a release.
const MIN_TAKE_FRAMES: usize = 8;
/// The identity modes a capture rig holds, beside ICT-FaceKit's other files.
pub const IDENTITIES_FILE: &str = "identities.npy";

/// What to bake.
#[derive(Clone, Debug, PartialEq)]
pub struct CaptureConfig {
    /// Number of persons (`p000`, `p001`, ...).
    pub persons: usize,
    /// Number of expression types, the first of [`EXPRESSION_TYPES`].
    pub expressions: usize,
    /// Nominal take length in seconds (each person's pace scales it by 0.8-1.25).
    pub seconds: f32,
    /// Frame rate of every take.
    pub fps: f32,
    /// Seed of every random draw.
    pub seed: u64,
    /// Standard deviation of the white tracking noise per coordinate, centimetres (0: none; the
    /// smooth noise and the glitch stay).
    pub noise_cm: f32,
    /// Worker threads for [`Capture::write`] (0: one per available core).
    pub threads: usize,
}

impl Default for CaptureConfig {
    /// FaMoS's size: 95 persons x 28 types, 2.4 s takes at 30 fps, 0.08 mm of white noise.
    fn default() -> Self {
        Self {
            persons: 95,
            expressions: EXPRESSION_TYPES.len(),
            seconds: 2.4,
            fps: 30.0,
            seed: 1,
            noise_cm: 0.008,
            threads: 0,
        }
    }
}

impl CaptureConfig {
    fn validate(&self) -> Result<()> {
        let bad = |what: String| Err(Error::Config(what));
        if self.persons == 0 {
            return bad("persons must be at least 1".into());
        }
        if !(1..=EXPRESSION_TYPES.len()).contains(&self.expressions) {
            return bad(format!(
                "expressions must be 1 to {} (the capture generator's types), found {}",
                EXPRESSION_TYPES.len(),
                self.expressions
            ));
        }
        if !(self.seconds.is_finite() && self.seconds > 0.0) {
            return bad(format!("seconds must be positive, found {}", self.seconds));
        }
        if !(self.fps.is_finite() && self.fps > 0.0) {
            return bad(format!("fps must be positive, found {}", self.fps));
        }
        if !(self.noise_cm.is_finite() && self.noise_cm >= 0.0) {
            return bad(format!(
                "noise must be 0 or more centimetres, found {}",
                self.noise_cm
            ));
        }
        Ok(())
    }
}

/// The rig a capture is baked from: ICT-FaceKit's folder, read with core's readers.
#[derive(Clone, Debug)]
pub struct CaptureRig {
    /// Neutral mesh, blendshape deltas and their names, faces (`neutral.obj`,
    /// `expressions.npy`, `expressions.txt`).
    pub rig: Rig,
    /// Identity modes, one "frame" each, in the rig's units (`identities.npy`).
    pub identities: Frames,
}

impl CaptureRig {
    /// Reads an ICT-FaceKit folder: the rig ([`Rig::read`]) and [`IDENTITIES_FILE`], which must
    /// hold at least 48 modes on the rig's vertices.
    pub fn read(dir: &Path) -> Result<Self> {
        let rig = Rig::read(dir)?;
        let path = dir.join(IDENTITIES_FILE);
        if !path.is_file() {
            return Err(Error::Format {
                path,
                message: "not found: the capture generator needs ICT-FaceKit's identity modes \
                          (an npy array of shape (modes, vertices, 3)) beside the rig"
                    .into(),
            });
        }
        let identities = facegen_core::read::npy::read_meshes(&path)?;
        if identities.vertex_count != rig.vertex_count() {
            return Err(Error::Format {
                path,
                message: format!(
                    "identity modes have {} vertices, but the rig's neutral has {}",
                    identities.vertex_count,
                    rig.vertex_count()
                ),
            });
        }
        if identities.count < NOISE_MODES.end {
            return Err(Error::Format {
                path,
                message: format!(
                    "holds {} identity modes; the capture generator needs at least {} ({} for \
                     identities, {}-{} as smooth noise fields)",
                    identities.count,
                    NOISE_MODES.end,
                    IDENTITY_MODES,
                    NOISE_MODES.start,
                    NOISE_MODES.end - 1
                ),
            });
        }
        Ok(Self { rig, identities })
    }

    /// Index of the shape named `name`.
    fn shape(&self, name: &str) -> Option<usize> {
        self.rig.names.iter().position(|n| n == name)
    }
}

/// A person: identity, pace, gains, timing and head style.
#[derive(Clone, Debug)]
struct Person {
    name: String,
    identity: Vec<f32>,
    pace: f64,
    /// Per rig shape: amplitude x gain x (1 +- asymmetry).
    gains: Vec<f64>,
    amplitude: f64,
    asymmetry: f64,
    /// An idiosyncratic shape co-activated in every take, and its weight.
    extra: (usize, f64),
    onset_scale: f64,
    apex_scale: f64,
    ease: f64,
    lag: f64,
    residual: f64,
    head_scale: f64,
    sway_deg: [f64; 3],
    drift_deg: f64,
    drift_cm: f64,
    place_cm: [f64; 3],
}

/// An expression type: shapes and apex weights, timing, head gesture.
#[derive(Clone, Debug)]
struct Expression {
    name: String,
    shapes: Vec<(usize, f64)>,
    onset: f64,
    apex: f64,
    head_deg: [f64; 3],
}

/// One take of the plan.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Take {
    /// Person index.
    pub person: usize,
    /// Expression-type index.
    pub expression: usize,
    /// Number of frames.
    pub frames: usize,
    /// Where it is written, relative to the output folder (`p000/e00_happiness.npy`).
    pub path: PathBuf,
}

/// What [`Capture::write`] wrote.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CaptureSummary {
    /// Takes written.
    pub takes: usize,
    /// Frames written, over all takes.
    pub frames: usize,
    /// Bytes of the take files (headers included), as the file system reports them.
    pub bytes: u64,
}

/// The plan of a bake (module docs): persons, types and takes drawn from the seed.
#[derive(Clone, Debug)]
pub struct Capture {
    rig: CaptureRig,
    config: CaptureConfig,
    persons: Vec<Person>,
    expressions: Vec<Expression>,
    takes: Vec<Take>,
    /// The smooth noise fields, unit RMS per coordinate, one 3V block each.
    noise_fields: Vec<f32>,
}

/// splitmix64 streams, one per thing drawn: a person, a type, a take.
fn stream(seed: u64, tag: u64, a: usize, b: usize) -> SplitMix64 {
    let mut h = seed;
    for x in [tag, a as u64, b as u64] {
        h = SplitMix64(h ^ x.wrapping_mul(0x9e37_79b9_7f4a_7c15)).next_u64();
    }
    SplitMix64(h)
}

const PERSON: u64 = 1;
const EXPRESSION: u64 = 2;
const TAKE: u64 = 3;

/// Uniform in `[lo, hi)`.
fn uniform(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.uniform()
}

/// Mouth and jaw shapes move first; eyes, brows, cheeks and nose follow after the person's lag.
fn leads(name: &str) -> bool {
    name.starts_with("mouth") || name.starts_with("jaw")
}

impl Capture {
    /// Draws the plan of `config` on `rig`.
    pub fn new(rig: CaptureRig, config: CaptureConfig) -> Result<Self> {
        config.validate()?;
        let expressions = EXPRESSION_TYPES[..config.expressions]
            .iter()
            .enumerate()
            .map(|(e, ty)| Self::expression(&rig, &config, e, ty))
            .collect::<Result<Vec<_>>>()?;
        let width = (config.persons - 1).to_string().len().max(3);
        let persons: Vec<Person> = (0..config.persons)
            .map(|p| Self::person(&rig, &config, p, width))
            .collect();
        let mut takes = Vec::with_capacity(persons.len() * expressions.len());
        for (p, person) in persons.iter().enumerate() {
            for (e, expression) in expressions.iter().enumerate() {
                let mut rng = stream(config.seed, TAKE, p, e);
                let seconds =
                    f64::from(config.seconds) * person.pace * uniform(&mut rng, 0.95, 1.05);
                let frames =
                    ((seconds * f64::from(config.fps)).round() as usize).max(MIN_TAKE_FRAMES);
                takes.push(Take {
                    person: p,
                    expression: e,
                    frames,
                    path: Path::new(&person.name).join(format!("{}.npy", expression.name)),
                });
            }
        }
        let v3 = rig.rig.neutral.len();
        let mut noise_fields = Vec::with_capacity(NOISE_MODES.len() * v3);
        for k in NOISE_MODES {
            let field = rig.identities.frame(k);
            let ms = field
                .iter()
                .map(|&x| f64::from(x) * f64::from(x))
                .sum::<f64>()
                / v3 as f64;
            let inv = if ms > 0.0 { 1.0 / ms.sqrt() } else { 0.0 };
            noise_fields.extend(field.iter().map(|&x| (f64::from(x) * inv) as f32));
        }
        Ok(Self {
            rig,
            config,
            persons,
            expressions,
            takes,
            noise_fields,
        })
    }

    fn expression(
        rig: &CaptureRig,
        config: &CaptureConfig,
        e: usize,
        ty: &ExpressionType,
    ) -> Result<Expression> {
        let mut shapes = Vec::new();
        for &(name, weight) in ty.shapes {
            let found: Vec<usize> = match rig.shape(name) {
                Some(i) => vec![i],
                None => ["_L", "_R"]
                    .iter()
                    .filter_map(|side| rig.shape(&format!("{name}{side}")))
                    .collect(),
            };
            if found.is_empty() {
                return Err(Error::Format {
                    path: rig.rig.source.clone(),
                    message: format!(
                        "the rig has no shape {name} (nor {name}_L / {name}_R), which the \
                         capture type {} uses: the generator needs ICT-FaceKit's shape names",
                        ty.name
                    ),
                });
            }
            shapes.extend(found.into_iter().map(|i| (i, f64::from(weight))));
        }
        let mut rng = stream(config.seed, EXPRESSION, e, 0);
        Ok(Expression {
            name: format!("e{e:02}_{}", ty.name),
            shapes,
            onset: uniform(&mut rng, 0.14, 0.32),
            apex: uniform(&mut rng, 0.2, 0.35),
            head_deg: [0; 3].map(|_| uniform(&mut rng, -6.0, 6.0)),
        })
    }

    fn person(rig: &CaptureRig, config: &CaptureConfig, p: usize, width: usize) -> Person {
        let mut rng = stream(config.seed, PERSON, p, 0);
        let identity = (0..IDENTITY_MODES).map(|_| rng.gaussian() as f32).collect();
        let pace = uniform(&mut rng, 0.8, 1.25);
        let amplitude = uniform(&mut rng, 0.85, 1.15);
        let asymmetry = uniform(&mut rng, -0.15, 0.15);
        let gains = rig
            .rig
            .names
            .iter()
            .map(|name| {
                let side = if name.ends_with("_L") {
                    1.0 + asymmetry
                } else if name.ends_with("_R") {
                    1.0 - asymmetry
                } else {
                    1.0
                };
                amplitude * uniform(&mut rng, 0.85, 1.15) * side
            })
            .collect();
        let extra = (
            (rng.next_u64() % rig.rig.shape_count() as u64) as usize,
            uniform(&mut rng, 0.05, 0.15),
        );
        Person {
            name: format!("p{p:0width$}"),
            identity,
            pace,
            gains,
            amplitude,
            asymmetry,
            extra,
            onset_scale: uniform(&mut rng, 0.8, 1.25),
            apex_scale: uniform(&mut rng, 0.8, 1.2),
            ease: uniform(&mut rng, 0.8, 1.4),
            lag: uniform(&mut rng, 0.02, 0.08),
            residual: uniform(&mut rng, 0.02, 0.07),
            head_scale: uniform(&mut rng, 0.6, 1.3),
            sway_deg: [0; 3].map(|_| uniform(&mut rng, 0.0, 1.5)),
            drift_deg: uniform(&mut rng, 1.0, 2.5),
            drift_cm: uniform(&mut rng, 0.2, 0.45),
            place_cm: [0; 3].map(|_| uniform(&mut rng, -1.5, 1.5)),
        }
    }

    /// The takes, persons then expression types.
    #[must_use]
    pub fn takes(&self) -> &[Take] {
        &self.takes
    }

    /// The configuration the plan was drawn from.
    #[must_use]
    pub fn config(&self) -> &CaptureConfig {
        &self.config
    }

    /// Frames over all takes.
    #[must_use]
    pub fn total_frames(&self) -> usize {
        self.takes.iter().map(|t| t.frames).sum()
    }

    /// Bytes of float32 positions over all takes (`frames x vertices x 3 x 4`, headers not
    /// counted).
    #[must_use]
    pub fn payload_bytes(&self) -> u64 {
        (self.total_frames() * self.rig.rig.neutral.len() * 4) as u64
    }

    /// Person `p`'s neutral face in the head frame (3V): the rig's neutral plus their identity
    /// modes. Their takes start here, moved by their place in the capture volume
    /// ([`Capture::place_cm`]), plus noise.
    #[must_use]
    pub fn person_neutral(&self, p: usize) -> Vec<f32> {
        let mut neutral = self.rig.rig.neutral.clone();
        for (k, &c) in self.persons[p].identity.iter().enumerate() {
            axpy(&mut neutral, c, self.rig.identities.frame(k));
        }
        neutral
    }

    /// Person `p`'s place in the capture volume: the translation of their first frames,
    /// centimetres.
    #[must_use]
    pub fn place_cm(&self, p: usize) -> [f32; 3] {
        self.persons[p].place_cm.map(|c| c as f32)
    }

    /// Bakes take `i` (of [`Capture::takes`]) into `out`, whose buffer is reused.
    pub fn bake_take(&self, i: usize, out: &mut Frames) {
        let take = &self.takes[i];
        let n = take.frames;
        let v3 = self.rig.rig.neutral.len();
        out.count = n;
        out.vertex_count = v3 / 3;
        out.positions.resize(n * v3, 0.0);

        let mut rng = stream(self.config.seed, TAKE, take.person, take.expression);
        let _duration = rng.uniform(); // the plan's draw of this take's length
        let weights = self.weights(take, &mut rng);
        let poses = self.poses(take, &mut rng);
        let mut ar: Vec<f64> = NOISE_MODES.map(|_| rng.gaussian()).collect();
        let glitch = n / 5 + (rng.next_u64() % (3 * n / 5) as u64) as usize;
        let pivot = CAPTURE_NECK_PIVOT_CM;
        let noise = self.config.noise_cm;
        let neutral = self.person_neutral(take.person);
        let shapes = self.rig.rig.shape_count();
        let innovation = (1.0 - NOISE_RHO * NOISE_RHO).sqrt();
        let field_cm = f64::from(SMOOTH_NOISE_CM) / (NOISE_MODES.len() as f64).sqrt();

        for (t, frame) in out.positions.chunks_exact_mut(v3).enumerate() {
            frame.copy_from_slice(&neutral);
            for (s, &w) in weights[t * shapes..(t + 1) * shapes].iter().enumerate() {
                if w != 0.0 {
                    axpy(frame, w, self.rig.rig.delta(s));
                }
            }
            for (k, z) in ar.iter_mut().enumerate() {
                if t > 0 {
                    *z = NOISE_RHO * *z + innovation * rng.gaussian();
                }
                let field = &self.noise_fields[k * v3..(k + 1) * v3];
                axpy(frame, (field_cm * *z) as f32, field);
            }
            let (m, tr) = poses[t];
            for x in frame.chunks_exact_mut(3) {
                let d = [x[0] - pivot[0], x[1] - pivot[1], x[2] - pivot[2]];
                for k in 0..3 {
                    let r = m[k][0] * d[0] + m[k][1] * d[1] + m[k][2] * d[2];
                    x[k] += r + tr[k] + noise * fast_normal(&mut rng);
                }
            }
            if t == glitch {
                for _ in 0..25 {
                    let v = (rng.next_u64() % (v3 / 3) as u64) as usize;
                    for c in &mut frame[3 * v..3 * v + 3] {
                        *c += (0.3 * rng.gaussian()) as f32;
                    }
                }
            }
        }
    }

    /// The shape weights of a take, frame-major (frames x shapes), in `[0, 1]`.
    fn weights(&self, take: &Take, rng: &mut SplitMix64) -> Vec<f32> {
        let person = &self.persons[take.person];
        let expression = &self.expressions[take.expression];
        let names = &self.rig.rig.names;
        let n = take.frames;
        let onset = expression.onset * person.onset_scale;
        let apex = expression.apex * person.apex_scale;
        let mut shapes = expression.shapes.clone();
        shapes.push(person.extra);
        let blink = self.blink(rng, n as f64 / f64::from(self.config.fps), expression);
        let mut weights = vec![0.0_f32; n * names.len()];
        for (t, w) in weights.chunks_exact_mut(names.len()).enumerate() {
            let tau = t as f64 / (n - 1) as f64;
            let mut sum = vec![0.0_f64; names.len()];
            for &(s, a) in &shapes {
                let lag = if leads(&names[s]) { 0.0 } else { person.lag };
                let env = envelope(tau, lag, onset, apex, person.ease, person.residual);
                sum[s] += person.gains[s] * a * env;
            }
            if let Some((eyes, at, half)) = blink {
                for s in eyes {
                    sum[s] += bump(tau - at, half);
                }
            }
            for (w, v) in w.iter_mut().zip(sum) {
                *w = v.clamp(0.0, 1.0) as f32;
            }
        }
        weights
    }

    /// The head pose of each frame of a take: `(R - I, translation)`.
    fn poses(&self, take: &Take, rng: &mut SplitMix64) -> Vec<([[f32; 3]; 3], [f32; 3])> {
        let person = &self.persons[take.person];
        let expression = &self.expressions[take.expression];
        let n = take.frames;
        let onset = expression.onset * person.onset_scale * 1.2;
        let apex = expression.apex * person.apex_scale;
        let width = (0.25 * f64::from(self.config.fps)).round().max(1.0) as usize;
        let step_deg = person.drift_deg / (n as f64).sqrt() * 2.0;
        let step_cm = person.drift_cm / (n as f64).sqrt() * 2.0;
        let drift_deg = [0; 3].map(|_| smooth_walk(rng, n, step_deg, width));
        let drift_cm = [0; 3].map(|_| smooth_walk(rng, n, step_cm, width));
        (0..n)
            .map(|t| {
                let tau = t as f64 / (n - 1) as f64;
                let gesture = envelope(tau, 0.05, onset, apex, 1.0, 0.0);
                let sway = sin_cos_turns(tau).0;
                let angle = |k: usize| {
                    expression.head_deg[k] * person.head_scale * gesture
                        + person.sway_deg[k] * sway
                        + drift_deg[k][t]
                };
                let q = quat_from_degrees(angle(0), angle(1), angle(2));
                let m = rotation_minus_identity(q).map(|row| row.map(|c| c as f32));
                let tr = [0, 1, 2].map(|k| (person.place_cm[k] + drift_cm[k][t]) as f32);
                (m, tr)
            })
            .collect()
    }

    /// A blink in 60% of takes whose type does not close the eyes itself: the two eyeBlink
    /// shapes, its centre in `tau` and its half-width (0.12 s), when it fits inside the take.
    fn blink(
        &self,
        rng: &mut SplitMix64,
        seconds: f64,
        expression: &Expression,
    ) -> Option<([usize; 2], f64, f64)> {
        let happens = rng.uniform() < 0.6;
        let at = uniform(rng, 0.15, 0.85);
        let half = 0.12 / seconds;
        let eyes = [self.rig.shape("eyeBlink_L")?, self.rig.shape("eyeBlink_R")?];
        let closes = expression.shapes.iter().any(|&(s, _)| eyes.contains(&s));
        (happens && !closes && at - half > 0.0 && at + half < 1.0).then_some((eyes, at, half))
    }
}

/// `y += a x`.
fn axpy(y: &mut [f32], a: f32, x: &[f32]) {
    for (y, x) in y.iter_mut().zip(x) {
        *y += a * x;
    }
}

/// A standard normal approximated by the Irwin-Hall sum of four 16-bit uniforms from one draw,
/// scaled to unit variance (bounded at +-sqrt(12)).
fn fast_normal(rng: &mut SplitMix64) -> f32 {
    let u = rng.next_u64();
    let sum = (u & 0xffff) + ((u >> 16) & 0xffff) + ((u >> 32) & 0xffff) + (u >> 48);
    // Each uniform is (bits + 0.5) / 65536: mean 2 of the sum is 2 * 65536 - 2 in bits.
    ((sum as f32 + 2.0) / 65536.0 - 2.0) * 3.0_f32.sqrt()
}

/// A random walk of `n` samples with steps of `step`, smoothed by a Gaussian of `width`
/// samples (edges extended), starting at 0.
fn smooth_walk(rng: &mut SplitMix64, n: usize, step: f64, width: usize) -> Vec<f64> {
    let mut walk = Vec::with_capacity(n);
    let mut x = 0.0;
    for _ in 0..n {
        x += step * rng.gaussian();
        walk.push(x);
    }
    let reach = 3 * width;
    let kernel: Vec<f64> = (0..=2 * reach)
        .map(|i| {
            let d = (i as f64 - reach as f64) / width as f64;
            crate::det::exp(-0.5 * d * d)
        })
        .collect();
    let total: f64 = kernel.iter().sum();
    let smoothed: Vec<f64> = (0..n)
        .map(|t| {
            kernel
                .iter()
                .enumerate()
                .map(|(i, k)| {
                    let at = (t + i).saturating_sub(reach).min(n - 1);
                    k * walk[at]
                })
                .sum::<f64>()
                / total
        })
        .collect();
    let first = smoothed[0];
    smoothed.into_iter().map(|v| v - first).collect()
}

impl Capture {
    /// Bakes every take into `out` (module docs: the files), on [`CaptureConfig::threads`]
    /// workers, one take in memory each; `progress` is called after each take is written (from
    /// the worker that wrote it). `out` must be absent or empty. Each file is written to a
    /// temporary sibling and renamed; `truth.json` comes last, so its presence means a whole
    /// bake. On an error the workers stop after their current take and the first error is
    /// returned; the takes already written stay.
    pub fn write(&self, out: &Path, progress: &(dyn Fn(&Take) + Sync)) -> Result<CaptureSummary> {
        check_empty(out)?;
        for person in &self.persons {
            let dir = out.join(&person.name);
            fs::create_dir_all(&dir).map_err(|source| Error::Io { path: dir, source })?;
        }
        facegen_core::export::write_topology_obj(
            &out.join("topology.obj"),
            &self.rig.rig.topology,
            &self.rig.rig.neutral,
        )?;
        let manifest = out.join(facegen_core::read::MANIFEST_FILE);
        let text = format!(
            "# Written by facegen demo-data --rig (capture-like data from {}).\nunits = \"cm\"\nfps = {}\n",
            self.rig.rig.source.display(),
            self.config.fps
        );
        facegen_core::fs::write_atomically(&manifest, |w| w.write_all(text.as_bytes()))?;

        let threads = match self.config.threads {
            0 => std::thread::available_parallelism().map_or(1, std::num::NonZero::get),
            n => n,
        };
        let next = AtomicUsize::new(0);
        let failed: Mutex<Option<Error>> = Mutex::new(None);
        let bytes = AtomicU64::new(0);
        std::thread::scope(|scope| {
            for _ in 0..threads.min(self.takes.len()) {
                scope.spawn(|| {
                    let mut frames = Frames {
                        count: 0,
                        vertex_count: 0,
                        positions: Vec::new(),
                    };
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let stop = failed.lock().map_or(true, |f| f.is_some());
                        if i >= self.takes.len() || stop {
                            break;
                        }
                        let take = &self.takes[i];
                        self.bake_take(i, &mut frames);
                        let path = out.join(&take.path);
                        let written =
                            facegen_core::export::write_npy(&path, &frames).and_then(|()| {
                                fs::metadata(&path).map_err(|source| Error::Io {
                                    path: path.clone(),
                                    source,
                                })
                            });
                        match written {
                            Ok(meta) => {
                                bytes.fetch_add(meta.len(), Ordering::Relaxed);
                                progress(take);
                            }
                            Err(e) => {
                                if let Ok(mut f) = failed.lock() {
                                    f.get_or_insert(e);
                                }
                                break;
                            }
                        }
                    }
                });
            }
        });
        if let Some(e) = failed.into_inner().ok().flatten() {
            return Err(e);
        }
        let truth = out.join("truth.json");
        let json = serde_json::to_vec(&self.truth()).map_err(|e| Error::Format {
            path: truth.clone(),
            message: e.to_string(),
        })?;
        facegen_core::fs::write_atomically(&truth, |w| w.write_all(&json))?;
        Ok(CaptureSummary {
            takes: self.takes.len(),
            frames: self.total_frames(),
            bytes: bytes.into_inner(),
        })
    }

    /// What `truth.json` holds (module docs).
    fn truth(&self) -> serde_json::Value {
        let names = &self.rig.rig.names;
        let persons: Vec<_> = self
            .persons
            .iter()
            .map(|p| {
                serde_json::json!({
                    "name": p.name,
                    "identity_weights": p.identity,
                    "pace": p.pace,
                    "amplitude": p.amplitude,
                    "asymmetry": p.asymmetry,
                    "gains": names
                        .iter()
                        .zip(&p.gains)
                        .map(|(n, &g)| (n.clone(), serde_json::json!(g)))
                        .collect::<serde_json::Map<_, _>>(),
                    "extra_shape": {"shape": names[p.extra.0], "weight": p.extra.1},
                    "onset_scale": p.onset_scale,
                    "apex_scale": p.apex_scale,
                    "ease": p.ease,
                    "lag": p.lag,
                    "end_residual": p.residual,
                    "head_scale": p.head_scale,
                    "sway_deg": p.sway_deg,
                    "drift_deg": p.drift_deg,
                    "drift_cm": p.drift_cm,
                    "place_cm": p.place_cm,
                })
            })
            .collect();
        let expressions: Vec<_> = self
            .expressions
            .iter()
            .map(|e| {
                serde_json::json!({
                    "name": e.name,
                    "shapes": e.shapes.iter().map(|&(s, w)| (names[s].clone(), serde_json::json!(w))).collect::<serde_json::Map<_, _>>(),
                    "onset": e.onset,
                    "apex": e.apex,
                    "head_deg": e.head_deg,
                })
            })
            .collect();
        let takes: Vec<_> = self
            .takes
            .iter()
            .map(|t| {
                serde_json::json!({
                    "person": self.persons[t.person].name,
                    "expression": self.expressions[t.expression].name,
                    "frames": t.frames,
                    "path": t.path,
                })
            })
            .collect();
        serde_json::json!({
            "generator": "facegen demo-data --rig",
            "rig": self.rig.rig.source,
            "seed": self.config.seed,
            "seconds": self.config.seconds,
            "fps": self.config.fps,
            "units": "cm",
            "noise_cm": self.config.noise_cm,
            "smooth_noise_cm": SMOOTH_NOISE_CM,
            "pivot_cm": CAPTURE_NECK_PIVOT_CM,
            "identity_modes": IDENTITY_MODES,
            "persons": persons,
            "expressions": expressions,
            "takes": takes,
        })
    }
}

/// `out` must not exist, or be an empty folder: a bake never mixes with older files.
fn check_empty(out: &Path) -> Result<()> {
    match fs::read_dir(out) {
        Ok(mut entries) => {
            if entries.next().is_some() {
                return Err(Error::Format {
                    path: out.to_path_buf(),
                    message: "the folder exists and is not empty; the capture generator writes \
                              only into a new or empty folder (remove it or choose another)"
                        .into(),
                });
            }
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            fs::create_dir_all(out).map_err(|source| Error::Io {
                path: out.to_path_buf(),
                source,
            })
        }
        Err(source) => Err(Error::Io {
            path: out.to_path_buf(),
            source,
        }),
    }
}

#[cfg(test)]
mod tests;
