//! The smalpets pipeline as a library: what the `smalpets` command line, `batch`, a
//! viewer or any embedding program call to turn an input into an avatar and to show it.
//!
//! - [`fit_avatar`]: an asset, a views folder or a photo ([`FitInput`]) in, an avatar
//!   folder out, in named steps, reporting [`events::Event`]s and stopping when a
//!   [`events::Cancel`] is raised; the folder appears whole or not at all.
//! - [`generators`]: the generative models users run themselves (image-to-3D, image
//!   edits, video to meshes), as configured commands the pipeline runs and checks.
//! - [`views`]: an asset's pseudo-ground-truth dataset; [`photo`]: a photo's foreground,
//!   body and textured proxy (also what `repose --target` and `track` read frames with).
//! - What every front end writes: pictures ([`picture`], [`caption`]), body meshes
//!   ([`mesh_out`]), animation frames ([`playback`] renders them, [`stage`] frames the
//!   cameras, [`sink`] writes GIF, MP4 or PNG frames).
//!
//! ```no_run
//! use smalpets_pipeline::events::{Cancel, Event};
//! use smalpets_pipeline::{CHECKPOINT_EVERY, FitInput, FitRequest, fit_avatar};
//!
//! let model = smalpets_smal::quadruped::builtin();
//! let request = FitRequest {
//!     input: FitInput::Asset("dog.glb".into()),
//!     family: "dog".into(),
//!     options: smalpets_fit::options::FitOptions::preset(smalpets_fit::options::Preset::Fast),
//!     output: "dog-avatar".into(),
//!     checkpoint_every: CHECKPOINT_EVERY,
//!     resume: false,
//!     model_source: "built-in".into(),
//! };
//! let on = |e: Event| {
//!     if let Event::Note(text) = e {
//!         eprintln!("{text}");
//!     }
//! };
//! let done = fit_avatar(model, &request, &on, &Cancel::new())?;
//! println!("Stage II {:.1} dB, {}", done.stage2_psnr, done.output.display());
//! # Ok::<(), anyhow::Error>(())
//! ```
//!
//! Errors are `anyhow` errors carrying the file and the problem in one sentence: this
//! layer joins every crate below it, and its callers print or record the message.

pub mod caption;
pub mod events;
mod fit;
pub mod generators;
pub mod mesh_out;
mod phases;
pub mod photo;
pub mod picture;
pub mod playback;
pub mod sink;
pub mod stage;
pub mod views;

pub use fit::{CHECKPOINT_EVERY, FitInput, FitRequest, FitSummary, checkpoint_path, fit_avatar};
