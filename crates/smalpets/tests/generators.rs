//! `fit --image --generator`: a stand-in for a user's image-to-3D model (a command that
//! writes a GLB) is run with the photo, and the fit goes on with the asset it wrote.

mod fit_fixture;

use fit_fixture::{FIT, Fixture};

#[test]
fn an_image_to_3d_generator_feeds_its_asset_to_the_fit() {
    let f = Fixture::new();
    let dog = f.path("dog.glb");
    std::fs::write(f.path("photo.png"), b"not read by the stand-in").unwrap();
    // The stand-in "generates" the built-in dog.
    let config = format!(
        "image_to_3d = [\"cp\", {:?}, \"{{output}}\"]\n",
        dog.display().to_string()
    );
    std::fs::write(f.path("gen.toml"), config).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_smalpets"))
        .args([
            "fit",
            "--image",
            "photo.png",
            "--generator",
            "image_to_3d",
            "--config",
            "gen.toml",
            "--quiet",
            "-o",
            "avatar",
        ])
        .args(FIT)
        .current_dir(f.path(""))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let avatar = f.path("avatar");
    assert!(avatar.join("avatar.safetensors").is_file());
    // The generated asset is kept with the avatar, byte for byte what the generator wrote.
    assert_eq!(
        std::fs::read(avatar.join("generated.glb")).unwrap(),
        std::fs::read(&dog).unwrap()
    );
    let report = f.report("avatar");
    assert!(
        report["input"].as_str().unwrap().ends_with("photo.png"),
        "{}",
        report["input"]
    );
    assert!(report["registration"]["iou"].as_f64().unwrap() > 0.5);
}
