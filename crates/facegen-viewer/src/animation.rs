//! The CPU side of the animation: what changes when the mix changes, and the few numbers that
//! change every frame. The maths is facegen-core's: this module only asks for it.
//!
//! **When the mix changes** ([`Animation::set_mix`]) the model is specialised to the mix or the
//! transition with [`Model::face_of`]: a [`Face`] whose coefficients are `J` polynomial blocks in
//! normalized time `τ` (one for a fixed mix; up to three for a transition, Fig. 6, or a geometry
//! morph, Eq. 18). Its motion blocks (J x K x 3V) and neutral blocks (J x 3V) go to the GPU once
//! ([`Coefficients`]).
//!
//! **Every frame** ([`Animation::frame`]) core's [`Face::weights_into`] gives the `J (1 + K)`
//! weights `[τʲ, τʲ ψ_k(x(u(τ)))]` at the facial phase, and [`Face::pose_at`] the head pose at
//! `τ` (one 4 x 4 matrix). The GPU does the rest (`deform.wgsl`): exactly what
//! [`Face::frame_into`] computes on the CPU.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use facegen_core::{Face, Mix, Model, Pose, Synthesis};

/// The face being shown, as uploaded to the GPU.
#[derive(Clone, Debug, PartialEq)]
pub struct Coefficients {
    /// Unique per computed set (the renderer uploads each generation once).
    pub generation: u64,
    /// The mix or transition, specialised by core.
    pub face: Face,
}

impl Coefficients {
    /// K: kernel terms.
    #[must_use]
    pub fn terms(&self) -> usize {
        self.face.kernel_len()
    }

    /// V: vertices.
    #[must_use]
    pub fn vertex_count(&self) -> usize {
        self.face.frame_len() / 3
    }

    /// What `deform.wgsl` computes, on the CPU, for coefficients larger than the GPU binds: with
    /// the frame's `weights` ([`Face::weights_into`]) `[a_j, b_jk]`, the motion
    /// `m = Σ b_jk B_j[k]` (core's [`Face::motion_with_weights_into`], into `motion`, 3V) and per vertex `out[v] =
    /// [Σ a_j n_j[v] + m[v], |m[v]|]` (V entries).
    ///
    /// # Panics
    /// If the lengths do not match the face (a programming error).
    pub fn deform_into(&self, weights: &[f32], motion: &mut [f32], out: &mut [[f32; 4]]) {
        let f = &self.face;
        let (j, n3) = (f.blocks, f.frame_len());
        assert_eq!(weights.len(), f.weights_len(), "weights of another face");
        assert_eq!(
            (motion.len(), 3 * out.len()),
            (n3, n3),
            "buffers of another mesh"
        );
        f.motion_with_weights_into(weights, motion);
        for (v, (o, m)) in out.iter_mut().zip(motion.chunks_exact(3)).enumerate() {
            let neutral = |c: usize| -> f32 {
                (0..j)
                    .map(|b| weights[b] * f.neutral[b * n3 + 3 * v + c])
                    .sum()
            };
            *o = [
                neutral(0) + m[0],
                neutral(1) + m[1],
                neutral(2) + m[2],
                (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt(),
            ];
        }
    }
}

/// What the GPU needs for one frame besides the coefficients.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameInputs {
    /// `[a_0 .. a_{J-1}, b_00 .. b_{J-1,K-1}]` ([`Face::weights_into`], `deform.wgsl`).
    pub weights: Vec<f32>,
    /// Head pose at this time (identity without head motion).
    pub pose: Pose,
    /// Facial phase `u` (Eq. 3).
    pub phase: f64,
}

static GENERATION: AtomicU64 = AtomicU64::new(1);

/// The face core specialises for the mix `from` (moving to `to`) over `frames` frames, with a new
/// generation number.
fn specialise(model: &Model, from: &Mix, to: Option<&Mix>, frames: usize) -> Coefficients {
    let request = Synthesis {
        from: from.clone(),
        to: to.cloned(),
        frames,
        timing: None,
        head_motion: true,
    };
    Coefficients {
        generation: GENERATION.fetch_add(1, Ordering::Relaxed),
        face: model.face_of(&request),
    }
}

/// The model, the mix being shown and its coefficients.
#[derive(Clone)]
pub struct Animation {
    model: Arc<Model>,
    from: Mix,
    to: Option<Mix>,
    frames: usize,
    coefficients: Arc<Coefficients>,
    /// CPU time of the last [`Animation::set_mix`].
    pub last_update: Duration,
}

