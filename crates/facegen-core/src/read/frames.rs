//! Reading the frames of planned sequences: every frame file and every sequence file is one
//! job, run in parallel (rayon), each writing straight into its slot of its sequence's buffer.

use std::fs::File;
use std::io::Read;
use std::path::Path;

use crate::dataset::Frames;
use crate::error::{Error, Result};
use crate::memory;
use crate::mesh::{FaceHash, Topology};

use super::format::{FrameReader, SequenceFile, Source};
use crate::par::prelude::*;

/// Checks that every sequence file's header states the topology's vertex count (frame files
/// are checked as they are read).
pub(super) fn check_vertex_counts(
    topology: &Topology,
    topology_source: &Path,
    sources: &[&Source],
) -> Result<()> {
    let v = topology.vertex_count;
    for source in sources {
        let Source::File { path, file, .. } = source else {
            continue;
        };
        let vertices = file.vertex_count();
        if vertices != v {
            return Err(Error::format(
                path,
                format!(
                    "has {vertices} vertices per frame, expected {v} (the vertex count of {})",
                    topology_source.display()
                ),
            ));
        }
    }
    Ok(())
}

/// Reads the frames of every source, in parallel over frame files and sequence files.
pub(super) fn read_sources(
    topology: &Topology,
    topology_source: &Path,
    sources: &[&Source],
) -> Result<Vec<Frames>> {
    check_vertex_counts(topology, topology_source, sources)?;
    let v = topology.vertex_count;
    let floats_per_frame = 3 * v;
    // Every buffer is bounded by what the machine can hold (a header's frame count, or
    // thousands of frame files, cannot abort the process), each and all together.
    let mut total = Some(0_usize);
    for source in sources {
        let what = format!(
            "{} frames of {v} vertices (frames x 3 x vertices floats)",
            source.frame_count()
        );
        let floats = memory::check(&what, &[source.frame_count(), floats_per_frame], 4)
            .map_err(|m| Error::format(source.path(), m))?;
        total = total.and_then(|t| t.checked_add(floats));
    }
    if sources.len() > 1 {
        let what = format!("the {} sequences read together", sources.len());
        memory::check_bytes(&what, total.and_then(|t| t.checked_mul(4)))
            .map_err(|m| Error::format(topology_source, m))?;
    }
    // Zeroed allocations are lazy: pages are touched only when their frame is read.
    let mut buffers: Vec<Vec<f32>> = sources
        .iter()
        .map(|s| vec![0.0; s.frame_count() * floats_per_frame])
        .collect();
    let mut jobs = Vec::new();
    for (source, buffer) in sources.iter().zip(&mut buffers) {
        match source {
            Source::Frames { reader, paths } => {
                for (frame, (path, out)) in paths
                    .iter()
                    .zip(buffer.chunks_exact_mut(floats_per_frame))
                    .enumerate()
                {
                    jobs.push(Job::Frame {
                        reader: *reader,
                        path,
                        frame,
                        out,
                    });
                }
            }
            Source::File { file, .. } => jobs.push(Job::File {
                file: file.as_ref(),
                out: buffer,
            }),
        }
    }
    let mesh = Mesh::of(topology, topology_source);
    jobs.into_par_iter()
        .try_for_each_init(Vec::new, |bytes, job| job.run(bytes, &mesh))?;

    Ok(sources
        .iter()
        .zip(buffers)
        .map(|(source, positions)| Frames {
            count: source.frame_count(),
            vertex_count: v,
            positions,
        })
        .collect())
}

/// The first frame of `source` alone (`3 x vertices` floats), checked as [`read_sources`]
/// checks every frame: for a frame folder its first file, for a sequence file as much of it
/// as its format needs ([`SequenceFile::read_first_into`]).
pub(super) fn read_first_frame(
    topology: &Topology,
    topology_source: &Path,
    source: &Source,
) -> Result<Vec<f32>> {
    let v = topology.vertex_count;
    let mut out = vec![0.0; 3 * v];
    let mut bytes = Vec::new();
    match source {
        Source::Frames { reader, paths } => {
            let path = paths
                .first()
                .ok_or_else(|| Error::format(source.path(), "no frames"))?;
            Job::Frame {
                reader: *reader,
                path,
                frame: 0,
                out: &mut out,
            }
            .run(&mut bytes, &Mesh::of(topology, topology_source))?;
        }
        Source::File { file, .. } => file.read_first_into(&mut out, &mut bytes)?,
    }
    Ok(out)
}

/// What every frame file must match: the topology's vertex count and faces.
struct Mesh<'a> {
    vertex_count: usize,
    faces: FaceHash,
    /// Where the topology came from, for messages.
    source: &'a Path,
}

impl<'a> Mesh<'a> {
    fn of(topology: &Topology, source: &'a Path) -> Self {
        Self {
            vertex_count: topology.vertex_count,
            faces: topology.face_hash(),
            source,
        }
    }
}

/// One unit of parallel reading: one frame file, or one whole sequence file.
enum Job<'a> {
    Frame {
        reader: FrameReader,
        path: &'a Path,
        frame: usize,
        out: &'a mut [f32],
    },
    File {
        file: &'a dyn SequenceFile,
        out: &'a mut [f32],
    },
}

impl Job<'_> {
    /// `bytes` is a per-thread buffer reused across jobs.
    fn run(self, bytes: &mut Vec<u8>, mesh: &Mesh<'_>) -> Result<()> {
        let vertex_count = mesh.vertex_count;
        match self {
            Job::Frame {
                reader,
                path,
                frame,
                out,
            } => {
                bytes.clear();
                File::open(path)
                    .and_then(|mut f| f.read_to_end(bytes))
                    .map_err(|e| Error::io(path, e))?;
                let found = (reader.frame)(bytes, path, frame, out)?;
                if found.vertices != vertex_count {
                    return Err(Error::format(
                        path,
                        format!(
                            "has {} vertices, expected {vertex_count} (the vertex count of {})",
                            found.vertices,
                            mesh.source.display()
                        ),
                    ));
                }
                // A frame without faces takes the topology's; one with faces must have its.
                if found.faces.faces() > 0 && found.faces != mesh.faces {
                    return Err(Error::format(
                        path,
                        format!(
                            "frame {frame} (0-based) is another mesh: its {} faces differ from \
                             the {} faces of {} (same vertex count, other face lists)",
                            found.faces.faces(),
                            mesh.faces.faces(),
                            mesh.source.display()
                        ),
                    ));
                }
                Ok(())
            }
            Job::File { file, out } => file.read_into(out, bytes),
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::read::fixtures::{err_text, frame_obj, obj_folder, write};
    use crate::read::read_dataset;

    #[test]
    fn mismatched_vertex_count_names_file_and_counts() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        obj_folder(&root.join("A/smile"), 3, 4);
        obj_folder(&root.join("B/smile"), 3, 4);
        write(&root.join("B/smile/frame_2.obj"), &frame_obj(2, 5));
        let e = err_text(read_dataset(root));
        assert!(
            e.contains("frame_2.obj") && e.contains("has 5 vertices") && e.contains("expected 4"),
            "{e}"
        );
    }
}
