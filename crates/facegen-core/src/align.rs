//! Head motion (Eq. 1-2): separating rigid head pose from facial motion.
//!
//! Each frame `y_t` (world coordinates) is related to the person's neutral face in the model's
//! canonical frame by a rigid transform, `y_t = T_t (n_p + m_t)` with
//! `T_t = world_from_canonical`. `T_t^{-1}` is estimated by iteratively reweighted Procrustes
//! (weighted Kabsch with Cauchy weights on the residuals), so that deforming regions (mouth,
//! cheeks, eyelids) get small weight and do not bias the pose. Poses are rotations as unit
//! quaternions plus translations, in the data's units.
//!
//! Trackers also leave glitch frames: a few vertices of one frame thrown off the surface.
//! Training finds them in the aligned motion and puts them back before the embedding and the
//! mapping see them.
//!
//! **Why this stage is public.** Research on the method needs the rigid fit alone: the
//! `phase_noise` example removes head motion from raw frames with [`robust_fit`] to measure
//! Eq. 3 on them as the paper states it, beside facegen's own phases. [`Rigid`] is also the
//! placement of a user's rig on the model ([`crate::rig::Placement::rigid`]). The rest of the
//! stage (neutral faces, per-frame tracks, glitch removal) is internal: [`crate::train()`] and
//! [`crate::estimate::observe`] run it.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use crate::dataset::Sequence;
use crate::mesh::Neighbours;
use crate::par::prelude::*;

/// Vertices used per frame for pose estimation (every k-th vertex of the mesh, see
/// [`stride_for`]).
pub(crate) const POSE_VERTICES: usize = 4000;

/// A rigid transform `y = R x + t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rigid {
    /// `R`.
    pub rotation: UnitQuaternion<f64>,
    /// `t`.
    pub translation: Vector3<f64>,
}

impl Default for Rigid {
    fn default() -> Self {
        Self::identity()
    }
}

impl Rigid {
    #[must_use]
    /// `y = x`.
    pub fn identity() -> Self {
        Self {
            rotation: UnitQuaternion::identity(),
            translation: Vector3::zeros(),
        }
    }

    #[must_use]
    /// `x = Rᵀ (y − t)`.
    pub fn inverse(&self) -> Self {
        let r = self.rotation.inverse();
        Self {
            rotation: r,
            translation: -(r * self.translation),
        }
    }

    /// `self ∘ other`: apply `other` first.
    #[must_use]
    pub fn then_after(&self, other: &Self) -> Self {
        Self {
            rotation: self.rotation * other.rotation,
            translation: self.rotation * other.translation + self.translation,
        }
    }

    /// Applies the transform to packed `x, y, z` positions.
    pub fn apply_into(&self, source: &[f32], out: &mut [f32]) {
        let m = self
            .rotation
            .to_rotation_matrix()
            .into_inner()
            .cast::<f32>();
        let t = self.translation.cast::<f32>();
        for (p, o) in source.chunks_exact(3).zip(out.chunks_exact_mut(3)) {
            let v = m * Vector3::new(p[0], p[1], p[2]) + t;
            o.copy_from_slice(v.as_slice());
        }
    }
}

/// Robust rigid fit `target ≈ R source + t` over every `stride`-th vertex, starting at `init`.
/// Cauchy weights `1 / (1 + (r / c)^2)` with `c = 2.385 * 1.4826 * median(r)`.
#[must_use]
pub fn robust_fit(
    source: &[f32],
    target: &[f32],
    stride: usize,
    iterations: usize,
    init: &Rigid,
) -> Rigid {
    let mut fitter = RobustFitter::onto(target, stride);
    fitter.fit(source, iterations, init)
}

/// [`robust_fit`] of many sources onto one target: the target's points are picked once, and
/// the buffers of every fit are reused.
pub(crate) struct RobustFitter {
    stride: usize,
    dst: Points,
    src: Points,
    weights: Vec<f64>,
    /// Squared residuals: their median is the squared median residual, and the weights need
    /// only `(r / c)^2`.
    squared: Vec<f64>,
    /// The squared residuals' bits, where the median is selected: a non-negative `f64`'s
    /// bits order as it does, and integers compare faster.
    keys: Vec<u64>,
}

impl RobustFitter {
    /// A fitter onto every `stride`-th vertex of `target`.
    pub(crate) fn onto(target: &[f32], stride: usize) -> Self {
        Self {
            stride,
            dst: Points::of(target, stride),
            src: Points::of(&[], 1),
            weights: Vec::new(),
            squared: Vec::new(),
            keys: Vec::new(),
        }
    }

