//! Training parameters: [`TrainConfig`] is a validated builder whose defaults work on the demo
//! data and on ICT-size captures without tuning.

use serde::{Deserialize, Serialize};

use crate::kernel::{Kernel, KernelSpace, MAX_CENTERS};
use crate::spill::MemoryBudget;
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
/// assert!(TrainConfig::default().with_energy(1.5).validate().is_err()); // a fraction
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
    /// (`None`: chosen by [`TrainConfig::energy`], at most one per person).
    pub style_rank: Option<usize>,
    /// Rank kept of the expression mode (`None`: chosen by [`TrainConfig::energy`], at most
    /// one per expression type).
    pub expression_rank: Option<usize>,
    /// Rank kept of the coefficient mode: the columns of the basis `F` (`None`: chosen by
    /// [`TrainConfig::energy`], at most persons x expressions).
    pub coefficient_rank: Option<usize>,
    /// Fraction of each mode's energy the motion decomposition keeps where no rank is given (the three ranks above; [`Rank::Energy`]): each mode keeps the fewest
    /// leading components whose squared singular values sum to at least this fraction of the
    /// mode's total. The energy is the motion's: cells are measured by the motion they make over
    /// one cycle, `tr(Bᵀ G B)` with `G` the kernel's cycle Gram
    /// ([`hosvd_in`](crate::decompose::hosvd_in)), so what a truncation leaves out is motion, not
    /// coefficients of nearly dependent kernel terms. `1` keeps the full numerical rank, so
    /// that the model reproduces every training cell. Where every take carries its own noise
    /// the last per mille is spread over almost every cell: on 12 persons of the FaMoS-size
    /// bake 99 % of the motion is in 21 components, 99.9 % in 180 of 336 (`docs/scale.md`);
    /// [`TrainConfig::noise_floor`] stops the coefficient rank there at 96. The
    /// head-motion and neutral-geometry decompositions stay exact ([`TrainConfig::head_ranks`],
    /// and the geometry's own rank): they are small. Model files written before this
    /// setting read as `1` (they were trained at full rank).
    #[serde(default = "full_energy")]
    pub energy: f64,
    /// Stops the coefficient rank chosen by [`TrainConfig::energy`] where its singular values
    /// reach the floor that every take's own tracking noise lays under them
    /// ([`Rank::EnergyAboveNoise`]): on the FaMoS-size bake what 99.9 % keeps beyond that
    /// floor is the takes' white tracking noise (without it the rank at 99.9 % is a quarter),
    /// and it made the rank grow with the cells. `false` keeps the energy's rank (and is what
    /// model files from before this setting hold).
    #[serde(default)]
    pub noise_floor: bool,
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
    /// How much memory training may use, and where the coefficient tensor goes where it takes
    /// more than half of that (a file, read back in blocks). A property of the run, not of the model: it is
    /// not saved with it.
    #[serde(skip)]
    pub memory: MemoryBudget,
}

/// How many components one mode of the HOSVD keeps.
///
/// Energies are the decomposed tensor's own, in the inner product it was decomposed in (the
/// motion over a cycle in training, [`crate::decompose::hosvd_in`]): mode m's squared singular
/// values `σ²` sum to the tensor's squared norm `‖ℬ‖²`, whatever the mode, and keeping the leading `r`
/// of them keeps `Σ_{k<r} σ_k² / Σ_k σ_k²` of it ([`crate::decompose::Tucker::retained_energy`]). No rank is ever
/// above the mode's numerical rank (singular values above `1e-6` of the largest).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rank {
    /// The full numerical rank: the decomposition reproduces its tensor.
    Full,
    /// At most this many components (an error where the mode is smaller).
    Fixed(usize),
    /// The fewest leading components whose squared singular values sum to at least this
    /// fraction (in `(0, 1]`) of the mode's total; `1` is [`Rank::Full`].
    Energy(f64),
    /// [`Rank::Energy`], but no component at the noise floor. Where the mode has at least
    /// 100 singular values and they end in a flat tail (the smallest
    /// at least half the median: independent noise in every cell, which spreads evenly over
    /// all of them, where a noise-free mode's values keep falling), the components kept are
    /// at most those above Gavish and Donoho's hard threshold for noise of unknown level,
    /// `ω(β)` times the median singular value (`β`: the Gram's size over the vectors'
    /// length, or its inverse; `ω ≈ 1.43` for long vectors). Elsewhere it is
    /// [`Rank::Energy`].
    EnergyAboveNoise(f64),
}

