//! The PLY header: element and property declarations, parsed and checked, with the vertex and
//! face properties facegen reads found by name.

use std::path::Path;

use crate::error::{Error, Result};

use super::shown;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Encoding {
    Ascii,
    Binary { big_endian: bool },
}

/// A PLY scalar type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    /// Both spellings of PLY 1.0 (`uchar` and `uint8`).
    pub(super) fn parse(name: &str) -> Option<Self> {
        Some(match name {
            "char" | "int8" => Self::I8,
            "uchar" | "uint8" => Self::U8,
            "short" | "int16" => Self::I16,
            "ushort" | "uint16" => Self::U16,
            "int" | "int32" => Self::I32,
            "uint" | "uint32" => Self::U32,
            "float" | "float32" => Self::F32,
            "double" | "float64" => Self::F64,
            _ => return None,
        })
    }

    pub(super) const fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }

    /// The PLY 1.0 name.
    pub(super) const fn name(self) -> &'static str {
        match self {
            Self::I8 => "char",
            Self::U8 => "uchar",
            Self::I16 => "short",
            Self::U16 => "ushort",
            Self::I32 => "int",
            Self::U32 => "uint",
            Self::F32 => "float",
            Self::F64 => "double",
        }
    }

    pub(super) const fn is_integer(self) -> bool {
        !matches!(self, Self::F32 | Self::F64)
    }

    /// The binary value at the start of `b` (which holds at least [`size`](Self::size) bytes);
    /// every PLY type is exact in `f64`.
    pub(super) fn decode(self, b: &[u8], big_endian: bool) -> f64 {
        macro_rules! number {
            ($t:ty, $n:literal) => {{
                let bytes: [u8; $n] = b[..$n].try_into().expect("the caller checked the length");
                f64::from(if big_endian {
                    <$t>::from_be_bytes(bytes)
                } else {
                    <$t>::from_le_bytes(bytes)
                })
            }};
        }
        match self {
            Self::I8 => number!(i8, 1),
            Self::U8 => number!(u8, 1),
            Self::I16 => number!(i16, 2),
            Self::U16 => number!(u16, 2),
            Self::I32 => number!(i32, 4),
            Self::U32 => number!(u32, 4),
            Self::F32 => number!(f32, 4),
            Self::F64 => number!(f64, 8),
        }
    }
}

/// The type of a coordinate property.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Coordinate {
    F32,
    F64,
}

#[derive(Clone, Copy, Debug)]
pub(super) enum Kind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Debug)]
pub(super) struct Property {
    pub(super) name: String,
    pub(super) kind: Kind,
}

#[derive(Debug)]
pub(super) struct Element {
    pub(super) name: String,
    pub(super) count: usize,
    pub(super) properties: Vec<Property>,
}

impl Element {
    /// The size of a binary row when every property is a scalar.
    pub(super) fn row_size(&self) -> Option<usize> {
        self.properties
            .iter()
            .all(|p| matches!(p.kind, Kind::Scalar(_)))
            .then(|| least_bytes(&self.properties))
    }

    /// The fewest bytes a row can take: a binary list may be empty, an ascii value is at least
    /// one character and a separator.
    pub(super) fn min_row_bytes(&self, encoding: Encoding) -> usize {
        match encoding {
            Encoding::Ascii => 2 * self.properties.len(),
            Encoding::Binary { .. } => least_bytes(&self.properties),
        }
    }

    pub(super) fn property(&self, name: &str) -> Option<usize> {
        self.properties.iter().position(|p| p.name == name)
    }
}

impl Coordinate {
    pub(super) const fn scalar(self) -> Scalar {
        match self {
            Self::F32 => Scalar::F32,
            Self::F64 => Scalar::F64,
        }
    }
}

/// The fewest bytes `properties` take in a binary row: each scalar's size, and a list's length
/// field (its items may be none). For properties without lists, their exact size.
pub(super) fn least_bytes(properties: &[Property]) -> usize {
    properties
        .iter()
        .map(|p| match p.kind {
            Kind::Scalar(s) | Kind::List { count: s, .. } => s.size(),
        })
        .sum()
}

/// How a property type is named in messages.
pub(super) fn kind_name(kind: Kind) -> String {
    match kind {
        Kind::Scalar(s) => format!("of type {}", s.name()),
        Kind::List { item, .. } => format!("a list of {}", item.name()),
    }
}

