//! The CPU side of the animation: what changes when the mix changes, and the few numbers that
//! change every frame.
//!
//! **When the mix changes** ([`Animation::set_mix`]) the model is specialised on the CPU with
//! [`Model::coefficients_into`]: the motion coefficients `B(s, e) = A x1 s x2 e x3 F`
//! (Eq. 8, K x 3V), the neutral face `n(g)` (Eq. 12-13, 3V) and the head-pose coefficients
//! (Eq. 10-11, K x 7). They go to the GPU once ([`Coefficients`]).
//!
//! A **transition** (Fig. 6: expression A -> B within one cycle) or **geometry morph**
//! (Eq. 18) moves the weights linearly from mix `from` to mix `to` over the cycle, so at
//! normalized time `tau` the mix is `from.lerp(to, tau)` (as `facegen export` and
//! [`Model::synthesize`] do). Style and expression vectors are linear in `tau` and `B` is
//! bilinear in them, so `B(tau)` is a quadratic polynomial in `tau` (the neutral face is linear,
//! the head coefficients quadratic too). It is therefore exactly
//! `B(tau) = sum_j L_j(tau) B(tau_j)` with the Lagrange polynomials `L_j` through
//! `tau_j = 0, 1/2, 1`: three coefficient blocks are uploaded once and every frame only the
//! weights change.
//!
//! **Every frame** ([`Animation::frame`]) the CPU evaluates the facial phase `u = timing(tau)`
//! (Eq. 3), the kernel vector `psi(x(u))` (Eq. 4, K floats) and the head pose at `tau`, and
//! sends `J + J K` weights and one 4 x 4 matrix. The GPU does the rest (`deform.wgsl`).

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use facegen_core::head::POSE_DIM;
use facegen_core::map::evaluate_into;
use facegen_core::synthesize::lagrange;
use facegen_core::{Face, Mix, Model, Pose, Synthesis, TimingCurve};

/// The coefficient blocks of the current mix, as uploaded to the GPU.
#[derive(Clone, Debug, PartialEq)]
pub struct Coefficients {
    /// Unique per computed set (the renderer uploads each generation once).
    pub generation: u64,
    /// J: 1 for a fixed mix, 3 for a transition (the mixes at `tau = 0, 1/2, 1`).
    pub blocks: usize,
    /// K: kernel terms.
    pub terms: usize,
    pub vertex_count: usize,
    /// J x 3V: neutral faces (canonical frame, data units).
    pub neutral: Vec<f32>,
    /// J x K x 3V: motion coefficients, term-major.
    pub motion: Vec<f32>,
    /// J x K x 7: head-pose coefficients.
    pub head: Vec<f32>,
}

/// What the GPU needs for one frame besides the coefficients.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameInputs {
    /// `[a_0 .. a_{J-1}, b_00 .. b_{J-1,K-1}]` (see `deform.wgsl`).
    pub weights: Vec<f32>,
    /// Head pose at this time (identity without head motion).
    pub pose: Pose,
    /// Facial phase `u` (Eq. 3).
    pub phase: f64,
}

static GENERATION: AtomicU64 = AtomicU64::new(1);

/// The model, the mix being shown and its coefficients.
pub struct Animation {
    model: Arc<Model>,
    from: Mix,
    to: Option<Mix>,
    frames: usize,
    timing: TimingCurve,
    coefficients: Arc<Coefficients>,
    scratch: Face,
    /// CPU time of the last [`Animation::set_mix`].
    pub last_update: Duration,
}

impl Animation {
    #[must_use]
    pub fn new(model: Arc<Model>, from: Mix, to: Option<Mix>) -> Self {
        let scratch = model.face(&from);
        let mut animation = Self {
            model,
            from: from.clone(),
            to: None,
            frames: 2,
            timing: TimingCurve::uniform(),
            coefficients: Arc::new(Coefficients {
                generation: 0,
                blocks: 0,
                terms: 0,
                vertex_count: 0,
                neutral: Vec::new(),
                motion: Vec::new(),
                head: Vec::new(),
            }),
            scratch,
            last_update: Duration::ZERO,
        };
        animation.set_mix(from, to);
        animation
    }

    /// Shows a new mix (and transition target); recomputes the coefficients on the CPU.
    pub fn set_mix(&mut self, from: Mix, to: Option<Mix>) {
        let start = Instant::now();
        let to = to.filter(|t| *t != from);
        let k = self.model.kernel_len();
        let v = self.model.vertex_count();
        let stops: &[f64] = if to.is_some() {
            &[0.0, 0.5, 1.0]
        } else {
            &[0.0]
        };
        let mut neutral = Vec::with_capacity(stops.len() * 3 * v);
        let mut motion = Vec::with_capacity(stops.len() * k * 3 * v);
        let mut head = Vec::with_capacity(stops.len() * k * POSE_DIM);
        for &t in stops {
            let mix = match &to {
                Some(to) => from.lerp(to, t as f32),
                None => from.clone(),
            };
            self.model.coefficients_into(&mix, &mut self.scratch);
            neutral.extend_from_slice(&self.scratch.neutral);
            motion.extend_from_slice(&self.scratch.motion);
            head.extend_from_slice(&self.scratch.head);
        }
        self.frames = self.model.default_frames(&from);
        self.from = from;
        self.to = to;
        self.timing = self.model.request_timing(&self.synthesis(true));
        self.coefficients = Arc::new(Coefficients {
            generation: GENERATION.fetch_add(1, Ordering::Relaxed),
            blocks: stops.len(),
            terms: k,
            vertex_count: v,
            neutral,
            motion,
            head,
        });
        self.last_update = start.elapsed();
    }

