//! ascii PLY data: white-space separated values, a row per line by convention (not required).

use crate::error::{Error, Result};
use crate::read::format::FaceSink;

use super::header::{AXES, Coordinate, Kind, Ply, Role};
use super::{parse_int, shown};

impl Ply<'_> {
    pub(super) fn read_ascii(
        &self,
        frame: Option<usize>,
        out: &mut [f32],
        faces: &mut FaceSink<'_>,
        role: impl Fn(usize) -> Role,
    ) -> Result<()> {
        let mut tokens = Tokens {
            bytes: self.bytes,
            pos: self.data_start,
            line: self.data_line,
        };
        let at = |line: usize, message: String| {
            Error::format(self.path, format!("line {line}: {message}"))
        };
        for (e, element) in self.elements.iter().enumerate() {
            if element.properties.is_empty() {
                // Rows of nothing take no text, however many the header declares.
                continue;
            }
            let role = role(e);
            // The coordinate each vertex property holds.
            let axes: Vec<Option<usize>> = (0..element.properties.len())
                .map(|p| {
                    if role == Role::Vertex {
                        self.axis_of(p)
                    } else {
                        None
                    }
                })
                .collect();
            let mut face = Vec::new();
            for row in 0..element.count {
                face.clear();
                for (p, property) in element.properties.iter().enumerate() {
                    let token = tokens.next().ok_or_else(|| self.truncated(element, row))?;
                    match property.kind {
                        Kind::Scalar(_) => {
                            if let Some(axis) = axes[p] {
                                out[3 * row + axis] = self
                                    .ascii_coordinate(token, axis, row, frame)
                                    .map_err(|m| at(tokens.line, m))?;
                            }
                        }
                        Kind::List { .. } => {
                            let n = parse_int(token)
                                .and_then(|n| usize::try_from(n).ok())
                                .ok_or_else(|| {
                                    at(
                                        tokens.line,
                                        format!(
                                            "expected the length of list '{}' of row {row} of \
                                             element '{}', found '{}'",
                                            property.name,
                                            element.name,
                                            shown(token)
                                        ),
                                    )
                                })?;
                            let store = role == Role::Faces(p);
                            for _ in 0..n {
                                let item =
                                    tokens.next().ok_or_else(|| self.truncated(element, row))?;
                                if store {
                                    let index = parse_int(item).ok_or_else(|| {
                                        at(
                                            tokens.line,
                                            format!(
                                                "expected a vertex index in face {row}, found '{}'",
                                                shown(item)
                                            ),
                                        )
                                    })?;
                                    face.push(self.face_index(row, index)?);
                                }
                            }
                        }
                    }
                }
                if let Role::Faces(_) = role {
                    self.push_face(row, &face, faces)?;
                }
            }
        }
        match tokens.next() {
            None => Ok(()),
            Some(token) => Err(at(
                tokens.line,
                format!(
                    "unexpected '{}' after the last element that the header declares",
                    shown(token)
                ),
            )),
        }
    }

    /// An ascii coordinate, parsed at its declared precision and stored as `f32`.
    fn ascii_coordinate(
        &self,
        token: &[u8],
        axis: usize,
        vertex: usize,
        frame: Option<usize>,
    ) -> Result<f32, String> {
        let name = AXES[axis];
        let value = match self.xyz[axis].1 {
            Coordinate::F32 => fast_float2::parse::<f32, _>(token).ok(),
            Coordinate::F64 => fast_float2::parse::<f64, _>(token).ok().map(|v| v as f32),
        };
        let Some(value) = value else {
            return Err(format!(
                "expected a number for the {name} coordinate of vertex {vertex}, found '{}'",
                shown(token)
            ));
        };
        if !value.is_finite() {
            let frame = frame.map_or_else(String::new, |t| format!("frame {t}, "));
            return Err(format!(
                "{frame}vertex {vertex} (0-based): the {name} coordinate '{}' is not finite in \
                 float32",
                shown(token)
            ));
        }
        Ok(value)
    }
}

/// White-space separated ascii values, counting lines.
struct Tokens<'a> {
    bytes: &'a [u8],
    pos: usize,
    /// The line of the last token returned.
    line: usize,
}

impl<'a> Tokens<'a> {
    fn next(&mut self) -> Option<&'a [u8]> {
        let bytes = self.bytes;
        let mut i = self.pos;
        while let Some(&b) = bytes.get(i) {
            if !b.is_ascii_whitespace() {
                break;
            }
            if b == b'\n' {
                self.line += 1;
            }
            i += 1;
        }
        if i == bytes.len() {
            self.pos = i;
            return None;
        }
        let start = i;
        while bytes.get(i).is_some_and(|b| !b.is_ascii_whitespace()) {
            i += 1;
        }
        self.pos = i;
        Some(&bytes[start..i])
    }
}
