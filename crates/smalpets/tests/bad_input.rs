//! Bad input across the commands: every case must exit with code 2, print exactly one
//! line on stderr that names the input and the problem, say no clause twice (a cause
//! is printed once, after what failed), never panic, and leave no output file or
//! folder behind.

use std::path::{Path, PathBuf};
use std::process::Command;

struct Case {
    dir: tempfile::TempDir,
}

impl Case {
    fn new() -> Self {
        Self {
            dir: tempfile::tempdir().unwrap(),
        }
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    fn write(&self, name: &str, bytes: &[u8]) -> PathBuf {
        let p = self.path(name);
        if let Some(parent) = p.parent() {
            std::fs::create_dir_all(parent).unwrap();
        }
        std::fs::write(&p, bytes).unwrap();
        p
    }

    /// Runs smalpets with `args`, which must succeed (to set a case up).
    fn ok(&self, args: &[&str]) {
        let out = Command::new(env!("CARGO_BIN_EXE_smalpets"))
            .args(args)
            .current_dir(self.dir.path())
            .output()
            .unwrap();
        assert!(out.status.success(), "{args:?}: {out:?}");
    }

    /// Runs smalpets with `args`; asserts the bad-input contract and that `mentions`
    /// appear in the message and `output` does not exist afterwards.
    fn fails(&self, args: &[&str], mentions: &[&str], output: Option<&Path>) {
        let out = Command::new(env!("CARGO_BIN_EXE_smalpets"))
            .args(args)
            .current_dir(self.dir.path())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: exit {:?}, stderr: {stderr}",
            out.status
        );
        assert!(
            !stderr.contains("panicked") && !stderr.contains("RUST_BACKTRACE"),
            "{args:?} panicked: {stderr}"
        );
        let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
        assert_eq!(lines.len(), 1, "{args:?}: expected one line, got: {stderr}");
        for m in mentions {
            assert!(
                lines[0].contains(m),
                "{args:?}: message lacks {m:?}: {}",
                lines[0]
            );
        }
        assert!(
            !lines[0].contains(".smalpets-"),
            "{args:?}: the message names a hidden staging file: {}",
            lines[0]
        );
        let clauses: Vec<&str> = lines[0]
            .split([':', '(', ')', ';'])
            .map(str::trim)
            .filter(|c| c.len() > 3)
            .collect();
        for (i, c) in clauses.iter().enumerate() {
            assert!(
                !clauses[..i].contains(c),
                "{args:?}: the message says `{c}` twice: {}",
                lines[0]
            );
        }
        if let Some(o) = output {
            assert!(!o.exists(), "{args:?} left {} behind", o.display());
        }
        // No staging leftovers either.
        let leftovers: Vec<_> = std::fs::read_dir(self.dir.path())
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().starts_with(".smalpets-"))
            .collect();
        assert!(leftovers.is_empty(), "{args:?} left temporary files");
    }
}

#[test]
fn fit_rejects_bad_inputs() {
    let c = Case::new();
    let out = c.path("out");
    c.fails(
        &["fit", "--views", "nowhere", "-o", "out"],
        &["nowhere"],
        Some(&out),
    );
    std::fs::create_dir(c.path("empty-views")).unwrap();
    c.fails(
        &["fit", "--views", "empty-views", "-o", "out"],
        &["empty-views", "transforms.json"],
        Some(&out),
    );
    c.write("broken.glb", b"glTF this is not a real file");
    c.fails(
        &[
            "fit",
            "--asset",
            "broken.glb",
            "--preset",
            "fast",
            "-o",
            "out",
        ],
        &["broken.glb"],
        Some(&out),
    );
    c.write("cube.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    c.fails(
        &[
            "fit", "--asset", "cube.obj", "--preset", "fast", "-o", "out",
        ],
        &["cube.obj"],
        Some(&out),
    );
    c.fails(
        &[
            "fit", "--asset", "x.glb", "--family", "unicorn", "-o", "out",
        ],
        &["unicorn"],
        Some(&out),
    );
    c.fails(
        &[
            "fit", "--asset", "x.glb", "--option", "nosuch=1", "-o", "out",
        ],
        &["nosuch"],
        Some(&out),
    );
    c.fails(
        &[
            "fit",
            "--asset",
            "x.glb",
            "--option",
            "stage1_iters=lots",
            "-o",
            "out",
        ],
        &["option"],
        Some(&out),
    );
    c.write("full/keep.txt", b"mine");
    c.fails(&["fit", "--asset", "x.glb", "-o", "full"], &["full"], None);
    assert!(
        c.path("full/keep.txt").exists(),
        "an existing folder is never touched"
    );
}

