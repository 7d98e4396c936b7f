//! Motion files (`smalpets_rig::motion::Motion::from_toml`: keyframed clips, gaits, pose
//! sequences) and pose-sequence files (`sequence::PoseSequence::read`, JSON and npz); a
//! parsed motion of at most 90 frames at 30 fps is also played on a small body model.
#![no_main]

use std::path::Path;
use std::sync::OnceLock;

use smalpets_rig::motion::Motion;
use smalpets_rig::sequence::PoseSequence;
use smalpets_smal::BodyModel;
use smalpets_smal::synthetic::{SyntheticSpec, synthetic_model};

fn model() -> &'static BodyModel {
    static M: OnceLock<BodyModel> = OnceLock::new();
    M.get_or_init(|| {
        synthetic_model(SyntheticSpec {
            verts: 64,
            betas: 2,
            influences: 2,
            posedirs: false,
            seed: 0,
        })
    })
}

fn play(m: &Motion) {
    if m.frame_count(30.0) <= 90 {
        let base = smalpets_smal::BodyParams::zeros(model());
        for p in m.frames(model(), &base, 30.0) {
            assert_eq!(p.pose.len(), base.pose.len());
        }
    }
}

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data)
        && let Ok(m) = Motion::from_toml("fuzz", text, Path::new("fuzz.toml"))
    {
        play(&m);
    }
    for name in ["seq.json", "seq.npz"] {
        let path = smalpets_fuzz::scratch_file(name, data);
        if let Ok(seq) = PoseSequence::read(&path) {
            play(&Motion::from_sequence("fuzz", seq));
        }
    }
});
