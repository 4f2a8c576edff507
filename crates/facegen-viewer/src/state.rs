//! What the animator edits: mix weights, playback, display options; and what they produce (an
//! [`Animation`] and, per frame, a [`Frame`]). No egui, wgpu or renderer types here: the panel
//! (`ui/`), the window (`app.rs`) and the headless modes (`headless.rs`) share this state, and
//! the renderer draws the [`Frame`] it describes.

use std::sync::Arc;

use facegen_core::{Mix, Model};

use crate::animation::Animation;
use crate::rig::{RigCurves, ViewerRig};
use crate::scene::{Camera, Frame, Shading};

/// How the viewer starts (`facegen view` options; [`ViewOptions::new`] for the defaults).
#[derive(Clone, Debug, PartialEq)]
#[allow(
    clippy::struct_excessive_bools,
    reason = "independent switches, as on the command line"
)]
pub struct ViewOptions {
    /// The mix shown on open.
    pub mix: Mix,
    /// Transition / geometry-morph target over one cycle (Fig. 6, Eq. 18).
    pub to: Option<Mix>,
    /// Normalized time `tau` in [0, 1].
    pub phase: f64,
    /// Play on open (otherwise paused at `phase`).
    pub playing: bool,
    /// Playback speed, a multiple of the training frame rate.
    pub speed: f64,
    /// Move the face with the model's head motion.
    pub head_motion: bool,
    /// Colour by displacement from neutral.
    pub colormap: bool,
    /// Draw the mesh's edges over the surface.
    pub wireframe: bool,
    /// Samples per pixel of the face image, 1 or 4; `None`: 4 on a GPU, 1 on a software
    /// rasterizer (where 4 cost 2.3-2.5x the frame time at 1280x720), and 4 for screenshots.
    pub samples: Option<u32>,
    /// Camera magnification over the framing on open (1: the whole mesh in view).
    pub zoom: f32,
    /// A blendshape rig to drive: the panel shows its weight curves and exports them.
    pub rig: Option<ViewerRig>,
}

impl ViewOptions {
    /// The first person performing the first expression, playing, with head motion.
    #[must_use]
    pub fn new(model: &Model) -> Self {
        Self {
            mix: Mix::cell(model, 0, 0),
            to: None,
            phase: 0.0,
            playing: true,
            speed: 1.0,
            head_motion: true,
            colormap: false,
            wireframe: false,
            samples: None,
            zoom: 1.0,
            rig: None,
        }
    }
}

/// Raw slider values (normalized when a [`Mix`] is made of them).
#[derive(Clone, Debug, PartialEq)]
#[allow(
    clippy::struct_excessive_bools,
    reason = "independent switches of the panel"
)]
pub struct MixControls {
    /// Style weight per person.
    pub style: Vec<f32>,
    /// Expression weight per type.
    pub expression: Vec<f32>,
    /// Geometry weight per person (used unless `geometry_follows_style`).
    pub geometry: Vec<f32>,
    /// Geometry weights = style weights.
    pub geometry_follows_style: bool,
    /// Expression A -> B within one cycle (Fig. 6).
    pub transition: bool,
    /// Expression weights at the end of a transition.
    pub to_expression: Vec<f32>,
    /// Within a transition, the style moves too (to `to_style`); geometry that follows the
    /// style follows it there.
    pub style_transition: bool,
    /// Style weights at the end of a style transition.
    pub to_style: Vec<f32>,
    /// Geometry morph over one cycle (Eq. 18).
    pub morph: bool,
    /// Geometry weights at the end of a morph.
    pub to_geometry: Vec<f32>,
}

impl MixControls {
    /// The sliders of the mix `from` (moving to `to`).
    #[must_use]
    pub fn new(from: &Mix, to: Option<&Mix>) -> Self {
        let geometry_follows_style = from.geometry == from.style;
        let style_transition = to.is_some_and(|t| t.style != from.style);
        let transition = style_transition || to.is_some_and(|t| t.expression != from.expression);
        // The geometry a transition ends on without a morph.
        let followed = |t: &Mix| {
            if geometry_follows_style {
                t.style.clone()
            } else {
                from.geometry.clone()
            }
        };
        let morph = to.is_some_and(|t| t.geometry != followed(t));
        Self {
            style: from.style.clone(),
            expression: from.expression.clone(),
            geometry: from.geometry.clone(),
            geometry_follows_style,
            transition,
            to_expression: to.filter(|_| transition).map_or_else(
                || last_one_hot(from.expression.len()),
                |t| t.expression.clone(),
            ),
            style_transition,
            to_style: to
                .filter(|_| style_transition)
                .map_or_else(|| last_one_hot(from.style.len()), |t| t.style.clone()),
            morph,
            to_geometry: to
                .filter(|_| morph)
                .map_or_else(|| last_one_hot(from.geometry.len()), |t| t.geometry.clone()),
        }
    }

