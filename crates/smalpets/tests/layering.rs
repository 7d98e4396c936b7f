//! The crate layering ARCHITECTURE.md promises: every crate depends only on crates above
//! it in the table (so `smalpets-rig` never reaches for the fitting code again), and every
//! crate inherits the workspace's `rust-version`.

use std::path::Path;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

/// The crates of ARCHITECTURE.md's table, top to bottom.
fn layers() -> Vec<String> {
    let text = std::fs::read_to_string(root().join("ARCHITECTURE.md")).unwrap();
    text.lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split('`').next())
        .filter(|name| name.starts_with("smalpets"))
        .map(str::to_string)
        .collect()
}

/// The workspace crates a crate's `[dependencies]` name.
fn dependencies(manifest: &str) -> Vec<String> {
    let mut inside = false;
    let mut out = Vec::new();
    for line in manifest.lines().map(str::trim) {
        if line.starts_with('[') {
            inside = line == "[dependencies]";
        } else if inside && line.starts_with("smalpets") {
            out.push(line.split(['.', ' ', '=']).next().unwrap().to_string());
        }
    }
    out
}

#[test]
fn crates_depend_only_on_crates_above_them() {
    let layers = layers();
    assert!(layers.len() >= 10, "the table lists {layers:?}");
    for (i, name) in layers.iter().enumerate() {
        let manifest = std::fs::read_to_string(root().join("crates").join(name).join("Cargo.toml"))
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        for dep in dependencies(&manifest) {
            let at = layers.iter().position(|l| *l == dep);
            assert!(
                at.is_some_and(|j| j < i),
                "{name} depends on {dep}, which is not above it in ARCHITECTURE.md"
            );
        }
        assert!(
            manifest.contains("rust-version.workspace = true"),
            "{name} does not inherit the workspace's rust-version"
        );
    }
    let cli = std::fs::read_to_string(root().join("crates/smalpets/Cargo.toml")).unwrap();
    assert!(dependencies(&cli).len() >= 8, "{:?}", dependencies(&cli));
    let rig = std::fs::read_to_string(root().join("crates/smalpets-rig/Cargo.toml")).unwrap();
    assert!(!dependencies(&rig).contains(&"smalpets-fit".to_string()));
}
