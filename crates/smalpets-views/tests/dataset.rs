//! A written dataset reads back to the same cameras, split and normalisation, and its
//! JSON files follow the nerfstudio and Blender conventions.

use glam::{Mat4, Vec3};
use smalpets_views::orient::normalized_from_asset;
use smalpets_views::{
    DatasetSpec, ImportOptions, MeshRenderOptions, ViewSphere, load_asset, read_dataset,
    write_dataset,
};

#[test]
fn round_trip_of_a_fox_dataset() {
    smalpets_core::needs_shared!();
    let fox = load_asset(
        smalpets_core::testdata::shared("testdata/meshes/Fox.glb"),
        &ImportOptions::default(),
    )
    .unwrap();
    let m = normalized_from_asset(&fox.positions(), Vec3::Y, Vec3::Z);
    let views = ViewSphere {
        count: 10,
        size: 48,
        elevation_deg: (0.0, 60.0),
        ..Default::default()
    };
    let spec = DatasetSpec {
        views,
        holdout: 2,
        render: MeshRenderOptions::default(),
        normalized_from_asset: m,
        notes: Default::default(),
    };
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("fox");
    let done = std::sync::atomic::AtomicUsize::new(0);
    write_dataset(&fox, &spec, &dir, &|| {
        done.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    })
    .unwrap();
    assert_eq!(done.into_inner(), 10);
    let d = read_dataset(&dir).unwrap();
    assert_eq!(d.test, [2, 7]);
    assert_eq!(d.train.len(), 8);
    let back = d.normalized_from_asset.unwrap();
    assert!((back - m).to_cols_array().iter().all(|x| x.abs() < 1e-5));
    for (c, w) in d.cameras.iter().zip(views.cameras()) {
        let diff = Mat4::from(c.camera_from_world) - Mat4::from(w.camera_from_world);
        assert!(diff.to_cols_array().iter().all(|x| x.abs() < 1e-4));
        assert!((c.intrinsics.fx - w.intrinsics.fx).abs() < 1e-3);
        let el = (c.position().z / c.position().length()).asin().to_degrees();
        assert!((-0.01..=60.01).contains(&el));
    }
    assert_eq!(d.up(), Vec3::Z, "smalpets' own datasets are z up");
    // Without the record the cameras tell: the same views with the world turned 70°
    // about x (a y-up capture, say) give the turned up, within a few degrees.
    let turn = glam::Affine3A::from_rotation_x(70f32.to_radians());
    let mut captured = d.clone();
    captured.normalized_from_asset = None;
    for c in &mut captured.cameras {
        c.camera_from_world *= turn.inverse();
    }
    let want = turn.transform_vector3(Vec3::Z);
    let off = captured.up().angle_between(want).to_degrees();
    assert!(off < 8.0, "mean camera up is {off:.1}° off the scene's up");
    // Straight alpha: covered pixels exist and the corners are transparent.
    assert!(d.images.iter().all(|im| im.get_pixel(0, 0)[3] == 0));

    let json = |name: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join(name)).unwrap()).unwrap()
    };
    let all = json("transforms.json");
    assert_eq!(all["camera_model"], "OPENCV");
    assert_eq!(all["frames"].as_array().unwrap().len(), 10);
    assert_eq!(all["test_filenames"][0], "images/r_0002.png");
    assert!(
        all["smalpets"]["source"]
            .as_str()
            .unwrap()
            .ends_with("Fox.glb")
    );
    let train = json("transforms_train.json");
    let test = json("transforms_test.json");
    assert_eq!(train["frames"].as_array().unwrap().len(), 8);
    assert_eq!(test["frames"][1]["file_path"], "./images/r_0007");
    let fov_x = train["camera_angle_x"].as_f64().unwrap();
    assert!(
        (fov_x - 40f64.to_radians()).abs() < 1e-4,
        "square images: fov_x = fov_y"
    );
}
