//! Every shared test asset imports with its known counts, gets the right up axis, and
//! renders into a small dataset in which every view sees the animal at a sensible size.
//! Sizes are tiny (12 views at 64²) so the whole file runs in seconds.

use std::path::PathBuf;

use smalpets_core::testdata::shared;
use smalpets_views::dataset::mask_extent;
use smalpets_views::orient::{SignedAxis, guess_orientation, normalized_from_asset};
use smalpets_views::{
    AssetContent, AssetFormat, DatasetSpec, ImportOptions, MeshRenderOptions, ViewSphere,
    load_asset, read_dataset, write_dataset,
};

struct Expect {
    file: &'static str,
    format: AssetFormat,
    /// Triangles (meshes) or Gaussians (splats).
    count: usize,
    textures: usize,
    vertex_colours: bool,
    skins: usize,
    /// The true up axis (checked by looking at the contact sheets).
    up: &'static str,
    /// Whether the geometric guess finds it (see orient.rs for the known miss).
    guessed: bool,
}

const ASSETS: &[Expect] = &[
    Expect {
        file: "meshes/Fox.glb",
        format: AssetFormat::Gltf,
        count: 576,
        textures: 1,
        vertex_colours: false,
        skins: 1,
        up: "+y",
        guessed: true,
    },
    Expect {
        file: "meshes/Quaternius_ShibaInu.glb",
        format: AssetFormat::Gltf,
        count: 1950,
        textures: 0,
        vertex_colours: false,
        skins: 1,
        up: "+y",
        guessed: true,
    },
    Expect {
        file: "meshes/Quaternius_Wolf.glb",
        format: AssetFormat::Gltf,
        count: 1962,
        textures: 0,
        vertex_colours: false,
        skins: 1,
        up: "+y",
        guessed: true,
    },
    Expect {
        file: "meshes/threejs_Horse.glb",
        format: AssetFormat::Gltf,
        count: 984,
        textures: 0,
        vertex_colours: true,
        skins: 0,
        up: "+y",
        guessed: true,
    },
    Expect {
        file: "generated/spar3d_dog_husky_sitting_fromphoto.glb",
        format: AssetFormat::Gltf,
        count: 24696,
        textures: 1,
        vertex_colours: false,
        skins: 0,
        up: "+z",
        guessed: true,
    },
    Expect {
        file: "generated/spar3d_cat_tabby_walking_fluxgen.glb",
        format: AssetFormat::Gltf,
        count: 32028,
        textures: 1,
        vertex_colours: false,
        skins: 0,
        up: "+y",
        guessed: true,
    },
    Expect {
        file: "generated/spar3d_horse_walking.glb",
        format: AssetFormat::Gltf,
        count: 14368,
        textures: 1,
        vertex_colours: false,
        skins: 0,
        up: "+z",
        guessed: true,
    },
    Expect {
        file: "generated/instantmesh_bluecat_cartoon_vertexcolor.obj",
        format: AssetFormat::Obj,
        count: 59944,
        textures: 0,
        vertex_colours: true,
        skins: 0,
        up: "-z",
        guessed: false,
    },
    Expect {
        file: "generated/dreamgaussian_catstatue_3dgs.ply",
        format: AssetFormat::PlySplat,
        count: 46493,
        textures: 0,
        vertex_colours: false,
        skins: 0,
        up: "+y",
        guessed: true,
    },
];

fn path(rel: &str) -> PathBuf {
    shared(&format!("testdata/{rel}"))
}

#[test]
fn every_asset_imports_with_its_counts_and_up_axis() {
    smalpets_core::needs_shared!();
    for e in ASSETS {
        let a = load_asset(path(e.file), &ImportOptions::default()).unwrap();
        let s = &a.stats;
        assert_eq!(s.format, e.format, "{}", e.file);
        match &a.content {
            AssetContent::Mesh(m) => {
                assert_eq!(m.triangle_count(), e.count, "{}", e.file);
                assert_eq!(s.triangles, e.count, "{}", e.file);
            }
            AssetContent::Splat(g) => assert_eq!(g.len(), e.count, "{}", e.file),
        }
        assert_eq!(s.textures.len(), e.textures, "{}", e.file);
        assert_eq!(
            s.vertex_colored_primitives > 0,
            e.vertex_colours,
            "{}",
            e.file
        );
        assert_eq!(s.skins.len(), e.skins, "{}", e.file);
        let g = guess_orientation(&a);
        let truth: SignedAxis = e.up.parse().unwrap();
        assert_eq!(g.up == truth, e.guessed, "{}: guessed up {}", e.file, g.up);
        assert!(
            g.forward.dot(truth.vector()).abs() < 1e-4,
            "forward is horizontal"
        );
    }
}

