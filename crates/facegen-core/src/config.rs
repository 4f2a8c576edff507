//! Training parameters: [`TrainConfig`] is a validated builder whose defaults work on the demo
//! data and on ICT-size captures without tuning.

use serde::{Deserialize, Serialize};

use crate::kernel::{Kernel, MAX_CENTERS};
use crate::{Error, Result};

/// Parameters of [`crate::train()`]. Build with `TrainConfig::default().with_...()`;
/// `train` calls [`TrainConfig::validate`]. The defaults work on the demo data and on ICT-size
/// captures without tuning.
///
/// ```
/// use facegen_core::{Fill, Kernel, TrainConfig};
///
/// let config = TrainConfig::default()
///     .with_centers(16)
///     .with_kernel(Kernel::ThinPlate)
///     .with_fill(Fill::Additive, None);
/// config.validate()?;
/// assert!(TrainConfig::default().with_centers(2).validate().is_err()); // at least 3 centres
/// # Ok::<(), facegen_core::Error>(())
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Number N of GRBF centres, equally spaced on the unit circle (Eq. 4).
    pub centers: usize,
    /// The radial basis function `φ` of those centres.
    pub kernel: Kernel,
    /// Gaussian width in units of the chord between neighbouring centres.
    pub kernel_width: f64,
    /// Ridge weight on the kernel coefficients, relative to the mean kernel energy (Eq. 6).
    pub smoothing: f64,
    /// The same for the head-pose track (Eq. 10), which is an average over thousands of
    /// vertices and so far less noisy than any one of them: a lighter ridge follows a drifting
    /// head to the last frame.
    #[serde(default = "default_head_smoothing")]
    pub head_smoothing: f64,
    /// Rank kept of the style mode of the HOSVD (Eq. 7): the length of a style vector
    /// (`None`: full rank, one per person).
    pub style_rank: Option<usize>,
    /// Rank kept of the expression mode (`None`: full rank, one per expression type).
    pub expression_rank: Option<usize>,
    /// Rank kept of the coefficient mode: the columns of the basis `F` (`None`: full rank, at
    /// most persons x expressions).
    pub coefficient_rank: Option<usize>,
    /// Leading principal components of a sequence's motion used to measure its frame-to-frame
    /// displacement for the embedding (Eq. 3); tracking noise lives in the rest.
    pub phase_components: usize,
    /// Iterations of reweighted Procrustes per frame (head motion, Eq. 1-2).
    pub align_iterations: usize,
    /// Adds the two drift terms to the kernel vector ([`KernelSpace`](crate::KernelSpace)), so that a take whose
    /// head or face ends elsewhere than it began is reproduced at both ends. `false` is the
    /// paper's strictly periodic mapping (and what model files from before it hold).
    #[serde(default)]
    pub drift: bool,
    /// How the decomposition fills the (person, expression) cells that have no sequence; a
    /// complete grid is never filled.
    #[serde(default)]
    pub fill: Fill,
    /// Style and expression ranks of the low-rank fill (`None`: chosen by leave-one-cell-out
    /// on the observed cells; `[0, 0]` keeps no deviation from the expression mean, full
    /// ranks give the additive fill).
    #[serde(default)]
    pub fill_ranks: Option<[usize; 2]>,
}

/// How missing cells of the persons x expressions grid are filled (`docs/missing-cells.md`
/// compares the methods; [`crate::crossval::crossval_cells`] measures them on a dataset).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Fill {
    /// EM imputation: a low-rank Tucker model of the deviations from the expression means,
    /// fitted to the observed cells by iterating.
    #[default]
    LowRank,
    /// Person offset plus expression mean (a two-way additive fit of the observed cells).
    Additive,
    /// The expression's mean over the persons who performed it.
    ExpressionMean,
}

