//! The one error type of this crate. Every variant reads as a full sentence that names
//! the input (file, field or parameter) and what is wrong with it, because the CLI
//! prints it verbatim as its only line of output before exiting with code 2.

use std::path::PathBuf;

/// Why a body model could not be read, written, validated or posed.
#[derive(Debug, thiserror::Error)]
pub enum SmalError {
    /// The file could not be opened or read.
    #[error("{}: cannot read the body model", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    /// The file is not a readable smalpets model file (corrupt, truncated, wrong kind).
    #[error("{}: not a valid smalpets model file: {reason}", path.display())]
    Format { path: PathBuf, reason: String },

    /// The model's arrays disagree with each other or hold invalid numbers.
    #[error("{path}: field `{field}` {problem}")]
    Invalid {
        path: PathBuf,
        field: String,
        problem: String,
    },

    /// A pose/shape parameter vector does not fit the model or is not finite.
    #[error("body parameter `{param}` {problem}")]
    Param {
        param: &'static str,
        problem: String,
    },

    /// A joint named on the command line or in a config does not exist in the model.
    #[error("the body model has no joint named `{name}` (its joints: {known})")]
    UnknownJoint { name: String, known: String },

    /// A prior in the model cannot be used (e.g. a covariance that is not positive definite).
    #[error("the {what} cannot be used: {problem}")]
    Prior { what: String, problem: String },

    /// The model builder's inputs do not fit together (`problem` names the input).
    #[error("cannot build a body model: {problem}")]
    Build { problem: String },

    /// An official SMAL pickle could not be read (its own sentence, naming the file).
    #[error(transparent)]
    Pickle(#[from] crate::pickle::PickleError),

    /// The file's container (safetensors) is unreadable, or a tensor has the wrong dtype/shape.
    #[error(transparent)]
    Tensor(#[from] smalpets_core::tensors::TensorError),

    /// The output could not be written.
    #[error(transparent)]
    Write(#[from] smalpets_core::atomic::WriteError),
}

impl SmalError {
    /// Shorthand for a validation failure of `field` in the model from `path`.
    pub(crate) fn invalid(
        path: &std::path::Path,
        field: impl Into<String>,
        problem: impl Into<String>,
    ) -> Self {
        SmalError::Invalid {
            path: path.to_path_buf(),
            field: field.into(),
            problem: problem.into(),
        }
    }
}
