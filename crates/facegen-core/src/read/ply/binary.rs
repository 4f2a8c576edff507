//! Binary PLY data: fixed-size rows as blocks, rows with lists one by one.

use crate::error::{Error, Result};
use crate::read::format::FaceSink;

use super::header::{Coordinate, Element, Kind, Ply, Role, Scalar, least_bytes};

impl Ply<'_> {
    pub(super) fn read_binary(
        &self,
        big_endian: bool,
        frame: Option<usize>,
        out: &mut [f32],
        faces: &mut FaceSink<'_>,
        role: impl Fn(usize) -> Role,
    ) -> Result<()> {
        let mut face = Vec::new();
        let mut at = Cursor {
            bytes: self.bytes,
            pos: self.data_start,
        };
        for (e, element) in self.elements.iter().enumerate() {
            match role(e) {
                Role::Vertex => self.binary_vertices(&mut at, big_endian, frame, out)?,
                Role::Faces(_)
                    if faces.store.is_none()
                        && self.hash_faces(&mut at, element, big_endian, faces)? => {}
                Role::Faces(list) => {
                    for row in 0..element.count {
                        face.clear();
                        self.binary_row(&mut at, element, row, big_endian, |p, value| {
                            if let (true, Value::List(item, items)) = (p == list, value) {
                                face.reserve(items.len() / item.size());
                                for b in items.chunks_exact(item.size()) {
                                    let index = item.decode(b, big_endian) as i64;
                                    face.push(self.face_index(row, index)?);
                                }
                            }
                            Ok(())
                        })?;
                        self.push_face(row, &face, faces)?;
                    }
                }
                Role::Skip => self.skip_binary(&mut at, element, big_endian)?,
            }
        }
        self.check_end(at.pos)
    }

    /// Hashes the face block of a later frame without storing it, in one tight loop over the
    /// rows, where the rows are the common `list uchar int|uint` among scalars; returns false
    /// (nothing read) for any other layout, which the row-by-row walk handles. The indices are
    /// not checked here: faces that hash like the topology's are its faces, and any other
    /// block is refused by the caller as another mesh.
    fn hash_faces(
        &self,
        at: &mut Cursor<'_>,
        element: &Element,
        big_endian: bool,
        faces: &mut FaceSink<'_>,
    ) -> Result<bool> {
        let Some(list) = OneList::of(element) else {
            return Ok(false);
        };
        if list.count != Scalar::U8 || list.item_size != 4 {
            return Ok(false);
        }
        let bytes = self.bytes;
        let mut pos = at.pos;
        for row in 0..element.count {
            let at_count = pos + list.before;
            let n = usize::from(
                *bytes
                    .get(at_count)
                    .ok_or_else(|| self.truncated(element, row))?,
            );
            let items = bytes
                .get(at_count + 1..at_count + 1 + 4 * n)
                .ok_or_else(|| self.truncated(element, row))?;
            let (indices, _) = items.as_chunks::<4>();
            faces.hash.push_indices(
                n,
                indices.iter().map(|b| {
                    if big_endian {
                        u32::from_be_bytes(*b)
                    } else {
                        u32::from_le_bytes(*b)
                    }
                }),
            );
            pos = at_count + 1 + 4 * n + list.after;
            if pos > bytes.len() {
                return Err(self.truncated(element, row));
            }
        }
        at.pos = pos;
        Ok(true)
    }

    fn skip_binary(&self, at: &mut Cursor<'_>, element: &Element, big_endian: bool) -> Result<()> {
        if let Some(size) = element.row_size() {
            let start = at.pos;
            return at
                .take(element.count.saturating_mul(size))
                .map(drop)
                .ok_or_else(|| self.truncated(element, (self.bytes.len() - start) / size.max(1)));
        }
        if let Some(list) = OneList::of(element) {
            return self.skip_one_list(at, element, list, big_endian);
        }
        for row in 0..element.count {
            self.binary_row(at, element, row, big_endian, |_, _| Ok(()))?;
        }
        Ok(())
    }

    /// Skips the rows of an element with one list among scalars (a face block: `list uchar int
    /// vertex_indices`, perhaps with flags): a tight loop that reads only the list lengths.
    fn skip_one_list(
        &self,
        at: &mut Cursor<'_>,
        element: &Element,
        list: OneList<'_>,
        big_endian: bool,
    ) -> Result<()> {
        let bytes = self.bytes;
        let count_size = list.count.size();
        let mut pos = at.pos;
        // Meshes of one face arity (all triangles, all quads): every row has the first row's
        // length, which independent loads confirm far faster than walking row after row.
        if list.count == Scalar::U8
            && let Some(&n) = bytes.get(pos + list.before)
        {
            let row = list.before + 1 + usize::from(n) * list.item_size + list.after;
            let uniform = element
                .count
                .checked_mul(row)
                .and_then(|len| pos.checked_add(len))
                .filter(|&end| end <= bytes.len())
                .filter(|_| (0..element.count).all(|r| bytes[pos + r * row + list.before] == n));
            if let Some(end) = uniform {
                at.pos = end;
                return Ok(());
            }
        }
        for row in 0..element.count {
            let at_count = pos + list.before;
            let n = match (list.count, bytes.get(at_count)) {
                (Scalar::U8, Some(&n)) => usize::from(n),
                (_, Some(_)) if at_count + count_size <= bytes.len() => {
                    let n = list.count.decode(&bytes[at_count..], big_endian);
                    if n < 0.0 {
                        return Err(self.negative_length_of(element, list.name, row, n));
                    }
                    n as usize
                }
                _ => return Err(self.truncated(element, row)),
            };
            pos = n
                .checked_mul(list.item_size)
                .and_then(|items| (at_count + count_size + list.after).checked_add(items))
                .filter(|&end| end <= bytes.len())
                .ok_or_else(|| self.truncated(element, row))?;
        }
        at.pos = pos;
        Ok(())
    }

    fn negative_length_of(&self, element: &Element, list: &str, row: usize, n: f64) -> Error {
        Error::format(
            self.path,
            format!(
                "row {row} (0-based) of element '{}': list '{list}' has length {n}",
                element.name
            ),
        )
    }

    /// Walks one row of `element`, handing each property's bytes to `visit`.
    fn binary_row<'b>(
        &self,
        at: &mut Cursor<'b>,
        element: &Element,
        row: usize,
        big_endian: bool,
        mut visit: impl FnMut(usize, Value<'b>) -> Result<()>,
    ) -> Result<()> {
        for (p, property) in element.properties.iter().enumerate() {
            let value = match property.kind {
                Kind::Scalar(s) => Value::Scalar(
                    at.take(s.size())
                        .ok_or_else(|| self.truncated(element, row))?,
                ),
                Kind::List { count, item } => {
                    let n = at
                        .take(count.size())
                        .ok_or_else(|| self.truncated(element, row))?;
                    let n = count.decode(n, big_endian);
                    if n < 0.0 {
                        return Err(self.negative_length_of(element, &property.name, row, n));
                    }
                    let items = at
                        .take((n as usize).saturating_mul(item.size()))
                        .ok_or_else(|| self.truncated(element, row))?;
                    Value::List(item, items)
                }
            };
            visit(p, value)?;
        }
        Ok(())
    }

    /// Converts the vertex block into `out`.
    fn binary_vertices(
        &self,
        at: &mut Cursor<'_>,
        big_endian: bool,
        frame: Option<usize>,
        out: &mut [f32],
    ) -> Result<()> {
        let element = &self.elements[self.vertex];
        let Some(stride) = element.row_size() else {
            // Rows with lists: one at a time.
            for row in 0..element.count {
                self.binary_row(at, element, row, big_endian, |p, value| {
                    if let (Some(axis), Value::Scalar(b)) = (self.axis_of(p), value) {
                        let wide = self.xyz[axis].1.scalar().decode(b, big_endian);
                        let narrow = wide as f32;
                        if !narrow.is_finite() {
                            return Err(self.non_finite(frame, row, axis, wide));
                        }
                        out[3 * row + axis] = narrow;
                    }
                    Ok(())
                })?;
            }
            return Ok(());
        };
        let start = at.pos;
        let block = at
            .take(element.count * stride)
            .ok_or_else(|| self.truncated(element, (self.bytes.len() - start) / stride))?;
        let offsets = self
            .xyz
            .map(|(p, coordinate)| (least_bytes(&element.properties[..p]), coordinate));
        let size = |c: Coordinate| c.scalar().size();
        let packed = offsets[0].0 == 0
            && offsets.iter().all(|o| o.1 == offsets[0].1)
            && offsets[1].0 == size(offsets[0].1)
            && offsets[2].0 == 2 * size(offsets[0].1)
            && stride == 3 * size(offsets[0].1);
        if packed {
            // Rows of `x y z` alone: one pass over the block.
            match (offsets[0].1, big_endian) {
                (Coordinate::F32, false) => fill_packed(block, out, f32::from_le_bytes),
                (Coordinate::F32, true) => fill_packed(block, out, f32::from_be_bytes),
                (Coordinate::F64, false) => {
                    fill_packed(block, out, |b| f64::from_le_bytes(b) as f32);
                }
                (Coordinate::F64, true) => {
                    fill_packed(block, out, |b| f64::from_be_bytes(b) as f32);
                }
            }
        } else {
            for (axis, &(offset, coordinate)) in offsets.iter().enumerate() {
                let rows = Rows {
                    block,
                    stride,
                    offset,
                    axis,
                };
                match (coordinate, big_endian) {
                    (Coordinate::F32, false) => rows.fill(out, f32::from_le_bytes),
                    (Coordinate::F32, true) => rows.fill(out, f32::from_be_bytes),
                    (Coordinate::F64, false) => rows.fill(out, |b| f64::from_le_bytes(b) as f32),
                    (Coordinate::F64, true) => rows.fill(out, |b| f64::from_be_bytes(b) as f32),
                }
            }
        }
        // One vectorised pass; the slow search runs only when something is wrong.
        if !out.iter().fold(true, |ok, v| ok & v.is_finite()) {
            let i = out.iter().position(|v| !v.is_finite()).unwrap_or_default();
            let (vertex, axis) = (i / 3, i % 3);
            let (offset, coordinate) = offsets[axis];
            let wide = coordinate
                .scalar()
                .decode(&block[vertex * stride + offset..], big_endian);
            return Err(self.non_finite(frame, vertex, axis, wide));
        }
        Ok(())
    }
}

