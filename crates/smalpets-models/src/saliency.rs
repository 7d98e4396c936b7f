//! A salient-object network (U²-Net) run on tract-onnx: what stands out in a photo, as a
//! probability per pixel. rembg's preprocessing is kept exactly (the photo squashed to
//! 320×320 with a Lanczos filter, divided by its brightest value, ImageNet mean and
//! deviation), so the maps are those the weights were measured with; the first output is
//! min–max stretched as rembg does.

use std::path::{Path, PathBuf};

use image::{RgbaImage, imageops};
use tract_onnx::prelude::*;

use crate::ModelError;
use crate::registry::ENSEMBLE;
use crate::square::{Plan, run_planar, squashed};
use crate::store::{installed, lookup, read_known};

/// The network's input side.
pub const SIDE: usize = 320;
const MEAN: [f32; 3] = [0.485, 0.456, 0.406];
const STD: [f32; 3] = [0.229, 0.224, 0.225];

/// A loaded salient-object network.
pub struct SaliencyNet {
    plan: Plan,
    path: PathBuf,
    pub name: &'static str,
}

/// A saliency map: `SIDE`×`SIDE` values in 0..=1 over the region it was predicted on.
#[derive(Clone, Debug)]
pub struct SaliencyMap {
    pub values: Vec<f32>,
}

impl SaliencyMap {
    /// The map at `(u, v)` in 0..1 × 0..1 of its region, bilinear between cell centres.
    pub fn at(&self, u: f32, v: f32) -> f32 {
        let n = SIDE as f32;
        let (x, y) = (
            (u * n - 0.5).clamp(0.0, n - 1.0),
            (v * n - 0.5).clamp(0.0, n - 1.0),
        );
        let (x0, y0) = (x.floor() as usize, y.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(SIDE - 1), (y0 + 1).min(SIDE - 1));
        let (fx, fy) = (x - x0 as f32, y - y0 as f32);
        let g = |x: usize, y: usize| self.values[y * SIDE + x];
        (g(x0, y0) * (1.0 - fx) + g(x1, y0) * fx) * (1.0 - fy)
            + (g(x0, y1) * (1.0 - fx) + g(x1, y1) * fx) * fy
    }
}

impl SaliencyNet {
    /// The installed model called `name`, or `Ok(None)` when it is not installed.
    pub fn installed(name: &str) -> Result<Option<Self>, ModelError> {
        let spec = lookup(name)?;
        installed(spec).map(|p| Self::from_file(&p)).transpose()
    }

    /// Every installed model of the [`ENSEMBLE`], in its order (empty when none is).
    pub fn ensemble() -> Result<Vec<Self>, ModelError> {
        ENSEMBLE
            .iter()
            .filter_map(|name| Self::installed(name).transpose())
            .collect()
    }

    /// Loads an ONNX salient-object model with U²-Net's input and output (1×3×320×320 in,
    /// the map first out). A file of a known model's size must be that model (its hash
    /// is checked); any other is the user's own.
    pub fn from_file(path: &Path) -> Result<Self, ModelError> {
        let (bytes, spec) = read_known(path)?;
        let onnx = |source| ModelError::Onnx {
            path: path.to_path_buf(),
            source,
        };
        let plan = tract_onnx::onnx()
            .model_for_read(&mut bytes.as_slice())
            .and_then(|m| {
                m.with_input_fact(0, f32::fact([1, 3, SIDE, SIDE]).into())?
                    .into_optimized()?
                    .into_runnable()
            })
            .map_err(onnx)?;
        Ok(SaliencyNet {
            plan,
            path: path.to_path_buf(),
            name: spec.map_or("own model", |s| s.name),
        })
    }

    /// The saliency of the part of `photo` inside `(x0, y0, x1, y1)` (photo pixels).
    pub fn predict(
        &self,
        photo: &RgbaImage,
        (x0, y0, x1, y1): (u32, u32, u32, u32),
    ) -> Result<SaliencyMap, ModelError> {
        let small = squashed(
            photo,
            (x0, y0, x1, y1),
            SIDE,
            imageops::FilterType::Lanczos3,
        );
        let brightest = small
            .pixels()
            .flat_map(|p| p.0[..3].iter().copied())
            .max()
            .unwrap_or(0)
            .max(1) as f32;
        let out = run_planar(&self.plan, &self.path, &small, |p, c| {
            (p[c] as f32 / brightest - MEAN[c]) / STD[c]
        })?;
        let run = |source| ModelError::Run {
            path: self.path.clone(),
            source,
        };
        let view = out[0].to_plain_array_view::<f32>().map_err(run)?;
        let mut values: Vec<f32> = view.iter().take(SIDE * SIDE).copied().collect();
        let lo = values.iter().copied().fold(f32::INFINITY, f32::min);
        let hi = values.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let span = (hi - lo).max(1e-6);
        for v in &mut values {
            *v = (*v - lo) / span;
        }
        Ok(SaliencyMap { values })
    }
}
