//! The blendshape rig the viewer drives (`facegen view --rig`): core's [`RigDriver`] fitted to
//! the face shown, so that the panel draws the rig's weight curves for the current mix and the
//! export box writes them.
//!
//! The track is the one `facegen export --rig` writes for the same mix: the viewer's
//! [`Face`](facegen_core::Face) (the mix or transition core specialised, [`Coefficients`]) over
//! one cycle at the mix's frame count ([`Animation::frames`]), fitted by
//! [`RigDriver::prepare`] and [`FaceRig::fit`](facegen_core::rig::FaceRig::fit). Preparing
//! costs tens of milliseconds at ICT-FaceKit's size, so the fit runs on a worker thread, one at
//! a time, at most every [`MIN_INTERVAL`] while the mix keeps changing (a slider being dragged),
//! and once more for the mix the sliders end on. The weights do not depend on the head motion,
//! so the curves are fitted without it.

use std::fmt;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, TryRecvError, channel};
use std::time::{Duration, Instant};

use facegen_core::rig::arkit::ArkitMap;
use facegen_core::rig::{RigDriver, RigTrack};

use crate::animation::{Animation, Coefficients};

/// The shortest time between the starts of two fits while the mix keeps changing.
pub const MIN_INTERVAL: Duration = Duration::from_millis(250);

/// A rig placed on the model, with the map of its shapes to Live Link Face's ARKit columns.
/// Cheap to clone (shared); two values are equal when they share the same loaded rig.
#[derive(Clone)]
pub struct ViewerRig {
    /// The fit of the rig's weights to the model's faces.
    pub driver: Arc<RigDriver>,
    /// Which rig shape feeds each ARKit column of the CSV.
    pub arkit: Arc<ArkitMap>,
}

impl ViewerRig {
    /// The rig `driver` fits, with `arkit`'s CSV names.
    #[must_use]
    pub fn new(driver: RigDriver, arkit: ArkitMap) -> Self {
        Self {
            driver: Arc::new(driver),
            arkit: Arc::new(arkit),
        }
    }

    /// The rig's shape names.
    #[must_use]
    pub fn names(&self) -> &[String] {
        &self.driver.rig.names
    }
}

impl PartialEq for ViewerRig {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.driver, &other.driver) && Arc::ptr_eq(&self.arkit, &other.arkit)
    }
}

impl fmt::Debug for ViewerRig {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ViewerRig")
            .field("source", &self.driver.rig.source)
            .field("shapes", &self.driver.shape_count())
            .finish_non_exhaustive()
    }
}

/// The rig's weights over one cycle of one face.
#[derive(Clone, Debug, PartialEq)]
pub struct Fitted {
    /// The [`Coefficients::generation`] fitted.
    pub generation: u64,
    /// The weights per frame, and the head pose correction.
    pub track: RigTrack,
    /// Per shape, its largest weight over the cycle.
    pub peaks: Vec<f32>,
    /// The shapes by peak weight, largest first (ties in the rig's order).
    pub by_peak: Vec<usize>,
    /// Wall time of the preparation and the fit.
    pub elapsed: Duration,
}

impl Fitted {
    /// Fits `frames` frames of `coefficients`' face (on this thread).
    #[must_use]
    pub fn compute(driver: &RigDriver, coefficients: &Coefficients, frames: usize) -> Self {
        let start = Instant::now();
        let track = driver.prepare(&coefficients.face).fit(frames, false);
        let shapes = driver.shape_count();
        let mut peaks = vec![0.0_f32; shapes];
        for t in 0..track.frame_count() {
            for (p, w) in peaks.iter_mut().zip(track.weights_at(t)) {
                *p = p.max(*w);
            }
        }
        let mut by_peak: Vec<usize> = (0..shapes).collect();
        by_peak.sort_by(|&a, &b| peaks[b].total_cmp(&peaks[a]));
        Self {
            generation: coefficients.generation,
            track,
            peaks,
            by_peak,
            elapsed: start.elapsed(),
        }
    }

    /// The frame shown at normalized time `tau` (the nearest of the cycle's frames).
    #[must_use]
    pub fn frame_at(&self, tau: f64) -> usize {
        let last = self.track.frame_count().saturating_sub(1);
        ((tau.clamp(0.0, 1.0) * last as f64).round() as usize).min(last)
    }
}

/// A fit running on its worker thread.
struct Job {
    generation: u64,
    result: Receiver<Fitted>,
}

/// The rig and the fit of the face shown, kept up to date as the mix changes.
pub struct RigCurves {
    /// The rig being driven.
    pub rig: ViewerRig,
    /// The latest finished fit (of the face shown, or of an earlier one while a newer fit runs).
    pub fitted: Option<Fitted>,
    /// The generation whose fit ended without a result (its worker panicked): not retried.
    pub failed: Option<u64>,
    job: Option<Job>,
    last_start: Option<Instant>,
}

impl RigCurves {
    /// Starts fitting the animation's face.
    #[must_use]
    pub fn new(rig: ViewerRig, animation: &Animation) -> Self {
        let mut curves = Self {
            rig,
            fitted: None,
            failed: None,
            job: None,
            last_start: None,
        };
        curves.start(animation);
        curves
    }

    /// Whether the fit shown is of the animation's face.
    #[must_use]
    pub fn is_current(&self, animation: &Animation) -> bool {
        self.fitted
            .as_ref()
            .is_some_and(|f| f.generation == animation.coefficients().generation)
    }

