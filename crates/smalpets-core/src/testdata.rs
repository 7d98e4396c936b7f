//! Locating the shared fixtures (`../shared/...` beside the repository) from tests and
//! benchmarks, with one clear message when they are absent. The SMAL data there may
//! not be redistributed, so it is only ever read in place, never copied.
//!
//! A user's clone has no `../shared`: a test that needs it starts with
//! [`needs_shared!`](crate::needs_shared), which skips the test with one line saying so;
//! CI (`SMALPETS_REQUIRE_CHECKERS=1`, [`checkers_required`]) fails it instead.

use std::path::PathBuf;

/// The `shared/` folder beside the repository root: `SMALPETS_SHARED` if set, else
/// found by walking up from the current directory.
pub fn shared_dir() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("SMALPETS_SHARED") {
        return Some(PathBuf::from(p)).filter(|p| p.join("DESIGN.md").exists());
    }
    let mut dir = std::env::current_dir().ok()?;
    loop {
        let cand = dir.join("shared");
        if cand.join("DESIGN.md").exists() {
            return Some(cand);
        }
        // The repository is checked out as `<x>/main` with `<x>/shared` beside it.
        let cand = dir.join("../shared");
        if cand.join("DESIGN.md").exists() {
            return Some(cand);
        }
        if !dir.pop() {
            return None;
        }
    }
}

/// The path of `rel` under the shared folder, or a panic that says where it looked.
/// For tests only: a missing fixture is a broken test setup, not user input.
pub fn shared(rel: &str) -> PathBuf {
    let dir = shared_dir().unwrap_or_else(|| {
        panic!("the shared fixtures folder was not found: put `shared/` beside the repository or set SMALPETS_SHARED")
    });
    let p = dir.join(rel);
    assert!(p.exists(), "shared fixture {} is missing", p.display());
    p
}

/// Whether the shared fixtures are here for `test`; when they are not, one line on
/// stderr says that `test` is skipped, or (with [`checkers_required`]) a panic fails it.
pub fn shared_present(test: &str) -> bool {
    if shared_dir().is_some() {
        return true;
    }
    let why = "the shared fixtures folder (`shared/` beside the repository, or SMALPETS_SHARED) is absent";
    assert!(!checkers_required(), "{test}: {why}");
    eprintln!("skipped {test}: {why}");
    false
}

/// Skips the calling test (returns from it) when the shared fixtures are absent; in CI
/// their absence fails it. See [`shared_present`].
#[macro_export]
macro_rules! needs_shared {
    () => {
        if !$crate::testdata::shared_present(concat!(file!(), ":", line!())) {
            return;
        }
    };
}

/// Whether tests that need an outside checker (a Python reader, the glTF validator) or
/// the shared fixtures must fail rather than skip when it is missing: `.ci/run` sets
/// `SMALPETS_REQUIRE_CHECKERS=1`, so CI always runs them while a bare clone passes.
pub fn checkers_required() -> bool {
    std::env::var("SMALPETS_REQUIRE_CHECKERS").is_ok_and(|v| v == "1")
}

/// An environment holding only `pairs`, for tests of code that reads its environment
/// through a function (the batch's scheduler indexes, the generators' config folder).
pub fn fake_env(pairs: &'static [(&'static str, &'static str)]) -> impl Fn(&str) -> Option<String> {
    move |k| {
        pairs
            .iter()
            .find(|(n, _)| *n == k)
            .map(|(_, v)| v.to_string())
    }
}
