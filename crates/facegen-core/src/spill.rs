//! The coefficient tensor, in memory or, past the memory budget, in a file.
//!
//! Training gathers every cell's motion coefficients (`cells x K x 3V` floats: 10.4 GB at
//! FaMoS size on the ICT rig) into one buffer that the motion decomposition reads. Where that
//! buffer would take more than half of the memory budget ([`MemoryBudget`]), it is written,
//! person by person, to a temporary file in the spill folder instead. The decomposition then
//! reads it back in blocks of cells of an eighth of the budget each, two blocks at a time: the
//! cells' Gram block pair by block pair, then the basis `F = M V Σ⁻¹` block by block
//! (`decompose::hosvd_in_place`). The file has no name in the folder (`O_TMPFILE` where the
//! system has it, else it is unlinked as soon as it is made), so nothing is left behind, not
//! even when training is killed.
//!
//! Why explicit reads and not a memory map: the Gram reads every cell's next panel of columns
//! at once, which through a map is one page fault per cell and term, with readahead that fills
//! the page cache with pages needed only much later. Under a real memory limit (a 1.5 GB
//! control group, the 12-person FaMoS subset) that thrashed: a minute's work had not finished
//! after five. Blocks are long sequential reads.
//!
//! What stays in memory beside the blocks: the basis `F` (about `r3 / cells` of the tensor),
//! the cells' Gram and the takes being fitted.

use std::fs::File;
use std::io::{BufWriter, Read, Seek, SeekFrom, Write};
use std::ops::Range;
use std::path::{Path, PathBuf};

use crate::{Error, Result};

/// How much memory training may use, and where what does not fit goes.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct MemoryBudget {
    /// Bytes training may hold in memory (`None`: the memory available when it starts,
    /// `MemAvailable + SwapFree` on Linux, or the control group's limit where that is less).
    pub bytes: Option<u64>,
    /// The folder the coefficient tensor is spilled to (`None`: the system's temporary
    /// folder). It needs room for the tensor on disk.
    pub spill_dir: Option<PathBuf>,
}

impl MemoryBudget {
    /// The budget in bytes: the one given, or the memory available now.
    #[must_use]
    pub fn bytes(&self) -> u64 {
        self.bytes.unwrap_or_else(|| crate::memory::limit().0)
    }

    /// The budget with its bytes fixed at [`MemoryBudget::bytes`] now, for one run's
    /// decisions to agree (the memory available changes while it runs).
    #[must_use]
    pub fn resolved(&self) -> Self {
        Self {
            bytes: Some(self.bytes()),
            spill_dir: self.spill_dir.clone(),
        }
    }

    /// Whether a tensor of `bytes` is spilled: it takes more than half of the budget.
    #[must_use]
    pub fn spills(&self, bytes: u64) -> bool {
        bytes > self.bytes() / 2
    }

    fn dir(&self) -> PathBuf {
        self.spill_dir.clone().unwrap_or_else(std::env::temp_dir)
    }
}

/// Gathers the cells' coefficients in order, into memory or into the spill file.
pub(crate) enum TensorWriter {
    /// The whole tensor, zeroed (its pages untouched until written), and how many of its
    /// numbers are written.
    Memory { tensor: Vec<f32>, filled: usize },
    File {
        out: BufWriter<File>,
        /// The spill, its `file` a handle on the same file that `out` writes.
        spill: Spill,
    },
}

impl TensorWriter {
    /// A writer for `cells` cells of `dim` numbers: in memory, or in a file in the budget's
    /// spill folder where they take more than half of the budget.
    pub fn new(cells: usize, dim: usize, budget: &MemoryBudget) -> Result<Self> {
        let bytes = (cells as u64).saturating_mul(dim as u64).saturating_mul(4);
        if !budget.spills(bytes) {
            return Ok(Self::Memory {
                tensor: vec![0.0; cells * dim],
                filled: 0,
            });
        }
        let dir = budget.dir();
        let file = tempfile::tempfile_in(&dir).map_err(|source| Error::Io {
            path: dir.clone(),
            source,
        })?;
        let read_back = file.try_clone().map_err(|source| Error::Io {
            path: dir.clone(),
            source,
        })?;
        let cell_bytes = (dim as u64 * 4).max(1);
        let block = usize::try_from(budget.bytes() / 8 / cell_bytes).unwrap_or(usize::MAX);
        Ok(Self::File {
            out: BufWriter::with_capacity(1 << 20, file),
            spill: Spill {
                file: read_back,
                dir,
                dim,
                cells: 0,
                block_cells: block.max(1),
            },
        })
    }

    /// Appends one cell's coefficients.
    pub fn push(&mut self, cell: &[f32]) -> Result<()> {
        match self {
            Self::Memory { tensor, filled } => {
                tensor[*filled..*filled + cell.len()].copy_from_slice(cell);
                *filled += cell.len();
            }
            Self::File { out, spill } => {
                out.write_all(bytemuck::cast_slice(cell))
                    .map_err(|source| spill.error(source))?;
                spill.cells += 1;
            }
        }
        Ok(())
    }

