//! Helpers shared by the fuzz targets: most smalpets readers take a path (they resolve
//! sibling files, pick the format by extension and name the file in errors), so a target
//! writes its input into a private scratch folder in memory (`/dev/shm` when present) and
//! calls the reader on that file.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// This process's scratch folder, created once and reused by every input.
pub fn scratch_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let base = Path::new("/dev/shm");
        let base = if base.is_dir() {
            base.to_path_buf()
        } else {
            std::env::temp_dir()
        };
        let dir = base.join(format!("smalpets-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("scratch folder");
        dir
    })
}

/// Writes `bytes` to `name` in the scratch folder and returns its path.
pub fn scratch_file(name: &str, bytes: &[u8]) -> PathBuf {
    let path = scratch_dir().join(name);
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).expect("scratch subfolder");
    }
    std::fs::write(&path, bytes).expect("scratch file");
    path
}

/// Splits `data` at the first `marker` (the rest is empty when there is none): targets
/// whose format spans two files (OBJ + MTL, transforms.json + an image) take both from
/// one input.
pub fn split2<'a>(data: &'a [u8], marker: &[u8]) -> (&'a [u8], &'a [u8]) {
    match data.windows(marker.len()).position(|w| w == marker) {
        Some(i) => (&data[..i], &data[i + marker.len()..]),
        None => (data, &[]),
    }
}

/// The marker between the two files of a two-file input.
pub const SPLIT: &[u8] = b"\n%%SMALPETS-FUZZ-NEXT-FILE%%\n";
