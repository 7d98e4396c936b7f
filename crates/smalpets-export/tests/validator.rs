//! The Khronos glTF-Validator (npm `gltf-validator`, installed by `.ci/run` under
//! `.ci/node`) on the rigged GLB and the splat GLB: 0 errors. Runs when node and the
//! validator are present (`SMALPETS_GLTF_VALIDATOR` names the `node_modules` folder
//! holding it; default `<repo>/.ci/node/node_modules`), skips otherwise, and fails
//! when it is missing under `SMALPETS_REQUIRE_CHECKERS=1`.
//!
//! One known gap: the newest validator (2.0.0-dev.3.10, 2024) predates the published
//! `KHR_gaussian_splatting` and reports its `KHR_gaussian_splatting:*` attribute
//! semantics as MESH_PRIMITIVE_INVALID_ATTRIBUTE. Those exact errors, on exactly the
//! attributes the extension defines, are counted separately; every other error fails.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;
use smalpets_export::{rigged_glb, splat_glb};
use smalpets_rig::drive::Driver;

fn validator() -> Option<PathBuf> {
    let modules = std::env::var_os("SMALPETS_GLTF_VALIDATOR")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../.ci/node/node_modules")
        });
    let node = Command::new("node")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    let found = node && modules.join("gltf-validator/package.json").exists();
    if !found {
        assert!(
            !smalpets_core::testdata::checkers_required(),
            "the glTF validator is required but node or {} is missing (run .ci/run, or npm install --prefix .ci/node gltf-validator@2.0.0-dev.3.10)",
            modules.display()
        );
        eprintln!(
            "skipped: node or the glTF validator ({}) is missing",
            modules.display()
        );
        return None;
    }
    Some(modules)
}

/// The validator's report on `bytes`.
fn validate(modules: &Path, bytes: &[u8], name: &str) -> Value {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join(name);
    std::fs::write(&file, bytes).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/gltf_validate.js");
    let out = Command::new("node")
        .arg(script)
        .arg(modules)
        .arg(&file)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "validator failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    let issues = &report["issues"];
    eprintln!(
        "{name}: {} errors, {} warnings, {} infos, {} hints: {}",
        issues["numErrors"],
        issues["numWarnings"],
        issues["numInfos"],
        issues["numHints"],
        issues["messages"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| format!("{} {}", m["code"], m["pointer"]))
            .collect::<Vec<_>>()
            .join("; ")
    );
    assert_eq!(report["validatorVersion"], "2.0.0-dev.3.10");
    report
}

/// Messages of `severity` (0 error, 1 warning, 2 info, 3 hint).
fn messages(report: &Value, severity: u64) -> Vec<&Value> {
    report["issues"]["messages"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|m| m["severity"] == severity)
        .collect()
}

#[test]
fn rigged_glb_passes_the_khronos_validator() {
    let Some(modules) = validator() else { return };
    let model = common::model();
    let avatar = common::avatar(1);
    let clip = common::leg_swing(model, &avatar.params, 8);
    let bytes = rigged_glb(model, &avatar, &[clip]).unwrap();
    let report = validate(&modules, &bytes, "rigged.glb");
    let issues = &report["issues"];
    assert_eq!(issues["numErrors"], 0, "errors: {:#}", issues);
    assert_eq!(issues["numWarnings"], 0, "warnings: {:#}", issues);
    assert!(messages(&report, 2).is_empty(), "infos: {:#}", issues);
    let info = &report["info"];
    assert_eq!(info["animationCount"], 1);
    assert_eq!(info["hasSkins"], true);
    assert_eq!(info["maxInfluences"], 4);
}

#[test]
fn splat_glb_passes_the_khronos_validator() {
    let Some(modules) = validator() else { return };
    let model = common::model();
    let avatar = common::avatar(1);
    let clip = common::leg_swing(model, &avatar.params, 4);
    let mut driver = Driver::new(model, &avatar).unwrap();
    let g = driver.pose(&clip.frames[1]).unwrap();
    let bytes = splat_glb(g).unwrap();
    let report = validate(&modules, &bytes, "splat.glb");
    let prefix = "/meshes/0/primitives/0/attributes/KHR_gaussian_splatting:";
    let (extension_attrs, others): (Vec<&Value>, Vec<&Value>) =
        messages(&report, 0).into_iter().partition(|m| {
            m["code"] == "MESH_PRIMITIVE_INVALID_ATTRIBUTE"
                && m["pointer"].as_str().is_some_and(|p| p.starts_with(prefix))
        });
    assert!(others.is_empty(), "errors: {others:#?}");
    // ROTATION, SCALE, OPACITY and the 4 SH coefficients of degrees 0 and 1.
    assert_eq!(extension_attrs.len(), 7, "{extension_attrs:#?}");
    assert!(
        messages(&report, 1).is_empty(),
        "warnings: {:#}",
        report["issues"]
    );
    let infos: Vec<&Value> = messages(&report, 2);
    assert!(
        infos.iter().all(|m| m["code"] == "UNSUPPORTED_EXTENSION"),
        "infos: {infos:#?}"
    );
    assert_eq!(report["info"]["totalVertexCount"], g.len());
}
