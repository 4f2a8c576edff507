//! Camera and lights, and what one frame shows ([`Frame`]: the state's description of a frame,
//! which the renderer draws). World frame = the model's canonical frame (the data's units; for
//! the ICT and demo data centimetres, y up, the face looking along +z), which the head pose
//! moves the face within.
//!
//! The camera orbits a target point: `eye = target + distance * R(yaw about up, pitch about
//! right) * front`. On open ([`Camera::frame`]) the target is the centre of the neutral face's
//! bounding box and the distance fits the box in the field of view (of a square view).
//! `front` is where the face moves: the mean vertex normal weighted by each vertex's motion
//! amplitude (on any face model the expressive part is the front; without motion, the
//! area-weighted mean normal; +z when that vanishes too, as for a closed head), snapped to the
//! nearest coordinate axis, since tracked data is stored axis-aligned and an asymmetric
//! expression would otherwise turn the camera sideways. `up` is +y, or +z when front is +-y.

use std::sync::Arc;

use facegen_core::{Pose, Topology};
use glam::{Mat4, Quat, Vec3, Vec4};

use crate::animation::{Animation, Coefficients, training_amplitudes};

/// An orbit camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// The point the camera orbits and looks at (world).
    pub target: Vec3,
    /// From the target to the eye (world units).
    pub distance: f32,
    /// Radians about `up`, and about the camera's right axis (positive: from above).
    pub yaw: f32,
    /// Radians about the camera's right axis (positive: from above).
    pub pitch: f32,
    /// Vertical field of view, radians.
    pub fov_y: f32,
    front: Vec3,
    up: Vec3,
    radius: f32,
    home: (Vec3, f32),
}

/// How the face is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shading {
    /// Move the face with the model's head motion (Eq. 10-11); off: the head stays still.
    pub head_motion: bool,
    /// Colour each vertex by its displacement from the neutral face.
    pub colormap: bool,
    /// Displacement at the top of the colour map, in the model's units; `None`: the largest
    /// displacement of the mix over its cycle.
    pub colormap_max: Option<f32>,
    /// Draw the mesh's edges over the surface.
    pub wireframe: bool,
    /// Samples per pixel, 1 or 4; `None`: 4 on a GPU, 1 on a software rasterizer.
    pub samples: Option<u32>,
    /// Background colour, sRGB-encoded RGBA.
    pub background: [f64; 4],
}

impl Default for Shading {
    fn default() -> Self {
        Self {
            head_motion: true,
            colormap: false,
            colormap_max: None,
            wireframe: false,
            samples: None,
            background: BACKGROUND,
        }
    }
}

/// How the face is lit and coloured (what the shaders see of [`Shading`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Look {
    /// Colour by displacement from neutral.
    pub colormap: bool,
    /// Displacement at the top of the colour map, data units.
    pub colormap_max: f32,
}

impl Camera {
    /// Frames `animation`'s neutral face, looking where the model's faces move
    /// ([`Camera::frame`] with the training cells' amplitudes).
    #[must_use]
    pub fn framing(animation: &Animation) -> Self {
        let c = animation.coefficients();
        let model = animation.model();
        Self::frame(
            model.topology(),
            &c.face.neutral[..3 * c.vertex_count()],
            &training_amplitudes(model),
        )
    }

    /// Frames the neutral face `positions` (3V) of `topology`; `amplitude` (V) is how far
    /// each vertex moves (may be all zero).
    #[must_use]
    pub fn frame(topology: &Topology, positions: &[f32], amplitude: &[f32]) -> Self {
        let points = || {
            positions
                .chunks_exact(3)
                .map(|p| Vec3::new(p[0], p[1], p[2]))
        };
        let (lo, hi) = points().fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(lo, hi), p| (lo.min(p), hi.max(p)),
        );
        let target = if lo.x <= hi.x {
            (lo + hi) / 2.0
        } else {
            Vec3::ZERO
        };
        let radius = points()
            .map(|p| p.distance(target))
            .fold(0.0_f32, f32::max)
            .max(1e-6);