/// The shape of a row with exactly one list: `before` bytes of scalars, the list's length and
/// items, `after` bytes of scalars.
#[derive(Clone, Copy)]
struct OneList<'e> {
    name: &'e str,
    before: usize,
    count: Scalar,
    item_size: usize,
    after: usize,
}

impl<'e> OneList<'e> {
    fn of(element: &'e Element) -> Option<Self> {
        let mut lists = element
            .properties
            .iter()
            .enumerate()
            .filter(|(_, p)| matches!(p.kind, Kind::List { .. }));
        let (i, property) = lists.next()?;
        if lists.next().is_some() {
            return None;
        }
        let Kind::List { count, item } = property.kind else {
            return None;
        };
        Some(Self {
            name: &property.name,
            before: least_bytes(&element.properties[..i]),
            count,
            item_size: item.size(),
            after: least_bytes(&element.properties[i + 1..]),
        })
    }
}

/// The bytes of one property of a binary row.
#[derive(Clone, Copy)]
enum Value<'b> {
    Scalar(&'b [u8]),
    /// The item type and the items' bytes.
    List(Scalar, &'b [u8]),
}

/// A read position in binary data.
struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Cursor<'a> {
    /// The next `n` bytes; `None` (and the position unchanged) when the data ends first.
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let end = self.pos.checked_add(n)?;
        let taken = self.bytes.get(self.pos..end)?;
        self.pos = end;
        Some(taken)
    }
}

/// Rows of `x y z` alone: every value in order.
fn fill_packed<const N: usize>(block: &[u8], out: &mut [f32], decode: impl Fn([u8; N]) -> f32) {
    let (values, _) = block.as_chunks::<N>();
    for (dest, bytes) in out.iter_mut().zip(values) {
        *dest = decode(*bytes);
    }
}

/// One coordinate of every row of a block of fixed-size rows.
struct Rows<'a> {
    block: &'a [u8],
    stride: usize,
    offset: usize,
    axis: usize,
}

impl Rows<'_> {
    fn fill<const N: usize>(&self, out: &mut [f32], decode: impl Fn([u8; N]) -> f32) {
        for (row, dest) in self
            .block
            .chunks_exact(self.stride)
            .zip(out.chunks_exact_mut(3))
        {
            if let Some(bytes) = row[self.offset..].first_chunk::<N>() {
                dest[self.axis] = decode(*bytes);
            }
        }
    }
}
