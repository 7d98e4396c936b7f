//! PLY files through the shared reader in `smalpets-splat`: a 3DGS splat file (its
//! `vertex` element has `f_dc_0` and `opacity`) becomes a Gaussian cloud; anything
//! else is a mesh with `face` lists (fan-triangulated) and optional vertex colours
//! (`red/green/blue[/alpha]`, any number type; display values decoded to linear).

use std::path::Path;

use glam::{Vec3, Vec4};
use smalpets_splat::gaussian_ply::{gaussians_from_ply, is_gaussian_ply};
use smalpets_splat::ply::Ply;

use super::{AssetContent, AssetFormat, AssetStats};
use crate::colour::srgb_to_linear;
use crate::error::ViewsError;
use crate::mesh::{Material, Mesh, Primitive};

pub(super) fn load(path: &Path) -> Result<(AssetContent, AssetStats), ViewsError> {
    let err = |e| ViewsError::Ply(Box::new(e));
    let ply = Ply::read(path).map_err(err)?;
    if is_gaussian_ply(&ply) {
        let g = gaussians_from_ply(&ply, path).map_err(err)?;
        if g.is_empty() {
            return Err(ViewsError::Empty {
                path: path.to_path_buf(),
            });
        }
        let finite = [&g.means, &g.log_scales, &g.quats, &g.opacity_logits, &g.sh]
            .iter()
            .all(|v| v.iter().all(|x| x.is_finite()));
        if !finite {
            return Err(ViewsError::NonFinite {
                path: path.to_path_buf(),
            });
        }
        let mut stats = AssetStats::new(AssetFormat::PlySplat);
        stats.gaussians = g.len();
        return Ok((AssetContent::Splat(g), stats));
    }
    let tri = ply
        .triangle_mesh()
        .map_err(|problem| ViewsError::malformed(path, problem))?;
    let positions: Vec<Vec3> = tri.positions.iter().map(|&p| Vec3::from(p)).collect();
    let v = ply.element("vertex").expect("triangle_mesh checked it");
    let channel = |name: &str| v.scalar(name).map(|c| c.to_unit_f32());
    let colors = match (channel("red"), channel("green"), channel("blue")) {
        (Some(r), Some(g), Some(b)) => {
            let a = channel("alpha");
            Some(
                (0..v.len())
                    .map(|i| {
                        let alpha = a.as_ref().map_or(1.0, |a| a[i]);
                        Vec4::new(
                            srgb_to_linear(r[i]),
                            srgb_to_linear(g[i]),
                            srgb_to_linear(b[i]),
                            alpha,
                        )
                    })
                    .collect(),
            )
        }
        _ => None,
    };
    let mesh = Mesh {
        primitives: vec![Primitive {
            positions,
            uvs: None,
            colors,
            triangles: tri.triangles,
            material: 0,
        }],
        materials: vec![Material::flat(Vec4::ONE)],
        textures: Vec::new(),
    };
    let mut stats = AssetStats::new(AssetFormat::PlyMesh);
    stats.meshes = 1;
    stats.count_mesh(&mesh);
    Ok((AssetContent::Mesh(mesh), stats))
}