    /// [`robust_fit`] of `source` onto the target.
    pub(crate) fn fit(&mut self, source: &[f32], iterations: usize, init: &Rigid) -> Rigid {
        self.src.pick(source, self.stride);
        let n = self.src.len().min(self.dst.len());
        self.weights.clear();
        self.weights.resize(n, 1.0);
        self.squared.resize(n, 0.0);
        self.keys.resize(n, 0);
        let mut pose = *init;
        let warm = *init != Rigid::identity();
        for iteration in 0..iterations.max(1) {
            if iteration > 0 || warm {
                self.src
                    .squared_distances(&pose, &self.dst, &mut self.squared);
                for (k, r) in self.keys.iter_mut().zip(&self.squared) {
                    *k = r.to_bits();
                }
                let mid = self.keys.len() / 2;
                let median = f64::from_bits(*self.keys.select_nth_unstable(mid).1);
                let scale = (2.385 * 1.4826 * median.sqrt()).max(1e-9);
                let inverse = 1.0 / (scale * scale);
                for (w, r) in self.weights.iter_mut().zip(&self.squared) {
                    *w = 1.0 / (1.0 + r * inverse);
                }
            }
            pose = weighted_kabsch(&self.src, &self.dst, &self.weights);
        }
        pose
    }
}

/// Points as three arrays of coordinates (f64): the layout in which the fit's loops over
/// thousands of points run as vector instructions.
pub(crate) struct Points {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
}

impl Points {
    /// Every `stride`-th point of packed `x, y, z` positions.
    pub(crate) fn of(packed: &[f32], stride: usize) -> Self {
        let mut points = Self {
            x: Vec::new(),
            y: Vec::new(),
            z: Vec::new(),
        };
        points.pick(packed, stride);
        points
    }

    /// Every `stride`-th point of packed `x, y, z` positions, in place of these points.
    fn pick(&mut self, packed: &[f32], stride: usize) {
        self.x.clear();
        self.y.clear();
        self.z.clear();
        for p in packed.chunks_exact(3).step_by(stride.max(1)) {
            self.x.push(f64::from(p[0]));
            self.y.push(f64::from(p[1]));
            self.z.push(f64::from(p[2]));
        }
    }

    /// The points of `vectors`.
    pub(crate) fn from_vectors(vectors: &[Vector3<f64>]) -> Self {
        let axis = |k: usize| vectors.iter().map(|v| v[k]).collect();
        Self {
            x: axis(0),
            y: axis(1),
            z: axis(2),
        }
    }

    fn len(&self) -> usize {
        self.x.len()
    }

    /// `|pose(p_i) - to_i|²` of every point into `out`.
    fn squared_distances(&self, pose: &Rigid, to: &Self, out: &mut [f64]) {
        let m = pose.rotation.to_rotation_matrix().into_inner();
        let t = pose.translation;
        let from = self.x.iter().zip(&self.y).zip(&self.z);
        let onto = to.x.iter().zip(&to.y).zip(&to.z);
        for (o, (((&x, &y), &z), ((&tx, &ty), &tz))) in out.iter_mut().zip(from.zip(onto)) {
            let ex = m[(0, 0)] * x + m[(0, 1)] * y + m[(0, 2)] * z + t[0] - tx;
            let ey = m[(1, 0)] * x + m[(1, 1)] * y + m[(1, 2)] * z + t[1] - ty;
            let ez = m[(2, 0)] * x + m[(2, 1)] * y + m[(2, 2)] * z + t[2] - tz;
            *o = ex * ex + ey * ey + ez * ez;
        }
    }
}

