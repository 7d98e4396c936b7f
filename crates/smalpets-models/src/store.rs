//! Where installed weights live: `SMALPETS_MODELS` if set, else the user's data folder
//! (`$XDG_DATA_HOME/smalpets/models`, or `~/.local/share/smalpets/models`).

use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use crate::ModelError;
use crate::registry::{MODELS, ModelSpec, spec};

/// The environment variable naming the models folder.
pub const MODELS_ENV: &str = "SMALPETS_MODELS";

/// The one line a caller prints when it falls back for want of a model.
pub const HOW_TO_INSTALL: &str = "no segmentation model is installed, so the weight-free graph cut is used alone; `smalpets models install` adds the two networks (181 MB), `smalpets models install u2netp` the small one (4.6 MB)";

/// The models folder (it need not exist yet).
pub fn models_dir() -> PathBuf {
    if let Some(p) = std::env::var_os(MODELS_ENV).filter(|p| !p.is_empty()) {
        return PathBuf::from(p);
    }
    let data = std::env::var_os("XDG_DATA_HOME")
        .filter(|p| !p.is_empty())
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/share")))
        .unwrap_or_else(|| PathBuf::from("."));
    data.join("smalpets").join("models")
}

/// The model called `name`, or an error listing the known ones.
pub fn lookup(name: &str) -> Result<&'static ModelSpec, ModelError> {
    spec(name).ok_or_else(|| ModelError::Unknown {
        name: name.to_string(),
        known: MODELS.iter().map(|m| m.name).collect::<Vec<_>>().join(", "),
    })
}

/// Where `model` is (or would be) installed.
pub fn path_of(model: &ModelSpec) -> PathBuf {
    models_dir().join(model.file)
}

/// The installed file of `model`, if there is one of the right size (the full hash is
/// checked when it is installed and when it is loaded).
pub fn installed(model: &ModelSpec) -> Option<PathBuf> {
    let p = path_of(model);
    let len = std::fs::metadata(&p).ok()?.len();
    (len == model.bytes).then_some(p)
}

/// The hex SHA-256 of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Checks that `bytes` (read from `path`) are `model`'s weights.
pub fn verify(path: &Path, model: &ModelSpec, bytes: &[u8]) -> Result<(), ModelError> {
    let got = sha256_hex(bytes);
    if got != model.sha256 {
        return Err(ModelError::Hash {
            path: path.to_path_buf(),
            name: model.name.to_string(),
            got,
            want: model.sha256.to_string(),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_of_a_known_string() {
        // FIPS 180-2's "abc" example.
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    #[test]
    fn an_unknown_model_lists_the_known_ones() {
        let e = lookup("yolo").unwrap_err().to_string();
        assert!(e.contains("u2netp") && e.starts_with("yolo:"), "{e}");
    }

    #[test]
    fn a_wrong_file_is_refused_by_its_hash() {
        let model = lookup("u2netp").unwrap();
        let e = verify(Path::new("fake.onnx"), model, b"not weights").unwrap_err();
        assert!(matches!(e, ModelError::Hash { .. }), "{e}");
    }
}
