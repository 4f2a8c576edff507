//! glTF accessors decoded by hand: every component of an accessor (normalized integers as the
//! spec defines them, sparse substitution applied), with each byte range checked against its
//! buffer view and buffer, so a damaged file is an error, never a panic or an absurd allocation.

use gltf::accessor::{DataType, Dimensions};

/// A `VEC3` accessor of positions or displacements; `what` names it in messages. Float, or,
/// with `quantized` (the file uses `KHR_mesh_quantization`), also 8- and 16-bit integers,
/// normalized or not, as that extension allows.
pub(super) fn read_vec3(
    accessor: &gltf::Accessor,
    buffers: &[&[u8]],
    what: &str,
    quantized: bool,
) -> Result<Vec<f32>, String> {
    let ty = accessor.data_type();
    let allowed = ty == DataType::F32
        || (quantized
            && matches!(
                ty,
                DataType::I8 | DataType::U8 | DataType::I16 | DataType::U16
            ));
    if !matches!(accessor.dimensions(), Dimensions::Vec3) || !allowed {
        let expected = if quantized {
            "float, byte or short VEC3 (KHR_mesh_quantization)"
        } else {
            "float VEC3 (integers need KHR_mesh_quantization)"
        };
        return Err(format!(
            "{what}: expected {expected}, found {:?} {:?}",
            accessor.data_type(),
            accessor.dimensions()
        ));
    }
    let values = read_components(accessor, buffers).map_err(|e| format!("{what}: {e}"))?;
    Ok(values.into_iter().map(|v| v as f32).collect())
}

/// The most components one accessor may hold (1 GiB as f64): a guard against absurd counts.
const MAX_COMPONENTS: usize = 1 << 27;

/// Every component of an accessor (count x dimensions, decoded, sparse substitution applied),
/// with each byte range checked against its buffer view.
pub(super) fn read_components(
    accessor: &gltf::Accessor,
    buffers: &[&[u8]],
) -> Result<Vec<f64>, String> {
    let dims = accessor.dimensions().multiplicity();
    let ty = accessor.data_type();
    let size = ty.size();
    let count = accessor.count();
    let normalized = accessor.normalized();
    let decode = |b: &[u8]| -> f64 {
        let raw = match ty {
            DataType::I8 => f64::from(i8::from_le_bytes([b[0]])),
            DataType::U8 => f64::from(b[0]),
            DataType::I16 => f64::from(i16::from_le_bytes([b[0], b[1]])),
            DataType::U16 => f64::from(u16::from_le_bytes([b[0], b[1]])),
            DataType::U32 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            DataType::F32 => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        };
        // Normalized integers as the glTF spec defines them.
        match (normalized, ty) {
            (true, DataType::I8) => (raw / 127.0).max(-1.0),
            (true, DataType::U8) => raw / 255.0,
            (true, DataType::I16) => (raw / 32767.0).max(-1.0),
            (true, DataType::U16) => raw / 65535.0,
            _ => raw,
        }
    };
    if matches!(
        accessor.dimensions(),
        Dimensions::Mat2 | Dimensions::Mat3 | Dimensions::Mat4
    ) {
        return Err("matrix accessors are not read".into());
    }
    // Signed integers that are not normalized: KHR_mesh_quantization positions (the callers
    // check which types each use allows).
    let element = size * dims;
    let total = count.checked_mul(dims).filter(|&n| n <= MAX_COMPONENTS).ok_or_else(|| {
        format!("{count} elements of {dims} components: more than facegen reads ({MAX_COMPONENTS} components)")
    })?;
    let view = accessor.view();
    let view_data = view.as_ref().map(|v| view_bytes(v, buffers)).transpose()?;
    let stride = view
        .as_ref()
        .and_then(gltf::buffer::View::stride)
        .unwrap_or(element);
    if let Some(data) = view_data {
        // Checked before allocating: the elements must fit in the view.
        let needed = count.checked_sub(1).map(|n| {
            n.checked_mul(stride)
                .and_then(|b| b.checked_add(accessor.offset()))
                .and_then(|b| b.checked_add(element))
        });
        if let Some(needed) = needed
            && needed.is_none_or(|n| n > data.len())
        {
            return Err(format!(
                "{count} elements do not fit in its buffer view ({} bytes)",
                data.len()
            ));
        }
    }
    if view_data.is_none() {
        // No buffer view (zeros, perhaps replaced by sparse values): the file's buffers must
        // still be able to hold the elements, or a few bytes of JSON could ask for gigabytes.
        let held: usize = buffers.iter().map(|b| b.len()).sum();
        if count.checked_mul(element).is_none_or(|n| n > held) {
            return Err(format!(
                "{count} elements of {element} bytes without a buffer view: more than the \
                 file's buffers hold ({held} bytes)"
            ));
        }
    }
    crate::memory::check(
        &format!("{count} elements of {dims} components (as f64)"),
        &[total],
        size_of::<f64>(),
    )?;
    let mut out = vec![0.0_f64; total];
    if let Some(data) = view_data {
        for i in 0..count {
            let start = i
                .checked_mul(stride)
                .and_then(|s| s.checked_add(accessor.offset()))
                .ok_or("offset overflow")?;
            let bytes = start
                .checked_add(element)
                .and_then(|end| data.get(start..end))
                .ok_or_else(|| {
                    format!(
                        "element {i} lies beyond its buffer view ({} bytes)",
                        data.len()
                    )
                })?;
            for (c, o) in out[i * dims..(i + 1) * dims].iter_mut().enumerate() {
                *o = decode(&bytes[c * size..(c + 1) * size]);
            }
        }
    }
    if let Some(sparse) = accessor.sparse() {
        apply_sparse(&sparse, buffers, (dims, size), &decode, &mut out)?;
    }
    Ok(out)
}