/// Least-squares rigid transform with per-point weights (Kabsch / Umeyama without scale).
#[must_use]
pub(crate) fn weighted_kabsch(src: &Points, dst: &Points, weights: &[f64]) -> Rigid {
    // One pass: the weighted sums of the points and of their products, then the centred
    // cross-covariance `H = Σ w s dᵀ - (Σ w s)(Σ w d)ᵀ / Σ w` (faces sit far nearer their
    // centroid than f64's precision could lose). Each sum runs in `LANES` partial sums, point
    // `i` in lane `i % LANES`, which the compiler keeps in vector registers.
    fn chunks(v: &[f64], n: usize) -> &[[f64; LANES]] {
        v[..n].as_chunks::<LANES>().0
    }
    let n = weights.len().min(src.len()).min(dst.len());
    let w = chunks(weights, n);
    let m = w.len();
    let (sx, sy, sz) = (
        &chunks(&src.x, n)[..m],
        &chunks(&src.y, n)[..m],
        &chunks(&src.z, n)[..m],
    );
    let (dx, dy, dz) = (
        &chunks(&dst.x, n)[..m],
        &chunks(&dst.y, n)[..m],
        &chunks(&dst.z, n)[..m],
    );
    let mut acc = [[0.0_f64; LANES]; 16];
    for c in 0..m {
        for l in 0..LANES {
            let s = [sx[c][l], sy[c][l], sz[c][l]];
            add_point(&mut acc, l, w[c][l], s, [dx[c][l], dy[c][l], dz[c][l]]);
        }
    }
    #[allow(clippy::needless_range_loop)] // seven arrays at one index
    for i in m * LANES..n {
        let s = [src.x[i], src.y[i], src.z[i]];
        add_point(&mut acc, 0, weights[i], s, [dst.x[i], dst.y[i], dst.z[i]]);
    }
    let sum = |q: usize| acc[q].iter().sum::<f64>();
    let total = sum(0).max(f64::MIN_POSITIVE);
    let ss = Vector3::new(sum(1), sum(2), sum(3));
    let sd = Vector3::new(sum(4), sum(5), sum(6));
    let (cs, cd) = (ss / total, sd / total);
    let h = Matrix3::from_fn(|k, j| sum(7 + 3 * k + j)) - ss * cd.transpose();
    let svd = h.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Rigid::identity();
    };
    let v = v_t.transpose();
    let d = (v * u.transpose()).determinant().signum();
    let r = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    Rigid {
        rotation,
        translation: cd - rotation * cs,
    }
}

/// Partial sums per lane of [`weighted_kabsch`].
const LANES: usize = 4;

/// Adds a point (weight `w`, source `s`, target `d`) to lane `l` of [`weighted_kabsch`]'s sums:
/// per lane Σ w, Σ w s (3), Σ w d (3), Σ w s dᵀ (9, row-major).
#[inline]
fn add_point(acc: &mut [[f64; LANES]; 16], l: usize, w: f64, s: [f64; 3], d: [f64; 3]) {
    acc[0][l] += w;
    for k in 0..3 {
        let ws = w * s[k];
        acc[1 + k][l] += ws;
        acc[4 + k][l] = w.mul_add(d[k], acc[4 + k][l]);
        for j in 0..3 {
            acc[7 + 3 * k + j][l] = ws.mul_add(d[j], acc[7 + 3 * k + j][l]);
        }
    }
}

/// Stride that keeps about `target` vertices for pose estimation.
#[must_use]
pub(crate) fn stride_for(vertex_count: usize, target: usize) -> usize {
    vertex_count.div_ceil(target.max(1)).max(1)
}

/// A person's neutral face: the mean of the first frames of all their sequences (`ends`), each
/// aligned onto the first one by a robust fit; also each sequence's first-frame pose
/// (`neutral_from_world`). Only first frames: a take starts at neutral, but a real one need not
/// come back to it.
#[must_use]
pub(crate) fn person_neutral(
    ends: &[&[f32]],
    stride: usize,
    iters: usize,
) -> (Vec<f32>, Vec<Rigid>) {
    let mut neutral = ends[0].to_vec();
    let mut poses = vec![Rigid::identity(); ends.len()];
    // Twice: onto the first frame, then onto the mean of the aligned neutral frames.
    for _ in 0..2 {
        let target = neutral.clone();
        let mut sum = vec![0.0_f64; neutral.len()];
        let mut aligned = vec![0.0_f32; neutral.len()];
        for (frame, pose) in ends.iter().zip(poses.iter_mut()) {
            *pose = robust_fit(frame, &target, stride, iters, pose);
            pose.apply_into(frame, &mut aligned);
            for (s, a) in sum.iter_mut().zip(&aligned) {
                *s += f64::from(*a);
            }
        }
        neutral = sum.iter().map(|s| (s / ends.len() as f64) as f32).collect();
    }
    (neutral, poses)
}

