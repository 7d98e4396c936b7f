//! `smalpets serve AVATAR... [--port P] [--host H] [--open] [--allow-fit]`: the browser
//! viewer of `smalpets-viewer` over the given avatars, with every library motion, and
//! with `--allow-fit` an upload that fits a photo or an asset and adds its avatar.

use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;
use std::sync::Arc;

use smalpets_fit::options::FitOptions;
use smalpets_rig::motion;
use smalpets_viewer::payload;
use smalpets_viewer::server::{Entry, FitSettings, Server};

use super::animate::open_avatar;
use super::body_model::SmalArg;
use super::fit::PresetArg;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Avatar files (avatar.safetensors written by `smalpets fit`); the page picks
    /// among them.
    #[arg(required_unless_present = "allow_fit")]
    pub avatars: Vec<PathBuf>,
    /// Port to listen on (0: any free one).
    #[arg(long, default_value_t = 8717)]
    pub port: u16,
    /// Address to listen on. The default serves this machine only; give 0.0.0.0 to let
    /// other machines on your network in (there is no login).
    #[arg(long, default_value = "127.0.0.1")]
    pub host: IpAddr,
    /// Open the page in the default browser.
    #[arg(long)]
    pub open: bool,
    /// Let the page upload a photo (PNG, JPEG) or an asset (GLB, OBJ, PLY) of a pet and
    /// fit it; the new avatar joins the picker when the fit is done. One fit at a time.
    #[arg(long)]
    pub allow_fit: bool,
    /// Where uploads and their avatars are kept (with --allow-fit).
    #[arg(
        long,
        default_value = "smalpets-fits",
        value_name = "DIR",
        requires = "allow_fit"
    )]
    pub fits: PathBuf,
    /// Schedule of the uploads' fits (with --allow-fit).
    #[arg(long, value_enum, default_value = "fast", requires = "allow_fit")]
    pub preset: PresetArg,
    /// Shape family of the uploads' fits (cat, dog, horse, ...).
    #[arg(long, default_value = "dog", requires = "allow_fit")]
    pub family: String,
    #[command(flatten)]
    pub smal: SmalArg,
}

/// The avatars with their payloads, named after their folders (or files).
fn entries(a: &Args) -> anyhow::Result<Vec<Entry>> {
    let motions = motion::library();
    a.avatars
        .iter()
        .map(|path| {
            let (avatar, model) = open_avatar(path, &a.smal)?;
            let name = display_name(path);
            let payload = payload::build(&model, &avatar, &motions, &name)
                .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
            Ok(Entry {
                name,
                avatar,
                model: Arc::new(model.into_owned()),
                payload,
            })
        })
        .collect()
}

/// `pets/rex/avatar.safetensors` is `rex`; any other file is its stem.
pub fn display_name(path: &std::path::Path) -> String {
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned());
    match (stem.as_deref(), path.parent().and_then(|p| p.file_name())) {
        (Some("avatar"), Some(dir)) => dir.to_string_lossy().into_owned(),
        (Some(s), _) => s.to_string(),
        _ => "avatar".into(),
    }
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let entries = entries(&a)?;
    let fit = if a.allow_fit {
        Some(FitSettings {
            model: Arc::new(a.smal.load()?.into_owned()),
            options: FitOptions::preset(a.preset.into()),
            family: a.family.clone(),
            dir: a.fits.clone(),
            model_source: a.smal.describe(),
        })
    } else {
        None
    };
    let server = Server::start(entries, fit, SocketAddr::new(a.host, a.port))?;
    let url = format!("http://{}/", server.addr());
    println!(
        "serving {} avatar(s) at {url} (Ctrl-C stops)",
        a.avatars.len()
    );
    if a.open {
        let opener = if cfg!(target_os = "macos") {
            "open"
        } else {
            "xdg-open"
        };
        if std::process::Command::new(opener)
            .arg(&url)
            .spawn()
            .is_err()
        {
            eprintln!("could not start a browser ({opener}): open {url} yourself");
        }
    }
    server.wait()
}
