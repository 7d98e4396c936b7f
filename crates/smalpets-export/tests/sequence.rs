//! Per-frame cloud folders and single clouds read back with the splat crate's readers.

mod common;

use smalpets_export::sequence::frame_name;
use smalpets_export::{CloudFormat, splat_glb, write_cloud, write_sequence};
use smalpets_rig::drive::Driver;
use smalpets_splat::Gaussians;

#[test]
fn a_motion_becomes_a_folder_of_readable_frames() {
    let model = common::model();
    let avatar = common::avatar(1);
    let clip = common::leg_swing(model, &avatar.params, 3);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("walk");
    let dest = write_sequence(&out, model, &avatar, &clip, CloudFormat::Ply).unwrap();
    assert_eq!(dest, out);
    let mut driver = Driver::new(model, &avatar).unwrap();
    for (k, frame) in clip.frames.iter().enumerate() {
        let g = smalpets_splat::read_ply(out.join(frame_name(k, CloudFormat::Ply))).unwrap();
        assert_eq!(g.len(), avatar.gaussians.len());
        assert_eq!(
            &g,
            driver.pose(frame).unwrap(),
            "frame {k} is the posed avatar"
        );
    }
    assert!(!out.join(frame_name(3, CloudFormat::Ply)).exists());
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("sequence.json")).unwrap()).unwrap();
    assert_eq!(manifest["frames"].as_array().unwrap().len(), 3);
    assert_eq!(manifest["fps"], 12.0);
    // The leg swing moves the Gaussians.
    let f0 = smalpets_splat::read_ply(out.join(frame_name(0, CloudFormat::Ply))).unwrap();
    let f1 = smalpets_splat::read_ply(out.join(frame_name(1, CloudFormat::Ply))).unwrap();
    assert_ne!(f0.means, f1.means);

    // A second export into the now full folder is refused and changes nothing.
    assert!(write_sequence(&out, model, &avatar, &clip, CloudFormat::Splat).is_err());
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 4);
    let leftovers = std::fs::read_dir(dir.path()).unwrap().count();
    assert_eq!(leftovers, 1, "only the folder itself");
}

#[test]
fn single_clouds_round_trip() {
    let avatar = common::avatar(1);
    let dir = tempfile::tempdir().unwrap();
    let ply = dir.path().join("a.ply");
    write_cloud(&ply, &avatar.gaussians, CloudFormat::Ply).unwrap();
    assert_eq!(smalpets_splat::read_ply(&ply).unwrap(), avatar.gaussians);
    let splat = dir.path().join("a.splat");
    write_cloud(&splat, &avatar.gaussians, CloudFormat::Splat).unwrap();
    assert_eq!(
        smalpets_splat::read_splat(&splat).unwrap().len(),
        avatar.gaussians.len()
    );
    assert!(write_cloud(&ply, &Gaussians::new(0), CloudFormat::Ply).is_err());
    assert!(splat_glb(&Gaussians::new(0)).is_err());
}
