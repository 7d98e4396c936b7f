//! The avatar file: everything needed to pose and render a fitted avatar, in one
//! versioned, self-describing safetensors file written atomically.
//!
//! It holds the Gaussians (in the rest pose they were fitted in), their face-based
//! skinning, the fitted body parameters and the rest mesh the skinning was baked on, the
//! scene's up direction (`scene.up`, optional: +z when absent), plus the identity of the
//! body model (name, vertex/face/joint counts and a content hash). The body model itself
//! is not embedded: the built-in quadruped is regenerated and a SMAL model, whose licence
//! forbids redistribution, stays with its owner, so an avatar can be shared without it.

use std::path::Path;

use smalpets_core::tensors::{TensorError, TensorReader, TensorWriter};
use smalpets_smal::{BodyModel, lbs::BodyParams};
use smalpets_splat::Gaussians;

use crate::motion::{POSTURES, Posture};
use crate::skinning::FaceSkinning;

/// The format name in the metadata header.
pub const FORMAT: &str = "smalpets-avatar";
/// The version this build writes and reads.
pub const VERSION: u32 = 1;

/// Why an avatar file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum AvatarError {
    #[error("{}: cannot read the avatar file", path.display())]
    Read {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Tensor(#[from] TensorError),
    #[error("{path}: not a smalpets avatar (its format is `{found}`)")]
    NotAnAvatar {
        path: std::path::PathBuf,
        found: String,
    },
    #[error(
        "{path}: avatar format version {found} is not supported (this smalpets reads version {VERSION}); refit it or use the smalpets that wrote it"
    )]
    Version {
        path: std::path::PathBuf,
        found: String,
    },
    #[error(
        "{path}: the avatar was fitted on body model `{want}` ({want_hash}) but `{got}` ({got_hash}) is loaded; pass the same model with --smal"
    )]
    ModelMismatch {
        path: std::path::PathBuf,
        want: String,
        want_hash: String,
        got: String,
        got_hash: String,
    },
    #[error(transparent)]
    Write(#[from] smalpets_core::atomic::WriteError),
}

/// Which body model an avatar belongs to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ModelId {
    pub name: String,
    /// Hex FNV-1a 64 hash of the model's template, faces, shape directions, regressor,
    /// weights and parents: cheap, stable across platforms, and enough to tell models
    /// apart (it is an identity check, not a security measure).
    pub hash: String,
}

impl ModelId {
    pub fn of(model: &BodyModel) -> Self {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |bytes: &[u8]| {
            for &b in bytes {
                h ^= b as u64;
                h = h.wrapping_mul(0x0100_0000_01b3);
            }
        };
        for v in model
            .v_template
            .iter()
            .chain(&model.shapedirs)
            .chain(&model.j_regressor.values)
            .chain(&model.weights.values)
        {
            eat(&v.to_le_bytes());
        }
        for f in &model.faces {
            for i in f {
                eat(&i.to_le_bytes());
            }
        }
        for c in model.j_regressor.cols.iter().chain(&model.weights.cols) {
            eat(&c.to_le_bytes());
        }
        for p in &model.parents {
            eat(&p.to_le_bytes());
        }
        Self {
            name: model.name.clone(),
            hash: format!("{h:016x}"),
        }
    }
}

/// A fitted, rigged avatar.
#[derive(Debug, Clone, PartialEq)]
pub struct Avatar {
    pub model: ModelId,
    /// Fitted body parameters (shape, rest pose, global transform, offsets).
    pub params: BodyParams,
    /// The posed body mesh the skinning was baked on, `V × 3`.
    pub rest_verts: Vec<f32>,
    /// Faces of the body mesh.
    pub faces: Vec<[u32; 3]>,
    /// The Gaussians in the rest pose.
    pub gaussians: Gaussians,
    pub skinning: FaceSkinning,
    /// The scene's up (against gravity), unit length. Turntables orbit about it and still
    /// views stand on it; the body's own up will not do, since it tilts with the pose (a
    /// sitting body's root points up along its back). Files without it are read as +z,
    /// the SMAL world frame every asset and photo fit works in.
    pub up: [f32; 3],
    /// How wide a training pixel was at the body (scene units): renders finer than
    /// that draw each Gaussian with the footprint it was trained with
    /// (`smalpets_raster::eps2d_for`). None in files from before it was recorded.
    pub train_pixel: Option<f32>,
    /// The posture the body was fitted in (a name of [`POSTURES`]): clips keyed from
    /// the standing body play relative to it. Files without it are read as `stand`.
    pub posture: String,
    /// Free-form JSON describing how the avatar was made (options, source, report).
    pub provenance: String,
}

