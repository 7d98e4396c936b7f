//! The end-to-end `--preset fast` fits of real inputs (a test mesh, a photo): one run of
//! the binary into a temporary folder, checked for its outputs, and its report.

use std::path::{Path, PathBuf};
use std::process::Command;

/// A finished fit: its output folder (inside a temporary folder that lives as long as
/// this) and report.json.
pub struct FastFit {
    _dir: tempfile::TempDir,
    pub out: PathBuf,
    pub report: serde_json::Value,
}

/// Runs `smalpets fit <input_flag> <input> --preset fast --quiet -o <name> <more...>`
/// and checks that it succeeded and wrote each of `files`.
pub fn fast_fit(
    input_flag: &str,
    input: &Path,
    name: &str,
    files: &[&str],
    more: &[&str],
) -> FastFit {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join(name);
    let status = Command::new(env!("CARGO_BIN_EXE_smalpets"))
        .args(["fit", input_flag])
        .arg(input)
        .args(["--preset", "fast", "--quiet", "-o"])
        .arg(&out)
        .args(more)
        .status()
        .unwrap();
    assert!(status.success());
    for f in files {
        assert!(out.join(f).exists(), "{f} was not written");
    }
    let report = serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    FastFit {
        _dir: dir,
        out,
        report,
    }
}
