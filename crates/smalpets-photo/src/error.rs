//! Everything that can go wrong on the photo path, each a sentence naming the input.

use std::path::PathBuf;

/// Errors of the single-photo backend.
#[derive(Debug, thiserror::Error)]
pub enum PhotoError {
    /// The photo (or mask) could not be read or decoded.
    #[error("{}: {problem}", path.display())]
    Read { path: PathBuf, problem: String },
    /// The photo is too small to segment.
    #[error("{}: the photo is {w}×{h} px; segmentation needs at least {min} px on each side", path.display(), min = crate::segment::MIN_SIDE)]
    TooSmall { path: PathBuf, w: u32, h: u32 },
    /// The given mask does not have the photo's size.
    #[error("{}: the given mask is {}×{} px but the photo is {}×{} px; the mask must have the photo's size", path.display(), mask.0, mask.1, photo.0, photo.1)]
    MaskSize {
        path: PathBuf,
        mask: (u32, u32),
        photo: (u32, u32),
    },
    /// The mask is empty.
    #[error("{}: {how}", path.display())]
    NoForeground { path: PathBuf, how: &'static str },
    /// Automatic segmentation found several animal-sized regions.
    #[error("{}: the photo seems to show more than one animal (several separate foreground regions of similar size); crop it to one animal, or pass --rect or --mask", path.display())]
    SeveralAnimals { path: PathBuf },
    /// A rectangle that does not parse.
    #[error("`{text}` is not a rectangle: expected x,y,w,h in pixels, w and h above 0")]
    RectSyntax { text: String },
    /// A rectangle that leaves the photo.
    #[error("{}: the rectangle {},{},{},{} reaches outside the {w}×{h} px photo", path.display(), rect.x, rect.y, rect.w, rect.h)]
    RectOutside {
        path: PathBuf,
        rect: crate::segment::Rect,
        w: u32,
        h: u32,
    },
    /// The keypoint file is not StanfordExtra / SMALify JSON.
    #[error("the keypoint file {}: {problem}", path.display())]
    Keypoints { path: PathBuf, problem: String },
    /// The fit schedule names no starting pose the model can take.
    #[error("the body fit has no starting pose that exists for this body model")]
    NoHypothesis,
    /// The salient-object network failed on the photo.
    #[error("{}: automatic segmentation failed", path.display())]
    Model {
        path: PathBuf,
        source: smalpets_models::ModelError,
    },
    /// Posing the body model failed (a model/parameter mismatch).
    #[error("the body fit to the photo failed")]
    Body(#[from] smalpets_smal::SmalError),
    /// Posing an avatar's Gaussians failed (an avatar that does not fit its body model).
    #[error("posing the avatar failed")]
    Rig(#[from] smalpets_rig::RigError),
    /// Rendering the body's silhouette failed.
    #[error("rendering the fitted body failed")]
    Render(#[from] smalpets_raster::RasterError),
}