#[test]
fn fit_rejects_views_without_foreground() {
    // A valid nerfstudio dataset whose four images are fully transparent.
    let c = Case::new();
    let mut frames = Vec::new();
    for i in 0..4 {
        let name = format!("images/r_{i}.png");
        let img = image::RgbaImage::new(16, 16);
        let mut png = std::io::Cursor::new(Vec::new());
        img.write_to(&mut png, image::ImageFormat::Png).unwrap();
        c.write(&format!("blank/{name}"), png.get_ref());
        let a = i as f32 * 1.57;
        let (x, y) = (3.0 * a.cos(), 3.0 * a.sin());
        // Camera-to-world in OpenGL axes, looking at the origin from (x, y, 0), z up.
        let m = [
            [-a.sin(), 0.0, a.cos(), x],
            [a.cos(), 0.0, a.sin(), y],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ];
        frames.push(serde_json::json!({ "file_path": name, "transform_matrix": m }));
    }
    let tj = serde_json::json!({
        "fl_x": 20.0, "fl_y": 20.0, "cx": 8.0, "cy": 8.0, "w": 16, "h": 16, "frames": frames
    });
    c.write("blank/transforms.json", tj.to_string().as_bytes());
    let out = c.path("out");
    c.fails(
        &["fit", "--views", "blank", "--preset", "fast", "-o", "out"],
        &["blank", "foreground"],
        Some(&out),
    );
}

#[test]
fn info_rejects_non_avatars() {
    let c = Case::new();
    c.fails(
        &["info", "missing.safetensors"],
        &["missing.safetensors"],
        None,
    );
    c.write(
        "junk.safetensors",
        b"\x10\x00\x00\x00\x00\x00\x00\x00{not json at all}",
    );
    c.fails(&["info", "junk.safetensors"], &["junk.safetensors"], None);
}

#[test]
fn views_and_asset_reject_bad_files() {
    let c = Case::new();
    let out = c.path("ds");
    c.fails(
        &["views", "--asset", "missing.glb", "-o", "ds"],
        &["missing.glb"],
        Some(&out),
    );
    c.write("nan.obj", b"v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n");
    c.fails(
        &["views", "--asset", "nan.obj", "-o", "ds"],
        &["nan.obj"],
        Some(&out),
    );
    c.write(
        "text.ply",
        b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n",
    );
    c.fails(&["asset", "info", "text.ply"], &["text.ply"], None);
    c.write("noimage.png", b"definitely not a PNG");
    c.fails(
        &["views", "--asset", "noimage.png", "-o", "ds"],
        &["noimage.png"],
        Some(&out),
    );
}

#[test]
fn model_commands_reject_bad_arguments() {
    let c = Case::new();
    let png = c.path("pose.png");
    c.fails(
        &["model", "pose", "--set", "Nope=0,0,10", "-o", "pose.png"],
        &["Nope"],
        Some(&png),
    );
    c.fails(
        &["model", "pose", "--set", "LLeg1=nan,0,0", "-o", "pose.png"],
        &["LLeg1"],
        Some(&png),
    );
    c.fails(
        &["model", "pose", "-o", "no/such/dir/pose.png"],
        &["no/such/dir/pose.png"],
        None,
    );
    c.write("trunc.pkl", b"\x80\x02}q\x00(U\x0av_template");
    let conv = c.path("conv.safetensors");
    c.fails(
        &["model", "convert", "trunc.pkl", "-o", "conv.safetensors"],
        &["trunc.pkl"],
        Some(&conv),
    );
    c.fails(
        &["model", "info", "--smal", "trunc.pkl"],
        &["trunc.pkl"],
        None,
    );
}