/// A person's neutral face moved onto the `canonical` face (robust rigid fit), and each
/// sequence's first-frame pose (`neutral_from_world`) turned into `canonical_from_world`: a warm
/// start for its [`track`].
#[must_use]
pub(crate) fn onto_canonical(
    neutral: &[f32],
    poses: &[Rigid],
    canonical: &[f32],
    stride: usize,
    iters: usize,
) -> (Vec<f32>, Vec<Rigid>) {
    let to_canonical = robust_fit(neutral, canonical, stride, iters, &Rigid::identity());
    let mut n = vec![0.0; neutral.len()];
    to_canonical.apply_into(neutral, &mut n);
    (
        n,
        poses.iter().map(|p| to_canonical.then_after(p)).collect(),
    )
}

/// A sequence with its head motion removed (Eq. 1-2).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Track {
    /// Facial motion `m_t = T_t^{-1} y_t - n` relative to the neutral face `n`, canonical frame,
    /// T x 3V row-major, data units.
    pub motion: Vec<f32>,
    /// `T_t` of every frame.
    pub world_from_canonical: Vec<Rigid>,
}

/// Memory that [`track`] and [`despike`] reuse from one sequence to the next: a take's buffers
/// are tens of megabytes, and fresh pages cost a fault and a zeroing each (the kernel's share
/// of training was a quarter before they were kept). They hold the largest take seen so far,
/// the size it needed anyway while it was fitted.
#[derive(Default)]
pub(crate) struct Buffers {
    motion: Vec<f32>,
    residuals: Vec<f32>,
    scores: Vec<f32>,
}

impl Buffers {
    /// Takes back a [`Track`]'s motion for the next [`track`].
    pub(crate) fn recycle(&mut self, motion: Vec<f32>) {
        self.motion = motion;
    }
}

/// `buffer` at length `len`, its memory kept. What it held before stays where it fits: every
/// user of [`Buffers`] writes each value before it reads it (a unit test reuses buffers of a
/// longer take), so clearing them again would only be a second pass over tens of megabytes.
fn sized(buffer: &mut Vec<f32>, len: usize) {
    buffer.truncate(len);
    buffer.resize(len, 0.0);
}

/// Tracks every frame of `sequence` onto `neutral` (canonical frame): a robust fit per frame,
/// warm-started from the previous frame's pose, the first from `first` (`canonical_from_world`,
/// from [`onto_canonical`]). The motion's memory comes from `buffers`.
#[must_use]
pub(crate) fn track(
    sequence: &Sequence,
    neutral: &[f32],
    first: &Rigid,
    (stride, iters): (usize, usize),
    buffers: &mut Buffers,
) -> Track {
    let n = neutral.len();
    let mut motion = std::mem::take(&mut buffers.motion);
    sized(&mut motion, sequence.frames.count * n);
    let mut world_from_canonical = Vec::with_capacity(sequence.frames.count);
    let mut pose = *first;
    let mut fitter = RobustFitter::onto(neutral, stride);
    for (t, m) in motion.chunks_exact_mut(n).enumerate() {
        let frame = sequence.frames.frame(t);
        pose = fitter.fit(frame, iters, &pose);
        pose.apply_into(frame, m);
        for (x, &b) in m.iter_mut().zip(neutral) {
            *x -= b;
        }
        world_from_canonical.push(pose.inverse());
    }
    Track {
        motion,
        world_from_canonical,
    }
}

/// A spike is a vertex whose score exceeds this multiple of the median score, [`SPIKE_TAIL`]
/// times the 99.9th percentile (far outside tracking noise) and [`SPIKE_MOTION`] times the 99th
/// percentile of the motion itself (so that data without noise, whose median score is close to
/// zero, keeps its sharp features).
const SPIKE_FACTOR: f32 = 10.0;
const SPIKE_TAIL: f32 = 3.0;
const SPIKE_MOTION: f32 = 0.1;

