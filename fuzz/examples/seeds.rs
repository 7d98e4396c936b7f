//! Writes the fuzz seeds into `seeds/<target>/`: tiny valid files made by smalpets' own
//! writers where it has one (3DGS PLY, `.splat`, body model, avatar, dataset, PNG) and
//! small hand-written ones for the formats it only reads (OBJ/MTL, mesh PLY, glTF/GLB,
//! npz). Every seed is read back with the reader its target fuzzes, so a seed that stops
//! parsing is noticed here. Pickle seeds come from `seeds/make_pickles.py`.
//!
//! Run from `fuzz/`: `cargo run --example seeds` (stable is fine).

use std::path::{Path, PathBuf};

use npyz::WriterBuilder;
use smalpets_fuzz::SPLIT;
use smalpets_smal::synthetic::{SyntheticSpec, synthetic_model};
use smalpets_splat::Gaussians;

fn seed(target: &str, name: &str, bytes: &[u8]) -> PathBuf {
    let dir = Path::new("seeds").join(target);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    assert!(bytes.len() <= 8192, "{} is not a tiny seed", path.display());
    path
}

/// Two Gaussians at SH degree 1.
fn gaussians() -> Gaussians {
    let mut g = Gaussians::new(1);
    let sh: Vec<f32> = (0..12).map(|i| i as f32 * 0.05).collect();
    g.push([0.0, 0.1, 0.2], [-3.0; 3], [1.0, 0.0, 0.0, 0.0], 0.5, &sh);
    g.push(
        [0.3, -0.1, 0.0],
        [-2.5, -3.0, -3.5],
        [0.9, 0.1, 0.0, 0.0],
        -1.0,
        &sh,
    );
    g
}

