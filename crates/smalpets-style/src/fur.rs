//! The fur pass: the coat detail DGE's "High quality dog." edit brings back, without
//! diffusion. A fitted avatar is smoother than its input (the pseudo-ground truth is
//! rendered from an asset, and training at a few hundred pixels averages its texture
//! away): it looks plastic. The pass adds thin splats lying along the coat's flow (down
//! the legs, out along the tail and ears, from the head back over the body), each one
//! a little lighter or darker than the coat under it, and chooses how much lighter or
//! darker by measuring: the renders' high-frequency energy is brought to the input
//! views' own ([`detail`]).
//!
//! Each strand is bound to the faces of the Gaussian it grew from, with its weights, so
//! it moves with that part of the coat in every motion.

use glam::{Mat3, Quat, Vec3};
use image::RgbaImage;
use rayon::prelude::*;
use smalpets_core::camera::Camera;
use smalpets_core::rng::{normal, seeded};
use smalpets_raster::{Rasterizer, RenderOptions};
use smalpets_rig::avatar::Avatar;
use smalpets_rig::skinning::FaceFrames;
use smalpets_smal::mesh_distance::distances_in_body_lengths;
use smalpets_smal::{BodyModel, Lbs};
use smalpets_splat::Gaussians;
use smalpets_splat::gaussians::{SH_C0, rgb_to_sh_dc};

use crate::StyleError;
use crate::body::place;

/// Strand length, in body lengths: a few training pixels of a default fit.
const STRAND: f32 = 0.014;
/// Strand width over its length.
const THIN: f32 = 0.12;
/// Opacity of a strand.
const STRAND_OPACITY: f32 = 0.7;
/// How far a strand sits out from the coat, in strand lengths: on top of the fur it
/// details, not inside it.
const LIFT: f32 = 0.2;
/// How far from the body surface (body lengths) a Gaussian may be to grow a strand.
const ON_COAT: f32 = 0.01;
/// Largest contrast the search tries (relative brightness change, one standard
/// deviation of the strands).
const MAX_CONTRAST: f32 = 1.2;
/// Strand brightness draws are cut at this many standard deviations, so that a strong
/// contrast does not draw black or white wires across a face.
const XI_CAP: f32 = 2.0;
/// Bisection steps of the contrast search.
const SEARCH_STEPS: usize = 9;
/// Blur of the detail measure, pixels: detail is what a blur of this width removes.
const DETAIL_SIGMA: f32 = 1.0;

/// A reference view: what the input looks like from `camera` (straight-alpha RGBA).
pub struct Reference {
    pub camera: Camera,
    pub image: RgbaImage,
}

/// What the fur pass did.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FurReport {
    pub strands: usize,
    /// Contrast chosen (relative brightness, one standard deviation).
    pub contrast: f32,
    /// Mean high-frequency energy over the reference views: of the input, of the avatar
    /// before and after the pass (luma², inside the coat).
    pub detail_input: f64,
    pub detail_before: f64,
    pub detail_after: f64,
    /// The same on views the contrast was not chosen on (none given: zeros).
    pub unseen_input: f64,
    pub unseen_before: f64,
    pub unseen_after: f64,
}

/// High-frequency energy of `rgb` (premultiplied over black, `w × h × 3`): the mean
/// squared difference between its luma and a Gaussian blur of it, over the pixels
/// `inside` marks.
pub fn detail(rgb: &[f32], w: usize, h: usize, inside: &[bool]) -> f64 {
    let luma: Vec<f32> = rgb
        .chunks_exact(3)
        .map(|p| 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2])
        .collect();
    let blurred = blur(&luma, w, h, DETAIL_SIGMA);
    let (mut sum, mut n) = (0.0f64, 0usize);
    for i in 0..w * h {
        if inside[i] {
            sum += ((luma[i] - blurred[i]) as f64).powi(2);
            n += 1;
        }
    }
    if n == 0 { 0.0 } else { sum / n as f64 }
}

/// Separable Gaussian blur, edges clamped.
fn blur(x: &[f32], w: usize, h: usize, sigma: f32) -> Vec<f32> {
    let r = (3.0 * sigma).ceil() as isize;
    let k: Vec<f32> = (-r..=r)
        .map(|d| (-(d * d) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let norm: f32 = k.iter().sum();
    let pass = |src: &[f32], horizontal: bool| -> Vec<f32> {
        let mut out = vec![0.0; src.len()];
        out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
            for (x, o) in row.iter_mut().enumerate() {
                let mut s = 0.0;
                for (j, kv) in k.iter().enumerate() {
                    let d = j as isize - r;
                    let (sx, sy) = if horizontal {
                        ((x as isize + d).clamp(0, w as isize - 1), y as isize)
                    } else {
                        (x as isize, (y as isize + d).clamp(0, h as isize - 1))
                    };
                    s += kv * src[sy as usize * w + sx as usize];
                }
                *o = s / norm;
            }
        });
        out
    };
    pass(&pass(x, true), false)
}

