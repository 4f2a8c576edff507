//! The viewer's one error type.

use std::path::PathBuf;

/// Everything that can go wrong in the viewer.
#[non_exhaustive]
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// No GPU adapter (hardware or software) could be found or opened.
    #[error(
        "no GPU adapter: {0} (without a GPU, install a software Vulkan driver: \
         apt-get install mesa-vulkan-drivers libvulkan1; or try WGPU_BACKEND=gl)"
    )]
    NoAdapter(String),
    /// The model does not fit the device (buffer size limits).
    #[error("the model does not fit the GPU: {0}")]
    TooLarge(String),
    /// A GPU operation failed (device lost, mapping failed, timeout).
    #[error("GPU error: {0}")]
    Gpu(String),
    /// Bad viewer settings (size, phase).
    #[error("{0}")]
    Settings(String),
    /// The window could not be opened or the event loop failed.
    #[error("cannot open the viewer window: {0} (no display? use --screenshot or --bench)")]
    Window(String),
    /// Writing a screenshot failed.
    #[error("{}: {message}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// A facegen-core call failed (weights, synthesis, export).
    #[error(transparent)]
    Core(#[from] facegen_core::Error),
}

/// Result with the viewer's error.
pub type Result<T, E = Error> = std::result::Result<T, E>;
