//! Cameras and pictures for animations: where the camera is on every frame, and the
//! posed Gaussians rendered over a backdrop.
//!
//! The camera is planned from the body meshes of all frames before anything is drawn,
//! so it frames the whole motion: `fixed` is one side-on three-quarter view (from the
//! animal's left and a little ahead and above, along its own axes) that holds every
//! frame; `follow` is the same view riding along with the root's travel, framed on the
//! motion with the travel taken out; `orbit` circles the animal once over the clip;
//! `auto` is `fixed` unless the animal travels more than [`FOLLOW_TRAVEL`] of its own
//! length, then `follow`: a fixed view holding a whole walk shows the animal small and
//! off to one side at every moment (a walk GIF of an unseen big cat had it in the right
//! half at 40% of the width), a following one keeps it centred and large.

use glam::{Affine3A, Quat, Vec3};
use image::RgbaImage;
use smalpets_core::camera::{Camera, Intrinsics};
use smalpets_raster::{EPS2D, Rasterizer, RenderOptions, eps2d_for};
use smalpets_rig::avatar::Avatar;
use smalpets_rig::motion::posture;
use smalpets_smal::BodyModel;
use smalpets_splat::Gaussians;

use crate::picture::frame_view;

/// Backdrop (display RGB, 0..1): a light warm grey.
const BACKDROP: [f32; 3] = [0.93, 0.93, 0.91];

/// Travel over the clip, in body lengths, beyond which `auto` follows the animal.
pub const FOLLOW_TRAVEL: f32 = 0.2;

/// How the camera moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum CameraMode {
    /// Fixed, or follow when the animal travels more than a fifth of its length.
    Auto,
    /// Circle the animal once over the clip.
    Orbit,
    /// One view that frames the whole motion.
    Fixed,
    /// Ride along with the animal's travel.
    Follow,
}

/// The avatar's body's forward and left axes levelled on the scene's up, and that up:
/// the camera stands on the ground, not on the body, whose own axes tilt with the pose
/// (a sitting body's forward points at the sky). Forward is the way the body faces
/// (`posture::facing`), else its root's forward axis.
fn axes(model: &BodyModel, avatar: &Avatar) -> (Vec3, Vec3, Vec3) {
    let up = Vec3::from(avatar.up);
    let r = Quat::from_scaled_axis(Vec3::from_array(avatar.params.global_orient));
    let level = |v: Vec3| (v - v.dot(up) * up).try_normalize();
    // A body rearing straight up has no level forward: its belly faces forward then.
    let fwd = posture::facing(model, &avatar.params, up)
        .or_else(|| level(r * Vec3::X))
        .or_else(|| level(-(r * Vec3::Z)))
        .unwrap_or_else(|| up.any_orthonormal_vector());
    (fwd, up.cross(fwd), up)
}

/// The side-on three-quarter view direction (target → eye) of the avatar.
pub fn side_view(model: &BodyModel, avatar: &Avatar) -> Vec3 {
    let (fwd, left, up) = axes(model, avatar);
    (0.45 * fwd + left + 0.3 * up).normalize()
}

/// One camera per frame. `bodies[f]` holds (a subsample of) frame f's body vertices
/// and `roots[f]` its root position; `avatar` gives the body's axes and the scene's up.
pub fn plan(
    mode: CameraMode,
    size: u32,
    model: &BodyModel,
    avatar: &Avatar,
    bodies: &[Vec<Vec3>],
    roots: &[Vec3],
) -> Vec<Camera> {
    let up = Vec3::from(avatar.up);
    let view = side_view(model, avatar);
    let n = bodies.len();
    let mode = match mode {
        CameraMode::Auto => {
            // Along the ground: a body sitting down lowers its root, it does not go away.
            let travel = match (roots.first(), roots.last()) {
                (Some(a), Some(b)) => {
                    let d = *b - *a;
                    (d - d.dot(up) * up).length()
                }
                _ => 0.0,
            };
            let (lo, hi) = bodies.first().into_iter().flatten().fold(
                (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
                |(l, h), p| (l.min(*p), h.max(*p)),
            );
            if travel > FOLLOW_TRAVEL * (hi - lo).max_element() {
                CameraMode::Follow
            } else {
                CameraMode::Fixed
            }
        }
        m => m,
    };
    match mode {
        CameraMode::Fixed => {
            let all: Vec<Vec3> = bodies.iter().flatten().copied().collect();
            vec![frame_view(&all, size, view, up); n]
        }
        CameraMode::Follow => {
            let r0 = roots.first().copied().unwrap_or(Vec3::ZERO);
            let rel: Vec<Vec3> = bodies
                .iter()
                .zip(roots)
                .flat_map(|(b, r)| b.iter().map(move |p| *p - (*r - r0)))
                .collect();
            let cam = frame_view(&rel, size, view, up);
            roots.iter().map(|r| shifted(&cam, *r - r0)).collect()
        }
        CameraMode::Orbit | CameraMode::Auto => {
            let all: Vec<Vec3> = bodies.iter().flatten().copied().collect();
            orbit(&all, size, view, up, n)
        }
    }
}

/// `n` cameras circling `pos` once about `up`, starting from `view`, all at the
/// distance that holds the bounding sphere.
pub fn orbit(pos: &[Vec3], size: u32, view: Vec3, up: Vec3, n: usize) -> Vec<Camera> {
    let (lo, hi) = pos.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(l, h), p| (l.min(*p), h.max(*p)),
    );
    let centre = 0.5 * (lo + hi);
    let radius = pos.iter().map(|p| p.distance(centre)).fold(1e-6, f32::max);
    let fov = 30f32.to_radians();
    let dist = radius / (0.5 * fov).sin() * 1.02;
    let intrinsics = Intrinsics::from_fov_y(fov, size, size);
    (0..n)
        .map(|i| {
            let turn = Quat::from_axis_angle(up, std::f32::consts::TAU * i as f32 / n as f32);
            Camera::look_at(intrinsics, centre + dist * (turn * view), centre, up)
        })
        .collect()
}

