//! Everything that can go wrong on the photo path, each a sentence naming the input.

use std::path::PathBuf;

/// Errors of the single-photo backend.
#[derive(Debug, thiserror::Error)]
pub enum PhotoError {
    /// The photo (or mask) could not be read or decoded.
    #[error("{}: {problem}", path.display())]
    Read { path: PathBuf, problem: String },
}