/// A small valid views folder (4 views of a tetrahedron, 16²): inputs that get past the
/// dataset so later checks (checkpoint, options) are reached.
fn tiny_views(c: &Case, name: &str) {
    c.write(
        "tetra.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n",
    );
    let out = Command::new(env!("CARGO_BIN_EXE_smalpets"))
        .args(["views", "--asset", "tetra.obj", "--count", "4", "--holdout"])
        .args(["1", "--size", "16", "--quiet", "-o", name])
        .current_dir(c.dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn assets_that_are_broken() {
    let c = Case::new();
    let ds = c.path("ds");
    c.write("trunc.glb", b"glTF\x02\x00\x00\x00\xff\xff\x00\x00");
    c.fails(&["asset", "info", "trunc.glb"], &["trunc.glb"], None);
    c.fails(
        &["views", "--asset", "trunc.glb", "-o", "ds"],
        &["trunc.glb"],
        Some(&ds),
    );
    c.write("oob.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
    c.fails(
        &["views", "--asset", "oob.obj", "-o", "ds"],
        &["oob.obj", "out of bounds"],
        Some(&ds),
    );
    c.write(
        "nan.ply",
        b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
          property float z\nelement face 1\nproperty list uchar int vertex_indices\n\
          end_header\n0 0 0\nnan 1 0\n0 1 0\n3 0 1 2\n",
    );
    c.fails(
        &["views", "--asset", "nan.ply", "-o", "ds"],
        &["nan.ply", "non-finite"],
        Some(&ds),
    );
    // A 3DGS header promising a million splats over four bytes of data.
    c.write(
        "short.ply",
        b"ply\nformat binary_little_endian 1.0\nelement vertex 1000000\nproperty float x\n\
          property float y\nproperty float z\nproperty float f_dc_0\nproperty float opacity\n\
          end_header\n\x00\x00\x00\x00",
    );
    c.fails(
        &["views", "--asset", "short.ply", "-o", "ds"],
        &["short.ply", "1000000"],
        Some(&ds),
    );
    c.write("pet.fbx", b"Kaydara FBX Binary  \x00");
    c.fails(
        &["asset", "info", "pet.fbx"],
        &["pet.fbx", "not supported"],
        None,
    );
    c.write(
        "lost.gltf",
        br#"{"asset":{"version":"2.0"},"buffers":[{"uri":"gone.bin","byteLength":12}]}"#,
    );
    c.fails(&["asset", "info", "lost.gltf"], &["lost.gltf"], None);
}

#[test]
fn datasets_that_are_broken() {
    let c = Case::new();
    let out = c.path("out");
    c.write(
        "noframes/transforms.json",
        br#"{"fl_x": 10, "w": 4, "h": 4}"#,
    );
    c.fails(
        &["fit", "--views", "noframes", "-o", "out"],
        &["noframes/transforms.json", "frames"],
        Some(&out),
    );
    let frame = |file: &str| {
        format!(
            r#"{{"fl_x": 10, "w": 4, "h": 4, "frames": [{{"file_path": "{file}",
                "transform_matrix": [[1,0,0,0],[0,1,0,0],[0,0,1,3],[0,0,0,1]]}}]}}"#
        )
    };
    c.write("lost/transforms.json", frame("images/gone.png").as_bytes());
    c.fails(
        &["fit", "--views", "lost", "-o", "out"],
        &["lost/images/gone.png"],
        Some(&out),
    );
    // An 8 × 8 image where the intrinsics say 4 × 4.
    let mut png = std::io::Cursor::new(Vec::new());
    image::RgbaImage::new(8, 8)
        .write_to(&mut png, image::ImageFormat::Png)
        .unwrap();
    c.write("sized/images/a.png", png.get_ref());
    c.write("sized/transforms.json", frame("images/a.png").as_bytes());
    c.fails(
        &["fit", "--views", "sized", "-o", "out"],
        &["sized/transforms.json", "size"],
        Some(&out),
    );
    tiny_views(&c, "views");
    let damaged = format!("{} stage=1\n\x07", smalpets_fit::fit::CHECKPOINT_FORMAT);
    c.write("out.checkpoint", damaged.as_bytes());
    c.fails(
        &[
            "fit", "--views", "views", "--preset", "fast", "--resume", "-o", "out",
        ],
        &["out.checkpoint", "damaged"],
        Some(&out),
    );
    c.write(
        "out.checkpoint",
        b"{\"format\": \"smalpets-fit-checkpoint-1\"",
    );
    c.fails(
        &[
            "fit", "--views", "views", "--preset", "fast", "--resume", "-o", "out",
        ],
        &["out.checkpoint", "not a smalpets fit checkpoint"],
        Some(&out),
    );
}

/// A valid synthetic body model with `verts` vertices.
fn synthetic(verts: usize) -> smalpets_smal::BodyModel {
    smalpets_smal::synthetic::synthetic_model(smalpets_smal::synthetic::SyntheticSpec {
        verts,
        betas: 2,
        influences: 2,
        posedirs: false,
        seed: 3,
    })
}

