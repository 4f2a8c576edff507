//! The data every stage shares: tracked face-mesh sequences, each a person performing an
//! expression type, and the dataset they form.
//!
//! [`read`](crate::read) builds a [`Dataset`] from files; training, synthesis, estimation and
//! export take these types from here. Positions are flat `f32`, `x, y, z` interleaved,
//! frame-major, world coordinates, in the data's units; every sequence of a dataset shares one
//! [`Topology`] (vertex correspondence by order).

use std::fmt::Write as _;
use std::path::PathBuf;

use crate::mesh::Topology;

/// The fewest frames a sequence may have (neutral, at least one expressive frame, neutral).
pub const MIN_FRAMES: usize = 3;

/// The frames of one sequence: `count` frames of `vertex_count` vertices, frame-major,
/// `x, y, z` interleaved, world coordinates, the data's units.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Frames {
    pub count: usize,
    pub vertex_count: usize,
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
    pub person: String,
    pub expression: String,
    /// Frames per second where the data says so.
    pub fps: Option<f32>,
    /// The file or folder the frames came from (for messages).
    pub source: PathBuf,
    pub frames: Frames,
}

/// Every sequence of a dataset folder.
#[derive(Clone, Debug, PartialEq)]
pub struct Dataset {
    pub root: PathBuf,
    pub topology: Topology,
    pub sequences: Vec<Sequence>,
}

impl Dataset {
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
        let persons = self.persons();
        let expressions = self.expressions();
        format!(
            "{}, {} ({}), {} ({}), {}, {}, {}",
            counted(self.sequences.len(), "sequence"),
            counted(persons.len(), "person"),
            label_list(&persons),
            counted(expressions.len(), "expression"),
            label_list(&expressions),
            counted(self.frame_count(), "frame"),
            counted(self.topology.vertex_count, "vertex"),
            counted(self.topology.faces.len(), "face"),
        )
    }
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
}
