//! The weight-free single-photo backend (DESIGN.md "What replaces the GPU generative
//! models"): the pet's foreground, a SMAL body fitted to its silhouette, and the photo
//! projected onto that body as a textured proxy asset for the normal fitting pipeline.

pub mod error;
pub mod segment;

pub use error::PhotoError;