    /// The mixes the sliders describe (weights normalized), or why there is none.
    pub fn mixes(&self, model: &Model) -> facegen_core::Result<(Mix, Option<Mix>)> {
        let (from, to) = self.weights();
        let mix = |[s, e, g]: [&[f32]; 3]| Mix::new(model, s, e, g);
        Ok((mix(from)?, to.map(mix).transpose()?))
    }

    /// The raw (style, expression, geometry) weights of the mixes at the start and, for a
    /// transition or morph, at the end of the cycle.
    fn weights(&self) -> ([&[f32]; 3], Option<[&[f32]; 3]>) {
        let geometry = if self.geometry_follows_style {
            &self.style
        } else {
            &self.geometry
        };
        let from = [&self.style[..], &self.expression, geometry];
        if !(self.transition || self.morph) {
            return (from, None);
        }
        let (style, expression) = match (self.transition, self.style_transition) {
            (true, true) => (&self.to_style, &self.to_expression),
            (true, false) => (&self.style, &self.to_expression),
            (false, _) => (&self.style, &self.expression),
        };
        let to_geometry = if self.morph {
            &self.to_geometry
        } else if self.geometry_follows_style {
            style
        } else {
            geometry
        };
        (from, Some([style, expression, to_geometry]))
    }
}

fn last_one_hot(n: usize) -> Vec<f32> {
    (0..n).map(|i| if i + 1 == n { 1.0 } else { 0.0 }).collect()
}

/// Normalized time and how it advances.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Playback {
    /// Normalized time `tau` in [0, 1].
    pub tau: f64,
    /// Advancing with wall time.
    pub playing: bool,
    /// Multiple of the training frame rate.
    pub speed: f64,
    /// Back to the start at the end of the cycle (otherwise it stops there).
    pub looping: bool,
}

impl Playback {
    /// Advances by `dt_secs` of wall time through a cycle of `duration_secs`.
    pub fn advance(&mut self, dt_secs: f64, duration_secs: f64) {
        if !self.playing {
            return;
        }
        self.tau += dt_secs * self.speed / duration_secs.max(1e-6);
        if self.tau > 1.0 {
            if self.looping {
                self.tau = self.tau.fract();
            } else {
                self.tau = 1.0;
                self.playing = false;
            }
        }
    }
}

/// Display options.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Display {
    /// Move the face with the model's head motion.
    pub head_motion: bool,
    /// Colour by displacement from neutral.
    pub colormap: bool,
    /// Draw the mesh's edges over the surface.
    pub wireframe: bool,
    /// Displacement at the top of the colour map, data units.
    pub colormap_max: f32,
}

/// The viewer's whole state.
pub struct ViewerState {
    /// The panel's sliders.
    pub controls: MixControls,
    /// Normalized time and how it advances.
    pub playback: Playback,
    /// Display options.
    pub display: Display,
    /// The orbit camera.
    pub camera: Camera,
    /// The mix shown, specialised.
    pub animation: Animation,
    /// The rig driven by the face shown, and its fit ([`crate::rig`]).
    pub rig: Option<RigCurves>,
    /// Why the sliders do not describe a mix (all weights zero), if they do not.
    pub mix_error: Option<String>,
    initial: ViewOptions,
    /// The largest displacement of the initial mix over its cycle (data units).
    pub max_displacement: f32,
    /// Each person's style vector on the plane of the style space's two main axes (the panel's
    /// style map).
    pub style_map: Vec<[f32; 2]>,
    /// Each expression type's vector on the plane of the expression space's two main axes.
    pub expression_map: Vec<[f32; 2]>,
}

