//! Shape edits through the body model (the paper's "puppy" edit, made by the body rather
//! than by diffusion): a new β for the avatar's body, the Gaussians carried onto the new
//! rest shape through their face frames, and the skinning baked again on it, so the
//! edited avatar poses and plays every motion as a fitted one does.
//!
//! Presets change the built-in model's named proportions relative to the avatar's own
//! (a puppy of a husky is still a husky's puppy); `NAME=VALUE` sets one β directly, by
//! its name on the built-in model or as `beta<K>` on any model.

use smalpets_rig::avatar::Avatar;
use smalpets_rig::skinning::{FaceFrames, FaceSkinning};
use smalpets_smal::quadruped::{self, ShapeParam};
use smalpets_smal::{BodyModel, Lbs};
use smalpets_splat::Gaussians;

use crate::StyleError;

/// A named shape edit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShapePreset {
    /// Larger head, shorter snout, neck and legs, a rounder, shorter body.
    Puppy,
    /// Thicker body, legs and tail, a shorter neck.
    Chunky,
    /// Thinner body, legs and tail on longer legs.
    Slim,
}

impl ShapePreset {
    pub const ALL: [ShapePreset; 3] = [ShapePreset::Puppy, ShapePreset::Chunky, ShapePreset::Slim];

    pub fn name(self) -> &'static str {
        match self {
            ShapePreset::Puppy => "puppy",
            ShapePreset::Chunky => "chunky",
            ShapePreset::Slim => "slim",
        }
    }

    pub fn parse(name: &str) -> Result<Self, StyleError> {
        let key = name.trim().to_ascii_lowercase();
        Self::ALL
            .into_iter()
            .find(|s| s.name() == key)
            .ok_or_else(|| StyleError::UnknownShape {
                name: name.to_string(),
                list: Self::ALL.map(Self::name).join(", "),
            })
    }

    /// Multipliers of the avatar's proportions, by direction name.
    fn factors(self) -> &'static [(&'static str, f32)] {
        match self {
            ShapePreset::Puppy => &[
                ("head_size", 1.3),
                ("snout_length", 0.6),
                ("leg_length", 0.78),
                ("neck_length", 0.75),
                ("body_length", 0.85),
                ("girth", 1.12),
                ("ear_size", 1.15),
                ("tail_length", 0.8),
                ("leg_thickness", 1.1),
            ],
            ShapePreset::Chunky => &[
                ("girth", 1.3),
                ("leg_thickness", 1.15),
                ("neck_length", 0.9),
                ("tail_thickness", 1.25),
                ("head_size", 1.05),
            ],
            ShapePreset::Slim => &[
                ("girth", 0.8),
                ("leg_thickness", 0.8),
                ("leg_length", 1.12),
                ("body_length", 1.06),
                ("neck_length", 1.1),
                ("tail_thickness", 0.85),
            ],
        }
    }
}

/// The smallest proportion an edit may leave (a fifth of the reference), so that no
/// part folds through itself.
const MIN_PROPORTION: f32 = 0.2;

/// The named directions of `model`, or why there are none.
fn directions(model: &BodyModel, asked: &str) -> Result<&'static [ShapeParam], StyleError> {
    quadruped::named_shapes(model).ok_or_else(|| StyleError::UnnamedShapes {
        model: model.name.clone(),
        asked: asked.to_string(),
    })
}

/// β after `preset`, from the avatar's `betas`.
pub fn preset_betas(
    model: &BodyModel,
    betas: &[f32],
    preset: ShapePreset,
) -> Result<Vec<f32>, StyleError> {
    let dirs = directions(model, preset.name())?;
    let mut out = full(betas, dirs.len());
    for &(name, factor) in preset.factors() {
        let k = dirs
            .iter()
            .position(|d| d.name == name)
            .expect("presets name the built-in model's directions");
        let now = 1.0 + dirs[k].step * out[k];
        out[k] = ((now * factor).max(MIN_PROPORTION) - 1.0) / dirs[k].step;
    }
    Ok(out)
}

