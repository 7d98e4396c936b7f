//! The pose priors SMAL's fitting code ships (../shared/data/smal/pose_prior_*.npz: two
//! of 105 dims, one of 102 without the root) load and work with the pose-prior loss: zero
//! at the mean, positive away from it, and a gradient that matches finite differences.

use smalpets_core::testdata::shared;
use smalpets_smal::losses::PosePriorLoss;
use smalpets_smal::priors::read_pose_prior;

#[test]
fn shared_pose_priors_load_and_evaluate() {
    smalpets_core::needs_shared!();
    for (file, dims) in [
        ("pose_prior_walking_toy_symmetric_35parts.npz", 105),
        ("pose_prior_unity_35parts.npz", 105),
        ("pose_prior_zebra_walking_symmetric_35parts.npz", 102),
    ] {
        let prior = read_pose_prior(&shared(&format!("data/smal/{file}"))).unwrap();
        assert_eq!(prior.mean.len(), dims, "{file}");
        let loss = PosePriorLoss::new(&prior, 35).unwrap();
        let mut at_mean = vec![0.0f32; 105];
        at_mean[105 - dims..].copy_from_slice(&prior.mean);
        // Rounding of the f32 mean only: pic entries reach ~1e4 in the unity prior.
        let v0 = loss.eval(&at_mean, None);
        assert!(v0 < 1e-6, "{file}: {v0}");
        let mut pose = at_mean.clone();
        pose[3 * 8] += 0.1; // bend LLeg2
        let mut g = vec![0.0; 105];
        let v = loss.eval(&pose, Some(&mut g));
        assert!(v > 0.0, "{file}");
        // Central difference along the bent coordinate (exact for a quadratic, up to rounding).
        let h = 1e-2f32;
        let (mut up, mut dn) = (pose.clone(), pose.clone());
        up[24] += h;
        dn[24] -= h;
        let fd = (loss.eval(&up, None) - loss.eval(&dn, None)) / ((up[24] - dn[24]) as f64);
        assert!(
            (fd - g[24] as f64).abs() < 1e-3 * fd.abs().max(1.0),
            "{file}: {fd} vs {}",
            g[24]
        );
    }
}

#[test]
fn a_missing_array_is_named() {
    smalpets_core::needs_shared!();
    let e = read_pose_prior(&shared("data/smal/barc_mean_dog_bone_lengths.npz"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("barc_mean_dog_bone_lengths.npz: field `mean_pose` is missing"),
        "{e}"
    );
}

/// SMAL's five family covariances (41 × 41) are singular to rounding; the shape prior
/// must still be usable (with a small ridge) and vanish at each family mean.
#[test]
fn shared_family_covariances_give_usable_shape_priors() {
    smalpets_core::needs_shared!();
    let path = shared("data/smal/smal_shape_prior_00781_4_all.npz");
    let mut npz = npyz::npz::NpzArchive::open(&path).unwrap();
    let mut read = |name: &str| -> Vec<f32> {
        npz.by_name(name)
            .unwrap()
            .unwrap()
            .into_vec::<f32>()
            .unwrap()
    };
    let (means, covs) = (read("cluster_means"), read("cluster_cov"));
    for f in 0..5 {
        let family = smalpets_smal::ShapeFamily {
            name: format!("family {f}"),
            mean: means[41 * f..41 * (f + 1)].to_vec(),
            cov: covs[41 * 41 * f..41 * 41 * (f + 1)].to_vec(),
        };
        let loss = smalpets_smal::losses::ShapePriorLoss::new(&family, 41).unwrap();
        assert!(
            loss.ridge <= 1e-6,
            "family {f} needed a ridge of {}",
            loss.ridge
        );
        assert!(loss.eval(&family.mean, None).abs() < 1e-3);
        let other = &means[41 * ((f + 1) % 5)..41 * ((f + 1) % 5 + 1)];
        assert!(loss.eval(other, None) > 1.0, "another family's mean is far");
    }
}