impl Avatar {
    /// Serialises and writes atomically.
    pub fn save(&self, path: &Path) -> Result<(), AvatarError> {
        let g = &self.gaussians;
        let n = g.len();
        let k = self.skinning.k;
        let nv = self.rest_verts.len() / 3;
        let faces: Vec<u32> = self.faces.iter().flatten().copied().collect();
        let p = &self.params;
        let mut w = TensorWriter::new();
        w.meta("format", FORMAT)
            .meta("version", VERSION.to_string())
            .meta("model_name", &self.model.name)
            .meta("model_hash", &self.model.hash)
            .meta("sh_degree", g.sh_degree.to_string())
            .meta("provenance", &self.provenance)
            .meta("posture", &self.posture)
            .f32("gaussians.means", &[n, 3], &g.means)
            .f32("gaussians.log_scales", &[n, 3], &g.log_scales)
            .f32("gaussians.quats", &[n, 4], &g.quats)
            .f32("gaussians.opacity_logits", &[n], &g.opacity_logits)
            .f32("gaussians.sh", &[n, g.coeffs(), 3], &g.sh)
            .u32("skinning.faces", &[n, k], &self.skinning.faces)
            .f32("skinning.weights", &[n, k], &self.skinning.weights)
            .f32(
                "skinning.local_positions",
                &[n, k, 3],
                &self.skinning.local_positions,
            )
            .f32(
                "skinning.local_rotations",
                &[n, k, 4],
                &self.skinning.local_rotations,
            )
            .f32(
                "skinning.rest_edge_sums",
                &[self.faces.len()],
                &self.skinning.rest_edge_sums,
            )
            .f32("body.rest_verts", &[nv, 3], &self.rest_verts)
            .u32("body.faces", &[self.faces.len(), 3], &faces)
            .f32("params.betas", &[p.betas.len()], &p.betas)
            .f32("params.pose", &[p.pose.len()], &p.pose)
            .f32("params.global_orient", &[3], &p.global_orient)
            .f32("params.transl", &[3], &p.transl)
            .f32("params.scale", &[1], &[p.scale])
            .f32("scene.up", &[3], &self.up);
        if let Some(d) = &p.offsets {
            w.f32("params.offsets", &[nv, 3], d);
        }
        if let Some(t) = self.train_pixel {
            w.f32("scene.train_pixel", &[1], &[t]);
        }
        w.write(path)?;
        Ok(())
    }

