//! `.npz` archives: the pose-prior reader (`smalpets_smal::priors::read_pose_prior`) and the
//! model builder's inputs (`builder::inputs::read_build_input`: template, parts, tree and
//! example shapes all from the one archive).
#![no_main]

use smalpets_smal::builder::inputs::{BuildFiles, read_build_input};

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let path = smalpets_fuzz::scratch_file("input.npz", data);
    let _ = smalpets_smal::priors::read_pose_prior(&path);
    let files = BuildFiles {
        template: path.clone(),
        parts: Some(path.clone()),
        parents: path.clone(),
        joint_names: None,
        shapes: vec![path.clone()],
        name: "fuzz".into(),
    };
    let _ = read_build_input(&files);
});