/// `cam` moved by `t` in the world.
fn shifted(cam: &Camera, t: Vec3) -> Camera {
    Camera::new(
        cam.intrinsics,
        cam.camera_from_world * Affine3A::from_translation(-t),
    )
}

/// The side view of `avatar` that frames `verts` (`V × 3`, its body in some pose) for a
/// single picture.
pub fn still(size: u32, model: &BodyModel, avatar: &Avatar, verts: &[f32]) -> Camera {
    let pos: Vec<Vec3> = verts.chunks_exact(3).map(Vec3::from_slice).collect();
    frame_view(&pos, size, side_view(model, avatar), Vec3::from(avatar.up))
}

/// Every `step`-th vertex of a flat `V × 3` array (enough to frame a body).
pub fn subsample(verts: &[f32], step: usize) -> Vec<Vec3> {
    verts
        .chunks_exact(3)
        .step_by(step.max(1))
        .map(Vec3::from_slice)
        .collect()
}

/// Renders an avatar's Gaussians over the backdrop, reusing the rasterizer's buffers.
#[derive(Debug)]
pub struct Painter {
    raster: Rasterizer,
    /// The avatar's training pixel width (`Avatar::train_pixel`).
    train_pixel: Option<f32>,
}

impl Painter {
    /// A painter of `avatar`'s Gaussians (posed or not), which draws each with the
    /// footprint it was trained with.
    pub fn of(avatar: &Avatar) -> Self {
        Self {
            raster: Rasterizer::default(),
            train_pixel: avatar.train_pixel,
        }
    }

    /// The picture of `g` from `cam`, opaque RGBA.
    pub fn paint(&mut self, g: &Gaussians, cam: &Camera) -> anyhow::Result<RgbaImage> {
        let here = cam.pixel_size_at(Vec3::from(g.centroid()));
        let opts = RenderOptions {
            background: BACKDROP,
            eps2d: match (self.train_pixel, here) {
                (Some(trained), Some(here)) => eps2d_for(trained, here),
                _ => EPS2D,
            },
            ..Default::default()
        };
        let out = self.raster.render(g, cam, &opts)?;
        let mut img = RgbaImage::new(out.width, out.height);
        for (px, rgb) in img.pixels_mut().zip(out.rgb.chunks_exact(3)) {
            let c = |v: f32| (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
            *px = image::Rgba([c(rgb[0]), c(rgb[1]), c(rgb[2]), 255]);
        }
        Ok(img)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use smalpets_rig::drive::surface_avatar;
    use smalpets_rig::motion::{self, Posture};
    use smalpets_smal::{BodyParams, Lbs, quadruped};

    /// Every frame's body, seen by its camera: centred, and filling most of the picture.
    #[test]
    fn animations_keep_the_animal_centred_and_large() {
        let m = quadruped::builtin();
        let base = BodyParams::zeros(m);
        let avatar = surface_avatar(m, &base, 500, 1).unwrap();
        let size = 128;
        for name in ["walk", "trot", "sit", "give_paw"] {
            let frames = motion::named(name)
                .unwrap()
                .frames(m, &base, &Posture::stand(m), 24.0);
            let mut lbs = Lbs::new();
            let (mut bodies, mut roots) = (Vec::new(), Vec::new());
            for f in &frames {
                let posed = lbs.forward(m, f).unwrap();
                bodies.push(subsample(&posed.verts, 3));
                roots.push(Vec3::from_slice(&posed.joints[0..3]));
            }
            let cams = plan(CameraMode::Auto, size, m, &avatar, &bodies, &roots);
            for (f, (cam, body)) in cams.iter().zip(&bodies).enumerate() {
                let (mut u0, mut u1, mut v0, mut v1) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
                for p in body {
                    let (u, v, _) = cam.project(*p).unwrap();
                    (u0, u1, v0, v1) = (u0.min(u), u1.max(u), v0.min(v), v1.max(v));
                }
                let s = size as f32;
                let centre = ((u0 + u1) / 2.0 - s / 2.0)
                    .abs()
                    .max(((v0 + v1) / 2.0 - s / 2.0).abs());
                let extent = (u1 - u0).max(v1 - v0);
                assert!(
                    u0 >= 0.0 && v0 >= 0.0 && u1 <= s && v1 <= s,
                    "{name} frame {f} leaves the picture: [{u0}, {u1}] × [{v0}, {v1}]"
                );
                assert!(
                    centre < 0.15 * s,
                    "{name} frame {f} is {centre} px off centre"
                );
                assert!(
                    extent > 0.6 * s,
                    "{name} frame {f} fills {extent} of {s} px"
                );
            }
        }
    }
}
