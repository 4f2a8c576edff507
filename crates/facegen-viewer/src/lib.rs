//! facegen viewer