/// The fewest singular values of a mode in which [`Rank::EnergyAboveNoise`] looks for a noise
/// floor: the median of fewer is too coarse an estimate of the noise's level.
pub(crate) const NOISE_FLOOR_MIN_VALUES: usize = 100;

impl Rank {
    /// `Some(r)`: [`Rank::Fixed`]; `None`: [`Rank::Energy`] at `energy` (the rule of
    /// [`crate::TrainConfig::energy`]: an explicit rank wins).
    #[must_use]
    pub fn or_energy(rank: Option<usize>, energy: f64) -> Self {
        rank.map_or(Self::Energy(energy), Self::Fixed)
    }

    /// The number of components kept of a mode whose singular values (all of them, descending)
    /// are `values` and whose numerical rank is `numerical`: those of a Gram of `values.len()`
    /// vectors of length `length`.
    pub(crate) fn kept(
        self,
        values: &[f64],
        numerical: usize,
        length: usize,
        mode: &str,
    ) -> Result<usize> {
        match self {
            Self::EnergyAboveNoise(e) => {
                let energy = Self::Energy(e).kept(values, numerical, length, mode)?;
                Ok(above_noise_floor(values, length).map_or(energy, |r| energy.min(r.max(1))))
            }
            Self::Full => Ok(numerical),
            Self::Fixed(r) if r > values.len() => Err(Error::Config(format!(
                "{mode} rank {r} is larger than the mode's size {}",
                values.len()
            ))),
            Self::Fixed(r) => Ok(r.min(numerical)),
            Self::Energy(e) if !(e > 0.0 && e <= 1.0) => Err(Error::Config(format!(
                "retained energy must be in (0, 1], got {e}"
            ))),
            Self::Energy(e) if e >= 1.0 => Ok(numerical),
            Self::Energy(e) => {
                let target = e * values.iter().map(|v| v * v).sum::<f64>();
                let (mut sum, mut r) = (0.0, 0);
                for v in values {
                    if sum >= target {
                        break;
                    }
                    sum += v * v;
                    r += 1;
                }
                Ok(r.clamp(1, numerical))
            }
        }
    }
}

/// The number of singular values (descending) above the hard threshold of their noise floor
/// ([`Rank::EnergyAboveNoise`]), or `None` where they show no floor.
pub(crate) fn above_noise_floor(values: &[f64], length: usize) -> Option<usize> {
    let n = values.len();
    let median = *values.get(n / 2)?;
    let smallest = *values.last()?;
    if n < NOISE_FLOOR_MIN_VALUES || median.is_nan() || median <= 0.0 || smallest < 0.5 * median {
        return None;
    }
    let beta = n.min(length) as f64 / n.max(length).max(1) as f64;
    // Gavish and Donoho (2014), Eq. 5: the optimal threshold over the median singular value.
    let omega = ((0.56 * beta - 0.95) * beta + 1.82) * beta + 1.43;
    Some(values.iter().filter(|&&v| v > omega * median).count())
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
            energy: DEFAULT_ENERGY,
            noise_floor: true,
            phase_components: 6,
            align_iterations: 6,
            drift: true,
            fill: Fill::LowRank,
            fill_ranks: None,
            memory: MemoryBudget::default(),
        }
    }
}

/// [`TrainConfig::energy`]'s default: 99.9 % of each mode's energy.
pub const DEFAULT_ENERGY: f64 = 0.999;