    #[must_use]
    pub fn model(&self) -> &Arc<Model> {
        &self.model
    }

    #[must_use]
    pub fn from(&self) -> &Mix {
        &self.from
    }

    #[must_use]
    pub fn to(&self) -> Option<&Mix> {
        self.to.as_ref()
    }

    #[must_use]
    pub fn coefficients(&self) -> &Arc<Coefficients> {
        &self.coefficients
    }

    /// Frames of one cycle (the training frame counts blended by the mix, as `facegen export`).
    #[must_use]
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Length of one cycle at the training frame rate.
    #[must_use]
    pub fn duration_secs(&self) -> f64 {
        (self.frames.max(2) - 1) as f64 / f64::from(self.model.fps().max(1.0))
    }

    /// The `facegen export` request for what is shown.
    #[must_use]
    pub fn synthesis(&self, head_motion: bool) -> Synthesis {
        Synthesis {
            from: self.from.clone(),
            to: self.to.clone(),
            frames: self.frames,
            timing: None,
            head_motion,
        }
    }

    /// The per-frame inputs at normalized time `tau` in [0, 1].
    #[must_use]
    pub fn frame(&self, tau: f64, head_motion: bool) -> FrameInputs {
        let c = &self.coefficients;
        let k = c.terms;
        let phase = self.timing.phase_at(tau);
        let mut psi = vec![0.0_f32; k];
        self.model.kernel_into(phase, &mut psi);
        let a: Vec<f64> = if c.blocks == 1 {
            vec![1.0]
        } else {
            lagrange(tau).to_vec()
        };
        let mut weights: Vec<f32> = a.iter().map(|&x| x as f32).collect();
        for &aj in &a {
            weights.extend(psi.iter().map(|&p| aj as f32 * p));
        }
        let pivot = self.model.pivot().map(|x| x as f32);
        let pose = if head_motion {
            // The head moves with tau itself (see `facegen_core::Face`).
            self.model.kernel_into(tau, &mut psi);
            let mut h = [0.0_f32; POSE_DIM];
            let mut hj = [0.0_f32; POSE_DIM];
            for (j, &aj) in a.iter().enumerate() {
                evaluate_into(
                    &c.head[j * k * POSE_DIM..(j + 1) * k * POSE_DIM],
                    &psi,
                    None,
                    &mut hj,
                );
                for (x, y) in h.iter_mut().zip(hj) {
                    *x += aj as f32 * y;
                }
            }
            Pose::from_sample(&h, pivot)
        } else {
            Pose::identity(pivot)
        };
        FrameInputs {
            weights,
            pose,
            phase,
        }
    }

    /// How far each vertex moves from its neutral position over the cycle (the maximum over 32
    /// phases, V values, data units): the top of the colour map.
    #[must_use]
    pub fn displacement_amplitudes(&self) -> Vec<f32> {
        let c = &self.coefficients;
        amplitudes(&self.model, &c.motion[..c.terms * 3 * c.vertex_count], 32)
    }
}

/// Per-vertex maximum of `|B psi(u)|` over `samples` phases, for K x 3V coefficients `motion`.
#[must_use]
pub fn amplitudes(model: &Model, motion: &[f32], samples: usize) -> Vec<f32> {
    let v = model.vertex_count();
    let mut out = vec![0.0_f32; 3 * v];
    let mut psi = vec![0.0_f32; model.kernel_len()];
    let mut amplitude = vec![0.0_f32; v];
    for i in 0..samples {
        model.kernel_into(i as f64 / samples as f64, &mut psi);
        evaluate_into(motion, &psi, None, &mut out);
        for (a, p) in amplitude.iter_mut().zip(out.chunks_exact(3)) {
            *a = a.max((p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt());
        }
    }
    amplitude
}

/// How much each vertex moves in all training cells together (the sum of their amplitudes over
/// 16 phases): where a model's faces move, whichever mix is shown.
#[must_use]
pub fn training_amplitudes(model: &Model) -> Vec<f32> {
    let mut total = vec![0.0_f32; model.vertex_count()];
    for p in 0..model.persons().len() {
        for e in 0..model.expressions().len() {
            let face = model.face(&Mix::cell(model, p, e));
            for (t, a) in total.iter_mut().zip(amplitudes(model, &face.motion, 16)) {
                *t += a;
            }
        }
    }
    total
}