/// Finds and replaces tracker glitches in a sequence's aligned motion (`frames` x 3V,
/// row-major, canonical frame); returns how many (frame, vertex) values it replaced.
///
/// Real facial motion is smooth in time and over the surface, a glitch is neither. For vertex
/// `v` at frame `t`, the temporal residual `e_t(v) = m_t(v) - (m_{t-1}(v) + m_{t+1}(v)) / 2`
/// (at the ends, `m_t` minus its extrapolation from the two frames beside it) minus the mean residual of `v`'s mesh neighbours is at the noise
/// level for motion, even for a fast blink (the eyelid moves together), and large for a vertex
/// thrown off alone. A vertex whose score is far above the noise (`SPIKE_FACTOR` x the median,
/// `SPIKE_TAIL` x the 99.9th percentile) and largest among its own frames `t-1, t, t+1` and
/// among its neighbours (a spike also raises the score of the frames and vertices beside it)
/// gets its neighbours' residual in place of its own. Two passes: the second finds spikes that
/// stood beside larger ones.
pub(crate) fn despike(
    motion: &mut [f32],
    frames: usize,
    neighbours: &Neighbours,
    buffers: &mut Buffers,
) -> usize {
    let vertices = neighbours.offsets.len().saturating_sub(1);
    if frames < 3 || vertices == 0 || motion.len() != frames * 3 * vertices {
        return 0;
    }
    let mut replaced = 0;
    // Both passes write over the same buffers.
    let Buffers {
        residuals, scores, ..
    } = buffers;
    sized(residuals, motion.len());
    sized(scores, frames * vertices);
    for _ in 0..2 {
        // The motion's scale first, in the residuals' memory, which is written next.
        let scale = motion_scale(motion, residuals);
        // Every vertex's residuals over all frames, then its spike at every frame from them;
        // vertex-major (`v * frames + t`), so that a neighbour's residuals are one run of
        // memory.
        residuals_into(motion, frames, vertices, residuals);
        scores
            .par_chunks_mut(frames)
            .enumerate()
            .for_each_init(Vec::new, |spikes, (v, scores)| {
                spikes_into(residuals, neighbours, v, frames, spikes);
                for (score, s) in scores.iter_mut().zip(spikes.chunks_exact(3)) {
                    *score = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
                }
            });
        let threshold = spike_threshold(scores).max(SPIKE_MOTION * scale);
        // Vertex by vertex; nearly every score is below the threshold.
        let mut found: Vec<(usize, usize)> = Vec::new();
        for (v, row) in scores.chunks_exact(frames).enumerate() {
            for (t, &s) in row.iter().enumerate() {
                if s > threshold
                    && (t == 0 || s >= row[t - 1])
                    && (t + 1 == frames || s >= row[t + 1])
                    && neighbours
                        .of(v)
                        .iter()
                        .all(|&u| s >= scores[u as usize * frames + t])
                {
                    found.push((t, v));
                }
            }
        }
        if found.is_empty() {
            break;
        }
        // Every fix from the residuals before any is made; `found` runs vertex by vertex.
        let mut spikes = Vec::new();
        for at_vertex in found.chunk_by(|a, b| a.1 == b.1) {
            let v = at_vertex[0].1;
            spikes_into(residuals, neighbours, v, frames, &mut spikes);
            for &(t, _) in at_vertex {
                let at = (t * vertices + v) * 3;
                for (m, f) in motion[at..at + 3].iter_mut().zip(&spikes[3 * t..3 * t + 3]) {
                    *m -= f;
                }
            }
        }
        replaced += found.len();
    }
    replaced
}

/// `e_t(v)` of every coordinate of `motion` (frames x 3V; see [`despike`]), vertex-major
/// (`(v * frames + t) * 3 + k`): the frame minus the mean of the frames beside it, at the ends
/// minus the line through the next two. Every value of `out` (as long as `motion`) is written.
fn residuals_into(motion: &[f32], frames: usize, vertices: usize, out: &mut [f32]) {
    // Blocks of vertices, each filled frame by frame from rows of `motion`.
    const BLOCK: usize = 256;
    let d = 3 * vertices;
    let at = |t: usize| &motion[t * d..(t + 1) * d];
    out.par_chunks_mut(3 * frames * BLOCK)
        .enumerate()
        .for_each(|(b, out)| {
            let first = b * BLOCK;
            for t in 0..frames {
                let (own, a, c) = if t == 0 {
                    (at(0), at(1), at(2))
                } else if t + 1 == frames {
                    (at(t), at(t - 1), at(t - 2))
                } else {
                    (at(t), at(t - 1), at(t + 1))
                };
                let ends = t == 0 || t + 1 == frames;
                for (i, o) in out.chunks_exact_mut(3 * frames).enumerate() {
                    let v = 3 * (first + i);
                    for k in 0..3 {
                        let (x, a, c) = (own[v + k], a[v + k], c[v + k]);
                        o[3 * t + k] = if ends {
                            x - (2.0 * a - c)
                        } else {
                            x - 0.5 * (a + c)
                        };
                    }
                }
            }
        });
}

