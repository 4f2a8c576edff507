//! The crate's one error type. Every message names the file (where there is one), the frame or
//! vertex, what was expected and what was found.

use std::path::PathBuf;

/// Everything that can go wrong in facegen-core.
#[non_exhaustive]
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The operating system refused a read or write.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
    /// A file was read but its content is not what it should be.
    #[error("{}: {message}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// The sequences read do not form a dataset the model can be trained on.
    #[error("{0}")]
    Dataset(String),
    /// A training or synthesis parameter is out of range.
    #[error("invalid configuration: {0}")]
    Config(String),
    /// Style, expression or geometry weights are unusable.
    #[error("invalid weights: {0}")]
    Weights(String),
    /// A model file written by a newer facegen.
    #[error(
        "{}: model file format version {found} is newer than the newest this facegen reads ({supported}); upgrade facegen",
        path.display()
    )]
    ModelVersion {
        /// The model file.
        path: PathBuf,
        /// The version the file states.
        found: u32,
        /// The newest version this facegen reads.
        supported: u32,
    },
    /// A numerical step failed (a singular system, a decomposition that did not converge).
    #[error("numerical failure: {0}")]
    Numeric(String),
    /// A name that is none of those allowed: what the `FromStr` of [`crate::Units`],
    /// [`crate::export::Format`] and [`crate::estimate::StyleEstimate`] refuse.
    #[error("{what} must be {}, found \"{found}\"", quoted_list(.allowed))]
    UnknownName {
        /// What the name names: `units`, `format`, `style estimate`.
        what: &'static str,
        /// The name given.
        found: String,
        /// The names allowed.
        allowed: Vec<&'static str>,
    },
}

/// `"a", "b" or "c"`.
fn quoted_list(names: &[&str]) -> String {
    let quoted: Vec<String> = names.iter().map(|n| format!("\"{n}\"")).collect();
    match quoted.split_last() {
        None => String::new(),
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
    }
}

/// Result with the crate's error.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }

    pub(crate) fn format(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Self::Format {
            path: path.into(),
            message: message.into(),
        }
    }
}
