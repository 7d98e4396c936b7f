//! SMAL-format animal body models.
//!
//! Start from [`BodyModel`]: the template mesh, shape space, skeleton and skinning of a
//! SMAL-style model, whichever of the three sources it came from (the official pickle,
//! the builder, or the built-in procedural quadruped).

pub mod builder;
pub mod error;
pub mod format;
pub mod lbs;
pub mod losses;
pub mod mesh_distance;
pub mod model;
pub mod pickle;
pub mod priors;
pub mod quadruped;
pub mod rotation;
pub mod synthetic;
mod validate;

pub use error::SmalError;
pub use format::{load_model, read_model, save_model};
pub use lbs::{BodyParams, Lbs, ParamGrads, Posed};
pub use model::{
    BodyModel, LEGS, Leg, PosePrior, SMAL_JOINT_NAMES, SMAL_PARENTS, ShapeFamily, SparseRows,
};