impl Animation {
    /// Specialises `model` to the mix `from` (moving to `to` over one cycle when given) on the CPU.
    #[must_use]
    pub fn new(model: Arc<Model>, from: Mix, to: Option<Mix>) -> Self {
        let start = Instant::now();
        let to = to.filter(|t| *t != from);
        let frames = model.default_frames(&from);
        let coefficients = Arc::new(specialise(&model, &from, to.as_ref(), frames));
        Self {
            model,
            from,
            to,
            frames,
            coefficients,
            last_update: start.elapsed(),
        }
    }

    /// Shows a new mix (and transition target); core recomputes the face on the CPU.
    pub fn set_mix(&mut self, from: Mix, to: Option<Mix>) {
        *self = Self::new(Arc::clone(&self.model), from, to);
    }

    /// The model shown.
    #[must_use]
    pub fn model(&self) -> &Arc<Model> {
        &self.model
    }

    /// The mix at the start of the cycle.
    #[must_use]
    pub fn from(&self) -> &Mix {
        &self.from
    }

    /// The mix at the end of the cycle, for a transition or a geometry morph.
    #[must_use]
    pub fn to(&self) -> Option<&Mix> {
        self.to.as_ref()
    }

    /// The coefficients the GPU evaluates (uploaded once per generation).
    #[must_use]
    pub fn coefficients(&self) -> &Arc<Coefficients> {
        &self.coefficients
    }

    /// Frames of one cycle (the mix's length at its own rate, as `facegen export` writes it).
    #[must_use]
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Length of one cycle at the mix's frame rate (its heaviest cell's training rate).
    #[must_use]
    pub fn duration_secs(&self) -> f64 {
        (self.frames.max(2) - 1) as f64 / f64::from(self.model.default_fps(&self.from).max(1.0))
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
        let face = &self.coefficients.face;
        let mut weights = vec![0.0_f32; face.weights_len()];
        face.weights_into(tau, &mut weights);
        let pose = if head_motion {
            face.pose_at(tau)
        } else {
            Pose::identity(face.pivot)
        };
        FrameInputs {
            weights,
            pose,
            phase: face.phase_at(tau),
        }
    }

    /// How far each vertex moves from its neutral position over the cycle (the maximum over 32
    /// phases, V values, data units): the top of the colour map.
    #[must_use]
    pub fn displacement_amplitudes(&self) -> Vec<f32> {
        let c = &self.coefficients;
        amplitudes(
            &self.model,
            &c.face.motion[..c.terms() * 3 * c.vertex_count()],
            32,
        )
    }

    /// The largest of the [`Animation::displacement_amplitudes`] (data units; 0 for a face that
    /// does not move).
    #[must_use]
    pub fn max_displacement(&self) -> f32 {
        self.displacement_amplitudes()
            .into_iter()
            .fold(0.0_f32, f32::max)
    }
}

/// Per-vertex maximum of `|B psi(u)|` over `samples` phases, for K x 3V coefficients `motion`.
#[must_use]
pub fn amplitudes(model: &Model, motion: &[f32], samples: usize) -> Vec<f32> {
    let v = model.vertex_count();
    let mut out = vec![0.0_f32; 3 * v];
    let mut amplitude = vec![0.0_f32; v];
    for i in 0..samples {
        model.motion_at_into(motion, i as f64 / samples as f64, &mut out);
        for (a, p) in amplitude.iter_mut().zip(out.chunks_exact(3)) {
            *a = a.max((p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt());
        }
    }
    amplitude
}

/// How much each vertex moves in the training expressions: the sum over expression types of
/// the mean person's amplitude over 16 phases (the mean of the style vectors with each
/// expression vector). Where a model's faces move, whichever mix is shown, from one rebuilt
/// cell per type: a model of 95 persons x 28 types rebuilds 28 cells, not 2,660, in one pass
/// over its basis.
#[must_use]
pub fn training_amplitudes(model: &Model) -> Vec<f32> {
    let motion = model.motion_decomposition();
    let persons = motion.persons();
    let rank = motion.ranks[0];
    let mut mean_style = vec![0.0_f64; rank];
    for p in 0..persons {
        for (m, s) in mean_style.iter_mut().zip(motion.style_of(p)) {
            *m += s / persons as f64;
        }
    }
    let pairs: Vec<(&[f64], &[f64])> = (0..motion.expressions())
        .map(|e| (mean_style.as_slice(), motion.expression_of(e)))
        .collect();
    let mut total = vec![0.0_f32; model.vertex_count()];
    for cell in motion.cells_of(&pairs) {
        for (t, a) in total.iter_mut().zip(amplitudes(model, &cell, 16)) {
            *t += a;
        }
    }
    total
}