#[test]
fn body_models_and_avatars_that_do_not_fit() {
    let c = Case::new();
    // A 12-vertex model with the skinning weights of a 16-vertex one.
    let mut m = synthetic(12);
    m.weights = synthetic(16).weights;
    let p = c.path("wrong.safetensors");
    let bytes = smalpets_smal::format::model_to_bytes(&m, &p).unwrap();
    c.write("wrong.safetensors", &bytes);
    c.fails(
        &["model", "info", "--smal", "wrong.safetensors"],
        &["wrong.safetensors"],
        None,
    );
    let png = c.path("pose.png");
    c.fails(
        &[
            "model",
            "pose",
            "--smal",
            "wrong.safetensors",
            "-o",
            "pose.png",
        ],
        &["wrong.safetensors"],
        Some(&png),
    );
    // An avatar of a future format version, and a body model passed as an avatar.
    let good = synthetic(12);
    let mut g = smalpets_splat::Gaussians::new(0);
    g.push([0.0; 3], [-3.0; 3], [1.0, 0.0, 0.0, 0.0], 0.0, &[0.0; 3]);
    let avatar = smalpets_rig::avatar::Avatar {
        model: smalpets_rig::avatar::ModelId::of(&good),
        params: smalpets_smal::BodyParams::zeros(&good),
        rest_verts: good.v_template.clone(),
        faces: good.faces.clone(),
        skinning: smalpets_rig::skinning::FaceSkinning::bake(&good.v_template, &good.faces, &g, 2),
        gaussians: g,
        up: [0.0, 0.0, 1.0],
        train_pixel: None,
        posture: "stand".into(),
        provenance: "{}".into(),
    };
    let v1 = c.path("v1.safetensors");
    avatar.save(&v1).unwrap();
    let mut future = std::fs::read(&v1).unwrap();
    let key = br#""version":"1""#;
    let at = future
        .windows(key.len())
        .position(|w| w == key)
        .expect("the version is in the header");
    future[at + key.len() - 2] = b'9';
    c.write("future.safetensors", &future);
    c.fails(
        &["info", "future.safetensors"],
        &["future.safetensors", "version 9"],
        None,
    );
    let model = smalpets_smal::format::model_to_bytes(&good, &p).unwrap();
    c.write("model.safetensors", &model);
    c.fails(
        &["info", "model.safetensors"],
        &["model.safetensors", "not a smalpets avatar"],
        None,
    );
}

