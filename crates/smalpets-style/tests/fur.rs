//! The fur pass on a smooth avatar of the built-in dog, matched to views of a detailed
//! coat (the same body with every Gaussian lighter or darker at random, as a textured
//! asset's fur is): the renders' fine detail must come up to the coat's from well
//! below it, the strands must lie along the coat (down the legs), and every library
//! motion must still pass its check.

use glam::{Quat, Vec3};
use smalpets_core::rng::{normal, seeded};
use smalpets_rig::drive::surface_avatar;
use smalpets_rig::quality::{check_library, check_report, failing};
use smalpets_smal::{BodyParams, quadruped};
use smalpets_splat::gaussians::{SH_C0, rgb_to_sh_dc};
use smalpets_style::fur::{Reference, add_fur};
use smalpets_views::ViewSphere;
use smalpets_views::dataset::render_view;
use smalpets_views::import::AssetContent;
use smalpets_views::mesh_render::MeshRenderOptions;

#[test]
fn fur_brings_the_detail_up_to_the_inputs_and_lies_along_the_legs() {
    let m = quadruped::builtin();
    let mut p = BodyParams::zeros(m);
    let mean = &m.family("dog").unwrap().mean;
    p.betas[..mean.len()].copy_from_slice(mean);
    let av = surface_avatar(m, &p, 12000, 4).unwrap();

    // The input: the same coat, each Gaussian's brightness varied by 40%.
    let mut coat = av.gaussians.clone();
    let mut rng = seeded(9);
    for dc in coat.sh.chunks_mut(3) {
        let k = (1.0 + 0.4 * normal(&mut rng)).max(0.0);
        for v in dc.iter_mut() {
            *v = rgb_to_sh_dc(((*v * SH_C0 + 0.5) * k).clamp(0.0, 1.0));
        }
    }
    let content = AssetContent::Splat(coat);
    let views = |count, elevation_deg| -> Vec<Reference> {
        ViewSphere {
            count,
            size: 160,
            elevation_deg,
            ..ViewSphere::default()
        }
        .cameras()
        .into_iter()
        .map(|camera| Reference {
            image: render_view(
                &content,
                &camera,
                &MeshRenderOptions::default(),
                "coat".as_ref(),
            )
            .unwrap(),
            camera,
        })
        .collect()
    };
    // The contrast is chosen on six views and checked on five others.
    let (refs, unseen) = (views(6, (-10.0, 50.0)), views(5, (0.0, 70.0)));

    let (furred, report) = add_fur(m, &av, &refs, &unseen, 6000, 1).unwrap();
    println!("{report:?}");
    assert!(report.strands > 3000);
    assert_eq!(furred.gaussians.len(), av.gaussians.len() + report.strands);
    assert!(
        report.detail_before < 0.6 * report.detail_input,
        "the smooth avatar is not smoother than its input"
    );
    let ratio = report.detail_after / report.detail_input;
    assert!(
        (0.85..1.15).contains(&ratio),
        "detail after / input = {ratio:.3}"
    );
    assert!(report.contrast > 0.05);

    // Strands low on the body (the legs) point along the legs, up or down.
    let g = &furred.gaussians;
    let z: Vec<f32> = av.gaussians.means.chunks(3).map(|p| p[2]).collect();
    let (lo, hi) = z
        .iter()
        .fold((f32::MAX, f32::MIN), |(l, h), v| (l.min(*v), h.max(*v)));
    let legs: Vec<f32> = (av.gaussians.len()..g.len())
        .filter(|&i| g.means[3 * i + 2] < lo + 0.25 * (hi - lo))
        .map(|i| {
            let q = &g.quats[4 * i..4 * i + 4];
            let t = Quat::from_xyzw(q[1], q[2], q[3], q[0]) * Vec3::X;
            t.z.abs()
        })
        .collect();
    let along = legs.iter().sum::<f32>() / legs.len() as f32;
    println!(
        "{} leg strands, mean |vertical| of their length {along:.2}",
        legs.len()
    );
    assert!(legs.len() > 100 && along > 0.7);

    let check = check_library(m, &furred).unwrap();
    assert!(failing(&check).is_empty(), "{:#}", check_report(&check));
}