fn full_energy() -> f64 {
    1.0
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

    /// The HOSVD's ranks of the style, expression and coefficient modes (`None`: chosen by
    /// [`TrainConfig::energy`]; [`TrainConfig::style_rank`] and the two after it).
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

    /// [`TrainConfig::energy`]: the fraction of each mode's energy kept where no rank is
    /// given, in `(0, 1]`; `1` is full rank.
    #[must_use]
    pub fn with_energy(mut self, energy: f64) -> Self {
        self.energy = energy;
        self
    }

    /// [`TrainConfig::noise_floor`]: `false` keeps the coefficient components at the noise
    /// floor that [`TrainConfig::energy`] asks for.
    #[must_use]
    pub fn with_noise_floor(mut self, noise_floor: bool) -> Self {
        self.noise_floor = noise_floor;
        self
    }

    /// The kernel space every take is mapped in (Eq. 4-6): [`TrainConfig::kernel`] at
    /// [`TrainConfig::centers`] and [`TrainConfig::kernel_width`], with the drift terms where
    /// [`TrainConfig::drift`].
    #[must_use]
    pub fn kernel_space(&self) -> KernelSpace {
        KernelSpace::new(self.kernel, self.centers, self.kernel_width).with_drift(self.drift)
    }

    /// How the motion decomposition truncates each mode: the given rank, else
    /// [`TrainConfig::energy`], the coefficients' above the noise floor
    /// ([`TrainConfig::noise_floor`]).
    #[must_use]
    pub fn ranks(&self) -> [Rank; 3] {
        let [style, expression, coefficients] =
            [self.style_rank, self.expression_rank, self.coefficient_rank]
                .map(|r| Rank::or_energy(r, self.energy));
        let coefficients = match coefficients {
            Rank::Energy(e) if self.noise_floor && e < 1.0 => Rank::EnergyAboveNoise(e),
            rank => rank,
        };
        [style, expression, coefficients]
    }

    /// How the head-motion decomposition truncates each mode: the given rank, else full. Its
    /// cells are K x 7 numbers (a few kB for all of them), and on the demo data dropping the
    /// 0.09 % of its energy that 99.9 % leaves out multiplied the world error 30-fold.
    #[must_use]
    pub fn head_ranks(&self) -> [Rank; 3] {
        [self.style_rank, self.expression_rank, self.coefficient_rank]
            .map(|r| Rank::or_energy(r, 1.0))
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

    /// [`TrainConfig::memory`]: the memory budget and the folder to spill to.
    #[must_use]
    pub fn with_memory(mut self, memory: MemoryBudget) -> Self {
        self.memory = memory;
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
        if !(self.energy > 0.0 && self.energy <= 1.0) {
            return Err(Error::Config(format!(
                "energy (the fraction of each mode's energy kept) must be in (0, 1], got {}",
                self.energy
            )));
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_coefficient_rank_stops_at_the_noise_floor_unless_told_otherwise() {
        let e = DEFAULT_ENERGY;
        let config = TrainConfig::default();
        assert_eq!(
            config.ranks(),
            [Rank::Energy(e), Rank::Energy(e), Rank::EnergyAboveNoise(e)]
        );
        assert_eq!(
            config.clone().with_noise_floor(false).ranks()[2],
            Rank::Energy(e)
        );
        // Full rank and a given rank are kept as asked.
        assert_eq!(
            config.clone().with_energy(1.0).ranks()[2],
            Rank::Energy(1.0)
        );
        let fixed = config.clone().with_ranks(None, None, Some(7));
        assert_eq!(fixed.ranks()[2], Rank::Fixed(7));
        // A model file from before the setting reads without it: the energy's rank alone.
        let mut saved = serde_json::to_value(&config).unwrap();
        saved.as_object_mut().unwrap().remove("noise_floor");
        let old: TrainConfig = serde_json::from_value(saved).unwrap();
        assert!(!old.noise_floor);
    }
}