        let normals = topology.vertex_normals(positions);
        let mean = |weight: &dyn Fn(usize) -> f32| {
            normals
                .chunks_exact(3)
                .enumerate()
                .map(|(i, n)| weight(i) * Vec3::new(n[0], n[1], n[2]))
                .sum::<Vec3>()
        };
        // A mean direction counts when it is at least 1% of the total weight behind it.
        let total_amplitude: f32 = amplitude.iter().sum();
        let moving = mean(&|i| amplitude.get(i).copied().unwrap_or(0.0));
        let all = mean(&|_| 1.0);
        let front = [(moving, total_amplitude), (all, normals.len() as f32 / 3.0)]
            .into_iter()
            .find(|(v, total)| v.is_finite() && v.length() > 0.01 * total)
            .map_or(Vec3::Z, |(v, _)| nearest_axis(v));
        let up = if front.y == 0.0 { Vec3::Y } else { Vec3::Z };
        // Fit the box's extent across the view (for a square or wider view), from in front of it.
        let half = (hi - lo).max(Vec3::ZERO) / 2.0;
        let right = up.cross(front);
        let across = half.dot(up.abs()).max(half.dot(right.abs()));
        let fov_y = 30.0_f32.to_radians();
        let distance = (across / (fov_y / 2.0).tan() * 1.08 + half.dot(front.abs())).max(1e-6);
        Self {
            target,
            distance,
            yaw: 0.0,
            pitch: 0.0,
            fov_y,
            front,
            up,
            radius,
            home: (target, distance),
        }
    }

    /// Unit vector from the target toward the eye.
    fn direction(&self) -> Vec3 {
        let right = self.up.cross(self.front);
        Quat::from_axis_angle(self.up, self.yaw)
            * Quat::from_axis_angle(right, -self.pitch)
            * self.front
    }

    /// The camera's position (world).
    #[must_use]
    pub fn eye(&self) -> Vec3 {
        self.target + self.distance * self.direction()
    }

    /// Camera right and up axes (world).
    fn axes(&self) -> (Vec3, Vec3) {
        let back = self.direction();
        let right = self.up.cross(back).normalize();
        (right, back.cross(right))
    }

    /// Vertical field of view in a viewport of `aspect` = width / height: `fov_y`, widened in a
    /// portrait viewport so that the horizontal field stays that of a square one.
    #[must_use]
    pub fn fov_in(&self, aspect: f32) -> f32 {
        let aspect = aspect.max(1e-3);
        if aspect >= 1.0 {
            self.fov_y
        } else {
            2.0 * ((self.fov_y / 2.0).tan() / aspect).atan()
        }
    }

    /// `clip_from_world` for a viewport of `aspect` = width / height (depth 0..1).
    #[must_use]
    pub fn clip_from_world(&self, aspect: f32) -> Mat4 {
        let (_, up) = self.axes();
        let near = (self.distance - 2.0 * self.radius).max(self.distance * 0.01);
        let far = self.distance + 2.0 * self.radius;
        perspective(self.fov_in(aspect), aspect.max(1e-3), near, far)
            * look_at(self.eye(), self.target, up)
    }

    /// Turns the camera by a mouse drag of `dx, dy` pixels.
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx * 0.008;
        self.pitch = (self.pitch + dy * 0.008).clamp(-1.45, 1.45);
    }

    /// Moves the target with a drag of `dx, dy` pixels in a `width` x `height` pixel viewport,
    /// so that the point under the cursor stays under it (at the target's depth).
    pub fn pan(&mut self, dx: f32, dy: f32, width: f32, height: f32) {
        let height = height.max(1.0);
        let per_pixel = 2.0 * self.distance * (self.fov_in(width / height) / 2.0).tan() / height;
        let (right, up) = self.axes();
        self.target += (-dx * right + dy * up) * per_pixel;
    }

    /// Moves toward (factor < 1) or away from the target.
    pub fn zoom(&mut self, factor: f32) {
        self.distance = (self.distance * factor).clamp(self.radius * 0.05, self.radius * 50.0);
    }

    /// Makes the current target and distance the ones [`Camera::reset`] returns to.
    pub fn set_home(&mut self) {
        self.home = (self.target, self.distance);
    }

    /// Back to the framing on open.
    pub fn reset(&mut self) {
        (self.target, self.distance) = self.home;
        self.yaw = 0.0;
        self.pitch = 0.0;
    }

    /// The camera and lights of one frame in a viewport of `aspect` = width / height.
    #[must_use]
    pub fn view(&self, aspect: f32) -> View {
        let (right, up) = self.axes();
        let back = self.direction();
        View {
            clip_from_world: self.clip_from_world(aspect),
            eye: self.eye(),
            key_light: (-0.5 * right + 0.7 * up + 0.9 * back).normalize(),
            fill_light: (0.8 * right - 0.1 * up + 0.5 * back).normalize(),
            up: self.up,
        }
    }
}

