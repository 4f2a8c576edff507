//! The safetensors layout of a model file, written and read tensor by tensor.
//!
//! The layout is safetensors' own: an 8-byte little-endian header length `n`, `n` bytes of
//! JSON (`__metadata__` first, then each tensor's `dtype`, `shape` and `data_offsets`, padded
//! with spaces to a multiple of 8 so that the data that follows stays aligned), then the
//! tensors' little-endian bytes back to back, in the order `safetensors::serialize` puts them
//! (dtype alignment descending, then name). The header is made by the safetensors crate's own
//! [`Metadata`] serializer, so a file is byte for byte what `safetensors::serialize` writes.
//!
//! Neither side holds the file in memory: [`Writer`] encodes each tensor in chunks of
//! [`CHUNK_BYTES`] straight into the output, and [`Reader`] reads the header, checks every
//! tensor's offsets against the file's length, then reads each tensor the model asks for
//! straight into its typed `Vec`, chunk by chunk. Loading a model needs the memory of one
//! model (plus a chunk), not two.

use std::borrow::Cow;
use std::collections::HashMap;
use std::io::{self, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use safetensors::Dtype;
use safetensors::tensor::{Metadata, TensorInfo};

use crate::{Error, Result};

/// Bytes encoded or decoded at a time.
pub(super) const CHUNK_BYTES: usize = 1 << 16;
/// Length of the header-length field.
const N_LEN: usize = 8;

/// One tensor's elements, borrowed from the model where it holds them as they are stored.
pub(super) enum Data<'a> {
    F64(Cow<'a, [f64]>),
    F32(Cow<'a, [f32]>),
    U32(Vec<u32>),
}

impl Data<'_> {
    fn dtype(&self) -> Dtype {
        match self {
            Self::F64(_) => Dtype::F64,
            Self::F32(_) => Dtype::F32,
            Self::U32(_) => Dtype::U32,
        }
    }

    fn byte_len(&self) -> usize {
        match self {
            Self::F64(v) => v.len() * 8,
            Self::F32(v) => v.len() * 4,
            Self::U32(v) => v.len() * 4,
        }
    }

    /// Writes the elements little-endian, [`CHUNK_BYTES`] at a time.
    fn write(&self, out: &mut dyn Write, buf: &mut Vec<u8>) -> io::Result<()> {
        match self {
            Self::F64(v) => write_le(out, buf, v, |x, b| b.extend(x.to_le_bytes())),
            Self::F32(v) => write_le(out, buf, v, |x, b| b.extend(x.to_le_bytes())),
            Self::U32(v) => write_le(out, buf, v, |x, b| b.extend(x.to_le_bytes())),
        }
    }
}

fn write_le<T: Copy>(
    out: &mut dyn Write,
    buf: &mut Vec<u8>,
    values: &[T],
    encode: impl Fn(T, &mut Vec<u8>),
) -> io::Result<()> {
    let per_chunk = CHUNK_BYTES / size_of::<T>();
    for chunk in values.chunks(per_chunk) {
        buf.clear();
        for &x in chunk {
            encode(x, buf);
        }
        out.write_all(buf)?;
    }
    Ok(())
}

/// A model file laid out: its header made, its tensors in file order, ready to be written.
pub(super) struct Writer<'a> {
    header: Vec<u8>,
    tensors: Vec<Data<'a>>,
    data_len: usize,
}

