//! Choosing the body model: `--smal FILE` (or `SMALPETS_SMAL`) names a smalpets model file
//! or an official SMAL pickle; without either, the built-in procedural quadruped. Every
//! subcommand that poses a body flattens [`SmalArg`] so they all choose alike.

use std::borrow::Cow;
use std::path::PathBuf;

use smalpets_smal::BodyModel;

/// The `--smal` option shared by the subcommands that need a body model.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct SmalArg {
    /// Body model: a smalpets model file (.safetensors) or an official SMAL pickle (.pkl).
    /// Default: the SMALPETS_SMAL environment variable if set, else the built-in
    /// procedural quadruped.
    #[arg(long, value_name = "FILE")]
    pub smal: Option<PathBuf>,
}

impl SmalArg {
    /// The model file chosen by `--smal` or `SMALPETS_SMAL` (an empty variable counts as
    /// unset), or `None` for the built-in model.
    pub fn path(&self) -> Option<PathBuf> {
        self.smal.clone().or_else(|| {
            std::env::var_os("SMALPETS_SMAL")
                .filter(|v| !v.is_empty())
                .map(PathBuf::from)
        })
    }

    /// The chosen model: borrowed when built-in, read from disk otherwise.
    pub fn load(&self) -> anyhow::Result<Cow<'static, BodyModel>> {
        match &self.path() {
            None => Ok(Cow::Borrowed(smalpets_smal::quadruped::builtin())),
            Some(p) => {
                let m = smalpets_smal::load_model(p)?;
                Ok(Cow::Owned(m))
            }
        }
    }

    /// How the model was chosen, for messages.
    pub fn describe(&self) -> String {
        match &self.path() {
            None => "built-in; choose another with --smal FILE or SMALPETS_SMAL".into(),
            Some(p) => p.display().to_string(),
        }
    }
}