/// `e_t(v)` minus the mean `e_t` of `v`'s neighbours at every frame `t` into `out` (3 per
/// frame; see [`despike`]), from the vertex-major [`residuals_into`].
fn spikes_into(
    residuals: &[f32],
    neighbours: &Neighbours,
    v: usize,
    frames: usize,
    out: &mut Vec<f32>,
) {
    let of = |v: usize| &residuals[3 * frames * v..3 * frames * (v + 1)];
    let around = neighbours.of(v);
    out.clear();
    if around.is_empty() {
        out.extend_from_slice(of(v));
        return;
    }
    // The neighbours' sum first, then the vertex's own residual less their mean.
    out.resize(3 * frames, 0.0);
    for &u in around {
        for (s, &r) in out.iter_mut().zip(of(u as usize)) {
            *s += r;
        }
    }
    let n = around.len() as f32;
    for (o, &own) in out.iter_mut().zip(of(v)) {
        *o = own - *o / n;
    }
}

/// The score above which a vertex is a spike, from the noise (see [`despike`]).
fn spike_threshold(scores: &[f32]) -> f32 {
    let [median, tail] = quantiles(scores, [0.5, 0.999]);
    (SPIKE_FACTOR * median).max(SPIKE_TAIL * tail)
}

/// The 99th percentile of the per-vertex displacement `|m_t(v)|`; the start of `scratch` (at
/// least one value per vertex and frame) is overwritten.
fn motion_scale(motion: &[f32], scratch: &mut [f32]) -> f32 {
    // Of the squared lengths: the same vertex, and one square root.
    let squared = &mut scratch[..motion.len() / 3];
    for (s, m) in squared.iter_mut().zip(motion.chunks_exact(3)) {
        *s = m[0] * m[0] + m[1] * m[1] + m[2] * m[2];
    }
    quantiles(squared, [0.99])[0].sqrt()
}

