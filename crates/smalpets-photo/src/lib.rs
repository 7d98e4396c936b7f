//! The weight-free single-photo backend (DESIGN.md "What replaces the GPU generative
//! models"): the pet's foreground, a SMAL body fitted to its silhouette, and the photo
//! projected onto that body as a textured proxy asset for the normal fitting pipeline.

pub mod camera;
pub mod error;
pub mod keypoints;
pub mod mask_box;
pub mod overlay;
pub mod proxy;
pub mod segment;
pub mod silhouette_fit;
pub mod subdivide;
pub mod texture;

pub use error::PhotoError;
