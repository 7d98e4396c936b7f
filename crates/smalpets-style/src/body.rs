//! Where each Gaussian sits on the avatar's body: in the body's own rest frame (unposed,
//! with the fitted shape, before the global rotation, scale and translation), so that a
//! pattern defined there stays on the same fur whatever the pose; and the outward normal
//! of the faces it is bound to, for outlines and highlights.

use glam::Vec3;
use smalpets_rig::avatar::Avatar;
use smalpets_rig::drive::Driver;
use smalpets_smal::BodyModel;

use crate::StyleError;

/// Per Gaussian: its position in the body's rest frame (in body lengths, about the
/// body's centre) and its world-space normal in the fitted pose.
pub struct Placement {
    pub rest: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    /// The fitted body's longest extent (world units).
    pub length: f32,
}

pub fn place(model: &BodyModel, avatar: &Avatar) -> Result<Placement, StyleError> {
    let mut unposed = avatar.params.clone();
    unposed.pose.iter_mut().for_each(|x| *x = 0.0);
    unposed.global_orient = [0.0; 3];
    unposed.transl = [0.0; 3];
    unposed.scale = 1.0;
    let mut driver = Driver::new(model, avatar)?;
    let g = driver.pose(&unposed)?;
    let means: Vec<Vec3> = g.means.chunks_exact(3).map(Vec3::from_slice).collect();
    let (lo, hi) = bounds(driver.verts());
    let (centre, extent) = ((lo + hi) * 0.5, (hi - lo).max_element().max(1e-6));
    let rest = means.iter().map(|p| (*p - centre) / extent).collect();

    let (wlo, whi) = bounds(&avatar.rest_verts);
    let v = |i: u32| Vec3::from_slice(&avatar.rest_verts[3 * i as usize..3 * i as usize + 3]);
    // Outward: a closed mesh wound the other way has a negative signed volume.
    let volume: f32 = avatar
        .faces
        .iter()
        .map(|f| v(f[0]).dot(v(f[1]).cross(v(f[2]))))
        .sum();
    let out = if volume < 0.0 { -1.0 } else { 1.0 };
    let face_normal = |f: [u32; 3]| (v(f[1]) - v(f[0])).cross(v(f[2]) - v(f[0]));
    let skin = &avatar.skinning;
    // The skinning's own blend of the K bound faces' normals: smooth across faces, as
    // the Gaussian's motion is.
    let normals = (0..avatar.gaussians.len())
        .map(|i| {
            let n: Vec3 = (0..skin.k)
                .map(|j| {
                    let f = avatar.faces[skin.faces[i * skin.k + j] as usize];
                    skin.weights[i * skin.k + j] * face_normal(f).normalize_or_zero()
                })
                .sum();
            out * n.normalize_or(Vec3::Z)
        })
        .collect();
    Ok(Placement {
        rest,
        normals,
        length: (whi - wlo).max_element(),
    })
}

fn bounds(verts: &[f32]) -> (Vec3, Vec3) {
    verts.chunks_exact(3).fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(lo, hi), p| {
            let p = Vec3::from_slice(p);
            (lo.min(p), hi.max(p))
        },
    )
}
