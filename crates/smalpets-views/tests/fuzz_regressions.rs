//! Inputs the fuzzer found (fuzz/README.md), kept as they were found: each must give an
//! error that names the file, never a panic.

use std::path::Path;

fn data(name: &str) -> Vec<u8> {
    std::fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/fuzz")
            .join(name),
    )
    .unwrap()
}

/// The error `load_asset` gives for the found file `name`, saved as `as_name`.
fn refusal(name: &str, as_name: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join(as_name);
    std::fs::write(&p, data(name)).unwrap();
    smalpets_views::load_asset(&p, &Default::default())
        .unwrap_err()
        .to_string()
}

/// A GLB whose rotation channel's output accessor is VEC3 (the `gltf` crate's reader
/// debug-asserted VEC4, and read garbage in release builds).
#[test]
fn gltf_rotation_of_the_wrong_type_is_refused() {
    let e = refusal("vec3-rotation.glb", "a.glb");
    assert!(e.contains("a.glb") && e.contains("animation values"), "{e}");
}

/// A glTF whose POSITION attribute names a missing accessor: `gltf-json`'s validation
/// indexed it and panicked.
#[test]
fn gltf_position_of_a_missing_accessor_is_refused() {
    let e = refusal("missing-position.gltf", "a.gltf");
    assert!(e.contains("a.gltf") && e.contains("POSITION"), "{e}");
}

/// A GLB whose header declares a total length of 0: `gltf` subtracted the header size
/// unchecked.
#[test]
fn glb_shorter_than_its_header_is_refused() {
    let e = refusal("zero-length.glb", "a.glb");
    assert!(e.contains("a.glb") && e.contains("GLB header"), "{e}");
}

/// A GLB animation channel with an unknown target path: `gltf`'s `Target::property`
/// unwrapped it.
#[test]
fn gltf_unknown_animation_path_is_refused() {
    let e = refusal("unknown-path.glb", "a.glb");
    assert!(e.contains("a.glb") && e.contains("unknown property"), "{e}");
}

/// A GLB image without a URI or buffer view: `gltf`'s `Image::source` unwrapped it.
#[test]
fn gltf_image_without_a_source_is_refused() {
    let e = refusal("sourceless-image.glb", "a.glb");
    assert!(e.contains("a.glb") && e.contains("image"), "{e}");
}

/// A glTF buffer URI whose percent escapes are not UTF-8 (`%AA`): `gltf` unwrapped the
/// decoded text.
#[test]
fn gltf_uri_escapes_that_are_not_utf8_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("a.gltf");
    let json = r#"{"asset":{"version":"2.0"},"buffers":[{"uri":"b%AA.bin","byteLength":4}]}"#;
    std::fs::write(&p, json).unwrap();
    let e = smalpets_views::load_asset(&p, &Default::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("a.gltf") && e.contains("UTF-8"), "{e}");
    // Valid escapes still name their file.
    let json = r#"{"asset":{"version":"2.0"},"buffers":[{"uri":"b%20c.bin","byteLength":4}]}"#;
    std::fs::write(&p, json).unwrap();
    let e = smalpets_views::load_asset(&p, &Default::default())
        .unwrap_err()
        .to_string();
    assert!(!e.contains("UTF-8"), "{e}");
}

/// An OBJ whose MTL has `Kd 0.`: `tobj` 4 panicked on colour lines with fewer than three
/// values. The input holds both files, split at the fuzz target's marker.
#[test]
fn mtl_with_a_short_colour_leaves_the_obj_grey() {
    let input = data("short-kd.obj-and-mtl");
    let marker = b"\n%%SMALPETS-FUZZ-NEXT-FILE%%\n";
    let at = input
        .windows(marker.len())
        .position(|w| w == marker)
        .unwrap();
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("m.mtl"), &input[at + marker.len()..]).unwrap();
    let p = dir.path().join("a.obj");
    std::fs::write(&p, &input[..at]).unwrap();
    // The mutated OBJ may be refused itself; what matters is a sentence naming the
    // file instead of a panic inside `tobj`.
    let e = smalpets_views::load_asset(&p, &Default::default())
        .err()
        .map(|e| e.to_string());
    assert!(e.as_deref().is_none_or(|e| e.contains("a.obj")), "{e:?}");
    // A short colour line alone loses the materials, not the mesh.
    std::fs::write(dir.path().join("m.mtl"), b"newmtl skin\nKd 0.\n").unwrap();
    std::fs::write(
        &p,
        b"mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl skin\nf 1 2 3\n",
    )
    .unwrap();
    let a = smalpets_views::load_asset(&p, &Default::default()).unwrap();
    let smalpets_views::AssetContent::Mesh(m) = a.content else {
        panic!("an OBJ is a mesh")
    };
    assert!(
        m.textures.is_empty() && m.materials.len() == 1,
        "{:?}",
        m.materials
    );
}

/// Face indices `tobj` multiplied unchecked: a relative index before the first texture
/// coordinate (as found), zero, and one far beyond the file.
#[test]
fn obj_face_indices_out_of_range_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("a.obj");
    let head = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n";
    for face in [
        "f -1/-13/-1 -2/-1/-1 -3/-1/-1",
        "f 0 1 2",
        "f 1 2 99999999999999999",
    ] {
        std::fs::write(&p, format!("{head}{face}\n")).unwrap();
        let e = smalpets_views::load_asset(&p, &Default::default()).unwrap_err();
        // What failed, then its cause, as the command line prints the chain.
        let e = format!("{e}: {}", std::error::Error::source(&e).unwrap());
        assert!(
            e.contains("a.obj") && e.contains("out of bounds"),
            "{face}: {e}"
        );
    }
    std::fs::write(&p, format!("{head}f -1/-1/-1 -2/-1/-1 -3/-1/-1\n")).unwrap();
    smalpets_views::load_asset(&p, &Default::default()).unwrap();
}

/// A GLB whose skin's inverse-bind-matrix accessor has a count of 0: `gltf`'s reader
/// computed `stride · (count − 1)` unchecked and overflowed.
#[test]
fn gltf_accessor_without_elements_is_refused() {
    let e = refusal("empty-accessor.glb", "a.glb");
    assert!(e.contains("a.glb") && e.contains("has no elements"), "{e}");
}
