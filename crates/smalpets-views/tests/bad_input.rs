//! Broken inputs give one clear error naming the file — never a panic — and never a
//! partial dataset folder. Every broken file is built here in a temp dir.

use std::path::Path;

use glam::Mat4;
use smalpets_views::{
    DatasetSpec, ImportOptions, MeshRenderOptions, ViewSphere, ViewsError, load_asset,
    write_dataset,
};

/// A one-triangle glTF: `tri.gltf` + `tri.bin`, optionally with a base-colour texture
/// `tex.png`. Returns the .gltf path; the caller breaks what it wants.
fn write_gltf(dir: &Path, textured: bool) -> std::path::PathBuf {
    let mut bin = Vec::new();
    for v in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
        for x in v {
            bin.extend_from_slice(&x.to_le_bytes());
        }
    }
    for uv in [[0.0f32, 0.0], [1.0, 0.0], [0.0, 1.0]] {
        for x in uv {
            bin.extend_from_slice(&x.to_le_bytes());
        }
    }
    std::fs::write(dir.join("tri.bin"), &bin).unwrap();
    let material = if textured {
        r#","materials":[{"pbrMetallicRoughness":{"baseColorTexture":{"index":0}}}],
            "textures":[{"source":0}],"images":[{"uri":"tex.png"}]"#
    } else {
        ""
    };
    let prim_mat = if textured { r#","material":0"# } else { "" };
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"TEXCOORD_0":1}}{prim_mat}}}]}}],
        "buffers":[{{"uri":"tri.bin","byteLength":60}}],
        "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":36}},{{"buffer":0,"byteOffset":36,"byteLength":24}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
                     {{"bufferView":1,"componentType":5126,"count":3,"type":"VEC2"}}]{material}}}"#
    );
    let p = dir.join("tri.gltf");
    std::fs::write(&p, json).unwrap();
    p
}

fn assert_names(err: &ViewsError, file: &Path) {
    let msg = err.to_string();
    assert!(
        msg.contains(&file.display().to_string()),
        "error does not name {}: {msg}",
        file.display()
    );
}

fn load(p: &Path) -> Result<smalpets_views::Asset, ViewsError> {
    load_asset(p, &ImportOptions::default())
}

#[test]
fn a_valid_hand_made_gltf_loads() {
    let tmp = tempfile::tempdir().unwrap();
    let p = write_gltf(tmp.path(), false);
    assert_eq!(load(&p).unwrap().stats.triangles, 1);
}

#[test]
fn missing_unreadable_and_unsupported_files() {
    let tmp = tempfile::tempdir().unwrap();
    let missing = tmp.path().join("nope.glb");
    let e = load(&missing).unwrap_err();
    assert!(matches!(e, ViewsError::Read { .. }));
    assert_names(&e, &missing);
    let dir_not_file = tmp.path().join("folder.obj");
    std::fs::create_dir(&dir_not_file).unwrap();
    assert_names(&load(&dir_not_file).unwrap_err(), &dir_not_file);
    let stl = tmp.path().join("x.stl");
    std::fs::write(&stl, b"solid x").unwrap();
    let e = load(&stl).unwrap_err();
    assert!(matches!(e, ViewsError::UnsupportedFormat { .. }));
    assert_names(&e, &stl);
}

#[test]
fn corrupt_files_of_every_format() {
    smalpets_core::needs_shared!();
    let tmp = tempfile::tempdir().unwrap();
    for name in ["bad.glb", "bad.gltf", "bad.ply"] {
        let p = tmp.path().join(name);
        std::fs::write(&p, b"\x00\x01garbage that is no asset at all\xff").unwrap();
        assert_names(&load(&p).unwrap_err(), &p);
    }
    // A truncated copy of a real GLB.
    let fox = std::fs::read(smalpets_core::testdata::shared("testdata/meshes/Fox.glb")).unwrap();
    let p = tmp.path().join("truncated.glb");
    std::fs::write(&p, &fox[..fox.len() / 2]).unwrap();
    assert_names(&load(&p).unwrap_err(), &p);
}