    /// In memory, the next `n` cells of `dim` numbers each, for their fits to write in place
    /// (`None` for a file: those cells are [`TensorWriter::push`]ed). Their pages are touched
    /// by those writes, on the threads that make them.
    pub fn slots(&mut self, n: usize, dim: usize) -> Option<std::slice::ChunksExactMut<'_, f32>> {
        match self {
            Self::Memory { tensor, filled } => {
                let start = *filled;
                *filled += n * dim;
                Some(tensor[start..*filled].chunks_exact_mut(dim.max(1)))
            }
            Self::File { .. } => None,
        }
    }

    /// The tensor, in memory or in its file.
    pub fn finish(self) -> Result<CellTensor> {
        match self {
            Self::Memory { mut tensor, filled } => {
                tensor.truncate(filled);
                Ok(CellTensor::Memory(tensor))
            }
            Self::File { out, spill } => {
                out.into_inner().map_err(|e| spill.error(e.into_error()))?;
                Ok(CellTensor::File(spill))
            }
        }
    }
}

/// Every cell's coefficients, cell `c` at `c * dim`: in memory, or in the spill file.
pub(crate) enum CellTensor {
    Memory(Vec<f32>),
    File(Spill),
}

impl CellTensor {
    /// The folder the tensor was spilled to, where it was.
    pub fn spilled_to(&self) -> Option<&Path> {
        match self {
            Self::Memory(_) => None,
            Self::File(s) => Some(&s.dir),
        }
    }

    /// The numbers, where they are in memory.
    pub fn in_memory(&self) -> Option<&[f32]> {
        match self {
            Self::Memory(v) => Some(v),
            Self::File(_) => None,
        }
    }
}

/// The cells written to the spill file, read back a block at a time.
pub(crate) struct Spill {
    file: File,
    dir: PathBuf,
    /// Numbers per cell.
    pub dim: usize,
    /// Cells written.
    pub cells: usize,
    /// Cells per block read back: an eighth of the budget.
    pub block_cells: usize,
}

impl Spill {
    /// The blocks of cells the file is read back in.
    pub fn blocks(&self) -> Vec<Range<usize>> {
        (0..self.cells)
            .step_by(self.block_cells)
            .map(|s| s..(s + self.block_cells).min(self.cells))
            .collect()
    }

    /// Cells `range`, `range.len() x dim` numbers.
    pub fn read(&self, range: Range<usize>) -> Result<Vec<f32>> {
        let mut out = vec![0.0_f32; range.len() * self.dim];
        let offset = (range.start * self.dim * 4) as u64;
        // `&File` reads and seeks on every platform; the blocks are read one at a time.
        let mut file = &self.file;
        file.seek(SeekFrom::Start(offset))
            .and_then(|_| file.read_exact(bytemuck::cast_slice_mut(&mut out)))
            .map_err(|source| self.error(source))?;
        Ok(out)
    }

    fn error(&self, source: std::io::Error) -> Error {
        Error::Io {
            path: self.dir.join("<the coefficient tensor's temporary file>"),
            source,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tensor_past_half_the_budget_goes_to_a_file_that_reads_back_and_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let cells: Vec<Vec<f32>> = (0..5)
            .map(|c| (0..1000).map(|i| (c * 1000 + i) as f32 * 0.5).collect())
            .collect();
        let floats = 5 * 1000;
        let small = MemoryBudget {
            bytes: Some(2 * 4 * floats as u64 - 1),
            spill_dir: Some(dir.path().to_path_buf()),
        };
        let large = MemoryBudget {
            bytes: Some(2 * 4 * floats as u64),
            ..small.clone()
        };
        for (budget, spilled) in [(&small, true), (&large, false)] {
            let mut w = TensorWriter::new(5, 1000, budget).unwrap();
            for c in &cells {
                w.push(c).unwrap();
            }
            let t = w.finish().unwrap();
            assert_eq!(t.spilled_to().is_some(), spilled);
            let back = match &t {
                CellTensor::Memory(v) => v.clone(),
                CellTensor::File(f) => {
                    // Blocks of an eighth of the budget: one cell each here.
                    assert_eq!(f.blocks(), (0..5).map(|c| c..c + 1).collect::<Vec<_>>());
                    assert_eq!(
                        f.read(1..3).unwrap(),
                        [&cells[1][..], &cells[2][..]].concat()
                    );
                    f.blocks()
                        .into_iter()
                        .map(|b| f.read(b).unwrap())
                        .collect::<Vec<_>>()
                        .concat()
                }
            };
            assert_eq!(back, cells.concat());
        }
        // The spill file has no name in the folder.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn a_spill_folder_that_is_not_there_is_an_error_naming_it() {
        let budget = MemoryBudget {
            bytes: Some(0),
            spill_dir: Some(PathBuf::from("/no/such/folder")),
        };
        let err = TensorWriter::new(10, 1, &budget).err().unwrap().to_string();
        assert!(err.contains("/no/such/folder"), "{err}");
    }
}
