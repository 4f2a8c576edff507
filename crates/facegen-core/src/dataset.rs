//! The data every stage shares: tracked face-mesh sequences, each a person performing an
//! expression type, and the dataset they form.
//!
//! [`read`](crate::read) builds a [`Dataset`] from files; training, synthesis, estimation and
//! export take these types from here. Positions are flat `f32`, `x, y, z` interleaved,
//! frame-major, world coordinates, in the data's units; every sequence of a dataset shares one
//! [`Topology`] (vertex correspondence by order).
//!
//! The data's units are [`Units`] where the data says so (`units` in `dataset.toml`,
//! `facegen train --units`): metres, centimetres or millimetres. facegen never rescales what it
//! reads; the units travel with the dataset into the model ([`crate::ModelInfo::units`]), where
//! they let errors be printed in millimetres and exports be converted
//! ([`crate::export::ExportOptions::units`]). Unknown units (`None`) stay "the data's units".

use std::borrow::Cow;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::mesh::Topology;

/// The fewest frames a sequence may have (neutral, at least one expressive frame, neutral).
pub const MIN_FRAMES: usize = 3;

/// The frames of one sequence: `count` frames of `vertex_count` vertices, frame-major,
/// `x, y, z` interleaved, world coordinates, the data's units.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Frames {
    /// Number of frames.
    pub count: usize,
    /// Vertices per frame.
    pub vertex_count: usize,
    /// `count x vertex_count x 3` floats.
    pub positions: Vec<f32>,
}

impl Frames {
    /// Positions of frame `t` (`3 * vertex_count` floats).
    #[must_use]
    pub fn frame(&self, t: usize) -> &[f32] {
        let n = 3 * self.vertex_count;
        &self.positions[t * n..(t + 1) * n]
    }
}

/// One performance: a person performing an expression type, neutral to neutral.
#[derive(Clone, Debug, PartialEq)]
pub struct Sequence {
    /// Who performs it (a style).
    pub person: String,
    /// What they perform (an expression type).
    pub expression: String,
    /// Frames per second where the data says so.
    pub fps: Option<f32>,
    /// The file or folder the frames came from (for messages).
    pub source: PathBuf,
    /// The tracked frames, world coordinates.
    pub frames: Frames,
}

/// What is known of a sequence before its frames are read: its labels, rate, file and size.
#[derive(Clone, Debug, PartialEq)]
pub struct Take {
    /// Who performs it (a style).
    pub person: String,
    /// What they perform (an expression type).
    pub expression: String,
    /// Frames per second where the data says so.
    pub fps: Option<f32>,
    /// The file or folder the frames come from (for messages).
    pub source: PathBuf,
    /// Number of frames.
    pub frames: usize,
    /// Vertices per frame.
    pub vertices: usize,
}

impl Take {
    /// The take of `sequence` (its frames left out).
    #[must_use]
    pub fn of(sequence: &Sequence) -> Self {
        Self {
            person: sequence.person.clone(),
            expression: sequence.expression.clone(),
            fps: sequence.fps,
            source: sequence.source.clone(),
            frames: sequence.frames.count,
            vertices: sequence.frames.vertex_count,
        }
    }

    /// Bytes of its frames as `f32`.
    #[must_use]
    pub fn bytes(&self) -> usize {
        self.frames * self.vertices * 3 * 4
    }
}

/// Sequences that training reads one at a time: a [`Dataset`] held in memory, or
/// [`DatasetFiles`](crate::read::DatasetFiles) read from disk when asked, so that memory holds
/// a few sequences in flight rather than the dataset. An app may implement it over its own
/// storage.
pub trait Sequences: Sync {
    /// The dataset's folder (for messages).
    fn root(&self) -> &Path;
    /// The faces every sequence shares.
    fn topology(&self) -> &Topology;
    /// The data's units, where it says.
    fn units(&self) -> Option<Units>;
    /// Every sequence's [`Take`], in dataset order.
    fn takes(&self) -> Cow<'_, [Take]>;
    /// Sequence `i` (of [`Sequences::takes`]) with its frames.
    ///
    /// # Errors
    /// Whatever reading it meets (the file named), or frames that disagree with its take.
    fn sequence(&self, i: usize) -> Result<Cow<'_, Sequence>>;