impl std::fmt::Display for Fill {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::LowRank => "low-rank",
            Self::Additive => "additive",
            Self::ExpressionMean => "expression-mean",
        })
    }
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            centers: 24,
            kernel: Kernel::Gaussian,
            kernel_width: 1.0,
            smoothing: 1e-3,
            head_smoothing: default_head_smoothing(),
            style_rank: None,
            expression_rank: None,
            coefficient_rank: None,
            phase_components: 6,
            align_iterations: 6,
            drift: true,
            fill: Fill::LowRank,
            fill_ranks: None,
        }
    }
}

fn default_head_smoothing() -> f64 {
    1e-4
}

impl TrainConfig {
    /// [`TrainConfig::centers`]: N GRBF centres on the circle (3 to 256).
    #[must_use]
    pub fn with_centers(mut self, centers: usize) -> Self {
        self.centers = centers;
        self
    }

    /// [`TrainConfig::kernel`]: the radial basis function.
    #[must_use]
    pub fn with_kernel(mut self, kernel: Kernel) -> Self {
        self.kernel = kernel;
        self
    }

    /// [`TrainConfig::kernel_width`]: the Gaussian's width, in chords between neighbouring
    /// centres (positive).
    #[must_use]
    pub fn with_kernel_width(mut self, width: f64) -> Self {
        self.kernel_width = width;
        self
    }

    /// [`TrainConfig::smoothing`]: the ridge on the facial motion's kernel coefficients
    /// (zero or positive; the head's is [`TrainConfig::head_smoothing`]).
    #[must_use]
    pub fn with_smoothing(mut self, smoothing: f64) -> Self {
        self.smoothing = smoothing;
        self
    }

    /// The HOSVD's ranks of the style, expression and coefficient modes (`None`: full rank;
    /// [`TrainConfig::style_rank`] and the two after it).
    #[must_use]
    pub fn with_ranks(
        mut self,
        style: Option<usize>,
        expression: Option<usize>,
        coefficients: Option<usize>,
    ) -> Self {
        self.style_rank = style;
        self.expression_rank = expression;
        self.coefficient_rank = coefficients;
        self
    }

    /// [`TrainConfig::phase_components`]: principal components the embedding measures motion
    /// in (at least 1).
    #[must_use]
    pub fn with_phase_components(mut self, components: usize) -> Self {
        self.phase_components = components;
        self
    }

    /// [`TrainConfig::drift`]: `false` for the paper's strictly periodic mapping.
    #[must_use]
    pub fn with_drift(mut self, drift: bool) -> Self {
        self.drift = drift;
        self
    }

    /// How missing cells are filled, and (low-rank fill) at which style and expression ranks.
    #[must_use]
    pub fn with_fill(mut self, fill: Fill, ranks: Option<[usize; 2]>) -> Self {
        self.fill = fill;
        self.fill_ranks = ranks;
        self
    }

    /// Checks every parameter; the message says which one and what range it must lie in.
    pub fn validate(&self) -> Result<()> {
        if !(3..=MAX_CENTERS).contains(&self.centers) {
            return Err(Error::Config(format!(
                "centers must be between 3 and {MAX_CENTERS}, got {}",
                self.centers
            )));
        }
        if !(self.kernel_width.is_finite() && self.kernel_width > 0.0) {
            return Err(Error::Config(format!(
                "kernel width must be positive, got {}",
                self.kernel_width
            )));
        }
        for (name, value) in [
            ("smoothing", self.smoothing),
            ("head smoothing", self.head_smoothing),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(Error::Config(format!(
                    "{name} must be zero or positive, got {value}"
                )));
            }
        }
        for (name, rank) in [
            ("style rank", self.style_rank),
            ("expression rank", self.expression_rank),
            ("coefficient rank", self.coefficient_rank),
        ] {
            if rank == Some(0) {
                return Err(Error::Config(format!("{name} must be at least 1")));
            }
        }
        if self.phase_components == 0 {
            return Err(Error::Config("phase components must be at least 1".into()));
        }
        if self.align_iterations == 0 {
            return Err(Error::Config("align iterations must be at least 1".into()));
        }
        Ok(())
    }
}
