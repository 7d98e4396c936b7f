//! The avatar in a browser. [`payload`] packs an avatar, its body and its motions for
//! the page; [`page`] holds the page (HTML, the WebGL2 renderer and the skinning worker,
//! embedded at build time: no CDN, no network) and writes the one-file HTML export;
//! [`server`] is `smalpets serve`, a local HTTP server of the page, the payloads and
//! the downloads.
//!
//! The page skins the Gaussians itself, in a worker, by the paper's face-based skinning
//! (`smalpets-rig::skinning`): LBS of the body, face frames, the K face-weighted carry of
//! each Gaussian. The `viewer` test compares its skinned means with the Rust rig's.

pub mod error;
pub mod page;
pub mod payload;
pub mod server;

pub use error::ViewerError;