/// The coat's pixels of a reference view: well inside its outline (an eroded alpha),
/// so that the outline's own edge is not counted as detail.
fn coat(img: &RgbaImage) -> Vec<bool> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let solid: Vec<bool> = img.pixels().map(|p| p[3] > 240).collect();
    let r = 2isize;
    (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as isize, (i / w) as isize);
            (-r..=r).all(|dy| {
                (-r..=r).all(|dx| {
                    let (sx, sy) = (x + dx, y + dy);
                    sx >= 0
                        && sy >= 0
                        && (sx as usize) < w
                        && (sy as usize) < h
                        && solid[sy as usize * w + sx as usize]
                })
            })
        })
        .collect()
}

/// Mean detail of `g` rendered through the references, and of the references.
fn measure(
    g: &Gaussians,
    refs: &[Reference],
    raster: &mut Rasterizer,
) -> Result<(f64, f64), StyleError> {
    let (mut mine, mut theirs) = (0.0, 0.0);
    for r in refs {
        let out = raster.render(g, &r.camera, &RenderOptions::default())?;
        let (w, h) = (out.width as usize, out.height as usize);
        let inside = coat(&r.image);
        mine += detail(&out.rgb, w, h, &inside);
        let prem: Vec<f32> = r
            .image
            .pixels()
            .flat_map(|p| {
                let a = p[3] as f32 / 255.0;
                [0, 1, 2].map(|c| p[c] as f32 / 255.0 * a)
            })
            .collect();
        theirs += detail(&prem, w, h, &inside);
    }
    let n = refs.len().max(1) as f64;
    Ok((mine / n, theirs / n))
}

/// The direction the coat lies in on each joint's part: outwards along legs, tail and
/// ears (from the joint to its child, or on from its parent at a tip), and from the head
/// back towards the tail over the head, neck and body, falling a little down the flanks.
fn flows(model: &BodyModel, joints: &[f32], down: Vec3) -> Vec<Vec3> {
    let at = |j: usize| Vec3::from_slice(&joints[3 * j..3 * j + 3]);
    let nj = model.num_joints();
    let child = |j: usize| (0..nj).find(|&c| model.parents[c] == j as i32);
    let named = |n: &str| model.joint_index(n);
    let tailward = match (named("Head"), named("Tail1").or(Some(0))) {
        (Some(head), Some(tail)) => (at(tail) - at(head)).normalize_or(Vec3::NEG_X),
        _ => Vec3::NEG_X,
    };
    (0..nj)
        .map(|j| {
            let name = &model.joint_names[j];
            let limb = ["Leg", "Foot", "Tail", "Ear"]
                .iter()
                .any(|k| name.contains(k));
            if limb {
                let bone = match (child(j), model.parents[j]) {
                    (Some(c), _) => at(c) - at(j),
                    (None, p) if p >= 0 => at(j) - at(p as usize),
                    _ => tailward,
                };
                bone.normalize_or(tailward)
            } else {
                (tailward + 0.35 * down).normalize_or(tailward)
            }
        })
        .collect()
}

/// The joint each face's first vertex follows most.
fn face_joint(model: &BodyModel, f: [u32; 3]) -> usize {
    let v = f[0] as usize;
    let w = &model.weights;
    let (lo, hi) = (w.offsets[v] as usize, w.offsets[v + 1] as usize);
    (lo..hi)
        .max_by(|&a, &b| w.values[a].total_cmp(&w.values[b]))
        .map_or(0, |k| w.cols[k] as usize)
}

/// The strands: one per opaque Gaussian (every `stride`-th), on the coat just outside
/// it, along the flow, its brightness `1 + contrast·ξ` of the coat's, with ξ standard
/// normal (drawn once, so that the contrast search only scales them).
struct Strands {
    means: Vec<Vec3>,
    quats: Vec<Quat>,
    log_scales: [f32; 3],
    base: Vec<Vec3>,
    xi: Vec<f32>,
    /// The Gaussian each strand grew from.
    source: Vec<usize>,
}

