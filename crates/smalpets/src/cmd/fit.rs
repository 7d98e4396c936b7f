//! `smalpets fit`: an asset, a views folder or a photo in, an animatable avatar out.
//! The flags become a `smalpets_pipeline::FitRequest`; the pipeline runs it
//! (`smalpets_pipeline::fit_avatar`, whose documentation lists the output folder) and
//! this module draws its events.

use std::path::PathBuf;

use anyhow::Context;
use serde_json::Value;
use smalpets_fit::options::{FitOptions, Preset};
use smalpets_photo::segment::Rect;
use smalpets_pipeline::events::Cancel;
use smalpets_pipeline::generators::Generators;
use smalpets_pipeline::photo::PhotoInput;
use smalpets_pipeline::{CHECKPOINT_EVERY, FitInput, FitRequest, fit_avatar};

use super::body_model::SmalArg;
use super::progress::Display;

#[derive(Debug, clap::Args)]
#[command(group = clap::ArgGroup::new("input").required(true).args(["asset", "views", "image"]))]
pub struct Args {
    /// A 3D asset of the animal (.glb, .gltf, .obj, .ply, 3DGS .ply): its views are
    /// rendered first.
    #[arg(long)]
    pub asset: Option<PathBuf>,
    /// A views folder written by `smalpets views` (or any nerfstudio transforms.json).
    #[arg(long)]
    pub views: Option<PathBuf>,
    #[command(flatten)]
    pub photo: PhotoArgs,
    #[command(flatten)]
    pub smal: SmalArg,
    /// Shape family: its prior guides registration and the fit (cat, dog, horse, ...).
    #[arg(long, default_value = "dog")]
    pub family: String,
    /// Schedule: fast (seconds, previews), default (minutes), paper (15k + 25k iterations).
    #[arg(long, value_enum, default_value = "default")]
    pub preset: PresetArg,
    /// Override any fit option by its name in report.json's "options", e.g.
    /// `--option weights.dist=5 --option stage2_iters=3000 --option lr.means=2e-4`.
    #[arg(long = "option", value_name = "NAME=VALUE")]
    pub options: Vec<String>,
    /// Random seed (the same inputs and seed give the same avatar).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder (must not exist, or be empty).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Save the fit's state every this-many iterations to OUTPUT.checkpoint (0: never).
    #[arg(long, default_value_t = CHECKPOINT_EVERY, value_name = "N")]
    pub checkpoint_every: usize,
    /// Continue a killed fit from OUTPUT.checkpoint (same inputs and options).
    #[arg(long)]
    pub resume: bool,
    /// Print nothing but errors.
    #[arg(long)]
    pub quiet: bool,
    /// Print progress as JSON lines on stdout instead of progress bars.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum PresetArg {
    Fast,
    Default,
    Paper,
}

impl From<PresetArg> for Preset {
    fn from(p: PresetArg) -> Self {
        match p {
            PresetArg::Fast => Preset::Fast,
            PresetArg::Default => Preset::Default,
            PresetArg::Paper => Preset::Paper,
        }
    }
}

/// The preset's options with `--option NAME=VALUE` overrides applied by name.
pub fn resolve_options(
    preset: Preset,
    seed: u64,
    overrides: &[String],
) -> anyhow::Result<FitOptions> {
    let mut opts = FitOptions::preset(preset);
    opts.seed = seed;
    let mut v = serde_json::to_value(&opts).expect("options serialise");
    for o in overrides {
        let (name, value) = o
            .split_once('=')
            .with_context(|| format!("--option {o:?} is not NAME=VALUE"))?;
        let mut slot = &mut v;
        for part in name.split('.') {
            slot = slot
                .get_mut(part)
                .with_context(|| format!("--option {name}: there is no fit option `{name}` (see report.json \"options\" for the names)"))?;
        }
        let parsed: Value =
            serde_json::from_str(value).unwrap_or_else(|_| Value::String(value.to_string()));
        *slot = parsed;
    }
    serde_json::from_value(v)
        .map_err(|e| anyhow::anyhow!("--option values do not fit the options: {e}"))
}

