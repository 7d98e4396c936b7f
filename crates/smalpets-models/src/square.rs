//! What the two networks share: a region of the photo squashed to the network's square
//! input, laid out as one planar 1×3×side×side tensor, and run on rayon's pool.

use std::path::Path;

use image::{Rgba, RgbaImage, imageops};
use tract_linalg::multithread::{Executor, multithread_tract_scope};
use tract_onnx::prelude::*;

use crate::ModelError;

/// A model loaded and optimised for its fixed input.
pub(crate) type Plan = std::sync::Arc<TypedRunnableModel>;

/// The part of `photo` inside `(x0, y0, x1, y1)` (photo pixels) squashed to
/// `side`×`side` with `filter`.
pub(crate) fn squashed(
    photo: &RgbaImage,
    (x0, y0, x1, y1): (u32, u32, u32, u32),
    side: usize,
    filter: imageops::FilterType,
) -> RgbaImage {
    let crop = imageops::crop_imm(photo, x0, y0, x1 - x0, y1 - y0).to_image();
    imageops::resize(&crop, side as u32, side as u32, filter)
}

/// Runs `plan` (loaded from `path`, named in errors) on the square image `small` as a
/// planar input whose channel `c` at a pixel is `value(pixel, c)`. On rayon's pool, so
/// that the matrix products use every core `--threads` allows (tract runs
/// single-threaded unless told).
pub(crate) fn run_planar(
    plan: &Plan,
    path: &Path,
    small: &RgbaImage,
    value: impl Fn(&Rgba<u8>, usize) -> f32,
) -> Result<TVec<TValue>, ModelError> {
    let side = small.width() as usize;
    let mut input = vec![0.0f32; 3 * side * side];
    for (i, p) in small.pixels().enumerate() {
        for c in 0..3 {
            input[c * side * side + i] = value(p, c);
        }
    }
    let run = |source| ModelError::Run {
        path: path.to_path_buf(),
        source,
    };
    let tensor = Tensor::from_shape(&[1, 3, side, side], &input).map_err(run)?;
    multithread_tract_scope(Executor::RayonGlobal, || plan.run(tvec!(tensor.into()))).map_err(run)
}