impl Strands {
    fn grow(model: &BodyModel, avatar: &Avatar, max: usize, seed: u64) -> Result<Self, StyleError> {
        let placed = place(model, avatar)?;
        let joints = Lbs::new().forward(model, &avatar.params)?.joints.clone();
        let down = -Vec3::from(avatar.up);
        let flow = flows(model, &joints, down);
        let g = &avatar.gaussians;
        let c = g.coeffs();
        // Coat, not floaters: a strand grown from a Gaussian that hangs off the body
        // (a whisker of the fit under a paw) would hang off it too, and drift in motion.
        let off = distances_in_body_lengths(&avatar.rest_verts, &avatar.faces, &g.means);
        let opaque: Vec<usize> = (0..g.len())
            .filter(|&i| {
                smalpets_splat::gaussians::sigmoid(g.opacity_logits[i]) > 0.5 && off[i] <= ON_COAT
            })
            .collect();
        let stride = opaque.len().div_ceil(max.max(1)).max(1);
        let length = STRAND * placed.length;
        let mut rng = seeded(seed);
        let mut s = Strands {
            means: Vec::new(),
            quats: Vec::new(),
            log_scales: [length.ln(), (THIN * length).ln(), (THIN * length).ln()],
            base: Vec::new(),
            xi: Vec::new(),
            source: Vec::new(),
        };
        for &i in opaque.iter().step_by(stride) {
            let n = placed.normals[i];
            let face = avatar.faces[avatar.skinning.faces[i * avatar.skinning.k] as usize];
            let along = flow[face_joint(model, face)];
            // The flow laid into the coat, and a little random turn in it.
            let t0 = (along - along.dot(n) * n).normalize_or(n.any_orthonormal_vector());
            let turn = Quat::from_axis_angle(n, 0.35 * normal(&mut rng));
            let t = turn * t0;
            let rot = Mat3::from_cols(t, n.cross(t), n);
            let p = Vec3::from_slice(&g.means[3 * i..3 * i + 3]) + LIFT * length * n;
            s.means.push(p);
            s.quats.push(Quat::from_mat3(&rot).normalize());
            s.base
                .push(Vec3::from_slice(&g.sh[3 * c * i..3 * c * i + 3]) * SH_C0 + Vec3::splat(0.5));
            s.xi.push(normal(&mut rng).clamp(-XI_CAP, XI_CAP));
            s.source.push(i);
        }
        Ok(s)
    }

    /// `g` with the strands appended at `contrast`.
    fn onto(&self, g: &Gaussians, contrast: f32) -> Gaussians {
        let mut out = g.clone();
        let mut sh = vec![0.0; 3 * g.coeffs()];
        for i in 0..self.means.len() {
            let rgb = (self.base[i] * (1.0 + contrast * self.xi[i])).clamp(Vec3::ZERO, Vec3::ONE);
            for k in 0..3 {
                sh[k] = rgb_to_sh_dc(rgb[k]);
            }
            let q = self.quats[i];
            out.push(
                self.means[i].to_array(),
                self.log_scales,
                [q.w, q.x, q.y, q.z],
                smalpets_splat::gaussians::logit(STRAND_OPACITY),
                &sh,
            );
        }
        out
    }
}

/// `avatar` with fur strands added, their contrast chosen so that renders through
/// `refs` carry as much fine detail as the references do; at most `max` strands. The
/// detail is also reported on `unseen`, views the choice did not look at.
pub fn add_fur(
    model: &BodyModel,
    avatar: &Avatar,
    refs: &[Reference],
    unseen: &[Reference],
    max: usize,
    seed: u64,
) -> Result<(Avatar, FurReport), StyleError> {
    let strands = Strands::grow(model, avatar, max, seed)?;
    let mut raster = Rasterizer::default();
    let (before, input) = measure(&avatar.gaussians, refs, &mut raster)?;
    let at = |c: f32, raster: &mut Rasterizer| -> Result<f64, StyleError> {
        Ok(measure(&strands.onto(&avatar.gaussians, c), refs, raster)?.0)
    };
    // Detail grows with the contrast: bisect for the input's.
    let (mut lo, mut hi) = (0.0f32, MAX_CONTRAST);
    let contrast = if at(hi, &mut raster)? <= input {
        hi
    } else if at(lo, &mut raster)? >= input {
        lo
    } else {
        for _ in 0..SEARCH_STEPS {
            let mid = 0.5 * (lo + hi);
            if at(mid, &mut raster)? < input {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    let g = strands.onto(&avatar.gaussians, contrast);
    let after = measure(&g, refs, &mut raster)?.0;
    let (unseen_before, unseen_input) = measure(&avatar.gaussians, unseen, &mut raster)?;
    let unseen_after = measure(&g, unseen, &mut raster)?.0;
    let mut skinning = avatar.skinning.clone();
    let added = strands.onto(&Gaussians::new(g.sh_degree), contrast);
    skinning.extend_like(
        &FaceFrames::compute(&avatar.rest_verts, &avatar.faces),
        &added,
        &strands.source,
    );
    let out = Avatar {
        gaussians: g,
        skinning,
        provenance: format!(
            "{{\"fur\":{{\"strands\":{},\"contrast\":{contrast}}},\"from\":{}}}",
            strands.means.len(),
            avatar.provenance
        ),
        ..avatar.clone()
    };
    Ok((
        out,
        FurReport {
            strands: strands.means.len(),
            contrast,
            detail_input: input,
            detail_before: before,
            detail_after: after,
            unseen_input,
            unseen_before,
            unseen_after,
        },
    ))
}