impl ViewerState {
    /// The viewer's state on open: `options`' mix, playback and display, the camera framing the face.
    #[must_use]
    pub fn new(model: Arc<Model>, options: ViewOptions) -> Self {
        let animation = Animation::new(model, options.mix.clone(), options.to.clone());
        let max_displacement = animation.max_displacement();
        let mut camera = Camera::framing(&animation);
        camera.zoom(1.0 / options.zoom.max(1e-3));
        camera.set_home();
        let rig = options.rig.clone().map(|r| RigCurves::new(r, &animation));
        let motion = animation.model().motion_decomposition();
        let [r1, r2, _] = motion.ranks;
        let style_map = principal_plane(&motion.style, motion.style.len() / r1.max(1), r1);
        let expression_map =
            principal_plane(&motion.expression, motion.expression.len() / r2.max(1), r2);
        Self {
            controls: MixControls::new(&options.mix, options.to.as_ref()),
            playback: Playback {
                tau: options.phase.clamp(0.0, 1.0),
                playing: options.playing,
                speed: options.speed,
                looping: true,
            },
            display: Display {
                head_motion: options.head_motion,
                colormap: options.colormap,
                wireframe: options.wireframe,
                colormap_max: max_displacement.max(1e-6),
            },
            camera,
            animation,
            rig,
            mix_error: None,
            initial: options,
            max_displacement,
            style_map,
            expression_map,
        }
    }

    /// The model shown.
    #[must_use]
    pub fn model(&self) -> &Arc<Model> {
        self.animation.model()
    }

    /// Recomputes the coefficients if the sliders describe a different mix than the one shown.
    /// Returns whether they changed.
    pub fn apply_controls(&mut self) -> bool {
        match self.controls.mixes(self.model()) {
            Ok((from, to)) => {
                self.mix_error = None;
                let to = to.filter(|t| *t != from);
                if from == *self.animation.from() && to.as_ref() == self.animation.to() {
                    return false;
                }
                self.animation.set_mix(from, to);
                true
            }
            Err(e) => {
                self.mix_error = Some(e.to_string());
                false
            }
        }
    }

    /// Keeps the rig's fit following the face shown ([`RigCurves::update`]); returns whether
    /// it still waits for one. Called once a frame.
    pub fn update_rig(&mut self) -> bool {
        self.rig.as_mut().is_some_and(|r| r.update(&self.animation))
    }

    /// Blocks until the rig's fit is of the face shown (tests, pictures).
    pub fn wait_for_rig(&mut self) {
        if let Some(r) = &mut self.rig {
            r.wait(&self.animation);
        }
    }

    /// Back to how the viewer opened (mix, playback, display, camera).
    pub fn reset(&mut self) {
        let o = self.initial.clone();
        self.animation.set_mix(o.mix.clone(), o.to.clone());
        self.controls = MixControls::new(&o.mix, o.to.as_ref());
        self.playback = Playback {
            tau: o.phase.clamp(0.0, 1.0),
            playing: o.playing,
            speed: o.speed,
            looping: true,
        };
        self.display = Display {
            head_motion: o.head_motion,
            colormap: o.colormap,
            wireframe: o.wireframe,
            colormap_max: self.max_displacement.max(1e-6),
        };
        self.camera.reset();
        self.mix_error = None;
    }

    /// How the face view draws the face now.
    #[must_use]
    pub fn shading(&self, samples: Option<u32>) -> Shading {
        let d = self.display;
        Shading {
            head_motion: d.head_motion,
            colormap: d.colormap,
            colormap_max: Some(d.colormap_max),
            wireframe: d.wireframe,
            samples,
            ..Shading::default()
        }
    }

    /// What the face view shows now.
    #[must_use]
    pub fn frame(&self) -> Frame {
        Frame::of(
            &self.animation,
            self.playback.tau,
            self.camera,
            &self.shading(None),
        )
    }
}

