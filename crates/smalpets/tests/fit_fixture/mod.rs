#![allow(dead_code)] // each test binary uses its own part of the fixture
//! A small fitting problem for the end-to-end fit tests (resume, determinism, memory):
//! the built-in dog exported by `smalpets model pose`, rendered by `smalpets views` into
//! 12 views of 64², and a schedule short enough for the test profile. Everything runs
//! the real binary.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The fast preset shortened: fewer Gaussians per face and iterations, densification
/// and an opacity reset still inside the schedule.
pub const FIT: &[&str] = &[
    "--preset",
    "fast",
    "--option",
    "gaussians_per_face=1",
    "--option",
    "stage1_iters=60",
    "--option",
    "stage2_iters=60",
    "--option",
    "densify_until=40",
    "--option",
    "densify_every=20",
    "--option",
    "opacity_reset_every=30",
];

pub struct Fixture {
    pub dir: tempfile::TempDir,
}

fn smalpets(dir: &Path, args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_smalpets"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "smalpets {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

impl Fixture {
    /// A temporary folder holding `dog.glb` and its `views/` dataset.
    pub fn new() -> Self {
        let dir = tempfile::tempdir().unwrap();
        smalpets(
            dir.path(),
            &["model", "pose", "--family", "dog", "-o", "dog.glb"],
        );
        smalpets(
            dir.path(),
            &[
                "views",
                "--asset",
                "dog.glb",
                "--count",
                "12",
                "--holdout",
                "2",
                "--size",
                "64",
                "--quiet",
                "-o",
                "views",
            ],
        );
        Self { dir }
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    /// `smalpets fit` of the views into `out` with [`FIT`] and `extra` arguments, run in
    /// the fixture's folder (so the recorded input path is the same for every run).
    pub fn fit_command(&self, out: &str, extra: &[&str]) -> Command {
        let mut c = Command::new(env!("CARGO_BIN_EXE_smalpets"));
        c.args(["fit", "--views", "views", "--quiet", "-o", out])
            .args(FIT)
            .args(extra)
            .current_dir(self.dir.path());
        c
    }

    /// Runs [`Fixture::fit_command`] to completion and returns the avatar file's bytes.
    pub fn fit(&self, out: &str, extra: &[&str]) -> Vec<u8> {
        let o = self.fit_command(out, extra).output().unwrap();
        assert!(
            o.status.success(),
            "fit {out}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(
            o.stderr.is_empty() && o.stdout.is_empty(),
            "--quiet printed: {o:?}"
        );
        std::fs::read(self.path(out).join("avatar.safetensors")).unwrap()
    }

    /// The fit's report.json.
    pub fn report(&self, out: &str) -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(self.path(out).join("report.json")).unwrap()).unwrap()
    }

    /// Hidden temporaries (`.smalpets-*`) in the fixture's folder.
    pub fn leftovers(&self) -> Vec<String> {
        std::fs::read_dir(self.dir.path())
            .unwrap()
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with(".smalpets-"))
            .collect()
    }
}