/// What the shaders need of the camera and lights (world frame, unit light directions toward
/// the lights), from [`Camera::view`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// World to clip space (depth 0..1).
    pub clip_from_world: Mat4,
    /// The camera's position (world).
    pub eye: Vec3,
    /// Unit direction toward the key light (world).
    pub key_light: Vec3,
    /// Unit direction toward the fill light (world).
    pub fill_light: Vec3,
    /// The camera's orbit axis (+y, or +z for a face looking along +-y).
    pub up: Vec3,
}

/// Everything one frame shows, in the viewer's own terms (no GPU types): the coefficients of
/// the mix, this frame's weights and head pose, the camera and the look. The state makes it
/// ([`crate::state::ViewerState::frame`]); the renderer turns it into GPU work
/// ([`crate::gpu::renderer::FaceRenderer::encode_frame`]).
#[derive(Clone, Debug)]
pub struct Frame {
    /// Uploaded when their generation is new.
    pub coefficients: Arc<Coefficients>,
    /// `[a_0 .. a_{J-1}, b_00 .. b_{J-1,K-1}]` (see `deform.wgsl`).
    pub weights: Vec<f32>,
    /// Head pose (identity without head motion).
    pub pose: Pose,
    /// The camera at this frame.
    pub camera: Camera,
    /// Colour map on or off, and its top.
    pub look: Look,
    /// Draw the mesh's edges over the surface.
    pub wireframe: bool,
    /// Background, sRGB-encoded RGBA.
    pub clear: [f64; 4],
}

impl Frame {
    /// `animation` at normalized time `tau` in [0, 1], seen by `camera`, drawn with `shading`.
    /// Without `shading.colormap_max` the colour map's top is the mix's largest displacement,
    /// computed here (32 phases of the whole mesh): pass it when making frames in a loop.
    #[must_use]
    pub fn of(animation: &Animation, tau: f64, camera: Camera, shading: &Shading) -> Self {
        let inputs = animation.frame(tau, shading.head_motion);
        let colormap_max = shading
            .colormap_max
            .unwrap_or_else(|| animation.max_displacement().max(1e-6));
        Self {
            coefficients: Arc::clone(animation.coefficients()),
            weights: inputs.weights,
            pose: inputs.pose,
            camera,
            look: Look {
                colormap: shading.colormap,
                colormap_max,
            },
            wireframe: shading.wireframe,
            clear: shading.background,
        }
    }
}

/// The signed coordinate axis closest to `v`'s direction.
fn nearest_axis(v: Vec3) -> Vec3 {
    let a = v.abs();
    if a.x >= a.y && a.x >= a.z {
        Vec3::X * v.x.signum()
    } else if a.y >= a.z {
        Vec3::Y * v.y.signum()
    } else {
        Vec3::Z * v.z.signum()
    }
}

