//! `--json` on the inspecting commands: one JSON document on stdout that scripts, batch
//! runners and servers can read, with the same facts the text shows.

use std::process::Command;

fn json(args: &[&str]) -> serde_json::Value {
    let out = Command::new(env!("CARGO_BIN_EXE_smalpets"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "{args:?} printed no JSON ({e}): {}",
            String::from_utf8_lossy(&out.stdout)
        )
    })
}

#[test]
fn inspecting_commands_print_json() {
    let m = json(&["model", "info", "--json"]);
    assert_eq!(m["joints"].as_array().unwrap().len(), 35);
    assert_eq!(m["joints"][0]["parent"], serde_json::Value::Null);
    assert_eq!(m["joints"][1]["parent"], "pelvis");
    assert!(m["families"].as_array().unwrap().len() >= 3);

    let lib = json(&["motions", "--json"]);
    let names: Vec<&str> = lib
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["name"].as_str().unwrap())
        .collect();
    assert!(
        names.contains(&"walk") && names.contains(&"give_paw"),
        "{names:?}"
    );

    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("tri.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let a = json(&["asset", "info", "--json", obj.to_str().unwrap()]);
    assert_eq!(
        (a["triangles"].as_u64(), a["vertices"].as_u64()),
        (Some(1), Some(3))
    );

    let model = smalpets_smal::quadruped::builtin();
    let params = smalpets_smal::BodyParams::zeros(model);
    // Enough Gaussians that the check's 99th percentiles are not a handful of splats.
    let avatar = smalpets_rig::drive::surface_avatar(model, &params, 2000, 1).unwrap();
    let path = dir.path().join("avatar.safetensors");
    avatar.save(&path).unwrap();
    let path = path.to_str().unwrap();
    let info = json(&["info", "--json", path]);
    assert_eq!(info["gaussians"], 2000);
    assert_eq!(info["posture"], "stand");
    let check = json(&["motions", "--check", path, "--json"]);
    let motions = check["motions"].as_array().unwrap();
    assert_eq!(motions.len(), names.len());
    assert_eq!(
        check["passed"].as_u64().unwrap() as usize,
        motions.iter().filter(|m| m["passes"] == true).count()
    );
}