/// The rows of `vectors` (`rows` x `cols`, row-major) projected onto their two principal axes
/// (the top eigenvectors of the centred rows' Gram, by power iteration): a plane where rows
/// near each other in the style (or expression) space are near each other.
#[must_use]
fn principal_plane(vectors: &[f64], rows: usize, cols: usize) -> Vec<[f32; 2]> {
    let mean: Vec<f64> = (0..cols)
        .map(|c| (0..rows).map(|r| vectors[r * cols + c]).sum::<f64>() / rows.max(1) as f64)
        .collect();
    let centred = |r: usize, c: usize| vectors[r * cols + c] - mean[c];
    let mut gram = vec![0.0; rows * rows];
    for a in 0..rows {
        for b in 0..rows {
            gram[a * rows + b] = (0..cols).map(|c| centred(a, c) * centred(b, c)).sum();
        }
    }
    let mut axes: Vec<Vec<f64>> = Vec::new();
    let mut out = vec![[0.0_f32; 2]; rows];
    for axis in 0..2 {
        // Power iteration, deflated against the axes found before.
        // A start with no special structure (a regular one can miss an axis of a symmetric set).
        let mut v: Vec<f64> = (0..rows)
            .map(|i| ((i as f64 + 1.0) * 12.9898 + axis as f64).sin())
            .collect();
        let mut value = 0.0;
        for _ in 0..300 {
            for u in &axes {
                let d: f64 = v.iter().zip(u).map(|(a, b)| a * b).sum();
                v.iter_mut().zip(u).for_each(|(a, b)| *a -= d * b);
            }
            let w: Vec<f64> = (0..rows)
                .map(|a| (0..rows).map(|b| gram[a * rows + b] * v[b]).sum())
                .collect();
            value = w.iter().map(|x| x * x).sum::<f64>().sqrt();
            if value < 1e-300 {
                break;
            }
            v = w.into_iter().map(|x| x / value).collect();
        }
        for (o, x) in out.iter_mut().zip(&v) {
            o[axis] = (x * value.sqrt()) as f32;
        }
        axes.push(v);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plane_keeps_distances_of_planar_rows() {
        // Four rows on a plane inside 3-D (a square of side 2 at height 5): the projection keeps
        // every pairwise distance.
        let rows = [
            [1.0, 1.0, 5.0],
            [-1.0, 1.0, 5.0],
            [-1.0, -1.0, 5.0],
            [1.0, -1.0, 5.0],
        ];
        let flat: Vec<f64> = rows.iter().flatten().copied().collect();
        let plane = principal_plane(&flat, 4, 3);
        for a in 0..4 {
            for b in 0..4 {
                let d3: f64 = (0..3)
                    .map(|c| (rows[a][c] - rows[b][c]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                let d2 = f64::from(
                    ((plane[a][0] - plane[b][0]).powi(2) + (plane[a][1] - plane[b][1]).powi(2))
                        .sqrt(),
                );
                assert!((d3 - d2).abs() < 1e-5, "rows {a}, {b}: {d3} vs {d2}");
            }
        }
    }

    fn mix(style: &[f32], expression: &[f32], geometry: &[f32]) -> Mix {
        Mix {
            style: style.to_vec(),
            expression: expression.to_vec(),
            geometry: geometry.to_vec(),
        }
    }

    #[test]
    fn controls_keep_every_part_of_a_transition() {
        let from = mix(&[1.0, 0.0], &[1.0, 0.0, 0.0], &[1.0, 0.0]);
        let cases = [
            // (what moves, the target, transition, style transition, morph)
            (
                "expression",
                mix(&[1.0, 0.0], &[0.0, 0.0, 1.0], &[1.0, 0.0]),
                true,
                false,
                false,
            ),
            (
                "style, geometry following it",
                mix(&[0.0, 1.0], &[1.0, 0.0, 0.0], &[0.0, 1.0]),
                true,
                true,
                false,
            ),
            (
                "style, geometry kept",
                mix(&[0.0, 1.0], &[0.0, 1.0, 0.0], &[1.0, 0.0]),
                true,
                true,
                true,
            ),
            (
                "geometry only",
                mix(&[1.0, 0.0], &[1.0, 0.0, 0.0], &[0.0, 1.0]),
                false,
                false,
                true,
            ),
        ];
        for (name, to, transition, style_transition, morph) in cases {
            let c = MixControls::new(&from, Some(&to));
            assert_eq!(
                (c.transition, c.style_transition, c.morph),
                (transition, style_transition, morph),
                "{name}"
            );
            // The sliders describe the same mixes again (what `apply_controls` compares).
            let (start, end) = c.weights();
            assert_eq!(
                start,
                [&from.style[..], &from.expression, &from.geometry],
                "{name}"
            );
            assert_eq!(
                end,
                Some([&to.style[..], &to.expression, &to.geometry]),
                "{name}"
            );
        }
    }

    #[test]
    fn playback_loops_or_stops() {
        let mut p = Playback {
            tau: 0.9,
            playing: true,
            speed: 2.0,
            looping: true,
        };
        p.advance(0.1, 1.0);
        assert!((p.tau - 0.1).abs() < 1e-12 && p.playing);
        p.looping = false;
        p.tau = 0.95;
        p.advance(0.1, 1.0);
        assert!((p.tau - 1.0).abs() < 1e-12 && !p.playing);
        p.advance(1.0, 1.0);
        assert!((p.tau - 1.0).abs() < 1e-12, "paused playback does not move");
    }
}