    /// The first frame of sequence `i` (`3 x vertices` floats): where the data streams, read
    /// without the others.
    ///
    /// # Errors
    /// As [`Sequences::sequence`].
    fn first_frame(&self, i: usize) -> Result<Vec<f32>> {
        Ok(self.sequence(i)?.frames.frame(0).to_vec())
    }
}

impl Sequences for Dataset {
    fn root(&self) -> &Path {
        &self.root
    }

    fn topology(&self) -> &Topology {
        &self.topology
    }

    fn units(&self) -> Option<Units> {
        self.units
    }

    fn takes(&self) -> Cow<'_, [Take]> {
        Cow::Owned(self.sequences.iter().map(Take::of).collect())
    }

    fn sequence(&self, i: usize) -> Result<Cow<'_, Sequence>> {
        self.sequences.get(i).map(Cow::Borrowed).ok_or_else(|| {
            Error::Dataset(format!(
                "{}: no sequence {i} (the dataset has {})",
                self.root.display(),
                self.sequences.len()
            ))
        })
    }
}

/// A length unit of positions: what one unit of the data is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Units {
    /// Metres (`m`): FLAME registrations (the `FaMoS`, `CoMA` and D3DFACS data), glTF.
    #[serde(rename = "m")]
    Metres,
    /// Centimetres (`cm`): the ICT-FaceKit rig, the demo data.
    #[serde(rename = "cm")]
    Centimetres,
    /// Millimetres (`mm`).
    #[serde(rename = "mm")]
    Millimetres,
}

impl Units {
    /// Every unit, in the order messages list them.
    pub const ALL: [Self; 3] = [Self::Metres, Self::Centimetres, Self::Millimetres];

    /// The symbol `dataset.toml` and `--units` take: `m`, `cm`, `mm`.
    #[must_use]
    pub fn symbol(self) -> &'static str {
        match self {
            Self::Metres => "m",
            Self::Centimetres => "cm",
            Self::Millimetres => "mm",
        }
    }

    /// Metres in one unit: 1, 0.01, 0.001.
    #[must_use]
    pub fn metres_per_unit(self) -> f64 {
        match self {
            Self::Metres => 1.0,
            Self::Centimetres => 0.01,
            Self::Millimetres => 0.001,
        }
    }

    /// Millimetres in one unit: 1000, 10, 1 (exact).
    #[must_use]
    pub fn millimetres_per_unit(self) -> f64 {
        match self {
            Self::Metres => 1000.0,
            Self::Centimetres => 10.0,
            Self::Millimetres => 1.0,
        }
    }

    /// The factor that takes a length in `self` to one in `to` (`cm` to `m`: 0.01), from the
    /// exact millimetre counts, so that a conversion and its inverse multiply to 1 exactly.
    #[must_use]
    pub fn factor_to(self, to: Self) -> f64 {
        self.millimetres_per_unit() / to.millimetres_per_unit()
    }
}

impl std::fmt::Display for Units {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.symbol())
    }
}

impl std::str::FromStr for Units {
    type Err = Error;

    /// `m`, `cm` or `mm` (any case, surrounding spaces ignored); anything else is
    /// [`Error::UnknownName`].
    fn from_str(s: &str) -> Result<Self> {
        let given = s.trim();
        Self::ALL
            .into_iter()
            .find(|u| u.symbol().eq_ignore_ascii_case(given))
            .ok_or_else(|| Error::UnknownName {
                what: "units",
                found: s.to_owned(),
                allowed: Self::ALL.map(Self::symbol).to_vec(),
            })
    }
}

/// A length for people: `0.00940 cm (0.0940 mm)` where the units are known (millimetres
/// alone when they are mm), `0.00940` (the data's units) otherwise. `precision` is the number
/// of decimals of the value in data units; the millimetre value gets one decimal fewer per
/// factor of ten it is larger, but never fewer than 3 (micrometres).
#[must_use]
pub fn format_length(value: f64, units: Option<Units>, precision: usize) -> String {
    match units {
        None => format!("{value:.precision$}"),
        Some(Units::Millimetres) => format!("{value:.precision$} mm"),
        Some(u) => {
            let mm = value * u.millimetres_per_unit();
            let fewer = u.millimetres_per_unit().log10().round() as usize;
            let mm_precision = precision.saturating_sub(fewer).max(3);
            format!("{value:.precision$} {u} ({mm:.mm_precision$} mm)")
        }
    }
}