    /// Whether the animation's face still waits for its fit.
    #[must_use]
    pub fn is_pending(&self, animation: &Animation) -> bool {
        !self.is_current(animation) && self.failed != Some(animation.coefficients().generation)
    }

    /// Collects a finished fit, and starts one for the animation's face when it has none, no
    /// fit runs and the last one started at least [`MIN_INTERVAL`] ago. Returns whether the
    /// face shown still waits for its fit (the caller looks again soon).
    pub fn update(&mut self, animation: &Animation) -> bool {
        self.collect(false);
        if !self.is_pending(animation) {
            return false;
        }
        let rested = self.last_start.is_none_or(|t| t.elapsed() >= MIN_INTERVAL);
        if self.job.is_none() && rested {
            self.start(animation);
        }
        true
    }

    /// Blocks until the fit of the animation's face is in (tests, pictures).
    pub fn wait(&mut self, animation: &Animation) {
        while self.is_pending(animation) {
            if self.job.is_none() {
                self.start(animation);
            }
            self.collect(true);
        }
    }

    /// Takes the running fit's result if it is done (or, with `block`, when it is).
    fn collect(&mut self, block: bool) {
        let Some(job) = &self.job else { return };
        let result = if block {
            job.result.recv().ok()
        } else {
            match job.result.try_recv() {
                Ok(f) => Some(f),
                Err(TryRecvError::Empty) => return,
                Err(TryRecvError::Disconnected) => None,
            }
        };
        match result {
            Some(f) => self.fitted = Some(f),
            None => self.failed = Some(job.generation),
        }
        self.job = None;
    }

    fn start(&mut self, animation: &Animation) {
        let (tx, rx) = channel();
        let driver = Arc::clone(&self.rig.driver);
        let coefficients = Arc::clone(animation.coefficients());
        let generation = coefficients.generation;
        let frames = animation.frames();
        std::thread::spawn(move || {
            // The receiver is gone when the viewer moved on or closed: nothing to do.
            let _ = tx.send(Fitted::compute(&driver, &coefficients, frames));
        });
        self.job = Some(Job {
            generation,
            result: rx,
        });
        self.last_start = Some(Instant::now());
    }
}

#[cfg(test)]
mod tests {
    use facegen_core::rig::{Rig, RigOptions};
    use facegen_core::{Mix, Model};

    use super::*;

    /// A one-shape rig on the demo model: alice's smile at its apex.
    fn rig(model: &Model) -> ViewerRig {
        let v3 = 3 * model.vertex_count();
        let face = model.face(&Mix::cell(model, 0, 0));
        let mut apex = vec![0.0; v3];
        face.positions_into(0.5, &mut apex);
        let neutral = face.neutral[..v3].to_vec();
        let rig = Rig {
            source: "smile-rig".into(),
            names: vec!["mouthSmile_L".into()],
            deltas: apex.iter().zip(&neutral).map(|(a, n)| a - n).collect(),
            neutral,
            topology: model.topology().clone(),
        };
        let arkit = ArkitMap::new(&rig.names, &std::collections::BTreeMap::new()).unwrap();
        ViewerRig::new(
            RigDriver::new(rig, model, RigOptions::default()).unwrap(),
            arkit,
        )
    }

    #[test]
    fn fits_run_one_at_a_time_and_rest_between_starts() {
        let model = Arc::new(facegen_demo::trained().clone());
        let mut animation = Animation::new(Arc::clone(&model), Mix::cell(&model, 0, 0), None);
        let mut curves = RigCurves::new(rig(&model), &animation);
        curves.wait(&animation);
        assert!(!curves.update(&animation), "the face shown has its fit");
        let smile = curves.fitted.clone().unwrap();
        assert!(
            smile.peaks[0] > 0.9,
            "the rig's own shape: {:?}",
            smile.peaks
        );

        // A new mix right after the last start: it waits its turn, nothing starts yet.
        animation.set_mix(Mix::cell(&model, 1, 2), None);
        curves.last_start = Some(Instant::now());
        assert!(curves.update(&animation), "the new face waits for its fit");
        assert!(curves.job.is_none(), "no fit starts within MIN_INTERVAL");
        // Rested: it starts.
        curves.last_start = Instant::now().checked_sub(MIN_INTERVAL);
        assert!(curves.update(&animation));
        let first = curves.job.as_ref().map(|j| j.generation);
        assert_eq!(first, Some(animation.coefficients().generation));

        // The mix moves on while that fit runs: no second fit beside it; the last mix gets
        // its fit once the running one is in.
        animation.set_mix(Mix::cell(&model, 2, 1), None);
        curves.last_start = Instant::now().checked_sub(MIN_INTERVAL);
        curves.update(&animation);
        if let Some(job) = &curves.job {
            assert!(
                job.generation == first.unwrap()
                    || job.generation == animation.coefficients().generation,
                "a fit of the running mix or the last one"
            );
        }
        curves.wait(&animation);
        let last = curves.fitted.as_ref().unwrap();
        assert_eq!(last.generation, animation.coefficients().generation);
        assert_eq!(last.track.frame_count(), animation.frames());
        assert_ne!(last.track, smile.track, "another mix, other weights");
        assert_eq!(
            *last,
            Fitted {
                elapsed: last.elapsed,
                ..Fitted::compute(
                    &curves.rig.driver,
                    animation.coefficients(),
                    animation.frames()
                )
            },
            "the worker's fit is the one made here"
        );
    }
}