impl<'a> Writer<'a> {
    /// Lays out `tensors` (name, shape, data) with `metadata` as safetensors does.
    pub fn new(
        mut tensors: Vec<(String, Vec<usize>, Data<'a>)>,
        metadata: HashMap<String, String>,
    ) -> Result<Self> {
        tensors.sort_by(|(a, _, x), (b, _, y)| y.dtype().cmp(&x.dtype()).then(a.cmp(b)));
        let mut infos = Vec::with_capacity(tensors.len());
        let mut offset = 0;
        for (name, shape, data) in &tensors {
            let n = data.byte_len();
            infos.push((
                name.clone(),
                TensorInfo {
                    dtype: data.dtype(),
                    shape: shape.clone(),
                    data_offsets: (offset, offset + n),
                },
            ));
            offset += n;
        }
        let header = Metadata::new(Some(metadata), infos)
            .map_err(|e| Error::Numeric(format!("laying out the model file: {e}")))?;
        let mut json = serde_json::to_string(&header)
            .map_err(|e| Error::Numeric(format!("writing the model file's header: {e}")))?
            .into_bytes();
        json.resize(json.len().next_multiple_of(N_LEN), b' ');
        let mut bytes = (json.len() as u64).to_le_bytes().to_vec();
        bytes.extend(json);
        Ok(Self {
            header: bytes,
            tensors: tensors.into_iter().map(|(_, _, d)| d).collect(),
            data_len: offset,
        })
    }

    /// The file's length in bytes.
    pub fn len(&self) -> usize {
        self.header.len() + self.data_len
    }

    /// Writes the file: the header, then each tensor in chunks.
    pub fn write(&self, out: &mut dyn Write) -> io::Result<()> {
        out.write_all(&self.header)?;
        let mut buf = Vec::with_capacity(CHUNK_BYTES);
        for t in &self.tensors {
            t.write(out, &mut buf)?;
        }
        Ok(())
    }
}

/// A model file opened: its header read and its layout checked; tensors are read on request.
pub(super) struct Reader<'r, R> {
    source: &'r mut R,
    path: PathBuf,
    metadata: Metadata,
    /// Where the tensor data begins in the file.
    data_start: u64,
}

/// A little-endian element type of a tensor.
pub(super) trait Element: Sized {
    const DTYPE: Dtype;
    const SIZE: usize;
    fn from_le(bytes: &[u8]) -> Self;
}

macro_rules! element {
    ($t:ty, $dtype:ident) => {
        impl Element for $t {
            const DTYPE: Dtype = Dtype::$dtype;
            const SIZE: usize = size_of::<$t>();
            fn from_le(bytes: &[u8]) -> Self {
                let mut a = [0; size_of::<$t>()];
                a.copy_from_slice(bytes);
                <$t>::from_le_bytes(a)
            }
        }
    };
}
element!(f64, F64);
element!(f32, F32);
element!(u32, U32);

impl<'r, R: Read + Seek> Reader<'r, R> {
    /// Reads the header of the file `reader` holds (`path` names it in errors) and checks that
    /// the tensors it lists lie back to back and fill the file exactly.
    pub fn open(reader: &'r mut R, path: &Path) -> Result<Self> {
        let bad = |m: String| Error::format(path, m);
        let unreadable = |m: String| {
            bad(format!(
                "not a facegen model file (safetensors header unreadable: {m})"
            ))
        };
        let io = |e: io::Error| Error::io(path, e);
        let len = reader.seek(SeekFrom::End(0)).map_err(io)?;
        reader.seek(SeekFrom::Start(0)).map_err(io)?;
        if len < N_LEN as u64 {
            return Err(unreadable(format!(
                "the file has {len} bytes, fewer than the {N_LEN} of the header length"
            )));
        }
        let mut n = [0; N_LEN];
        reader.read_exact(&mut n).map_err(io)?;
        let n = u64::from_le_bytes(n);
        if n > len - N_LEN as u64 {
            return Err(unreadable(format!(
                "a header of {n} bytes, but the file has {len} bytes (truncated?)"
            )));
        }
        let mut header = vec![0; usize::try_from(n).map_err(|e| unreadable(e.to_string()))?];
        reader.read_exact(&mut header).map_err(io)?;
        let text = std::str::from_utf8(&header).map_err(|e| unreadable(e.to_string()))?;
        let metadata: Metadata =
            serde_json::from_str(text).map_err(|e| unreadable(e.to_string()))?;
        let data_start = N_LEN as u64 + n;
        let data_len = len - data_start;
        // Parsing checked that the tensors lie back to back from 0, each as long as its shape
        // says; they must fill the file exactly.
        let end = metadata.data_len() as u64;
        if end > data_len {
            let cut = metadata
                .offset_keys()
                .into_iter()
                .find(|name| {
                    metadata
                        .info(name)
                        .is_some_and(|i| i.data_offsets.1 as u64 > data_len)
                })
                .unwrap_or_default();
            return Err(bad(format!(
                "truncated: tensor '{cut}' ends at byte {} of the data, but the file holds {data_len} \
                 bytes after its header (the tensors need {end})",
                metadata.info(&cut).map_or(0, |i| i.data_offsets.1)
            )));
        }
        if end < data_len {
            return Err(bad(format!(
                "tensor data damaged: the header lists {end} bytes of tensors, but the file holds \
                 {data_len} after its header"
            )));
        }
        Ok(Self {
            source: reader,
            path: path.to_owned(),
            metadata,
            data_start,
        })
    }

