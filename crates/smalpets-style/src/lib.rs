//! Named appearance styles for an avatar, without trained weights: what the paper gets
//! from DGE's diffusion edits ("marble", "manga"), made from the avatar's own body.
//!
//! A style changes the Gaussians' colours (their SH) and may add Gaussians; it never
//! moves them, and added ones are bound to the body like the rest, so the styled avatar
//! poses and plays every motion as the original does. Patterns are laid out in the
//! body's rest frame ([`body`]), so marble's veins stay on the same fur in motion.
//!
//! - `marble`: white stone with grey veins through the body; matte.
//! - `toon`: flat colour bands; every Gaussian darkens to ink where its surface turns
//!   edge-on to the camera, which draws an outline at the silhouettes.
//! - `manga`: three inks (paper, screentone, black) and the same outlines.
//! - `gold`, `bronze`: a metal tint with a highlight where the surface faces the camera.
//!
//! The outlines and highlights are view-dependent colour in each Gaussian's SH
//! ([`sh`]); the normal is that of the face the Gaussian is bound to, in the fitted
//! pose (the SH is not turned with a posed limb, so a highlight keeps its direction).
//!
//! Free text picks a style by its words ([`from_prompt`]).

pub mod body;
pub mod fur;
pub mod lift;
pub mod noise;
pub mod paint;
pub mod sh;
pub mod shape;

use glam::Vec3;
use rayon::prelude::*;
use smalpets_rig::avatar::Avatar;
use smalpets_smal::BodyModel;
use smalpets_splat::Gaussians;
use smalpets_splat::gaussians::{SH_C0, rgb_to_sh_dc};

/// Strength of the metals' highlight (colour units where the surface faces the camera).
const HIGHLIGHT: f32 = 0.45;

/// What stops a style.
#[derive(Debug, thiserror::Error)]
pub enum StyleError {
    #[error(transparent)]
    Rig(#[from] smalpets_rig::error::RigError),
    #[error("unknown style `{0}` (choose {list})", list = names())]
    Unknown(String),
    #[error("no style matches \"{0}\": name one of {list} (or a word such as statue, cartoon, ink, golden)", list = names())]
    NoMatch(String),
    #[error(transparent)]
    Smal(#[from] smalpets_smal::SmalError),
    #[error("unknown shape `{name}` (choose {list})")]
    UnknownShape { name: String, list: String },
    #[error(
        "`{asked}` needs named shape directions, and body model `{model}` has none (its β are unnamed components): set them by number, --set-shape beta0=0.5"
    )]
    UnnamedShapes { model: String, asked: String },
    #[error("unknown shape direction `{name}` (the built-in model's are {list}, or beta<K>)")]
    UnknownDirection { name: String, list: String },
    #[error("shape direction `{name}` is past the model's {count} (beta0 to beta{})", count - 1)]
    DirectionOutOfRange { name: String, count: usize },
    #[error("shape direction `{0}`: the value is not a finite number")]
    BadShapeValue(String),
    #[error(transparent)]
    Views(#[from] smalpets_views::ViewsError),
    #[error(transparent)]
    Raster(#[from] smalpets_raster::RasterError),
    #[error(
        "{}: every image is the avatar's own render; edit some of them (or pass --keep-unchanged)",
        .0.display()
    )]
    NothingEdited(std::path::PathBuf),
}

/// A named style.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    Marble,
    Toon,
    Manga,
    Gold,
    Bronze,
}

impl Style {
    pub const ALL: [Style; 5] = [
        Style::Marble,
        Style::Toon,
        Style::Manga,
        Style::Gold,
        Style::Bronze,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Style::Marble => "marble",
            Style::Toon => "toon",
            Style::Manga => "manga",
            Style::Gold => "gold",
            Style::Bronze => "bronze",
        }
    }

    /// The style called `name` (case-insensitive).
    pub fn parse(name: &str) -> Result<Self, StyleError> {
        let key = name.trim().to_ascii_lowercase();
        Self::ALL
            .into_iter()
            .find(|s| s.name() == key)
            .ok_or_else(|| StyleError::Unknown(name.to_string()))
    }

    /// Words that ask for this style in a prompt.
    fn words(self) -> &'static [&'static str] {
        match self {
            Style::Marble => &[
                "marble",
                "statue",
                "stone",
                "sculpture",
                "sculpted",
                "carved",
                "granite",
                "alabaster",
                "plaster",
            ],
            Style::Toon => &[
                "toon", "cartoon", "cel", "anime", "animated", "pixar", "comic", "cute",
            ],
            Style::Manga => &["manga", "ink", "inked", "sketch", "drawing", "monochrome"],
            Style::Gold => &["gold", "golden", "gilded", "gilt", "trophy", "shiny"],
            Style::Bronze => &["bronze", "copper", "brass", "metal", "metallic", "cast"],
        }
    }
}

fn names() -> String {
    Style::ALL.map(Style::name).join(", ")
}

/// A style chosen from free text, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Choice {
    pub style: Style,
    pub why: String,
}

/// How close (Jaro–Winkler) a misspelt word must be to a style's word to count.
const CLOSE: f64 = 0.88;