/// The photo input of `smalpets fit`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct PhotoArgs {
    /// A photo of one animal (PNG with alpha, or any photo with --mask, or a photo for
    /// automatic segmentation): a textured body proxy is made from it first.
    #[arg(long)]
    pub image: Option<PathBuf>,
    /// The animal's mask for --image, of the photo's size: grey (≥ 128 = animal), or a
    /// cut-out whose alpha is the mask.
    #[arg(long, requires = "image")]
    pub mask: Option<PathBuf>,
    /// A rectangle x,y,w,h (pixels) around the animal, seeding automatic segmentation.
    #[arg(long, requires = "image", value_parser = parse_rect)]
    pub rect: Option<Rect>,
    /// 2D keypoints for --image (StanfordExtra / SMALify JSON), extra terms of the body fit.
    #[arg(long, requires = "image")]
    pub keypoints: Option<PathBuf>,
    /// The salient-object model for automatic segmentation (an ONNX file of a model
    /// `smalpets models list` names); default: the installed models together (u2net and
    /// u2netp, their maps averaged), else the weight-free graph cut alone.
    #[arg(long, requires = "image", value_name = "FILE")]
    pub seg_model: Option<PathBuf>,
    /// Re-pose the body fitted to --image to the neutral standing pose before texturing
    /// and training (animations then start from a clean rest pose).
    #[arg(long, requires = "image")]
    pub canonical: bool,
    /// Turn --image into a 3D asset with your own image-to-3D model first (TripoSG,
    /// TRELLIS, SAM 3D, ...): the generator of this name in the generators config, e.g.
    /// `image_to_3d = ["python", "run_triposg.py", "--image", "{input}", "--out", "{output}"]`
    /// (the arguments a list, run without a shell; {output} is a .glb unless the entry's
    /// `ext` says otherwise). The fit goes on with the asset it writes.
    #[arg(long, requires = "image", value_name = "NAME", conflicts_with_all = ["mask", "rect", "keypoints", "canonical", "seg_model"])]
    pub generator: Option<String>,
    /// The generators config (TOML). Default: SMALPETS_CONFIG, else generators.toml in
    /// the user's config folder (~/.config/smalpets/).
    #[arg(long, requires = "generator", value_name = "FILE")]
    pub config: Option<PathBuf>,
}

pub fn parse_rect(s: &str) -> Result<Rect, String> {
    s.parse()
        .map_err(|e: smalpets_photo::PhotoError| e.to_string())
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let options = resolve_options(a.preset.into(), a.seed, &a.options)?;
    let model = a.smal.load()?;
    let input = match (a.asset, a.views, a.photo.image) {
        (Some(p), _, _) => FitInput::Asset(p),
        (None, Some(v), _) => FitInput::Views(v),
        (None, None, Some(image)) if a.photo.generator.is_some() => {
            let name = a.photo.generator.as_deref().expect("checked");
            let generator = Generators::load(a.photo.config.as_deref())?
                .get(name)?
                .clone();
            FitInput::Generated { image, generator }
        }
        (None, None, Some(image)) => FitInput::Photo(PhotoInput {
            image,
            mask: a.photo.mask,
            rect: a.photo.rect,
            keypoints: a.photo.keypoints,
            seg_model: a.photo.seg_model,
            canonical: a.photo.canonical,
        }),
        (None, None, None) => unreachable!("clap requires --asset, --views or --image"),
    };
    let request = FitRequest {
        input,
        family: a.family,
        options,
        output: a.output,
        checkpoint_every: a.checkpoint_every,
        resume: a.resume,
        model_source: a.smal.describe(),
    };
    let show = Display::new(a.quiet, a.json);
    let done = fit_avatar(&model, &request, &|e| show.event(e), &Cancel::new());
    show.finish();
    done.map(|_| ())
}