/// Every sequence of a dataset folder.
#[derive(Clone, Debug, PartialEq)]
pub struct Dataset {
    /// The folder it was read from.
    pub root: PathBuf,
    /// The faces every sequence shares.
    pub topology: Topology,
    /// One per (person, expression) cell that was read.
    pub sequences: Vec<Sequence>,
    /// What one unit of the positions is, where the data says so (`dataset.toml`'s `units`,
    /// or [`Dataset::with_units`]); `None`: unknown, "the data's units".
    pub units: Option<Units>,
}

impl Dataset {
    /// The dataset with its units set to `units` (as `facegen train --units` does); an error
    /// when the data already names other units (its `dataset.toml`), which are not overridden.
    pub fn with_units(mut self, units: Units) -> Result<Self> {
        self.units = Some(units_of(&self.root, self.units, units)?);
        Ok(self)
    }

    /// Person labels in order of first appearance.
    #[must_use]
    pub fn persons(&self) -> Vec<String> {
        unique(self.sequences.iter().map(|s| s.person.as_str()))
    }

    /// Expression labels in order of first appearance.
    #[must_use]
    pub fn expressions(&self) -> Vec<String> {
        unique(self.sequences.iter().map(|s| s.expression.as_str()))
    }

    /// Total number of frames over all sequences.
    #[must_use]
    pub fn frame_count(&self) -> usize {
        self.sequences.iter().map(|s| s.frames.count).sum()
    }

    /// The sequence of `person` performing `expression`, if the dataset has it.
    #[must_use]
    pub fn sequence(&self, person: &str, expression: &str) -> Option<&Sequence> {
        self.sequences
            .iter()
            .find(|s| s.person == person && s.expression == expression)
    }

    /// One line for people: `9 sequences, 3 persons (A, B, C), 3 expressions (smile, ...),
    /// 1,234 frames, 2,345 vertices, 2,300 faces`.
    #[must_use]
    pub fn summary(&self) -> String {
        summary(&Sequences::takes(self), &self.topology)
    }
}

/// `units` for a dataset at `root` whose data says `own`: an error where they disagree (the
/// data's units are never overridden; positions are never rescaled).
pub(crate) fn units_of(root: &Path, own: Option<Units>, units: Units) -> Result<Units> {
    match own {
        Some(own) if own != units => Err(Error::Dataset(format!(
            "{}: the dataset says units = \"{own}\" (dataset.toml), which disagrees with the \
             units asked for, \"{units}\"; positions are never rescaled on reading, so give \
             one of them",
            root.display()
        ))),
        _ => Ok(units),
    }
}

/// [`Dataset::summary`] of any takes on `topology`.
pub(crate) fn summary(takes: &[Take], topology: &Topology) -> String {
    let persons = unique(takes.iter().map(|t| t.person.as_str()));
    let expressions = unique(takes.iter().map(|t| t.expression.as_str()));
    format!(
        "{}, {} ({}), {} ({}), {}, {}, {}",
        counted(takes.len(), "sequence"),
        counted(persons.len(), "person"),
        label_list(&persons),
        counted(expressions.len(), "expression"),
        label_list(&expressions),
        counted(takes.iter().map(|t| t.frames).sum(), "frame"),
        counted(topology.vertex_count, "vertex"),
        counted(topology.faces.len(), "face"),
    )
}

/// Person labels, then expression labels, of `takes` in order of first appearance.
pub(crate) fn labels(takes: &[Take]) -> (Vec<String>, Vec<String>) {
    (
        unique(takes.iter().map(|t| t.person.as_str())),
        unique(takes.iter().map(|t| t.expression.as_str())),
    )
}

fn unique<'a>(labels: impl Iterator<Item = &'a str>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for l in labels {
        if !out.iter().any(|o| o == l) {
            out.push(l.to_owned());
        }
    }
    out
}

/// `1,234 frames`, `1 frame`, `2 vertices`.
fn counted(n: usize, noun: &str) -> String {
    let digits = n.to_string();
    let mut grouped = String::with_capacity(digits.len() + digits.len() / 3);
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            grouped.push(',');
        }
        grouped.push(c);
    }
    let noun = match (n, noun) {
        (1, _) => noun.to_owned(),
        (_, "vertex") => "vertices".to_owned(),
        _ => format!("{noun}s"),
    };
    format!("{grouped} {noun}")
}