    /// The header's `__metadata__` (empty where it has none).
    pub fn metadata(&self) -> HashMap<String, String> {
        self.metadata.metadata().clone().unwrap_or_default()
    }

    /// Reads tensor `name`, which must have `T`'s dtype and exactly `shape`.
    pub fn tensor<T: Element>(&mut self, name: &str, shape: &[usize]) -> Result<Vec<T>> {
        let bad = |m: String| Error::format(&self.path, m);
        let info = self
            .metadata
            .info(name)
            .ok_or_else(|| bad(format!("tensor '{name}' is missing")))?;
        if info.dtype != T::DTYPE {
            return Err(bad(format!(
                "tensor '{name}' has dtype {:?}, expected {:?}",
                info.dtype,
                T::DTYPE
            )));
        }
        if info.shape != shape {
            return Err(bad(format!(
                "tensor '{name}': expected shape {shape:?} (from the header), found {:?}",
                info.shape
            )));
        }
        let (start, end) = info.data_offsets;
        let count = (end - start) / T::SIZE;
        self.source
            .seek(SeekFrom::Start(self.data_start + start as u64))
            .map_err(|e| Error::io(&self.path, e))?;
        let mut out = Vec::with_capacity(count);
        let mut buf = vec![0; CHUNK_BYTES.min(end - start)];
        let per_chunk = CHUNK_BYTES / T::SIZE;
        while out.len() < count {
            let bytes = &mut buf[..(count - out.len()).min(per_chunk) * T::SIZE];
            self.source.read_exact(bytes).map_err(|e| {
                Error::format(&self.path, format!("tensor '{name}' cannot be read: {e}"))
            })?;
            out.extend(bytes.chunks_exact(T::SIZE).map(T::from_le));
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use safetensors::SafeTensors;
    use safetensors::tensor::TensorView;

    use super::*;

    fn le<T: Copy>(v: &[T], f: impl Fn(T) -> Vec<u8>) -> Vec<u8> {
        v.iter().flat_map(|&x| f(x)).collect()
    }

    #[test]
    fn the_writer_writes_what_safetensors_serialize_writes_and_the_reader_reads_it() {
        // Names out of order, all three dtypes, a tensor longer than a chunk, an empty one,
        // and a header whose length is not a multiple of 8 before padding.
        let big: Vec<f32> = (0..40_000).map(|i| i as f32 * 0.25 - 7.0).collect();
        let f64s = vec![1.5, -2.0, f64::MAX];
        let u32s = vec![7_u32, 0, u32::MAX];
        let tensors = || {
            vec![
                ("z.u".to_owned(), vec![3], Data::U32(u32s.clone())),
                (
                    "b.big".to_owned(),
                    vec![200, 200],
                    Data::F32(Cow::Borrowed(&big)),
                ),
                (
                    "a.f64".to_owned(),
                    vec![1, 3],
                    Data::F64(Cow::Borrowed(&f64s)),
                ),
                (
                    "e.empty".to_owned(),
                    vec![0],
                    Data::F32(Cow::Owned(Vec::new())),
                ),
            ]
        };
        let metadata = HashMap::from([
            ("format".to_owned(), "x".to_owned()),
            ("model".to_owned(), "{\"a\": 1}".to_owned()),
        ]);
        let writer = Writer::new(tensors(), metadata.clone()).unwrap();
        let mut ours = Vec::new();
        writer.write(&mut ours).unwrap();
        assert_eq!(ours.len(), writer.len());

        let data: Vec<(String, Dtype, Vec<usize>, Vec<u8>)> = vec![
            (
                "z.u".into(),
                Dtype::U32,
                vec![3],
                le(&u32s, |x| x.to_le_bytes().to_vec()),
            ),
            (
                "b.big".into(),
                Dtype::F32,
                vec![200, 200],
                le(&big, |x| x.to_le_bytes().to_vec()),
            ),
            (
                "a.f64".into(),
                Dtype::F64,
                vec![1, 3],
                le(&f64s, |x| x.to_le_bytes().to_vec()),
            ),
            ("e.empty".into(), Dtype::F32, vec![0], Vec::new()),
        ];
        let views = data
            .iter()
            .map(|(n, d, s, b)| (n.clone(), TensorView::new(*d, s.clone(), b).unwrap()));
        let theirs = safetensors::serialize(views, Some(metadata)).unwrap();
        assert_eq!(
            ours, theirs,
            "the bytes differ from safetensors::serialize's"
        );
        assert_eq!(u64::from_le_bytes(ours[..8].try_into().unwrap()) % 8, 0);
        let st = SafeTensors::deserialize(&ours).unwrap();
        assert_eq!(st.tensor("b.big").unwrap().data(), data[1].3.as_slice());

        let mut cursor = io::Cursor::new(&ours);
        let mut reader = Reader::open(&mut cursor, Path::new("t.st")).unwrap();
        assert_eq!(reader.metadata()["format"], "x");
        assert_eq!(reader.tensor::<f32>("b.big", &[200, 200]).unwrap(), big);
        assert_eq!(reader.tensor::<f64>("a.f64", &[1, 3]).unwrap(), f64s);
        assert_eq!(reader.tensor::<u32>("z.u", &[3]).unwrap(), u32s);
        assert!(reader.tensor::<f32>("e.empty", &[0]).unwrap().is_empty());
        for (result, want) in [
            (
                reader.tensor::<f64>("b.big", &[200, 200]).map(drop),
                "dtype F32, expected F64",
            ),
            (
                reader.tensor::<f32>("b.big", &[40_000]).map(drop),
                "expected shape [40000]",
            ),
            (
                reader.tensor::<f32>("nope", &[1]).map(drop),
                "'nope' is missing",
            ),
        ] {
            let e = result.unwrap_err().to_string();
            assert!(e.contains("t.st") && e.contains(want), "{e}");
        }
    }

    #[test]
    fn a_cut_or_padded_file_names_the_file_and_the_tensor() {
        let big: Vec<f32> = vec![1.0; 1000];
        let tensors = vec![
            ("a".to_owned(), vec![1000], Data::F32(Cow::Borrowed(&big))),
            ("b".to_owned(), vec![2], Data::U32(vec![1, 2])),
        ];
        let writer = Writer::new(tensors, HashMap::new()).unwrap();
        let mut bytes = Vec::new();
        writer.write(&mut bytes).unwrap();
        let open = |b: &[u8]| {
            let mut c = io::Cursor::new(b);
            Reader::open(&mut c, Path::new("cut.st"))
                .map(drop)
                .unwrap_err()
                .to_string()
        };
        let e = open(&bytes[..bytes.len() - 100]);
        assert!(
            e.contains("cut.st") && e.contains("truncated") && e.contains("tensor 'a'"),
            "{e}"
        );
        let e = open(&bytes[..bytes.len() - 4]);
        assert!(e.contains("truncated") && e.contains("tensor 'b'"), "{e}");
        let e = open(&bytes[..12]);
        assert!(
            e.contains("cut.st") && e.contains("header unreadable"),
            "{e}"
        );
        let e = open(&bytes[..3]);
        assert!(e.contains("fewer than the 8"), "{e}");
        let mut longer = bytes.clone();
        longer.extend([0; 8]);
        let e = open(&longer);
        assert!(
            e.contains("cut.st") && e.contains("after its header"),
            "{e}"
        );
    }
}
