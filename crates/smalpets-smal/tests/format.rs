//! The body-model file: round trips, and one clear sentence for each kind of invalid
//! model, whether it is checked in memory or read from a file.

use std::path::Path;

use smalpets_smal::format::{model_from_bytes, model_to_bytes};
use smalpets_smal::synthetic::{SyntheticSpec, synthetic_model};
use smalpets_smal::{BodyModel, load_model, read_model, save_model};

fn model(posedirs: bool) -> BodyModel {
    let mut m = synthetic_model(SyntheticSpec {
        verts: 40,
        betas: 4,
        influences: 3,
        posedirs,
        seed: 3,
    });
    // A symmetry map (here: a valid permutation) so the optional field round-trips too.
    m.sym_idx = Some((0..40u32).rev().collect());
    m
}

#[test]
fn round_trip_preserves_every_field() {
    let dir = tempfile::tempdir().unwrap();
    for posedirs in [true, false] {
        let m = model(posedirs);
        let p = dir.path().join("m.safetensors");
        save_model(&m, &p).unwrap();
        assert_eq!(read_model(&p).unwrap(), m);
        assert_eq!(
            load_model(&p).unwrap(),
            m,
            "load_model dispatches on content"
        );
    }
    // Optional fields absent.
    let mut m = model(false);
    m.sym_idx = None;
    m.face_parts = None;
    m.families.clear();
    m.pose_prior = None;
    m.shapedirs.clear();
    let p = dir.path().join("bare.safetensors");
    save_model(&m, &p).unwrap();
    assert_eq!(read_model(&p).unwrap(), m);
}

/// The message `validate` gives after `break_it` spoils a valid model.
fn violation(break_it: impl FnOnce(&mut BodyModel)) -> String {
    let mut m = model(true);
    break_it(&mut m);
    m.validate(Path::new("model.safetensors"))
        .expect_err("the spoiled model must be rejected")
        .to_string()
}

#[test]
fn each_violation_is_one_sentence_naming_file_and_field() {
    let cases: Vec<(String, &str)> = vec![
        (
            violation(|m| {
                let (a, b) = (
                    m.weights.offsets[17] as usize,
                    m.weights.offsets[18] as usize,
                );
                let sum: f32 = m.weights.values[a..b].iter().sum();
                m.weights.values[a..b]
                    .iter_mut()
                    .for_each(|w| *w *= 0.93 / sum);
            }),
            "model.safetensors: field `weights` row 17 sums to 0.93",
        ),
        (
            violation(|m| m.weights.values[5] = -0.1),
            "model.safetensors: field `weights` entry 5 is -0.1, expected non-negative",
        ),
        (
            violation(|m| m.parents[0] = 3),
            "model.safetensors: field `parents` entry 0 is 3, expected -1 (joint 0 is the root)",
        ),
        (
            violation(|m| m.parents[4] = 99),
            "model.safetensors: field `parents` entry 4 is 99, expected the index of another joint in 0..35",
        ),
        (
            violation(|m| {
                m.parents[1] = 2;
                m.parents[2] = 1;
            }),
            "model.safetensors: field `parents` has a cycle through joint 1, expected a tree",
        ),
        (
            violation(|m| m.v_template[7] = f32::NAN),
            "model.safetensors: field `v_template` entry 7 is NaN, expected a finite number",
        ),
        (
            violation(|m| m.shapedirs.pop().map(drop).unwrap_or(())),
            "model.safetensors: field `shapedirs` has 479 values, not a multiple of V × 3 = 120",
        ),
        (
            violation(|m| m.posedirs.as_mut().unwrap().truncate(10)),
            "model.safetensors: field `posedirs` has 10 values, expected 9 × (J − 1) × V × 3 = 36720",
        ),
        (
            violation(|m| m.j_regressor.cols[2] = 40),
            "model.safetensors: field `j_regressor` entry 2 names column 40, expected below 40",
        ),
        (
            violation(|m| m.faces[3][1] = 40),
            "model.safetensors: field `faces` row 3 names vertex 40, but the model has 40 vertices",
        ),
        (
            violation(|m| {
                m.joint_names.pop();
            }),
            "model.safetensors: field `joint_names` has 34 names for 35 joints",
        ),
        (
            violation(|m| m.sym_idx.as_mut().unwrap()[0] = 40),
            "model.safetensors: field `sym_idx` entry 0 is 40, but the model has 40 vertices",
        ),
        (
            violation(|m| m.pose_prior.as_mut().unwrap().mean.truncate(30)),
            "model.safetensors: field `pose_prior` has a mean of 30 values, expected 3 × J = 105 or 3 × (J − 1) = 102 (without the root)",
        ),
    ];
    for (got, want) in cases {
        assert!(got.starts_with(want), "got:  {got}\nwant: {want}…");
        assert!(!got.contains('\n'), "one line: {got}");
    }
}

#[test]
fn reading_validates_and_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.safetensors");
    let mut m = model(false);
    m.weights.values[0] += 0.5;
    // Serialised without validation, as a buggy or foreign writer might.
    std::fs::write(&p, model_to_bytes(&m, &p).unwrap()).unwrap();
    let e = read_model(&p).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!("{}: field `weights` row 0 sums to", p.display())),
        "{e}"
    );
}

#[test]
fn corrupt_and_foreign_files_are_refused_clearly() {
    let p = Path::new("x.safetensors");
    let good = model_to_bytes(&model(true), p).unwrap();
    let e = model_from_bytes(&good[..good.len() / 2], p)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("x.safetensors: "), "{e}");

    // A safetensors file of something else.
    let mut w = smalpets_core::tensors::TensorWriter::new();
    w.f32("a", &[1], &[1.0]).meta("format", "smalpets-avatar");
    let e = model_from_bytes(&w.to_bytes(), p).unwrap_err().to_string();
    assert_eq!(
        e,
        "x.safetensors: not a valid smalpets model file: its metadata `format` is Some(\"smalpets-avatar\"), expected \"smalpets-body-model\""
    );

    let e = read_model(Path::new("/nonexistent/m.safetensors"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("/nonexistent/m.safetensors"), "{e}");
}

#[test]
fn unwritable_output_leaves_nothing() {
    let e = save_model(&model(true), Path::new("/nonexistent-dir/m.safetensors"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("/nonexistent-dir/m.safetensors"), "{e}");
    // An invalid model is refused before anything is written.
    let dir = tempfile::tempdir().unwrap();
    let mut m = model(true);
    m.parents[0] = 0;
    assert!(save_model(&m, &dir.path().join("m.safetensors")).is_err());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn pickle_extension_goes_to_the_pickle_loader() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("smal.pkl");
    std::fs::write(&p, b"not a pickle").unwrap();
    let e = load_model(&p).unwrap_err().to_string();
    assert!(e.contains("smal.pkl") && e.contains("pickle"), "{e}");
}