#[test]
fn gltf_with_a_missing_buffer_or_texture_or_a_texture_that_is_no_image() {
    let tmp = tempfile::tempdir().unwrap();
    let p = write_gltf(tmp.path(), false);
    std::fs::remove_file(tmp.path().join("tri.bin")).unwrap();
    let e = load(&p).unwrap_err();
    assert!(matches!(e, ViewsError::Gltf { .. }), "{e}");
    assert_names(&e, &p);

    let tmp = tempfile::tempdir().unwrap();
    let p = write_gltf(tmp.path(), true);
    let e = load(&p).unwrap_err(); // tex.png was never written
    assert_names(&e, &p);
    std::fs::write(tmp.path().join("tex.png"), b"this is text, not a PNG").unwrap();
    let e = load(&p).unwrap_err();
    assert_names(&e, &p);
}

#[test]
fn obj_without_triangles_or_with_non_finite_vertices() {
    let tmp = tempfile::tempdir().unwrap();
    let empty = tmp.path().join("points.obj");
    std::fs::write(&empty, "v 0 0 0\nv 1 0 0\nv 0 1 0\n").unwrap();
    let e = load(&empty).unwrap_err();
    assert!(matches!(e, ViewsError::Empty { .. }), "{e}");
    assert_names(&e, &empty);
    let nan = tmp.path().join("nan.obj");
    std::fs::write(&nan, "v 0 0 0\nv inf 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let e = load(&nan).unwrap_err();
    assert!(matches!(e, ViewsError::NonFinite { .. }), "{e}");
    assert_names(&e, &nan);
    let bad_index = tmp.path().join("index.obj");
    std::fs::write(&bad_index, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n").unwrap();
    assert_names(&load(&bad_index).unwrap_err(), &bad_index);
}

#[test]
fn ply_mesh_with_colours_loads_and_one_without_faces_is_empty() {
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("quad.ply");
    std::fs::write(
        &p,
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\nelement face 1\n\
         property list uchar int vertex_indices\nend_header\n\
         0 0 0 255 0 0\n1 0 0 255 0 0\n1 1 0 255 0 0\n0 1 0 255 0 0\n4 0 1 2 3\n",
    )
    .unwrap();
    let a = load(&p).unwrap();
    assert_eq!(a.stats.triangles, 2);
    assert_eq!(a.stats.vertex_colored_primitives, 1);
    let cloud = tmp.path().join("cloud.ply");
    std::fs::write(
        &cloud,
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n",
    )
    .unwrap();
    let e = load(&cloud).unwrap_err();
    assert!(matches!(e, ViewsError::Empty { .. }), "{e}");
}

#[test]
fn a_failed_dataset_leaves_no_folder_behind() {
    let tmp = tempfile::tempdir().unwrap();
    let asset = load(&write_gltf(tmp.path(), false)).unwrap();
    let spec = DatasetSpec {
        views: ViewSphere {
            count: 4,
            size: 16,
            ..Default::default()
        },
        holdout: 1,
        render: MeshRenderOptions::default(),
        normalized_from_asset: Mat4::IDENTITY,
        notes: Default::default(),
    };
    // The destination is a non-empty folder: refused, and left untouched.
    let busy = tmp.path().join("busy");
    std::fs::create_dir(&busy).unwrap();
    std::fs::write(busy.join("keep.txt"), b"mine").unwrap();
    let e = write_dataset(&asset, &spec, &busy, &|| {}).unwrap_err();
    assert!(e.to_string().contains("busy"), "{e}");
    assert_eq!(std::fs::read_dir(&busy).unwrap().count(), 1);
    // A destination inside a missing folder: nothing is created anywhere.
    let before = std::fs::read_dir(tmp.path()).unwrap().count();
    assert!(write_dataset(&asset, &spec, &tmp.path().join("no/such/dir"), &|| {}).is_err());
    assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), before);
    // Success leaves exactly the dataset (no staging folder) beside the inputs.
    let out = tmp.path().join("ok");
    write_dataset(&asset, &spec, &out, &|| {}).unwrap();
    assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), before + 1);
    assert_eq!(std::fs::read_dir(out.join("images")).unwrap().count(), 4);
}
