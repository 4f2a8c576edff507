//! The viewer's control panel ([`panel`], its rig section [`rig`], weight lists and maps that
//! stay usable with many persons [`weights`]); the face beside it is a
//! [`crate::FaceView`]. Functions that draw widgets end in `_ui`.

pub mod panel;
pub mod rig;
pub mod weights;

/// Frame time as the panel shows it (exponential moving average of wall time between frames).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameStats {
    /// Milliseconds between frames (moving average).
    pub frame_ms: f64,
}

impl FrameStats {
    /// Adds one frame's `dt_secs`.
    pub fn record(&mut self, dt_secs: f64) {
        let ms = dt_secs * 1e3;
        self.frame_ms = if self.frame_ms == 0.0 {
            ms
        } else {
            0.9 * self.frame_ms + 0.1 * ms
        };
    }

    /// Frames per second (0 before the first frame).
    #[must_use]
    pub fn fps(&self) -> f64 {
        if self.frame_ms > 0.0 {
            1e3 / self.frame_ms
        } else {
            0.0
        }
    }
}
