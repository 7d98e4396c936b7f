//! One module per subcommand; `run` dispatches.

pub mod animate;
pub mod asset;
pub mod batch;
pub mod bench;
pub mod body_model;
pub mod demo;
pub mod export;
pub mod fit;
pub mod info;
pub mod model;
pub mod models;
pub mod motions;
pub mod pose;
pub mod progress;
pub mod render;
pub mod repose;
pub mod restyle;
pub mod serve;
pub mod track;
pub mod views;

use crate::cli::{Cli, Command};

pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Demo(a) => demo::run(a),
        Command::Model(c) => model::run(c),
        Command::Asset(c) => asset::run(c),
        Command::Views(a) => views::run(a),
        Command::Fit(a) => fit::run(a),
        Command::Batch(a) => batch::run(a),
        Command::Info(a) => info::run(a),
        Command::Export(a) => export::run(a),
        Command::Pose(a) => pose::run(a),
        Command::Motions(a) => motions::run(a),
        Command::Animate(a) => animate::run(a),
        Command::Render(a) => render::run(a),
        Command::Repose(a) => repose::run(a),
        Command::Track(a) => track::run(a),
        Command::Serve(a) => serve::run(a),
        Command::Restyle(a) => restyle::run(a),
        Command::Models(c) => models::run(c),
        Command::Bench(c) => bench::run(c),
    }
}