/// A parsed header over the file's bytes.
#[derive(Debug)]
pub(super) struct Ply<'a> {
    pub(super) path: &'a Path,
    pub(super) bytes: &'a [u8],
    pub(super) encoding: Encoding,
    pub(super) elements: Vec<Element>,
    /// Where the data begins, and the line it begins on (for ascii messages).
    pub(super) data_start: usize,
    pub(super) data_line: usize,
    /// The `vertex` element, and its `x`, `y`, `z` properties with their types.
    pub(super) vertex: usize,
    pub(super) xyz: [(usize, Coordinate); 3],
    /// The `face` element and its index list, where there is one.
    pub(super) face: Option<(usize, usize)>,
}

/// The element being parsed and its roles.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Role {
    Vertex,
    /// The faces, to be decoded (stored or hashed); the index list property.
    Faces(usize),
    Skip,
}

pub(super) const AXES: [&str; 3] = ["x", "y", "z"];

impl<'a> Ply<'a> {
    /// Parses and checks the header of `bytes`, and checks that the file is long enough for the
    /// elements it declares.
    #[allow(clippy::too_many_lines)] // one pass over the header lines
    pub(super) fn parse(bytes: &'a [u8], path: &'a Path) -> Result<Self> {
        let bad = |line: usize, message: String| {
            Error::format(path, format!("header line {line}: {message}"))
        };
        if !(bytes.starts_with(b"ply\n") || bytes.starts_with(b"ply\r\n")) {
            let begins = bytes.split(|&b| b == b'\n').next().unwrap_or_default();
            return Err(Error::format(
                path,
                format!(
                    "not a PLY file: its first line should be 'ply', found '{}'",
                    shown(begins)
                ),
            ));
        }
        let mut encoding = None;
        let mut elements: Vec<Element> = Vec::new();
        let mut pos = 0;
        let mut line_no = 0;
        loop {
            let Some(len) = bytes[pos..].iter().position(|&b| b == b'\n') else {
                return Err(Error::format(
                    path,
                    format!("the header has no end_header line (it ends after line {line_no})"),
                ));
            };
            let raw = &bytes[pos..pos + len];
            pos += len + 1;
            line_no += 1;
            if line_no == 1 {
                continue;
            }
            let line = String::from_utf8_lossy(raw);
            let words: Vec<&str> = line.split_ascii_whitespace().collect();
            match words.as_slice() {
                [] | ["comment" | "obj_info", ..] => {}
                ["end_header"] => break,
                ["format", format, version] => {
                    if encoding.is_some() {
                        return Err(bad(line_no, "a second format line".to_owned()));
                    }
                    encoding = Some(match *format {
                        "ascii" => Encoding::Ascii,
                        "binary_little_endian" => Encoding::Binary { big_endian: false },
                        "binary_big_endian" => Encoding::Binary { big_endian: true },
                        other => {
                            return Err(bad(
                                line_no,
                                format!(
                                    "unsupported PLY format '{other}' (facegen reads ascii, \
                                     binary_little_endian and binary_big_endian)"
                                ),
                            ));
                        }
                    });
                    if *version != "1.0" {
                        return Err(bad(
                            line_no,
                            format!("unsupported PLY version '{version}' (facegen reads 1.0)"),
                        ));
                    }
                }
                ["element", name, count] => {
                    let count: usize = count.parse().map_err(|_| {
                        bad(
                            line_no,
                            format!("expected the row count of element '{name}', found '{count}'"),
                        )
                    })?;
                    if elements.iter().any(|e| e.name == *name) {
                        return Err(bad(line_no, format!("a second element '{name}'")));
                    }
                    elements.push(Element {
                        name: (*name).to_owned(),
                        count,
                        properties: Vec::new(),
                    });
                }
                ["property", rest @ ..] => {
                    let Some(element) = elements.last_mut() else {
                        return Err(bad(line_no, "a property before any element".to_owned()));
                    };
                    let type_of = |name: &str| {
                        Scalar::parse(name).ok_or_else(|| {
                            bad(
                                line_no,
                                format!(
                                    "unknown property type '{name}' (PLY types: char uchar short \
                                     ushort int uint float double, or int8 uint8 int16 uint16 \
                                     int32 uint32 float32 float64)"
                                ),
                            )
                        })
                    };
                    let (name, kind) = match rest {
                        ["list", count, item, name] => {
                            let count = type_of(count)?;
                            if !count.is_integer() {
                                return Err(bad(
                                    line_no,
                                    format!("the length of list '{name}' must be an integer type"),
                                ));
                            }
                            (
                                *name,
                                Kind::List {
                                    count,
                                    item: type_of(item)?,
                                },
                            )
                        }
                        [scalar, name] if *scalar != "list" => {
                            (*name, Kind::Scalar(type_of(scalar)?))
                        }
                        _ => {
                            return Err(bad(
                                line_no,
                                format!(
                                    "expected 'property TYPE NAME' or 'property list COUNT_TYPE \
                                     ITEM_TYPE NAME', found '{}'",
                                    line.trim()
                                ),
                            ));
                        }
                    };
                    if element.property(name).is_some() {
                        return Err(bad(
                            line_no,
                            format!("a second property '{name}' in element '{}'", element.name),
                        ));
                    }
                    element.properties.push(Property {
                        name: name.to_owned(),
                        kind,
                    });
                }
                _ => {
                    return Err(bad(
                        line_no,
                        format!(
                            "unexpected header line '{}' (expected format, element, property, \
                             comment, obj_info or end_header)",
                            shown(line.trim().as_bytes())
                        ),
                    ));
                }
            }
        }
        let Some(encoding) = encoding else {
            return Err(Error::format(path, "the header has no format line"));
        };

        let vertex = elements
            .iter()
            .position(|e| e.name == "vertex")
            .ok_or_else(|| Error::format(path, "the header declares no vertex element"))?;
        let element = &elements[vertex];
        let mut xyz = [(0, Coordinate::F32); 3];
        for (slot, axis) in xyz.iter_mut().zip(AXES) {
            let p = element.property(axis).ok_or_else(|| {
                let found: Vec<&str> = element.properties.iter().map(|p| p.name.as_str()).collect();
                Error::format(
                    path,
                    format!(
                        "the vertex element has no '{axis}' property (it has: {})",
                        found.join(" ")
                    ),
                )
            })?;
            let coordinate = match element.properties[p].kind {
                Kind::Scalar(Scalar::F32) => Coordinate::F32,
                Kind::Scalar(Scalar::F64) => Coordinate::F64,
                other => {
                    return Err(Error::format(
                        path,
                        format!(
                            "vertex property '{axis}' is {}, expected float or double",
                            kind_name(other)
                        ),
                    ));
                }
            };
            *slot = (p, coordinate);
        }

        let face = match elements.iter().position(|e| e.name == "face") {
            None => None,
            Some(f) => {
                let element = &elements[f];
                let p = element
                    .property("vertex_indices")
                    .or_else(|| element.property("vertex_index"))
                    .ok_or_else(|| {
                        Error::format(
                            path,
                            "the face element has no vertex_indices or vertex_index list",
                        )
                    })?;
                match element.properties[p].kind {
                    Kind::List { item, .. } if item.is_integer() => Some((f, p)),
                    other => {
                        return Err(Error::format(
                            path,
                            format!(
                                "face property '{}' is {}, expected a list of integers",
                                element.properties[p].name,
                                kind_name(other)
                            ),
                        ));
                    }
                }
            }
        };

        let ply = Self {
            path,
            bytes,
            encoding,
            elements,
            data_start: pos,
            data_line: line_no + 1,
            vertex,
            xyz,
            face,
        };
        ply.check_min_size()?;
        Ok(ply)
    }

    /// Which coordinate vertex property `p` is.
    pub(super) fn axis_of(&self, p: usize) -> Option<usize> {
        self.xyz.iter().position(|&(q, _)| q == p)
    }

    pub(super) fn vertex_count(&self) -> usize {
        self.elements[self.vertex].count
    }

    /// A file shorter than its elements' smallest possible size is truncated; this also bounds
    /// every allocation that the header's counts ask for.
    pub(super) fn check_min_size(&self) -> Result<()> {
        let data = self.bytes.len() - self.data_start;
        let mut need = 0_usize;
        for element in &self.elements {
            need = element
                .count
                .checked_mul(element.min_row_bytes(self.encoding))
                .and_then(|n| n.checked_add(need))
                .unwrap_or(usize::MAX);
        }
        // The last ascii value needs no separator after it.
        let need = match self.encoding {
            Encoding::Ascii => need.saturating_sub(1),
            Encoding::Binary { .. } => need,
        };
        if need > data {
            return Err(Error::format(
                self.path,
                format!(
                    "truncated: the header declares {}, which need at least {need} bytes of data, \
                     but the file holds {data} after its header",
                    self.elements
                        .iter()
                        .map(|e| format!("{} {}", e.count, e.name))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        }
        Ok(())
    }
}