/// The style a prompt asks for: the first of its words that names one (`"a marble
/// statue of my dog"` → marble), else the closest spelling of such a word (`marbel`).
pub fn from_prompt(text: &str) -> Result<Choice, StyleError> {
    let lower = text.to_lowercase();
    let words: Vec<&str> = lower
        .split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .collect();
    for w in &words {
        for s in Style::ALL {
            if s.words().contains(w) {
                return Ok(Choice {
                    style: s,
                    why: format!("the word \"{w}\""),
                });
            }
        }
    }
    let best = words
        .iter()
        .flat_map(|w| {
            Style::ALL.into_iter().flat_map(move |s| {
                s.words()
                    .iter()
                    .map(move |k| (strsim::jaro_winkler(w, k), s, *w, *k))
            })
        })
        .filter(|c| c.2.len() >= 4)
        .max_by(|a, b| a.0.total_cmp(&b.0));
    match best {
        Some((score, style, w, k)) if score >= CLOSE => Ok(Choice {
            style,
            why: format!("\"{w}\" reads as \"{k}\""),
        }),
        _ => Err(StyleError::NoMatch(text.to_string())),
    }
}

/// SH degree of the view-dependent styles: enough for a rim a tenth of the way in.
const VIEW_DEGREE: usize = 3;
/// Where the toon rim turns to ink: the cosine between the view and the surface normal.
const RIM: (f32, f32) = (0.12, 0.4);
/// The ink of outlines.
const INK: Vec3 = Vec3::splat(0.04);

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// `avatar` in `style`: every Gaussian recoloured where it is, on the same binding, so
/// the styled avatar poses and plays exactly as the original.
pub fn restyle(model: &BodyModel, avatar: &Avatar, style: Style) -> Result<Avatar, StyleError> {
    let place = body::place(model, avatar)?;
    let degree = if style == Style::Marble {
        0
    } else {
        VIEW_DEGREE
    };
    let mut g = with_degree(&avatar.gaussians, degree);
    let coeffs = g.coeffs();
    let dirs = sh::directions();
    let own_colours: Vec<Vec3> = (0..g.len())
        .map(|i| {
            let dc = &avatar.gaussians.sh[3 * avatar.gaussians.coeffs() * i..][..3];
            Vec3::new(dc[0], dc[1], dc[2]) * SH_C0 + Vec3::splat(0.5)
        })
        .collect();
    g.sh.par_chunks_mut(3 * coeffs)
        .enumerate()
        .for_each(|(i, sh)| {
            let own = own_colours[i];
            let n = place.normals[i];
            // Cosine between the surface and the direction back to the camera.
            let facing = |d: Vec3| (-d.dot(n)).clamp(0.0, 1.0);
            let coloured: Vec<f32> = match style {
                Style::Marble => paint::marble(own, place.rest[i]).to_array().to_vec(),
                Style::Toon | Style::Manga => {
                    let flat = if style == Style::Toon {
                        paint::toon(own, 4.0)
                    } else {
                        paint::manga(own)
                    };
                    sh::project(degree, &dirs, |d| {
                        INK.lerp(flat, smoothstep(RIM.0, RIM.1, facing(d)))
                    })
                }
                Style::Gold | Style::Bronze => {
                    let (tint, light) = if style == Style::Gold {
                        (Vec3::new(1.0, 0.76, 0.3), Vec3::new(1.0, 0.92, 0.7))
                    } else {
                        (Vec3::new(0.72, 0.45, 0.22), Vec3::new(1.0, 0.8, 0.6))
                    };
                    let base = paint::metal(own, tint);
                    sh::project(degree, &dirs, |d| {
                        let f = facing(d);
                        base * (0.55 + 0.45 * f) + light * HIGHLIGHT * f.powf(6.0)
                    })
                }
            };
            if degree == 0 {
                for c in 0..3 {
                    sh[c] = rgb_to_sh_dc(coloured[c]);
                }
            } else {
                sh.copy_from_slice(&coloured);
            }
        });
    let mut out = avatar.clone();
    out.gaussians = g;
    out.provenance = format!(
        "{{\"style\":\"{}\",\"from\":{}}}",
        style.name(),
        avatar.provenance
    );
    Ok(out)
}

/// `g` with SH degree `degree`: bands above it dropped, missing ones zero.
fn with_degree(g: &Gaussians, degree: usize) -> Gaussians {
    let mut out = g.clone();
    out.sh_degree = degree;
    let (from, to) = (g.coeffs(), out.coeffs());
    out.sh = (0..g.len())
        .flat_map(|i| {
            (0..3 * to).map(move |j| {
                if j < 3 * from {
                    g.sh[3 * from * i + j]
                } else {
                    0.0
                }
            })
        })
        .collect();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prompts_pick_styles_by_their_words_or_close_spellings() {
        let pick = |t: &str| from_prompt(t).map(|c| c.style);
        assert_eq!(pick("a marble statue of my dog").unwrap(), Style::Marble);
        assert_eq!(pick("Make him a CARTOON").unwrap(), Style::Toon);
        assert_eq!(pick("black ink, manga style").unwrap(), Style::Manga);
        assert_eq!(pick("a golden trophy").unwrap(), Style::Gold);
        assert_eq!(pick("cast in bronze").unwrap(), Style::Bronze);
        let typo = from_prompt("a marbel dog").unwrap();
        assert_eq!(typo.style, Style::Marble);
        assert!(typo.why.contains("marbel"), "{}", typo.why);
        assert!(matches!(
            from_prompt("make it fluffier"),
            Err(StyleError::NoMatch(_))
        ));
        assert_eq!(Style::parse("Gold").unwrap(), Style::Gold);
        assert!(
            Style::parse("neon")
                .unwrap_err()
                .to_string()
                .contains("marble, toon")
        );
    }
}
