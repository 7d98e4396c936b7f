//! Fitting a body to outlines: the differentiable silhouette of a mesh ([`render`]) and
//! the blurred soft-IoU loss that compares it with a mask ([`loss`]). The photo fit
//! uses them on one view, the asset's body fit ([`crate::body_fit`]) on many.

pub mod loss;
pub mod render;

pub use loss::{blur, hard_iou, soft_iou_loss};
pub use render::SoftSilhouette;