    /// Reads and validates an avatar file.
    pub fn load(path: &Path) -> Result<Self, AvatarError> {
        let bytes = std::fs::read(path).map_err(|source| AvatarError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let r = TensorReader::new(path, &bytes)?;
        let format = r.meta_opt("format").unwrap_or("(none)");
        if format != FORMAT {
            return Err(AvatarError::NotAnAvatar {
                path: path.to_path_buf(),
                found: format.to_string(),
            });
        }
        let version = r.meta("version")?;
        if version != VERSION.to_string() {
            return Err(AvatarError::Version {
                path: path.to_path_buf(),
                found: version.to_string(),
            });
        }
        let sh_degree: usize = r
            .meta("sh_degree")?
            .parse()
            .ok()
            .filter(|d| *d <= 3)
            .ok_or_else(|| r.field_error("sh_degree", "is not a degree between 0 and 3"))?;
        let means = r.f32("gaussians.means", &[None, Some(3)])?;
        let n = means.len() / 3;
        let mut gaussians = Gaussians::new(sh_degree);
        let c = gaussians.coeffs();
        gaussians.means = means;
        gaussians.log_scales = r.f32("gaussians.log_scales", &[Some(n), Some(3)])?;
        gaussians.quats = r.f32("gaussians.quats", &[Some(n), Some(4)])?;
        gaussians.opacity_logits = r.f32("gaussians.opacity_logits", &[Some(n)])?;
        gaussians.sh = r.f32("gaussians.sh", &[Some(n), Some(c), Some(3)])?;
        let rest_verts = r.f32("body.rest_verts", &[None, Some(3)])?;
        let nv = rest_verts.len() / 3;
        let flat_faces = r.u32("body.faces", &[None, Some(3)])?;
        if let Some(i) = flat_faces.iter().position(|&v| v as usize >= nv) {
            return Err(r
                .field_error(
                    "body.faces",
                    format!("entry {i} indexes vertex {} of only {nv}", flat_faces[i]),
                )
                .into());
        }
        let faces: Vec<[u32; 3]> = flat_faces
            .chunks_exact(3)
            .map(|f| [f[0], f[1], f[2]])
            .collect();
        let nf = faces.len();
        let k = r.shape("skinning.faces")?.get(1).copied().unwrap_or(0);
        let skin_faces = r.u32("skinning.faces", &[Some(n), Some(k)])?;
        if let Some(i) = skin_faces.iter().position(|&f| f as usize >= nf) {
            return Err(r
                .field_error(
                    "skinning.faces",
                    format!("entry {i} indexes face {} of only {nf}", skin_faces[i]),
                )
                .into());
        }
        let skinning = FaceSkinning {
            k,
            faces: skin_faces,
            weights: r.f32("skinning.weights", &[Some(n), Some(k)])?,
            local_positions: r.f32("skinning.local_positions", &[Some(n), Some(k), Some(3)])?,
            local_rotations: r.f32("skinning.local_rotations", &[Some(n), Some(k), Some(4)])?,
            rest_edge_sums: r.f32("skinning.rest_edge_sums", &[Some(nf)])?,
        };
        let params = BodyParams {
            betas: r.f32("params.betas", &[None])?,
            pose: r.f32("params.pose", &[None])?,
            global_orient: three(&r, "params.global_orient")?,
            transl: three(&r, "params.transl")?,
            scale: r.f32("params.scale", &[Some(1)])?[0],
            offsets: if r.has("params.offsets") {
                Some(r.f32("params.offsets", &[Some(nv), Some(3)])?)
            } else {
                None
            },
        };
        let up = if r.has("scene.up") {
            let v = glam::Vec3::from(three(&r, "scene.up")?);
            v.try_normalize()
                .ok_or_else(|| r.field_error("scene.up", "is not a finite, non-zero direction"))?
                .to_array()
        } else {
            [0.0, 0.0, 1.0]
        };
        let train_pixel = if r.has("scene.train_pixel") {
            let t = r.f32("scene.train_pixel", &[Some(1)])?[0];
            if !(t.is_finite() && t > 0.0) {
                return Err(r
                    .field_error("scene.train_pixel", "is not a positive length")
                    .into());
            }
            Some(t)
        } else {
            None
        };
        let posture = r.meta_opt("posture").unwrap_or("stand");
        if !POSTURES.contains(&posture) {
            return Err(r
                .field_error(
                    "posture",
                    format!(
                        "is `{posture}`, not one of the postures {}",
                        POSTURES.join(", ")
                    ),
                )
                .into());
        }
        Ok(Self {
            model: ModelId {
                name: r.meta("model_name")?.to_string(),
                hash: r.meta("model_hash")?.to_string(),
            },
            params,
            rest_verts,
            faces,
            gaussians,
            skinning,
            up,
            train_pixel,
            posture: posture.to_string(),
            provenance: r.meta_opt("provenance").unwrap_or("{}").to_string(),
        })
    }

    /// The avatar's posture on `model` (standing where the name is unknown).
    pub fn posture_on(&self, model: &BodyModel) -> Posture {
        Posture::named(model, &self.posture).unwrap_or_else(|| Posture::stand(model))
    }

    /// Checks that `model` is the body model this avatar was fitted on.
    pub fn check_model(&self, model: &BodyModel, path: &Path) -> Result<(), AvatarError> {
        let got = ModelId::of(model);
        if got.hash != self.model.hash {
            return Err(AvatarError::ModelMismatch {
                path: path.to_path_buf(),
                want: self.model.name.clone(),
                want_hash: self.model.hash.clone(),
                got: got.name,
                got_hash: got.hash,
            });
        }
        Ok(())
    }
}

fn three(r: &TensorReader<'_>, name: &str) -> Result<[f32; 3], TensorError> {
    let v = r.f32(name, &[Some(3)])?;
    Ok([v[0], v[1], v[2]])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn avatar() -> Avatar {
        let rest_verts = vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        let faces = vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        let mut g = Gaussians::new(1);
        for i in 0..5 {
            let x = i as f32 * 0.1;
            g.push(
                [x, 0.2, 0.1],
                [-3.0; 3],
                [1.0, 0.0, 0.0, 0.0],
                0.5,
                &[x; 12],
            );
        }
        let skinning = FaceSkinning::bake(&rest_verts, &faces, &g, 3);
        Avatar {
            model: ModelId {
                name: "test".into(),
                hash: "0123".into(),
            },
            params: BodyParams {
                betas: vec![0.5, -0.2],
                pose: vec![0.1; 6],
                global_orient: [0.0, 0.1, 0.2],
                transl: [1.0, 2.0, 3.0],
                scale: 1.5,
                offsets: Some(vec![0.01; 12]),
            },
            rest_verts,
            faces,
            gaussians: g,
            skinning,
            up: [0.0, 0.6, 0.8],
            train_pixel: Some(0.0125),
            posture: "sit".into(),
            provenance: "{\"source\":\"test\"}".into(),
        }
    }

    #[test]
    fn round_trip_is_exact() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.avatar");
        let a = avatar();
        a.save(&p).unwrap();
        assert_eq!(Avatar::load(&p).unwrap(), a);
    }

    #[test]
    fn other_versions_and_files_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.avatar");
        let a = avatar();
        a.save(&p).unwrap();
        let mut bytes = std::fs::read(&p).unwrap();
        // Same header length: the version digit is patched in place.
        let key = b"\"version\":\"1\"";
        let at = bytes.windows(key.len()).position(|w| w == key).unwrap();
        bytes[at + key.len() - 2] = b'9';
        std::fs::write(&p, &bytes).unwrap();
        let e = Avatar::load(&p).unwrap_err().to_string();
        assert!(e.contains("version 9 is not supported"), "{e}");
        let mut w = TensorWriter::new();
        w.meta("format", "something-else").f32("x", &[1], &[0.0]);
        w.write(&p).unwrap();
        let e = Avatar::load(&p).unwrap_err().to_string();
        assert!(e.contains("not a smalpets avatar"), "{e}");
    }
}