#[test]
fn model_build_rejects_inconsistent_inputs() {
    let c = Case::new();
    c.write(
        "t.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n",
    );
    c.write("tree.json", br#"{"parents": [-1, 0]}"#);
    c.write("parts.json", b"[0, 1, 1]");
    let out = c.path("m.safetensors");
    let build = |parts: &str, tree: &str| {
        [
            "model",
            "build",
            "--template",
            "t.obj",
            "--parts",
            parts,
            "--parents",
            tree,
            "-o",
            "m.safetensors",
        ]
        .map(str::to_string)
    };
    let args = build("parts.json", "tree.json");
    c.fails(
        &args.iter().map(String::as_str).collect::<Vec<_>>(),
        &["parts.json", "face-part labels"],
        Some(&out),
    );
    c.write("parts4.json", b"[0, 1, 1, 0]");
    c.write("cycle.json", br#"{"parents": [-1, 2, 1]}"#);
    let args = build("parts4.json", "cycle.json");
    c.fails(
        &args.iter().map(String::as_str).collect::<Vec<_>>(),
        &["parents"],
        Some(&out),
    );
}

#[test]
fn unwritable_outputs_fail_before_any_work() {
    let c = Case::new();
    c.write(
        "tetra.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n",
    );
    // A read-only folder, unless we are root (who may write anyway): then /proc, where
    // nobody can create anything.
    let ro = c.path("ro");
    std::fs::create_dir(&ro).unwrap();
    let mut perms = std::fs::metadata(&ro).unwrap().permissions();
    perms.set_readonly(true);
    std::fs::set_permissions(&ro, perms).unwrap();
    let parent = if std::fs::write(ro.join("probe"), b"").is_ok() {
        PathBuf::from("/proc")
    } else {
        ro.clone()
    };
    let ds = parent.join("smalpets-ds");
    let ds_arg = ds.to_str().unwrap();
    let start = std::time::Instant::now();
    c.fails(
        &["views", "--asset", "tetra.obj", "-o", ds_arg],
        &[ds_arg],
        Some(&ds),
    );
    let out = parent.join("smalpets-out");
    let out_arg = out.to_str().unwrap();
    c.fails(
        &[
            "fit",
            "--asset",
            "tetra.obj",
            "--preset",
            "default",
            "-o",
            out_arg,
        ],
        &[out_arg],
        Some(&out),
    );
    // Both fail at once rather than after rendering or training.
    assert!(start.elapsed().as_secs() < 20, "{:?}", start.elapsed());
    let mut perms = std::fs::metadata(&ro).unwrap().permissions();
    #[allow(clippy::permissions_set_readonly_false)]
    perms.set_readonly(false);
    std::fs::set_permissions(&ro, perms).unwrap();
}

#[test]
fn bench_rejects_impossible_sizes() {
    let c = Case::new();
    c.fails(&["bench", "lbs", "--verts", "0"], &["--verts"], None);
    c.fails(&["bench", "raster", "--n", "99999999999"], &["--n"], None);
    c.fails(&["bench", "raster", "--iters", "0"], &["--iters"], None);
    c.fails(&["bench", "fit", "--iters", "0"], &["--iters"], None);
}

/// PNG bytes of an image.
fn png_bytes(img: image::DynamicImage) -> Vec<u8> {
    let mut png = std::io::Cursor::new(Vec::new());
    img.write_to(&mut png, image::ImageFormat::Png).unwrap();
    png.into_inner()
}

#[test]
fn fit_rejects_bad_photos() {
    let c = Case::new();
    let out = c.path("out");
    let photo = image::RgbImage::from_pixel(64, 64, image::Rgb([120, 90, 60]));
    c.write("photo.png", &png_bytes(photo.into()));
    c.write("tiny.png", &png_bytes(image::RgbImage::new(16, 16).into()));
    c.write("notaphoto.png", b"this is not an image");
    c.write(
        "mask32.png",
        &png_bytes(image::GrayImage::from_pixel(32, 32, image::Luma([255])).into()),
    );
    c.write(
        "empty.png",
        &png_bytes(image::GrayImage::new(64, 64).into()),
    );
    c.write(
        "clear.png",
        &png_bytes(image::RgbaImage::new(64, 64).into()),
    );
    let fit = |args: &[&str], mentions: &[&str]| {
        let mut all = vec!["fit"];
        all.extend_from_slice(args);
        all.extend_from_slice(&["--preset", "fast", "-o", "out"]);
        c.fails(&all, mentions, Some(&out));
    };
    fit(&["--image", "tiny.png"], &["tiny.png", "16×16"]);
    fit(
        &["--image", "notaphoto.png"],
        &["notaphoto.png", "not a readable image"],
    );
    fit(&["--image", "nowhere.png"], &["nowhere.png"]);
    fit(
        &["--image", "photo.png", "--mask", "mask32.png"],
        &["photo.png", "32×32", "mask"],
    );
    fit(
        &["--image", "photo.png", "--mask", "empty.png"],
        &["photo.png", "empty"],
    );
    fit(&["--image", "clear.png"], &["clear.png", "transparent"]);
    fit(
        &["--image", "photo.png", "--mask", "notaphoto.png"],
        &["notaphoto.png", "mask"],
    );
}

#[test]
fn export_rejects_bad_arguments() {
    let c = Case::new();
    let model = smalpets_smal::quadruped::builtin();
    let avatar = smalpets_rig::drive::surface_avatar(
        model,
        &smalpets_smal::BodyParams::zeros(model),
        200,
        0,
    )
    .unwrap();
    avatar.save(&c.path("a.safetensors")).unwrap();
    let obj = c.path("out.obj");
    c.fails(
        &[
            "export",
            "a.safetensors",
            "--format",
            "obj",
            "-o",
            "out.obj",
        ],
        &["unknown export format `obj`"],
        Some(&obj),
    );
    let glb = c.path("a.glb");
    c.fails(
        &[
            "export",
            "missing.safetensors",
            "--format",
            "rigged-glb",
            "-o",
            "a.glb",
        ],
        &["missing.safetensors"],
        Some(&glb),
    );
    c.fails(
        &[
            "export",
            "a.safetensors",
            "--format",
            "rigged-glb",
            "-o",
            "no/such/dir/a.glb",
        ],
        &["no/such/dir/a.glb"],
        None,
    );
    c.fails(
        &[
            "export",
            "a.safetensors",
            "--format",
            "rigged-glb",
            "--motion",
            "moonwalk",
            "-o",
            "a.glb",
        ],
        &["moonwalk"],
        Some(&glb),
    );
    let seq = c.path("seq");
    c.fails(
        &[
            "export",
            "a.safetensors",
            "--format",
            "ply",
            "--motion",
            "walk",
            "--motion",
            "sit",
            "-o",
            "seq",
        ],
        &["--motion", "rigged-glb"],
        Some(&seq),
    );
    c.fails(
        &[
            "export",
            "a.safetensors",
            "--format",
            "splat-glb",
            "--motion",
            "walk",
            "--frames",
            "2",
            "--frame",
            "5",
            "-o",
            "a.glb",
        ],
        &["--frame 5", "2 frames"],
        Some(&glb),
    );
    // A sequence into a folder that holds something already: refused, left as it was.
    c.write("full/keep.txt", b"mine");
    c.fails(
        &[
            "export",
            "a.safetensors",
            "--format",
            "ply",
            "--motion",
            "walk",
            "--frames",
            "2",
            "-o",
            "full",
        ],
        &["full"],
        None,
    );
    assert_eq!(std::fs::read_dir(c.path("full")).unwrap().count(), 1);
    let html = c.path("pet.html");
    c.fails(
        &[
            "export",
            "a.safetensors",
            "--format",
            "html",
            "--motion",
            "walk",
            "--motion",
            "moonwalk",
            "-o",
            "pet.html",
        ],
        &["moonwalk"],
        Some(&html),
    );
}

#[test]
fn restyle_rejects_unknown_styles_and_leaves_no_folder() {
    let c = Case::new();
    small_avatar(&c, "a.safetensors", false);
    let out = c.path("styled");
    c.fails(
        &[
            "restyle",
            "a.safetensors",
            "--style",
            "neon",
            "-o",
            "styled",
        ],
        &["unknown style `neon`", "marble"],
        Some(&out),
    );
    c.fails(
        &[
            "restyle",
            "a.safetensors",
            "--prompt",
            "make it fluffier",
            "-o",
            "styled",
        ],
        &["make it fluffier", "marble"],
        Some(&out),
    );
    c.fails(
        &[
            "restyle",
            "missing.safetensors",
            "--style",
            "gold",
            "-o",
            "styled",
        ],
        &["missing.safetensors"],
        Some(&out),
    );
}

#[test]
fn restyle_rejects_bad_shapes_and_edited_views_and_leaves_no_folder() {
    let c = Case::new();
    small_avatar(&c, "a.safetensors", false);
    let out = c.path("edited");
    let restyle = |extra: &[&str], want: &[&str]| {
        let mut args = vec!["restyle", "a.safetensors", "-o", "edited"];
        args.extend_from_slice(extra);
        c.fails(&args, want, Some(&out));
    };
    restyle(&["--shape", "giant"], &["unknown shape `giant`", "puppy"]);
    restyle(&["--set-shape", "wings=2"], &["`wings`", "head_size"]);
    restyle(&["--set-shape", "beta99=1"], &["beta99", "beta9"]);
    restyle(&["--set-shape", "head_size"], &["NAME=VALUE"]);
    restyle(
        &["--set-shape", "head_size=big"],
        &["`big` is not a number"],
    );
    restyle(&["--edited", "nowhere"], &["nowhere"]);
    // No views beside the avatar to match the fur's detail to.
    restyle(&["--fur"], &["views", "--reference"]);
    // Views that nobody edited.
    c.ok(&[
        "render",
        "a.safetensors",
        "--views",
        "3",
        "--size",
        "48",
        "-o",
        "views",
    ]);
    restyle(&["--edited", "views"], &["views", "edit some of them"]);
    // An edited image saved at another size.
    let img = c.path("views/images/r_0001.png");
    image::RgbaImage::new(20, 20).save(&img).unwrap();
    restyle(
        &["--edited", "views"],
        &["transforms.json", "frame 1's image size"],
    );
    c.fails(
        &["render", "a.safetensors", "--views", "0", "-o", "none"],
        &["--views 0"],
        Some(&c.path("none")),
    );
}

#[test]
fn serve_rejects_bad_avatars_and_busy_ports() {
    let c = Case::new();
    small_avatar(&c, "a.safetensors", false);
    c.write("junk.safetensors", b"not an avatar");
    c.fails(
        &["serve", "missing.safetensors", "--port", "0"],
        &["missing.safetensors"],
        None,
    );
    c.fails(
        &["serve", "a.safetensors", "junk.safetensors", "--port", "0"],
        &["junk.safetensors"],
        None,
    );
    small_avatar(&c, "foreign.safetensors", true);
    c.fails(
        &["serve", "foreign.safetensors", "--port", "0"],
        &["foreign.safetensors"],
        None,
    );
    // A port another program holds.
    let busy = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = busy.local_addr().unwrap().port().to_string();
    c.fails(
        &["serve", "a.safetensors", "--port", &port],
        &["cannot listen", &port],
        None,
    );
}

/// A small avatar on the built-in body (Gaussians sampled on its surface), saved in
/// the case folder; with `foreign`, it claims another body model.
fn small_avatar(c: &Case, name: &str, foreign: bool) -> PathBuf {
    let m = smalpets_smal::quadruped::builtin();
    let mut av =
        smalpets_rig::drive::surface_avatar(m, &smalpets_smal::BodyParams::zeros(m), 200, 0)
            .unwrap();
    if foreign {
        av.model.name = "another model".into();
        av.model.hash = "0123456789abcdef".into();
    }
    let p = c.path(name);
    av.save(&p).unwrap();
    p
}

#[test]
fn repose_rejects_bad_inputs_and_leaves_no_folder() {
    let c = Case::new();
    small_avatar(&c, "dog.safetensors", false);
    let out = c.path("out");
    c.fails(
        &["repose", "dog.safetensors", "--to", "moonwalk", "-o", "out"],
        &["moonwalk", "`walk`"],
        Some(&out),
    );
    c.fails(
        &[
            "repose",
            "dog.safetensors",
            "--target",
            "missing.jpg",
            "-o",
            "out",
        ],
        &["missing.jpg"],
        Some(&out),
    );
    c.write("notes.jpg", b"not a picture");
    c.fails(
        &[
            "repose",
            "dog.safetensors",
            "--target",
            "notes.jpg",
            "-o",
            "out",
        ],
        &["notes.jpg", "not a readable image"],
        Some(&out),
    );
    c.fails(
        &[
            "repose",
            "dog.safetensors",
            "--to",
            "sit",
            "--seconds",
            "0",
            "-o",
            "out",
        ],
        &["--seconds"],
        Some(&out),
    );
}

#[test]
fn track_rejects_bad_inputs_and_leaves_no_folder() {
    let c = Case::new();
    small_avatar(&c, "dog.safetensors", false);
    let out = c.path("out");
    c.fails(
        &[
            "track",
            "dog.safetensors",
            "--frames",
            "nowhere",
            "-o",
            "out",
        ],
        &["nowhere", "cannot read the folder"],
        Some(&out),
    );
    std::fs::create_dir(c.path("empty")).unwrap();
    c.fails(
        &["track", "dog.safetensors", "--frames", "empty", "-o", "out"],
        &["empty", "no PNG or JPEG frames"],
        Some(&out),
    );
    let png = |name: &str| {
        image::RgbaImage::from_pixel(48, 48, image::Rgba([9, 9, 9, 255]))
            .save(c.path(name))
            .unwrap()
    };
    std::fs::create_dir(c.path("clip")).unwrap();
    png("clip/frame_0.png");
    png("clip/frame_1.png");
    png("clip/mask_0.png");
    c.fails(
        &[
            "track",
            "dog.safetensors",
            "--frames",
            "clip",
            "--masks",
            "clip",
            "-o",
            "out",
        ],
        &["1 masks for 2 frames"],
        Some(&out),
    );
    c.fails(
        &[
            "track",
            "dog.safetensors",
            "--video",
            "missing.mp4",
            "-o",
            "out",
        ],
        &["missing.mp4"],
        Some(&out),
    );
}

#[test]
fn pose_and_animate_reject_bad_inputs() {
    let c = Case::new();
    small_avatar(&c, "dog.safetensors", false);
    small_avatar(&c, "other.safetensors", true);
    let gif = c.path("out.gif");
    c.fails(
        &[
            "animate",
            "dog.safetensors",
            "--motion",
            "moonwalk",
            "-o",
            "out.gif",
        ],
        &["moonwalk", "walk"],
        Some(&gif),
    );
    c.fails(
        &[
            "animate",
            "other.safetensors",
            "--motion",
            "walk",
            "-o",
            "out.gif",
        ],
        &["other.safetensors", "another model"],
        Some(&gif),
    );
    c.write("broken.toml", b"[[key]]\ntime = -1\n");
    c.fails(
        &[
            "animate",
            "dog.safetensors",
            "--motion",
            "broken.toml",
            "-o",
            "out.gif",
        ],
        &["broken.toml"],
        Some(&gif),
    );
    let png = c.path("frame.png");
    c.write("pose.toml", b"wings = [0, 0, 10]\n");
    c.fails(
        &[
            "pose",
            "dog.safetensors",
            "--pose",
            "pose.toml",
            "-o",
            "frame.png",
        ],
        &["pose.toml", "wings"],
        Some(&png),
    );
    c.write("pose.json", b"{\"head\": [1, 2]");
    c.fails(
        &[
            "pose",
            "dog.safetensors",
            "--pose",
            "pose.json",
            "-o",
            "frame.png",
        ],
        &["pose.json"],
        Some(&png),
    );
    c.fails(
        &[
            "pose",
            "dog.safetensors",
            "--set",
            "tail=0,x,0",
            "-o",
            "frame.png",
        ],
        &["tail=0,x,0"],
        Some(&png),
    );
    c.fails(
        &[
            "pose",
            "other.safetensors",
            "--set",
            "head=0,0,10",
            "-o",
            "frame.png",
        ],
        &["another model"],
        Some(&png),
    );
    c.fails(
        &["motions", "--check", "missing.safetensors"],
        &["missing.safetensors"],
        None,
    );
}

#[test]
fn out_of_range_options_are_named_not_panicked_on() {
    let c = Case::new();
    let out = c.path("out");
    let asset = c.write("pet.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    let asset = asset.to_str().unwrap();
    for (option, says) in [
        (
            "sh_degree=4",
            "option `sh_degree` = 4 is out of range (0 to 3)",
        ),
        ("densify_until=999999", "densify_until"),
        ("weights.dist=-1", "weights.dist"),
        ("image_size=8", "image_size"),
    ] {
        c.fails(
            &["fit", "--asset", asset, "--option", option, "-o", "out"],
            &[says],
            Some(&out),
        );
    }
    c.fails(
        &["--threads", "0", "model", "info"],
        &["--threads 0", "1 to 1024"],
        None,
    );
}

#[test]
fn outputs_in_missing_folders_name_the_output_once() {
    let c = Case::new();
    let asset = c.write("pet.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    let asset = asset.to_str().unwrap();
    c.fails(
        &["views", "--asset", asset, "-o", "/nonexistent-smalpets/ds"],
        &["/nonexistent-smalpets/ds: ", "No such file"],
        None,
    );
    c.fails(
        &["fit", "--asset", asset, "-o", "/nonexistent-smalpets/x"],
        &["/nonexistent-smalpets/x: ", "No such file"],
        None,
    );
}

#[test]
fn batch_rejects_bad_manifests_and_flags_before_any_work() {
    let c = Case::new();
    let out = c.path("out");
    c.fails(
        &["batch", "missing.csv", "-o", "out"],
        &["missing.csv", "cannot read the manifest"],
        Some(&out),
    );
    c.write("dup.csv", b"id,input\na,x.glb\na,y.glb\n");
    c.fails(
        &["batch", "dup.csv", "-o", "out"],
        &["dup.csv", "line 3", "the id `a` is used twice"],
        Some(&out),
    );
    c.write("bad.jsonl", b"{\"id\": \"a\", \"input\": 3}\n");
    c.fails(
        &["batch", "bad.jsonl", "-o", "out"],
        &["bad.jsonl", "line 1"],
        Some(&out),
    );
    c.write("ok.csv", b"id,input\na,x.glb\n");
    c.fails(
        &["batch", "ok.csv", "-o", "out", "--shard-count", "3"],
        &["--shard-count 3 needs a shard index"],
        Some(&out),
    );
    c.fails(
        &["batch", "ok.csv", "-o", "out", "--jobs", "0"],
        &["--jobs 0"],
        Some(&out),
    );
}

#[test]
fn generators_that_fail_hang_or_write_junk_are_named_and_leave_nothing() {
    let c = Case::new();
    let out = c.path("out");
    let photo = c.write(
        "my dog; $(touch pwned).png",
        &png_bytes(image::DynamicImage::new_rgb8(8, 8)),
    );
    let photo = photo.to_str().unwrap();
    c.write(
        "gen.toml",
        br#"oom = ["sh", "-c", "echo loading weights >&2; echo 'CUDA out of memory' >&2; exit 3"]
junk = ["sh", "-c", "echo junk > \"$0\"", "{output}"]
silent = ["true"]
[hang]
command = ["sleep", "30"]
timeout_s = 1
"#,
    );
    // --quiet: without it the fit says which command it starts before the error.
    let fit = |name: &str| {
        vec![
            "fit",
            "--image",
            photo,
            "--generator",
            name,
            "--config",
            "gen.toml",
            "--preset",
            "fast",
            "--quiet",
            "-o",
            "out",
        ]
        .into_iter()
        .map(String::from)
        .collect::<Vec<_>>()
    };
    for (name, mentions) in [
        ("oom", &["`oom` failed", "CUDA out of memory"][..]),
        ("hang", &["`hang` ran past its timeout of 1 s"][..]),
        (
            "junk",
            &["`junk` wrote generated.glb", "not a readable 3D asset"][..],
        ),
        (
            "silent",
            &["`silent` exited successfully but did not write generated.glb"][..],
        ),
        (
            "nope",
            &[
                "gen.toml names no such generator",
                "hang, junk, oom, silent",
            ][..],
        ),
    ] {
        let args = fit(name);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        c.fails(&args, mentions, Some(&out));
    }
    assert!(
        !c.path("pwned").exists(),
        "a file name was run as a command"
    );
    c.write("bad.toml", b"image_to_3d = [\"x\", \"{inptu}\"]\n");
    c.fails(
        &[
            "fit",
            "--image",
            photo,
            "--generator",
            "image_to_3d",
            "--config",
            "bad.toml",
            "-o",
            "out",
        ],
        &["bad.toml", "unknown placeholder {inptu}"],
        Some(&out),
    );
}