/// β with one coefficient set: `name` is a direction of the built-in model
/// (`head_size`) or `beta<K>` (0-based) on any model.
pub fn set_beta(
    model: &BodyModel,
    betas: &[f32],
    name: &str,
    value: f32,
) -> Result<Vec<f32>, StyleError> {
    let k = model.num_betas();
    let index = match name.strip_prefix("beta").map(str::parse::<usize>) {
        Some(Ok(i)) => i,
        _ => {
            let dirs = directions(model, name)?;
            dirs.iter().position(|d| d.name == name).ok_or_else(|| {
                StyleError::UnknownDirection {
                    name: name.to_string(),
                    list: dirs.iter().map(|d| d.name).collect::<Vec<_>>().join(", "),
                }
            })?
        }
    };
    if index >= k {
        return Err(StyleError::DirectionOutOfRange {
            name: name.to_string(),
            count: k,
        });
    }
    if !value.is_finite() {
        return Err(StyleError::BadShapeValue(name.to_string()));
    }
    let mut out = full(betas, k);
    out[index] = value;
    if let Some(dirs) = quadruped::named_shapes(model) {
        let floor = (MIN_PROPORTION - 1.0) / dirs[index].step;
        out[index] = out[index].max(floor);
    }
    Ok(out)
}

fn full(betas: &[f32], k: usize) -> Vec<f32> {
    let mut out = betas.to_vec();
    out.resize(k.max(out.len()), 0.0);
    out
}

/// `avatar` with the body shape `betas`: the fitted pose kept, every Gaussian carried
/// with its faces onto the new rest shape, and the skinning baked again there.
///
/// The new rest mesh is the old one plus the change LBS makes, so whatever the fit
/// left on the mesh beyond its parameters stays.
pub fn reshape(model: &BodyModel, avatar: &Avatar, betas: &[f32]) -> Result<Avatar, StyleError> {
    let mut params = avatar.params.clone();
    params.betas = betas.to_vec();
    let mut lbs = Lbs::new();
    let before = lbs.forward(model, &avatar.params)?.verts.clone();
    let after = lbs.forward(model, &params)?.verts.clone();
    let verts: Vec<f32> = avatar
        .rest_verts
        .iter()
        .zip(before.iter().zip(&after))
        .map(|(v, (b, a))| v + (a - b))
        .collect();
    let frames = FaceFrames::compute(&verts, &avatar.faces);
    let mut g = Gaussians::new(0);
    avatar.skinning.reshape(&avatar.gaussians, &frames, &mut g);
    let skinning = FaceSkinning::bake(&verts, &avatar.faces, &g, avatar.skinning.k);
    Ok(Avatar {
        params,
        rest_verts: verts,
        gaussians: g,
        skinning,
        provenance: format!("{{\"shape\":{:?},\"from\":{}}}", betas, avatar.provenance),
        ..avatar.clone()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_scale_the_avatars_own_proportions_and_names_set_one_beta() {
        let m = quadruped::builtin();
        let husky = m.family("dog").unwrap().mean.clone();
        let puppy = preset_betas(m, &husky, ShapePreset::Puppy).unwrap();
        let p0 = quadruped::proportions(&husky);
        let p1 = quadruped::proportions(&puppy);
        let head = 4;
        assert!((p1[head] / p0[head] - 1.3).abs() < 1e-5);
        assert!((p1[5] / p0[5] - 0.6).abs() < 1e-5, "snout");
        assert_eq!(p1[9], p0[9], "tail thickness is left alone");
        let set = set_beta(m, &husky, "ear_size", 2.0).unwrap();
        assert_eq!(set[6], 2.0);
        assert_eq!(set_beta(m, &husky, "beta6", 2.0).unwrap(), set);
        // No proportion goes below a fifth of the reference.
        let tiny = set_beta(m, &husky, "leg_length", -100.0).unwrap();
        assert!((quadruped::proportions(&tiny)[0] - MIN_PROPORTION).abs() < 1e-5);
        assert!(matches!(
            set_beta(m, &husky, "wings", 1.0),
            Err(StyleError::UnknownDirection { .. })
        ));
        assert!(matches!(
            set_beta(m, &husky, "beta10", 1.0),
            Err(StyleError::DirectionOutOfRange { .. })
        ));
        assert!(ShapePreset::parse("Puppy").is_ok());
        assert!(ShapePreset::parse("giant").is_err());
    }
}
