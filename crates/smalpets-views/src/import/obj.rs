//! Wavefront OBJ + MTL through `tobj`: one primitive per OBJ object/group, `Kd` as the
//! base colour, `map_Kd` (relative to the MTL) as the texture, and the per-vertex RGB
//! that image-to-3D tools (InstantMesh) append to `v` lines. OBJ colours are display
//! (sRGB) values and are decoded to linear; OBJ's v axis points up, so v is flipped to
//! the glTF convention the renderer uses.

use std::collections::HashMap;
use std::path::Path;

use glam::{Vec2, Vec3, Vec4};

use super::{AssetContent, AssetFormat, AssetStats};
use crate::colour::srgb_to_linear;
use crate::error::ViewsError;
use crate::mesh::{Material, Mesh, Primitive};
use crate::texture::{Texture, Wrap};

pub(super) fn load(path: &Path) -> Result<(AssetContent, AssetStats), ViewsError> {
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    let text = std::fs::read_to_string(path).map_err(|source| ViewsError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let obj_err = |source| ViewsError::Obj {
        path: path.to_path_buf(),
        source,
    };
    if !face_indices_in_range(&text) {
        return Err(obj_err(tobj::LoadError::FaceVertexOutOfBounds));
    }
    let dir = path.parent().unwrap_or(Path::new("."));
    let (models, mtls) =
        tobj::load_obj_buf(&mut text.as_bytes(), &opts, |mtl| load_mtl(&dir.join(mtl)))
            .map_err(obj_err)?;
    // A missing or broken MTL leaves the mesh flat grey rather than failing the import.
    let mtls = mtls.unwrap_or_default();
    let mut mesh = Mesh::default();
    let mut tex_cache: HashMap<String, usize> = HashMap::new();
    for m in &mtls {
        let kd = m.diffuse.unwrap_or([0.8, 0.8, 0.8]);
        let texture = match &m.diffuse_texture {
            Some(name) => Some(match tex_cache.get(name) {
                Some(&i) => i,
                None => {
                    let file = dir.join(name.replace('\\', "/"));
                    let img = image::ImageReader::open(&file)
                        .map_err(|source| ViewsError::Read {
                            path: file.clone(),
                            source,
                        })?
                        .with_guessed_format()
                        .map_err(|source| ViewsError::Read {
                            path: file.clone(),
                            source,
                        })?
                        .decode()
                        .map_err(|source| ViewsError::Texture {
                            path: path.to_path_buf(),
                            texture: file.clone(),
                            source,
                        })?;
                    // OBJ images store the first row at v = 1; flipping the image keeps
                    // the glTF convention (row 0 at v = 0) with v flipped below.
                    mesh.textures
                        .push(Texture::from_image(&img, Wrap::Repeat, Wrap::Repeat));
                    tex_cache.insert(name.clone(), mesh.textures.len() - 1);
                    mesh.textures.len() - 1
                }
            }),
            None => None,
        };
        mesh.materials.push(Material {
            base_color: Vec4::new(
                srgb_to_linear(kd[0]),
                srgb_to_linear(kd[1]),
                srgb_to_linear(kd[2]),
                1.0,
            ),
            texture,
            name: Some(m.name.clone()),
        });
    }
    let default_material = mesh.materials.len();
    mesh.materials.push(Material::flat(Vec4::ONE));
    for model in &models {
        let m = &model.mesh;
        let n = m.positions.len() / 3;
        let positions: Vec<Vec3> = m.positions.chunks_exact(3).map(Vec3::from_slice).collect();
        let uvs = (m.texcoords.len() == 2 * n && n > 0).then(|| {
            m.texcoords
                .chunks_exact(2)
                .map(|t| Vec2::new(t[0], 1.0 - t[1]))
                .collect()
        });
        let colors = (m.vertex_color.len() == 3 * n && n > 0).then(|| {
            m.vertex_color
                .chunks_exact(3)
                .map(|c| {
                    Vec4::new(
                        srgb_to_linear(c[0]),
                        srgb_to_linear(c[1]),
                        srgb_to_linear(c[2]),
                        1.0,
                    )
                })
                .collect()
        });
        let triangles = m
            .indices
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect();
        let material = m
            .material_id
            .filter(|&i| i < default_material)
            .unwrap_or(default_material);
        mesh.primitives.push(Primitive {
            positions,
            uvs,
            colors,
            triangles,
            material,
        });
    }
    let mut stats = AssetStats::new(AssetFormat::Obj);
    stats.meshes = models.len();
    stats.count_mesh(&mesh);
    Ok((AssetContent::Mesh(mesh), stats))
}

/// Reads an MTL file through `tobj`, refusing one whose colour lines (`Ka`, `Kd`, `Ks`,
/// `Ke`) have fewer than three values: `tobj` 4 panics on those (found by fuzzing, see
/// fuzz/README.md).
fn load_mtl(path: &Path) -> tobj::MTLLoadResult {
    let text = std::fs::read_to_string(path).map_err(|_| tobj::LoadError::OpenFileFailed)?;
    let short_colour = text.lines().any(|line| {
        let mut words = line.split_whitespace();
        matches!(words.next(), Some("Ka" | "Kd" | "Ks" | "Ke")) && words.count() < 3
    });
    if short_colour {
        return Err(tobj::LoadError::MaterialParseError);
    }
    tobj::load_mtl_buf(&mut text.as_bytes())
}

/// Whether every face index can refer to an element: `tobj` 4 turns a zero, a relative
/// index reaching before the first element or a huge one into a wrapped `usize` and
/// multiplies it unchecked (an overflow panic in debug builds; found by fuzzing, see
/// fuzz/README.md). No valid index exceeds the file's line count.
fn face_indices_in_range(text: &str) -> bool {
    let lines = text.lines().count() as i64;
    let mut seen = [0i64; 3]; // v, vt, vn so far
    for line in text.lines() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => seen[0] += 1,
            Some("vt") => seen[1] += 1,
            Some("vn") => seen[2] += 1,
            Some("f" | "l" | "p") => {
                for corner in words {
                    for (k, i) in corner.split('/').enumerate().take(3) {
                        // Empty and unparsable indices are tobj's to report.
                        let Ok(i) = i.parse::<i64>() else { continue };
                        if i == 0 || i < -seen[k] || i > lines {
                            return false;
                        }
                    }
                }
            }
            _ => {}
        }
    }
    true
}
