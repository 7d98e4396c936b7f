//! The official SMAL pickle (`smal_CVPR2017.pkl`) and the BARC / BITE dog variants, read
//! without Python.
//!
//! Those files are Python 2 pickles of a dict holding numpy arrays, a chumpy `Ch` and a scipy
//! sparse matrix. Loading them with Python's own unpickler would import and call whatever
//! the file names; here [`vm`] runs the pickle as data only (globals on an allow-list are
//! named, never called), [`numpy`] and [`scipy`] read the recorded arrays and matrices, and
//! [`smal`] maps the dict onto [`BodyModel`]. Start from [`load_smal_pickle`]; [`priors`]
//! reads the shape-family and pose prior files that come with the model.
//!
//! (The `serde-pickle` crate was considered: it discards the names of globals and replaces
//! objects by their `BUILD` state, so a dtype's type code is lost and an unexpected global
//! can not be refused — hence this small machine.)

mod literal;
pub mod numpy;
pub mod priors;
pub mod scipy;
pub mod smal;
pub mod vm;

use std::path::{Path, PathBuf};

pub use numpy::{ArrayData, NdArray};
pub use priors::{SMAL_FAMILY_NAMES, load_smal_families, load_smal_pose_prior};
pub use scipy::SparseMatrix;
pub use smal::SmalArrays;
pub use vm::Pickle;

use crate::error::SmalError;
use crate::model::BodyModel;

/// What can go wrong reading a SMAL pickle; each message names the file. Reaches users as
/// [`SmalError::Pickle`], the crate's error for everything else.
#[derive(Debug, thiserror::Error)]
pub enum PickleError {
    #[error("{}: cannot read the pickle", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: unexpected Python global `{global}` in the pickle; refusing to load it", path.display())]
    UnexpectedGlobal { path: PathBuf, global: String },
    #[error("{}: the pickle is truncated or corrupt (at byte {offset}): {problem}", path.display())]
    Corrupt {
        path: PathBuf,
        offset: usize,
        problem: String,
    },
    #[error("{}: the pickle holds {kind}, not the dict of a SMAL model", path.display())]
    NotADict { path: PathBuf, kind: &'static str },
    #[error("{}: the SMAL pickle has no `{key}` key", path.display())]
    MissingKey { path: PathBuf, key: &'static str },
    #[error("{}: `{key}` in the SMAL pickle {problem}", path.display())]
    BadField {
        path: PathBuf,
        key: String,
        problem: String,
    },
}

/// Reads the model arrays of a SMAL pickle in the pickle's own layouts and precision.
pub fn read_smal_arrays(path: &Path) -> Result<SmalArrays, PickleError> {
    let bytes = std::fs::read(path).map_err(|source| PickleError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    smal_arrays_from_bytes(&bytes, path)
}

/// [`read_smal_arrays`] on bytes already in memory (`path` is only used in messages).
pub fn smal_arrays_from_bytes(bytes: &[u8], path: &Path) -> Result<SmalArrays, PickleError> {
    SmalArrays::from_pickle(&Pickle::parse(bytes, path)?)
}

/// Loads an official SMAL (or BARC / BITE) pickle as a validated [`BodyModel`] named after
/// the file. Pickle problems come back as [`SmalError::Pickle`], model invariants (weights
/// summing to 1, a tree of joints, finite numbers) as the validator's own errors.
pub fn load_smal_pickle(path: &Path) -> Result<BodyModel, SmalError> {
    let bytes = std::fs::read(path).map_err(|source| PickleError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    smal_pickle_from_bytes(&bytes, path)
}

/// [`load_smal_pickle`] on bytes already in memory (`path` names the model and the errors).
pub fn smal_pickle_from_bytes(bytes: &[u8], path: &Path) -> Result<BodyModel, SmalError> {
    let name = path.file_stem().map_or_else(
        || "SMAL pickle".into(),
        |s| s.to_string_lossy().into_owned(),
    );
    let model = smal_arrays_from_bytes(bytes, path)?.to_body_model(path, &name)?;
    model.validate(path)?;
    Ok(model)
}
