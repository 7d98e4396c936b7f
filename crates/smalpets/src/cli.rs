//! Command-line arguments (clap). Each subcommand's arguments live beside its code in
//! `cmd/`; this file only names the subcommands and the help text that ties them together.

use clap::{Parser, Subcommand};

/// Turn a photo of a pet, or the 3D asset an image-to-3D model made from it, into an
/// animatable 3D Gaussian-splat avatar bound to the SMAL animal body model.
///
/// The pipeline: import an asset (or a photo) -> render a multi-view dataset -> fit SMAL
/// and Gaussians (Stage I bound, Stage II unbound) -> bake skinning -> pose, animate,
/// render and export. Everything runs on the CPU.
///
/// Body model: a built-in procedural quadruped by default; `--smal FILE` (or the
/// SMALPETS_SMAL environment variable) selects a SMAL pickle or a smalpets model file.
#[derive(Debug, Parser)]
#[command(name = "smalpets", version, about, long_about, max_term_width = 100)]
pub struct Cli {
    /// Worker threads for every command that computes (fits, renders, exports): a shared
    /// machine, a batch runner or a server gives each job its share. Default: one per
    /// core (or RAYON_NUM_THREADS).
    #[arg(long, global = true, value_name = "N")]
    pub threads: Option<usize>,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the built-in demo: pictures of the built-in quadruped, a fit of a dog it makes itself, and its walking GIF.
    Demo(crate::cmd::demo::Args),
    /// Inspect, convert, build and pose body models.
    #[command(subcommand)]
    Model(crate::cmd::model::ModelCommand),
    /// Inspect a 3D asset (glTF/GLB, OBJ, PLY, 3DGS PLY).
    #[command(subcommand)]
    Asset(crate::cmd::asset::AssetCommand),
    /// Render the pseudo-ground-truth multi-view dataset of an asset.
    Views(crate::cmd::views::Args),
    /// Fit an animatable avatar to an asset or a views folder (registration, Stage I, Stage II, skinning).
    Fit(crate::cmd::fit::Args),
    /// Fit many avatars from a manifest (CSV or JSONL), each into OUT/ID/: re-runs skip
    /// what is done, failures are recorded and the batch goes on, --shard I/N (or a Slurm
    /// array, a Kubernetes Indexed Job) splits it across machines.
    Batch(crate::cmd::batch::Args),
    /// Show what an avatar file holds.
    Info(crate::cmd::info::Args),
    /// Export an avatar: 3DGS PLY or .splat (per frame for a motion), rigged glTF with
    /// animations, or a KHR_gaussian_splatting GLB.
    Export(crate::cmd::export::Args),
    /// Pose an avatar (joint rotations by name or a pose file) and write a picture or PLY.
    Pose(crate::cmd::pose::Args),
    /// List the motion library, or check its quality on an avatar.
    Motions(crate::cmd::motions::Args),
    /// Play a motion on an avatar and write a GIF, an MP4 or PNG frames.
    Animate(crate::cmd::animate::Args),
    /// Repose an avatar to a photo of a pet in the wanted pose, or to a phrase ("sit",
    /// "give a paw", "look left"): writes the pose, a motion to it and a GIF of it.
    Repose(crate::cmd::repose::Args),
    /// Track a pet video (a folder of frames, or a video through ffmpeg) with an avatar's
    /// body: a motion any avatar can play, and the frames with the fit over them.
    Track(crate::cmd::track::Args),
    /// Look at, pose and play avatars in the browser: a local web viewer (orbit, joint
    /// sliders, motions, downloads), bound to 127.0.0.1.
    Serve(crate::cmd::serve::Args),
    /// Restyle an avatar (marble, toon, manga, gold, bronze, or free text naming one):
    /// a new avatar that poses and plays every motion as the original.
    Restyle(crate::cmd::restyle::Args),
    /// Render an avatar: a still picture or a turntable.
    Render(crate::cmd::render::Args),
    /// List and install the learned models (the salient-object segmenter of `fit --image`).
    #[command(subcommand)]
    Models(crate::cmd::models::ModelsCommand),
    /// Measure the speed of the hot paths (rasterizer, LBS, animation frames).
    #[command(subcommand)]
    Bench(crate::cmd::bench::BenchCommand),
}