/// `camera_from_world` of a camera at `eye` looking at `target` (right-handed: the camera looks
/// along its -z, x right, y up).
#[must_use]
pub fn look_at(eye: Vec3, target: Vec3, up: Vec3) -> Mat4 {
    let f = (target - eye).normalize();
    let s = f.cross(up).normalize();
    let u = s.cross(f);
    Mat4::from_cols(
        Vec4::new(s.x, u.x, -f.x, 0.0),
        Vec4::new(s.y, u.y, -f.y, 0.0),
        Vec4::new(s.z, u.z, -f.z, 0.0),
        Vec4::new(-s.dot(eye), -u.dot(eye), f.dot(eye), 1.0),
    )
}

/// `clip_from_camera`: perspective with vertical field of view `fov_y` (radians), depth 0 at
/// `near` and 1 at `far` (wgpu's clip space).
#[must_use]
pub fn perspective(fov_y: f32, aspect: f32, near: f32, far: f32) -> Mat4 {
    let h = 1.0 / (fov_y / 2.0).tan();
    let r = far / (near - far);
    Mat4::from_cols(
        Vec4::new(h / aspect, 0.0, 0.0, 0.0),
        Vec4::new(0.0, h, 0.0, 0.0),
        Vec4::new(0.0, 0.0, r, -1.0),
        Vec4::new(0.0, 0.0, r * near, 0.0),
    )
}

/// Background of the face image (sRGB-encoded).
pub const BACKGROUND: [f64; 4] = [0.105, 0.11, 0.125, 1.0];

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit square facing +z (or +x): its front is its normal.
    fn plate(normal_z: bool) -> (Topology, Vec<f32>) {
        let topology = Topology {
            vertex_count: 4,
            faces: vec![vec![0, 1, 2, 3]],
        };
        let p: Vec<f32> = if normal_z {
            vec![
                -1.0, -1.0, 0.0, 1.0, -1.0, 0.0, 1.0, 1.0, 0.0, -1.0, 1.0, 0.0,
            ]
        } else {
            // Facing +x.
            vec![
                0.0, -1.0, 1.0, 0.0, -1.0, -1.0, 0.0, 1.0, -1.0, 0.0, 1.0, 1.0,
            ]
        };
        (topology, p)
    }

    #[test]
    fn framing_looks_at_the_front_and_fits_the_mesh() {
        for facing_z in [true, false] {
            let (topology, p) = plate(facing_z);
            let camera = Camera::frame(&topology, &p, &[1.0; 4]);
            let expected = if facing_z { Vec3::Z } else { Vec3::X };
            assert!(
                (camera.direction() - expected).length() < 1e-5,
                "{:?}",
                camera.direction()
            );
            // Every vertex projects inside the view, in portrait, square and landscape viewports,
            // and the target is in the middle.
            for aspect in [0.5, 1.0, 2.0] {
                let m = camera.clip_from_world(aspect);
                for v in p.chunks_exact(3) {
                    let c = m * Vec4::new(v[0], v[1], v[2], 1.0);
                    let ndc = c / c.w;
                    assert!(
                        ndc.x.abs() <= 1.0 && ndc.y.abs() <= 1.0 && (0.0..=1.0).contains(&ndc.z),
                        "aspect {aspect}: {ndc:?}"
                    );
                }
                let c = m * camera.target.extend(1.0);
                assert!((c.x / c.w).abs() < 1e-5 && (c.y / c.w).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn orbit_pan_zoom_and_reset() {
        let (topology, p) = plate(true);
        let mut camera = Camera::frame(&topology, &p, &[0.0; 4]);
        let home = camera;
        camera.orbit(100.0, 50.0);
        assert!(camera.eye().y > 0.0, "dragging down looks from above");
        camera.zoom(0.5);
        assert!((camera.distance - home.distance * 0.5).abs() < 1e-5);
        camera.pan(10.0, 0.0, 100.0, 100.0);
        assert!(camera.target != home.target);
        camera.reset();
        assert_eq!(camera, home);
    }
}
