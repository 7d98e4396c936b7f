//! Every style on a small avatar of the built-in dog: nothing moves and the binding is
//! the original's (so every motion plays as on the original, `motions --check`
//! included), the colours are the style's, toon and manga outline the silhouette (a
//! Gaussian seen edge-on is ink, seen face-on its colour), metals shine face-on, and
//! marble's pattern is the same on the body whatever pose the avatar was fitted in.

use glam::Vec3;
use smalpets_rig::drive::{Driver, surface_avatar};
use smalpets_rig::skinning::FaceSkinning;
use smalpets_smal::{BodyParams, quadruped};
use smalpets_style::paint::{self, luma};
use smalpets_style::{Style, body, restyle, sh};

fn dog(
    bend: f32,
) -> (
    &'static smalpets_smal::BodyModel,
    smalpets_rig::avatar::Avatar,
) {
    let m = quadruped::builtin();
    let mut p = BodyParams::zeros(m);
    let mean = &m.family("dog").unwrap().mean;
    p.betas[..mean.len()].copy_from_slice(mean);
    p.pose[3 * m.joint_index("Head").unwrap() + 2] = bend;
    (m, surface_avatar(m, &p, 600, 3).unwrap())
}

#[test]
fn styles_recolour_in_place_and_keep_the_binding() {
    let (m, av) = dog(0.0);
    let place = body::place(m, &av).unwrap();
    for style in Style::ALL {
        let s = restyle(m, &av, style).unwrap();
        let name = style.name();
        assert_eq!(s.gaussians.means, av.gaussians.means, "{name} moved them");
        assert_eq!(s.gaussians.quats, av.gaussians.quats);
        assert_eq!(s.gaussians.log_scales, av.gaussians.log_scales);
        assert_eq!(s.gaussians.opacity_logits, av.gaussians.opacity_logits);
        assert_eq!(s.skinning, av.skinning, "{name} changed the binding");
        assert_eq!(s.params, av.params);
        let d = s.gaussians.sh_degree;
        let c = s.gaussians.coeffs();
        let seen =
            |i: usize, dir: Vec3| sh::colour(d, &s.gaussians.sh[3 * c * i..3 * c * (i + 1)], dir);
        let (mut face_l, mut edge_l) = (0.0, 0.0);
        for i in 0..s.gaussians.len() {
            let n = place.normals[i];
            face_l += luma(seen(i, -n));
            edge_l += luma(seen(i, n.any_orthonormal_vector()));
        }
        let k = s.gaussians.len() as f32;
        let (face_l, edge_l) = (face_l / k, edge_l / k);
        println!("{name}: mean brightness face-on {face_l:.3}, edge-on {edge_l:.3}");
        match style {
            Style::Marble => {
                assert_eq!(d, 0, "marble is matte");
                assert!(face_l > 0.7, "marble is not pale stone");
            }
            Style::Toon | Style::Manga => {
                assert!(edge_l < 0.35 * face_l, "{name}: no ink at the silhouette");
            }
            Style::Gold | Style::Bronze => {
                assert!(face_l > 1.3 * edge_l, "{name}: no highlight face-on");
            }
        }
    }
}

#[test]
fn marble_is_laid_out_on_the_body_not_in_the_world() {
    // The same Gaussians fitted with the head turned (the straight avatar posed, and
    // bound again in that pose): each gets the stone it gets on the straight avatar,
    // because the pattern lives in the unposed body.
    let (m, straight) = dog(0.0);
    let mut turned = straight.clone();
    turned.params.pose[3 * m.joint_index("Head").unwrap() + 2] = 0.9;
    let mut driver = Driver::new(m, &straight).unwrap();
    turned.gaussians = driver.pose(&turned.params).unwrap().clone();
    turned.rest_verts = driver.verts().to_vec();
    turned.skinning = FaceSkinning::bake(&turned.rest_verts, &turned.faces, &turned.gaussians, 10);
    let a = restyle(m, &straight, Style::Marble).unwrap();
    let b = restyle(m, &turned, Style::Marble).unwrap();
    // What a pattern laid out in the world would do: the same stone read at where the
    // Gaussians are, straight and turned.
    let world = |g: &smalpets_splat::Gaussians| -> Vec<f32> {
        g.means
            .chunks_exact(3)
            .map(|p| luma(paint::marble(Vec3::splat(0.5), Vec3::from_slice(p) / 1.5)))
            .collect()
    };
    let l = |s: &smalpets_splat::Gaussians| -> Vec<f32> {
        s.sh.chunks_exact(3)
            .map(|c| luma(Vec3::new(c[0], c[1], c[2]) * 0.2821 + Vec3::splat(0.5)))
            .collect()
    };
    // Over the Gaussians the turn moved (the head's and the neck's).
    let moved: Vec<usize> = (0..straight.gaussians.len())
        .filter(|&i| {
            let p = |g: &smalpets_splat::Gaussians| Vec3::from_slice(&g.means[3 * i..3 * i + 3]);
            (p(&straight.gaussians) - p(&turned.gaussians)).length() > 0.02
        })
        .collect();
    assert!(
        moved.len() > 20,
        "the turn moved only {} Gaussians",
        moved.len()
    );
    let mean_diff = |x: &[f32], y: &[f32]| {
        moved.iter().map(|&i| (x[i] - y[i]).abs()).sum::<f32>() / moved.len() as f32
    };
    let body = mean_diff(&l(&a.gaussians), &l(&b.gaussians));
    let in_world = mean_diff(&world(&straight.gaussians), &world(&turned.gaussians));
    println!(
        "marble brightness change with the fitted pose: {body:.4} on the body, {in_world:.4} laid out in the world"
    );
    // The stone's brightness spans about 0.5; what is left on the body is the skinning's
    // own round trip through the turned pose.
    assert!(
        body < 0.01 && body < 0.5 * in_world,
        "the veins moved with the pose"
    );
}
