//! Writing a posed body mesh as OBJ, PLY (binary) or GLB (one mesh with positions,
//! normals and indices; the GLB writer is `smalpets_export::glb`), chosen by the
//! output's extension. Each writer fills a buffer that is written atomically, so a
//! failed write leaves no partial file.

use std::path::Path;

/// The mesh formats `smalpets model pose` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshFormat {
    Obj,
    Ply,
    Glb,
}

impl MeshFormat {
    /// The format named by `path`'s extension, if it is a mesh format.
    pub fn of(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "obj" => Some(MeshFormat::Obj),
            "ply" => Some(MeshFormat::Ply),
            "glb" => Some(MeshFormat::Glb),
            _ => None,
        }
    }
}

/// Writes `verts` (V × 3) and `faces` to `path` in `format`.
pub fn write_mesh(
    path: &Path,
    format: MeshFormat,
    verts: &[f32],
    faces: &[[u32; 3]],
) -> anyhow::Result<()> {
    let bytes = match format {
        MeshFormat::Obj => obj_bytes(verts, faces),
        MeshFormat::Ply => ply_bytes(verts, faces),
        MeshFormat::Glb => smalpets_export::glb::mesh_glb("body", verts, faces, None)?,
    };
    Ok(smalpets_core::atomic::write_atomic(path, &bytes)?)
}

fn obj_bytes(verts: &[f32], faces: &[[u32; 3]]) -> Vec<u8> {
    use std::fmt::Write;
    let mut s = String::from("# smalpets posed body mesh (SMAL frame: x forward, y left, z up)\n");
    for p in verts.chunks_exact(3) {
        let _ = writeln!(s, "v {} {} {}", p[0], p[1], p[2]);
    }
    for f in faces {
        let _ = writeln!(s, "f {} {} {}", f[0] + 1, f[1] + 1, f[2] + 1);
    }
    s.into_bytes()
}

fn ply_bytes(verts: &[f32], faces: &[[u32; 3]]) -> Vec<u8> {
    let header = format!(
        "ply\nformat binary_little_endian 1.0\ncomment smalpets posed body mesh\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list uchar uint vertex_indices\nend_header\n",
        verts.len() / 3,
        faces.len()
    );
    let mut b = header.into_bytes();
    for x in verts {
        b.extend(x.to_le_bytes());
    }
    for f in faces {
        b.push(3);
        for v in f {
            b.extend(v.to_le_bytes());
        }
    }
    b
}

/// Writes a GLB whose vertices carry linear RGBA colours (COLOR_0), the form in which
/// the demo hands its procedurally coated animal to the asset importer.
pub fn write_coloured_glb(
    path: &Path,
    verts: &[f32],
    faces: &[[u32; 3]],
    colours: &[[f32; 4]],
) -> anyhow::Result<()> {
    let bytes = smalpets_export::glb::mesh_glb("body", verts, faces, Some(colours))?;
    Ok(smalpets_core::atomic::write_atomic(path, &bytes)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coloured_glb_imports_with_its_colours() {
        let v = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        let f = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        let c = [
            [1.0, 0.0, 0.0, 1.0],
            [0.0, 1.0, 0.0, 1.0],
            [0.0, 0.0, 1.0, 1.0],
            [0.5; 4],
        ];
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.glb");
        write_coloured_glb(&p, &v, &f, &c).unwrap();
        let asset = smalpets_views::load_asset(&p, &Default::default()).unwrap();
        let smalpets_views::AssetContent::Mesh(m) = &asset.content else {
            panic!("a mesh was written");
        };
        let prim = &m.primitives[0];
        assert_eq!(prim.triangles.len(), 4);
        let colours = prim.colors.as_ref().expect("COLOR_0 is read back");
        assert!((colours[1].y - 1.0).abs() < 1e-6 && colours[1].x.abs() < 1e-6);
        assert!(write_coloured_glb(&p, &v, &f, &c[..3]).is_err());
    }

    #[test]
    fn tetrahedron_files_are_well_formed() {
        let v = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        let f = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        let ply = ply_bytes(&v, &f);
        assert!(ply.starts_with(b"ply\n"));
        assert_eq!(
            ply.len() - ply.windows(11).position(|w| w == b"end_header\n").unwrap() - 11,
            4 * 12 + 4 * 13
        );
        let obj = String::from_utf8(obj_bytes(&v, &f)).unwrap();
        assert_eq!(obj.lines().filter(|l| l.starts_with("f ")).count(), 4);
    }
}