#[test]
fn known_details_of_the_game_meshes() {
    smalpets_core::needs_shared!();
    let fox = load_asset(path("meshes/Fox.glb"), &ImportOptions::default()).unwrap();
    assert_eq!(fox.stats.skins[0].joints, 24);
    let names: Vec<&str> = fox
        .stats
        .animations
        .iter()
        .map(|a| a.name.as_str())
        .collect();
    assert_eq!(names, ["Survey", "Walk", "Run"]);
    assert!(fox.stats.animations.iter().all(|a| a.duration_secs > 0.5));
    assert_eq!(fox.stats.textures, [(1024, 1024)]);
    let shiba = load_asset(
        path("meshes/Quaternius_ShibaInu.glb"),
        &ImportOptions::default(),
    )
    .unwrap();
    assert_eq!(shiba.stats.materials, 6);
    assert_eq!(shiba.stats.animations.len(), 12);
    let horse = load_asset(
        path("generated/spar3d_horse_walking.glb"),
        &ImportOptions::default(),
    )
    .unwrap();
    assert!(
        horse.stats.nodes > 100,
        "the SPAR3D export keeps its empty helper nodes"
    );
}

#[test]
fn the_black_factor_horse_shows_its_vertex_colours() {
    smalpets_core::needs_shared!();
    let a = load_asset(path("meshes/threejs_Horse.glb"), &ImportOptions::default()).unwrap();
    let AssetContent::Mesh(m) = &a.content else {
        panic!("a mesh")
    };
    let vs = ViewSphere {
        size: 64,
        radius: 3.0,
        ..Default::default()
    };
    let norm = normalized_from_asset(&a.positions(), glam::Vec3::Y, glam::Vec3::Z);
    let mut m = m.clone();
    m.transform(norm);
    let img = smalpets_views::render_mesh(&m, &vs.ring(1, 0.0)[0], &MeshRenderOptions::default());
    let covered: Vec<_> = img.pixels().filter(|p| p[3] == 255).collect();
    assert!(!covered.is_empty());
    let mean_red = covered.iter().map(|p| p[0] as f32).sum::<f32>() / covered.len() as f32;
    assert!(
        mean_red > 100.0,
        "the horse is brown, not black: mean red {mean_red}"
    );
}

#[test]
fn an_animation_frame_moves_the_skinned_fox() {
    smalpets_core::needs_shared!();
    let rest = load_asset(path("meshes/Fox.glb"), &ImportOptions::default()).unwrap();
    let opts = ImportOptions {
        frame: Some(10),
        animation: Some("Run".into()),
    };
    let posed = load_asset(path("meshes/Fox.glb"), &opts).unwrap();
    let (a, b) = (rest.positions(), posed.positions());
    let moved = a
        .iter()
        .zip(&b)
        .filter(|(p, q)| (**p - **q).length() > 1.0)
        .count();
    assert!(
        moved > a.len() / 10,
        "only {moved} of {} vertices moved",
        a.len()
    );
    // The pose is a deformation, not a blow-up: the bounding boxes stay comparable.
    let size = |v: &[glam::Vec3]| {
        let (lo, hi) = v
            .iter()
            .fold((glam::Vec3::MAX, glam::Vec3::MIN), |(l, h), p| {
                (l.min(*p), h.max(*p))
            });
        (hi - lo).length()
    };
    assert!((size(&b) / size(&a) - 1.0).abs() < 0.3);
    let missing = ImportOptions {
        frame: Some(1),
        animation: Some("Fly".into()),
    };
    let err = load_asset(path("meshes/Fox.glb"), &missing)
        .unwrap_err()
        .to_string();
    assert!(err.contains("Fly") && err.contains("Fox.glb"), "{err}");
}

#[test]
fn every_view_of_every_asset_sees_the_animal() {
    smalpets_core::needs_shared!();
    let tmp = tempfile::tempdir().unwrap();
    for (k, e) in ASSETS.iter().enumerate() {
        let a = load_asset(path(e.file), &ImportOptions::default()).unwrap();
        let g = guess_orientation(&a);
        let up: SignedAxis = e.up.parse().unwrap();
        let forward = if g.up == up {
            g.forward
        } else {
            SignedAxis::new((up.axis + 1) % 3, true).vector()
        };
        let spec = DatasetSpec {
            // Radius 3 rather than the default 2: at 2 with a 40° FoV the unit sphere
            // overfills the frame (sin 30° > tan 20°), so long animals touch both borders.
            views: ViewSphere {
                count: 12,
                size: 64,
                radius: 3.0,
                ..Default::default()
            },
            holdout: 2,
            render: MeshRenderOptions::default(),
            normalized_from_asset: normalized_from_asset(&a.positions(), up.vector(), forward),
            notes: Default::default(),
        };
        let dir = tmp.path().join(format!("d{k}"));
        write_dataset(&a, &spec, &dir, &|| {}).unwrap();
        let d = read_dataset(&dir).unwrap();
        assert_eq!(d.images.len(), 12);
        assert_eq!(d.test, [3, 9]);
        for (i, img) in d.images.iter().enumerate() {
            let (w, h) = mask_extent(img).unwrap_or_else(|| panic!("{} view {i} is empty", e.file));
            let fits = |x: f32| (0.2..=0.95).contains(&x);
            assert!(
                fits(w) || fits(h),
                "{} view {i}: mask bbox {w:.2} x {h:.2} of the frame",
                e.file
            );
        }
    }
}