fn png(w: u32, h: u32) -> Vec<u8> {
    let img = image::RgbaImage::from_fn(w, h, |x, y| {
        image::Rgba([
            (x * 40) as u8,
            (y * 40) as u8,
            128,
            if x > 0 { 255 } else { 0 },
        ])
    });
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

fn image_seeds() {
    let tiny = png(4, 4);
    seed("image", "tiny.png", &tiny);
    let rgb = image::RgbImage::from_fn(8, 8, |x, y| {
        image::Rgb([(x * 30) as u8, (y * 30) as u8, 60])
    });
    for (name, format) in [
        ("tiny.jpg", image::ImageFormat::Jpeg),
        ("tiny.gif", image::ImageFormat::Gif),
    ] {
        let mut out = std::io::Cursor::new(Vec::new());
        image::DynamicImage::ImageRgb8(rgb.clone())
            .write_to(&mut out, format)
            .unwrap();
        let p = seed("image", name, out.get_ref());
        image::open(p).unwrap();
    }
}

fn splat_seeds() {
    let g = gaussians();
    let mut ply = Vec::new();
    smalpets_splat::write_ply_to(&mut ply, &g).unwrap();
    seed("splat_ply", "two.ply", &ply);
    let mut splat = Vec::new();
    smalpets_splat::write_splat_to(&mut splat, &g).unwrap();
    seed("splat_ply", "two.splat", &splat);
    // The general reader's path: ASCII, doubles, a property order of its own.
    let ascii = "ply\nformat ascii 1.0\ncomment 3DGS in ASCII\nelement vertex 2\n\
        property double x\nproperty double y\nproperty double z\nproperty float opacity\n\
        property float f_dc_0\nproperty float f_dc_1\nproperty float f_dc_2\n\
        property float scale_0\nproperty float scale_1\nproperty float scale_2\n\
        property float rot_0\nproperty float rot_1\nproperty float rot_2\nproperty float rot_3\n\
        end_header\n0 0 0 0.5 0.1 0.2 0.3 -3 -3 -3 1 0 0 0\n1 0 0 -1 0 0 0 -2 -2 -2 1 0 0 0\n";
    let p = seed("splat_ply", "ascii.ply", ascii.as_bytes());
    assert_eq!(smalpets_splat::read_ply(&p).unwrap().len(), 2);
    assert_eq!(smalpets_splat::read_ply_bytes(&ply, &p).unwrap(), g);
}

fn ply_seeds() {
    let ascii = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n\
        property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n\
        element face 2\nproperty list uchar int vertex_indices\nend_header\n\
        0 0 0 255 0 0\n1 0 0 0 255 0\n1 1 0 0 0 255\n0 1 1 9 9 9\n3 0 1 2\n4 0 1 2 3\n";
    seed("ply", "mesh_ascii.ply", ascii.as_bytes());
    let mut bin = b"ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty float x\n\
        property float y\nproperty float z\nproperty float nx\nelement face 1\n\
        property list uchar uint vertex_index\nend_header\n"
        .to_vec();
    for v in [
        [0.0f32, 0.0, 0.0, 1.0],
        [1.0, 0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0, 1.0],
    ] {
        for x in v {
            bin.extend_from_slice(&x.to_be_bytes());
        }
    }
    bin.push(3);
    for i in 0u32..3 {
        bin.extend_from_slice(&i.to_be_bytes());
    }
    seed("ply", "mesh_be.ply", &bin);
    let mut splat = Vec::new();
    smalpets_splat::write_ply_to(&mut splat, &gaussians()).unwrap();
    for (name, bytes) in [
        ("mesh_ascii.ply", ascii.as_bytes()),
        ("mesh_be.ply", &bin[..]),
        ("splat.ply", &splat[..]),
    ] {
        let p = seed("ply", name, bytes);
        smalpets_views::load_asset(&p, &Default::default()).unwrap();
    }
}

fn obj_seeds() {
    let dir = std::env::temp_dir().join(format!("smalpets-seeds-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("t.png"), png(4, 4)).unwrap();
    let textured = "mtllib m.mtl\no quad\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n\
        vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\nusemtl skin\nf 1/1/1 2/2/1 3/3/1 4/4/1\n\
        g back\nusemtl plain\nf -1/-1 -2/-2 -3/-3\n";
    let mtl = "newmtl skin\nKd 0.8 0.5 0.2\nmap_Kd t.png\nnewmtl plain\nKd 0.1 0.2 0.3\n";
    let coloured = "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nv 0 0 1 0.5 0.5 0.5\n\
        f 1 2 3\nf 1 3 4\nf 2 3 4\n";
    for (name, obj, mtl) in [
        ("textured.obj", textured, mtl),
        ("coloured.obj", coloured, ""),
    ] {
        let mut input = obj.as_bytes().to_vec();
        if !mtl.is_empty() {
            input.extend_from_slice(SPLIT);
            input.extend_from_slice(mtl.as_bytes());
        }
        seed("obj", name, &input);
        std::fs::write(dir.join("m.mtl"), mtl).unwrap();
        std::fs::write(dir.join("a.obj"), obj).unwrap();
        let a = smalpets_views::load_asset(dir.join("a.obj"), &Default::default()).unwrap();
        if name == "textured.obj" {
            let smalpets_views::AssetContent::Mesh(m) = &a.content else {
                panic!("an OBJ is a mesh")
            };
            assert_eq!(m.textures.len(), 1, "the seed's texture is found");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

fn base64(bytes: &[u8]) -> String {
    const ABC: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in bytes.chunks(3) {
        let n = (u32::from(c[0]) << 16)
            | (u32::from(*c.get(1).unwrap_or(&0)) << 8)
            | u32::from(*c.get(2).unwrap_or(&0));
        for k in 0..4 {
            if k <= c.len() {
                s.push(ABC[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// A skinned, animated, textured triangle: buffer bytes and the glTF JSON naming them by
/// `buffer_uri` (None: the GLB's own BIN chunk).
fn gltf_parts(buffer_uri: Option<&str>) -> (Vec<u8>, String) {
    let mut bin = Vec::new();
    let f32s = |bin: &mut Vec<u8>, v: &[f32]| v.iter().for_each(|x| bin.extend(x.to_le_bytes()));
    f32s(&mut bin, &[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]); // 0: positions, 36
    bin.extend([0u8, 0, 1, 0, 2, 0, 0, 0]); // 36: u16 indices (6) + pad
    bin.extend([0u8, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]); // 44: JOINTS_0 u8 × 4 × 3
    f32s(&mut bin, &[1.0, 0.0, 0.0, 0.0].repeat(3)); // 56: WEIGHTS_0, 48
    let identity = [
        1.0, 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1.,
    ];
    f32s(&mut bin, &identity); // 104: inverse bind matrix, 64
    f32s(&mut bin, &[0.0, 1.0]); // 168: times, 8
    f32s(&mut bin, &[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.7071, 0.7071]); // 176: rotations, 32
    f32s(&mut bin, &[0.0, 0.0, 1.0, 0.0, 0.0, 1.0]); // 208: TEXCOORD_0, 24
    let view = |offset: usize, len: usize| serde_json::json!({"buffer": 0, "byteOffset": offset, "byteLength": len});
    let acc = |view: usize, ctype: u32, count: usize, ty: &str| serde_json::json!({"bufferView": view, "componentType": ctype, "count": count, "type": ty});
    let mut positions = acc(0, 5126, 3, "VEC3");
    positions["min"] = serde_json::json!([0.0, 0.0, 0.0]);
    positions["max"] = serde_json::json!([1.0, 1.0, 0.0]);
    let mut buffer = serde_json::json!({"byteLength": bin.len()});
    if let Some(uri) = buffer_uri {
        buffer["uri"] = uri.into();
    }
    let json = serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [
            {"name": "root", "rotation": [0.0, 0.0, 0.0, 1.0]},
            {"mesh": 0, "skin": 0, "translation": [0.0, 0.0, 0.5]}
        ],
        "meshes": [{"primitives": [{
            "attributes": {"POSITION": 0, "JOINTS_0": 2, "WEIGHTS_0": 3, "TEXCOORD_0": 7},
            "indices": 1, "material": 0
        }]}],
        "materials": [{"pbrMetallicRoughness": {
            "baseColorFactor": [1.0, 0.8, 0.6, 1.0], "baseColorTexture": {"index": 0}
        }}],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"wrapS": 33648, "wrapT": 33071}],
        "images": [{"uri": format!("data:image/png;base64,{}", base64(&png(2, 2)))}],
        "skins": [{"joints": [0], "inverseBindMatrices": 4}],
        "animations": [{"name": "turn",
            "samplers": [{"input": 5, "output": 6, "interpolation": "LINEAR"}],
            "channels": [{"sampler": 0, "target": {"node": 0, "path": "rotation"}}]}],
        "buffers": [buffer],
        "bufferViews": [view(0, 36), view(36, 6), view(44, 12), view(56, 48), view(104, 64),
                        view(168, 8), view(176, 32), view(208, 24)],
        "accessors": [positions, acc(1, 5123, 3, "SCALAR"), acc(2, 5121, 3, "VEC4"),
                      acc(3, 5126, 3, "VEC4"), acc(4, 5126, 1, "MAT4"),
                      {"bufferView": 5, "componentType": 5126, "count": 2, "type": "SCALAR",
                       "min": [0.0], "max": [1.0]},
                      acc(6, 5126, 2, "VEC4"), acc(7, 5126, 3, "VEC2")]
    });
    (bin, json.to_string())
}

fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
    let mut json = json.as_bytes().to_vec();
    while json.len() % 4 != 0 {
        json.push(b' ');
    }
    let mut bin = bin.to_vec();
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = b"glTF".to_vec();
    for x in [2u32, total as u32, json.len() as u32, 0x4E4F_534A] {
        out.extend(x.to_le_bytes());
    }
    out.extend(&json);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(0x004E_4942u32.to_le_bytes());
    out.extend(&bin);
    out
}

fn gltf_seeds() {
    let (bin, json) = gltf_parts(None);
    let p = seed("gltf", "skinned.glb", &glb(&json, &bin));
    let a = smalpets_views::load_asset(&p, &Default::default()).unwrap();
    assert_eq!(a.stats.animations.len(), 1);
    let posed = smalpets_views::ImportOptions {
        frame: Some(15),
        animation: None,
    };
    smalpets_views::load_asset(&p, &posed).unwrap();
    let uri = format!("data:application/octet-stream;base64,{}", base64(&bin));
    let (_, json) = gltf_parts(Some(&uri));
    let p = seed("gltf", "skinned.gltf", json.as_bytes());
    smalpets_views::load_asset(&p, &Default::default()).unwrap();
}

fn npz_array<T: npyz::Serialize + npyz::AutoSerialize + Copy>(
    npz: &mut npyz::npz::NpzWriter<std::io::BufWriter<std::fs::File>>,
    name: &str,
    shape: &[u64],
    values: &[T],
) {
    let mut w = npz
        .array::<T>(name, Default::default())
        .unwrap()
        .default_dtype()
        .shape(shape)
        .begin_nd()
        .unwrap();
    w.extend(values.iter().copied()).unwrap();
    w.finish().unwrap();
}

fn npz_seeds() {
    std::fs::create_dir_all("seeds/npz").unwrap();
    let p = Path::new("seeds/npz/template.npz");
    {
        let mut z = npyz::npz::NpzWriter::create(p).unwrap();
        let v = [0.0f64, 0., 0., 1., 0., 0., 0., 1., 0., 0., 0., 1.];
        npz_array(&mut z, "v_template", &[4, 3], &v);
        npz_array(
            &mut z,
            "f",
            &[4, 3],
            &[0i64, 1, 2, 0, 1, 3, 0, 2, 3, 1, 2, 3],
        );
        npz_array(&mut z, "face_part", &[4], &[0i32, 0, 1, 1]);
        npz_array(&mut z, "parents", &[2], &[-1i32, 0]);
        let shapes: Vec<f32> = v.iter().chain(&v).map(|&x| 1.1 * x as f32).collect();
        npz_array(&mut z, "family_mean_vertices", &[2, 4, 3], &shapes);
        npz_array(&mut z, "mean_pose", &[6], &[0.0f64; 6]);
        let pic: Vec<f32> = (0..36)
            .map(|i| if i % 7 == 0 { 1.0 } else { 0.0 })
            .collect();
        npz_array(&mut z, "pic", &[6, 6], &pic);
    }
    let files = smalpets_smal::builder::inputs::BuildFiles {
        template: p.to_path_buf(),
        parts: Some(p.to_path_buf()),
        parents: p.to_path_buf(),
        joint_names: None,
        shapes: vec![p.to_path_buf()],
        name: "seed".into(),
    };
    smalpets_smal::builder::inputs::read_build_input(&files).unwrap();
    smalpets_smal::priors::read_pose_prior(p).unwrap();
    let k = Path::new("seeds/npz/kintree.npz");
    {
        let mut z = npyz::npz::NpzWriter::create(k).unwrap();
        npz_array(
            &mut z,
            "kintree_table",
            &[2, 3],
            &[4294967295u32, 0, 1, 0, 1, 2],
        );
    }
    assert!(std::fs::metadata(p).unwrap().len() <= 8192);
}

fn model_seeds() {
    let mut model = synthetic_model(SyntheticSpec {
        verts: 12,
        betas: 2,
        influences: 2,
        posedirs: false,
        seed: 1,
    });
    // Without the 105 × 105 pose prior (44 kB) the seed stays tiny.
    model.pose_prior = None;
    let path = Path::new("seeds/body_model/synthetic.safetensors");
    let bytes = smalpets_smal::format::model_to_bytes(&model, path).unwrap();
    seed("body_model", "synthetic.safetensors", &bytes);
    smalpets_smal::format::model_from_bytes(&bytes, path).unwrap();

    let verts = model.v_template.clone();
    let g = gaussians();
    let skinning = smalpets_rig::skinning::FaceSkinning::bake(&verts, &model.faces, &g, 2);
    let avatar = smalpets_rig::avatar::Avatar {
        model: smalpets_rig::avatar::ModelId::of(&model),
        params: smalpets_smal::BodyParams::zeros(&model),
        rest_verts: verts,
        faces: model.faces.clone(),
        gaussians: g,
        skinning,
        provenance: r#"{"seed":"fuzz"}"#.into(),
    };
    std::fs::create_dir_all("seeds/avatar").unwrap();
    let p = Path::new("seeds/avatar/tiny.safetensors");
    avatar.save(p).unwrap();
    assert_eq!(smalpets_rig::avatar::Avatar::load(p).unwrap(), avatar);
}

fn transforms_seeds() {
    let dir = std::env::temp_dir().join(format!("smalpets-seeds-ds-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let obj = dir.join("a.obj");
    std::fs::write(
        &obj,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\nf 2 3 4\n",
    )
    .unwrap();
    let asset = smalpets_views::load_asset(&obj, &Default::default()).unwrap();
    let spec = smalpets_views::DatasetSpec {
        views: smalpets_views::ViewSphere {
            count: 1,
            radius: 3.0,
            fov_y_deg: 40.0,
            size: 4,
            elevation_deg: (-90.0, 90.0),
        },
        holdout: 0,
        render: Default::default(),
        normalized_from_asset: glam::Mat4::IDENTITY,
        notes: Default::default(),
    };
    let ds = dir.join("ds");
    smalpets_views::write_dataset(&asset, &spec, &ds, &|| ()).unwrap();
    smalpets_views::read_dataset(&ds).unwrap();
    let mut input = std::fs::read(ds.join("transforms.json")).unwrap();
    input.extend_from_slice(SPLIT);
    input.extend(std::fs::read(ds.join("images/r_0000.png")).unwrap());
    seed("transforms", "one_view.json", &input);
    std::fs::remove_dir_all(&dir).unwrap();
}

fn rig_seeds() {
    let pose_json = r#"{"LLeg1": [0, -40, 0], "tail": {"euler": [10, 0, 5]}, "Head": {"axis_angle": [0, 0, 15]}}"#;
    let pose_toml = "LLeg1 = [0, -40, 0]\ntail = { euler = [10, 0, 5] }\n";
    for (name, text) in [("pose.json", pose_json), ("pose.toml", pose_toml)] {
        let p = seed("pose", name, text.as_bytes());
        smalpets_rig::pose::PoseSpec::read(&p).unwrap();
    }
    for (name, text) in smalpets_rig::motion::LIBRARY {
        if text.len() <= 4096 {
            let p = seed("motion", &format!("{name}.toml"), text.as_bytes());
            smalpets_rig::motion::Motion::from_toml(name, text, &p).unwrap();
        }
    }
    let pose: Vec<f32> = (0..105).map(|i| if i == 21 { 0.5 } else { 0.0 }).collect();
    let seq = serde_json::json!({"fps": 10, "loop": true, "frames": [
        {"pose": pose, "transl": [0.0, 0.0, 0.0]}, {"pose": vec![0.0; 105], "transl": [0.1, 0.0, 0.0]}
    ]});
    let p = seed("motion", "sequence.json", seq.to_string().as_bytes());
    smalpets_rig::sequence::PoseSequence::read(&p).unwrap();
}

fn main() {
    rig_seeds();
    image_seeds();
    splat_seeds();
    ply_seeds();
    obj_seeds();
    gltf_seeds();
    npz_seeds();
    model_seeds();
    transforms_seeds();
    // The pickle seeds (made by make_pickles.py) must load too.
    smalpets_smal::pickle::load_smal_pickle(Path::new("seeds/pickle/model_p2.pkl")).unwrap();
    smalpets_smal::pickle::load_smal_pickle(Path::new("seeds/pickle/model_p4.pkl")).unwrap();
    smalpets_smal::pickle::load_smal_families(Path::new("seeds/pickle/families_p2.pkl")).unwrap();
    smalpets_smal::pickle::load_smal_pose_prior(Path::new("seeds/pickle/pose_prior_p2.pkl"))
        .unwrap();
    println!("seeds written under seeds/");
}
