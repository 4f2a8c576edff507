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

use facegen_core::rig::RigDriver;
use facegen_core::rig::arkit::ArkitMap;
use facegen_core::rig::fit::RigTrack;

use crate::animation::{Animation, Coefficients};

/// The shortest time between the starts of two fits while the mix keeps changing.
pub const MIN_INTERVAL: Duration = Duration::from_millis(250);

/// A rig placed on the model, with the map of its shapes to Live Link Face's ARKit columns.
/// Cheap to clone (shared); two values are equal when they share the same loaded rig.
#[derive(Clone)]
pub struct ViewerRig {
    pub driver: Arc<RigDriver>,
    pub arkit: Arc<ArkitMap>,
}

impl ViewerRig {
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