/// Replaces the elements a sparse accessor lists; `out` holds `count x dims` components of
/// `size` bytes each.
fn apply_sparse(
    sparse: &gltf::accessor::sparse::Sparse,
    buffers: &[&[u8]],
    (dims, size): (usize, usize),
    decode: &dyn Fn(&[u8]) -> f64,
    out: &mut [f64],
) -> Result<(), String> {
    let count = out.len() / dims;
    let element = dims * size;
    let indices = sparse.indices();
    let index_size = indices.index_type().size();
    let index_data = view_bytes(&indices.view(), buffers)?;
    let value_data = view_bytes(&sparse.values().view(), buffers)?;
    let beyond = |what: &str| format!("sparse {what} lie beyond their buffer view");
    for j in 0..sparse.count() {
        let b =
            slice(index_data, indices.offset(), j, index_size).ok_or_else(|| beyond("indices"))?;
        let index = match index_size {
            1 => usize::from(b[0]),
            2 => usize::from(u16::from_le_bytes([b[0], b[1]])),
            _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize,
        };
        if index >= count {
            return Err(format!(
                "sparse index {index} beyond the accessor's {count} elements"
            ));
        }
        let bytes = slice(value_data, sparse.values().offset(), j, element)
            .ok_or_else(|| beyond("values"))?;
        for (c, o) in out[index * dims..(index + 1) * dims].iter_mut().enumerate() {
            *o = decode(&bytes[c * size..(c + 1) * size]);
        }
    }
    Ok(())
}

/// The `size` bytes at `start + j * size` in `data`, where they lie within it.
fn slice(data: &[u8], start: usize, j: usize, size: usize) -> Option<&[u8]> {
    let at = j.checked_mul(size)?.checked_add(start)?;
    data.get(at..at.checked_add(size)?)
}

fn view_bytes<'a>(view: &gltf::buffer::View, buffers: &[&'a [u8]]) -> Result<&'a [u8], String> {
    let buffer = buffers
        .get(view.buffer().index())
        .ok_or("a buffer view refers to a missing buffer")?;
    let end = view
        .offset()
        .checked_add(view.length())
        .ok_or("buffer view overflow")?;
    buffer.get(view.offset()..end).ok_or_else(|| {
        format!(
            "buffer view {} (bytes {}..{end}) lies beyond its buffer ({} bytes)",
            view.index(),
            view.offset(),
            buffer.len()
        )
    })
}