/// Labels joined by `, `; long lists end in `... (N more)`.
fn label_list(labels: &[String]) -> String {
    const SHOWN: usize = 8;
    let mut out = labels
        .iter()
        .take(SHOWN)
        .map(String::as_str)
        .collect::<Vec<_>>()
        .join(", ");
    if labels.len() > SHOWN {
        let _ = write!(out, ", ... ({} more)", labels.len() - SHOWN);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sequence(person: &str, expression: &str, count: usize) -> Sequence {
        Sequence {
            person: person.to_owned(),
            expression: expression.to_owned(),
            fps: None,
            source: PathBuf::from(format!("{person}/{expression}")),
            frames: Frames {
                count,
                vertex_count: 1,
                positions: vec![0.0; 3 * count],
            },
        }
    }

    #[test]
    fn labels_in_first_appearance_order_and_a_grouped_summary() {
        let data = Dataset {
            root: PathBuf::from("root"),
            topology: Topology {
                vertex_count: 1,
                faces: Vec::new(),
            },
            sequences: vec![
                sequence("zoe", "smile", 1000),
                sequence("adam", "smile", 230),
                sequence("zoe", "frown", 4),
            ],
            units: None,
        };
        assert_eq!(data.persons(), ["zoe", "adam"]);
        assert_eq!(data.expressions(), ["smile", "frown"]);
        assert_eq!(
            data.sequence("adam", "smile").map(|s| s.frames.count),
            Some(230)
        );
        assert!(data.sequence("adam", "frown").is_none());
        assert_eq!(data.frame_count(), 1234);
        assert_eq!(
            data.summary(),
            "3 sequences, 2 persons (zoe, adam), 2 expressions (smile, frown), 1,234 frames, \
             1 vertex, 0 faces"
        );
        assert_eq!(data.sequences[2].frames.frame(3).len(), 3);
    }

    #[test]
    #[allow(clippy::float_cmp, reason = "exact powers of ten")]
    fn units_parse_print_and_convert() {
        for u in Units::ALL {
            assert_eq!(u.symbol().parse::<Units>().ok(), Some(u));
            assert_eq!(u.to_string(), u.symbol());
            assert_eq!(u.factor_to(u), 1.0);
            let json = serde_json::to_string(&u).unwrap();
            assert_eq!(json, format!("\"{}\"", u.symbol()));
            assert_eq!(serde_json::from_str::<Units>(&json).unwrap(), u);
        }
        assert_eq!(" CM ".parse::<Units>().ok(), Some(Units::Centimetres));
        let e = "inch".parse::<Units>().unwrap_err().to_string();
        assert!(e.contains("\"inch\"") && e.contains("\"mm\""), "{e}");
        assert_eq!(Units::Centimetres.factor_to(Units::Metres), 0.01);
        assert_eq!(Units::Metres.factor_to(Units::Millimetres), 1000.0);
        assert_eq!(Units::Millimetres.factor_to(Units::Centimetres), 0.1);
        assert_eq!(Units::Metres.metres_per_unit(), 1.0);
        assert_eq!(Units::Millimetres.metres_per_unit(), 0.001);

        assert_eq!(format_length(0.0094, None, 5), "0.00940");
        assert_eq!(
            format_length(0.0094, Some(Units::Centimetres), 5),
            "0.00940 cm (0.0940 mm)"
        );
        assert_eq!(
            format_length(0.000_094, Some(Units::Metres), 6),
            "0.000094 m (0.094 mm)"
        );
        assert_eq!(
            format_length(0.094, Some(Units::Millimetres), 3),
            "0.094 mm"
        );
    }

    #[test]
    fn with_units_sets_unknown_units_and_refuses_other_ones() {
        let data = Dataset {
            root: PathBuf::from("root"),
            topology: Topology::default(),
            sequences: Vec::new(),
            units: None,
        };
        let data = data.with_units(Units::Metres).unwrap();
        assert_eq!(data.units, Some(Units::Metres));
        let data = data.with_units(Units::Metres).unwrap();
        let e = data.with_units(Units::Millimetres).unwrap_err().to_string();
        assert!(
            e.contains("root") && e.contains("\"m\"") && e.contains("\"mm\""),
            "{e}"
        );
    }
}
