//! Pose files (`smalpets_rig::pose::PoseSpec::read`, TOML and JSON: joint or word names →
//! axis-angle or Euler degrees), checked against SMAL's joint names as the CLI does.
#![no_main]

use smalpets_rig::pose::PoseSpec;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let names: Vec<String> = smalpets_smal::SMAL_JOINT_NAMES
        .iter()
        .map(|s| s.to_string())
        .collect();
    for name in ["pose.json", "pose.toml"] {
        let path = smalpets_fuzz::scratch_file(name, data);
        if let Ok(spec) = PoseSpec::read(&path) {
            let _ = spec.check_names(&names, true);
        }
    }
});