/// The `qs` quantiles of `values` (not empty): the values of rank `⌊len q⌋` in
/// [`f32::total_cmp`]'s order, exactly as sorting would find them. One pass counts the values
/// by the top 16 bits of an order-preserving key; each quantile is then selected among the
/// keys of the few values that share its rank's bucket (integers compare faster than
/// `total_cmp`).
fn quantiles<const N: usize>(values: &[f32], qs: [f64; N]) -> [f32; N] {
    // total_cmp's order as unsigned integers: negatives reversed below the positives.
    let key = |x: f32| {
        let bits = x.to_bits();
        if bits >> 31 == 1 {
            !bits
        } else {
            bits | 1 << 31
        }
    };
    let value = |k: u32| f32::from_bits(if k >> 31 == 1 { k & !(1 << 31) } else { !k });
    let mut counts = vec![0_u32; 1 << 16];
    for &x in values {
        counts[(key(x) >> 16) as usize] += 1;
    }
    qs.map(|q| {
        let rank = ((values.len() as f64 * q) as usize).min(values.len() - 1);
        let (mut b, mut below) = (0, 0);
        while below + counts[b] as usize <= rank {
            below += counts[b] as usize;
            b += 1;
        }
        let mut inside: Vec<u32> = Vec::with_capacity(counts[b] as usize);
        inside.extend(
            values
                .iter()
                .map(|&x| key(x))
                .filter(|&k| (k >> 16) as usize == b),
        );
        value(*inside.select_nth_unstable(rank - below).1)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Topology;

    fn cloud(n: usize) -> Vec<f32> {
        (0..n)
            .flat_map(|i| {
                let a = i as f32 * 0.37;
                let b = i as f32 * 0.11;
                [
                    8.0 * a.cos() * b.sin(),
                    10.0 * b.cos(),
                    9.0 * a.sin() * b.sin(),
                ]
            })
            .collect()
    }

    #[test]
    fn quantiles_are_the_sorted_values_at_their_ranks() {
        // Negative and positive values, zeros of both signs, repeats, and runs that share
        // their top 16 bits (one bucket holds many).
        let mut values: Vec<f32> = (0..5000)
            .map(|i| ((i * 7919) % 5003) as f32 * 0.37 - 600.0)
            .chain((0..3000).map(|i| 1.0 + i as f32 * 1e-6))
            .chain([0.0, -0.0, 0.0, f32::MAX, -f32::MAX])
            .collect();
        values.extend_from_within(..100);
        let qs = [0.0, 0.01, 0.5, 0.99, 0.999, 1.0];
        let mut sorted = values.clone();
        sorted.sort_by(f32::total_cmp);
        let at = |q: f64| sorted[((values.len() as f64 * q) as usize).min(values.len() - 1)];
        let found = quantiles(&values, qs);
        for (q, f) in qs.iter().zip(found) {
            assert_eq!(f.to_bits(), at(*q).to_bits(), "quantile {q}");
        }
    }

    #[test]
    fn weighted_kabsch_counts_every_point_wherever_it_lies() {
        // Counts that leave 0-3 points after the chunks of LANES. The points in reverse order
        // must give the same pose (a point left out in either order would change it), and
        // the point moved far away has weight zero and must be left out.
        let truth = Rigid {
            rotation: UnitQuaternion::from_euler_angles(-0.3, 0.15, 0.4),
            translation: Vector3::new(0.2, 3.0, -1.0),
        };
        let reversed =
            |v: &[f32]| -> Vec<f32> { v.chunks_exact(3).rev().flatten().copied().collect() };
        for n in [5, 6, 7, 8, 4003] {
            let source = cloud(n);
            let mut target = vec![0.0; source.len()];
            truth.apply_into(&source, &mut target);
            for (i, x) in target.iter_mut().enumerate() {
                *x += 0.01 * (i as f32 * 1.7).sin();
            }
            target[0] += 50.0;
            let mut weights: Vec<f64> = (0..n).map(|i| 0.5 + (i % 3) as f64).collect();
            weights[0] = 0.0;
            let fit = weighted_kabsch(&Points::of(&source, 1), &Points::of(&target, 1), &weights);
            let back: Vec<f64> = weights.iter().rev().copied().collect();
            let other = weighted_kabsch(
                &Points::of(&reversed(&source), 1),
                &Points::of(&reversed(&target), 1),
                &back,
            );
            let apart = (fit.rotation.inverse() * other.rotation).angle()
                + (fit.translation - other.translation).norm();
            assert!(apart < 1e-9, "{n} points: the orders differ by {apart}");
            let angle = (fit.rotation.inverse() * truth.rotation).angle();
            assert!(angle < 0.05, "{n} points: {angle} rad off the truth");
        }
    }

    #[test]
    fn recovers_a_known_pose_despite_a_deforming_region() {
        let n = 3000;
        let source = cloud(n);
        let truth = Rigid {
            rotation: UnitQuaternion::from_euler_angles(0.1, -0.2, 0.05),
            translation: Vector3::new(1.0, -2.0, 0.5),
        };
        let mut target = vec![0.0; source.len()];
        truth.apply_into(&source, &mut target);
        // A fifth of the vertices deform by up to 1.5 units (a "mouth").
        for i in 0..n / 5 {
            target[3 * i] += 1.5 * (i as f32 * 0.01).sin();
            target[3 * i + 1] += 1.0;
        }
        let fit = robust_fit(&source, &target, 1, 10, &Rigid::identity());
        let angle = (fit.rotation.inverse() * truth.rotation).angle();
        let offset = (fit.translation - truth.translation).norm();
        assert!(angle < 2e-3, "rotation off by {angle} rad");
        assert!(offset < 2e-2, "translation off by {offset}");
        // Plain least squares is pulled by the deforming region far more.
        let plain = robust_fit(&source, &target, 1, 0, &Rigid::identity());
        let plain_offset = (plain.translation - truth.translation).norm();
        assert!(
            plain_offset > 5.0 * offset,
            "robust {offset} vs plain {plain_offset}"
        );
    }

    #[test]
    fn a_fitter_reused_over_frames_fits_each_as_robust_fit_does() {
        // Frames of other poses, one after another through one fitter: each fit must
        // be exactly the fresh one (nothing of an earlier frame kept in the buffers).
        let target = cloud(3000);
        let mut fitter = RobustFitter::onto(&target, 2);
        for (i, angle) in [0.1_f64, -0.3, 0.2].into_iter().enumerate() {
            let pose = Rigid {
                rotation: UnitQuaternion::from_euler_angles(angle, 0.5 * angle, -angle),
                translation: Vector3::new(angle, 1.0, -2.0 * angle),
            };
            let mut frame = vec![0.0; target.len()];
            pose.apply_into(&target, &mut frame);
            frame[3 * i] += 5.0;
            let init = if i == 1 { pose } else { Rigid::identity() };
            let reused = fitter.fit(&frame, 6, &init);
            assert_eq!(
                reused,
                robust_fit(&frame, &target, 2, 6, &init),
                "frame {i}"
            );
            let back = (reused.rotation * pose.rotation).angle();
            assert!(back < 1e-4, "frame {i}: {back} rad from the inverse pose");
        }
    }

    /// An n x n grid of quads.
    fn grid(n: usize) -> Topology {
        let at = |i: usize, j: usize| (i * n + j) as u32;
        let faces = (0..n - 1)
            .flat_map(|i| {
                (0..n - 1)
                    .map(move |j| vec![at(i, j), at(i, j + 1), at(i + 1, j + 1), at(i + 1, j)])
            })
            .collect();
        Topology {
            vertex_count: n * n,
            faces,
        }
    }

    #[test]
    fn despike_puts_back_glitch_vertices_and_leaves_a_fast_blink_alone() {
        let (n, frames) = (30, 60);
        let topology = grid(n);
        let d = 3 * n * n;
        // Smooth motion over the grid, a blink (a smooth bump moving fast: 1.5 frames wide),
        // and deterministic pseudo-random noise.
        let mut noise_state = 12345_u64;
        let mut noise = move || {
            noise_state = noise_state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            ((noise_state >> 33) as f32 / (1u64 << 31) as f32 - 0.5) * 0.02
        };
        let mut clean = vec![0.0_f32; frames * d];
        for t in 0..frames {
            let tau = t as f32 / (frames - 1) as f32;
            let envelope = (std::f32::consts::PI * tau).sin().powi(2);
            let blink = (-0.5 * ((t as f32 - 40.0) / 1.5).powi(2)).exp();
            for i in 0..n {
                for j in 0..n {
                    let v = i * n + j;
                    let (x, y) = (i as f32 / n as f32, j as f32 / n as f32);
                    let bump =
                        (-((i as f32 - 8.0).powi(2) + (j as f32 - 20.0).powi(2)) / 18.0).exp();
                    let at = t * d + 3 * v;
                    clean[at] = envelope * (2.0 * x).sin();
                    clean[at + 1] = envelope * (x * y) - blink * bump;
                    clean[at + 2] = 0.3 * envelope * y;
                }
            }
        }
        let noisy: Vec<f32> = clean.iter().map(|&c| c + noise()).collect();
        let glitched_vertices = [(3, 4), (15, 15), (25, 7), (10, 27), (20, 22)];
        let mut motion = noisy.clone();
        for (k, &(i, j)) in glitched_vertices.iter().enumerate() {
            let at = 30 * d + 3 * (i * n + j);
            motion[at + k % 3] += 0.4 + 0.1 * k as f32;
        }
        let glitched = motion.clone();
        let replaced = despike(
            &mut motion,
            frames,
            &topology.neighbours(),
            &mut Buffers::default(),
        );
        assert_eq!(replaced, glitched_vertices.len());
        for (t, (m, x)) in motion.chunks(d).zip(noisy.chunks(d)).enumerate() {
            for v in 0..n * n {
                let moved = (0..3)
                    .map(|k| (m[3 * v + k] - x[3 * v + k]).abs())
                    .fold(0.0, f32::max);
                if t == 30 && glitched_vertices.contains(&(v / n, v % n)) {
                    // Back within noise of where it was.
                    let off = (0..3)
                        .map(|k| (m[3 * v + k] - clean[t * d + 3 * v + k]).abs())
                        .fold(0.0, f32::max);
                    assert!(off < 0.04, "vertex {v}: still {off} off");
                } else {
                    assert!(moved == 0.0, "frame {t} vertex {v} changed by {moved}");
                }
            }
        }
        // Clean, noisy or glitch-free motion is left exactly as it is.
        for data in [&clean, &noisy] {
            let mut copy = data.clone();
            assert_eq!(
                despike(
                    &mut copy,
                    frames,
                    &topology.neighbours(),
                    &mut Buffers::default()
                ),
                0
            );
            assert_eq!(&copy, data);
        }
        // Buffers left by another take (twice as long, other values) change nothing.
        let mut used = Buffers::default();
        let mut longer: Vec<f32> = noisy.iter().chain(&noisy).map(|x| 3.0 * x).collect();
        despike(&mut longer, 2 * frames, &topology.neighbours(), &mut used);
        let mut again = glitched;
        let found = despike(&mut again, frames, &topology.neighbours(), &mut used);
        assert_eq!(found, replaced);
        assert_eq!(again, motion);
    }

    #[test]
    fn inverse_and_composition_round_trip() {
        let a = Rigid {
            rotation: UnitQuaternion::from_euler_angles(0.3, 0.1, -0.4),
            translation: Vector3::new(0.2, 3.0, -1.0),
        };
        let id = a.then_after(&a.inverse());
        assert!(id.rotation.angle() < 1e-12 && id.translation.norm() < 1e-12);
    }
}
