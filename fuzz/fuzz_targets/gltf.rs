//! glTF 2.0 through `smalpets_views::load_asset`: a binary `.glb` when the input starts
//! with the GLB magic, else a JSON `.gltf` (buffers and images as data URIs); every
//! animation frame the input names is sampled too.
#![no_main]

use smalpets_views::ImportOptions;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let name = if data.starts_with(b"glTF") {
        "asset.glb"
    } else {
        "asset.gltf"
    };
    let path = smalpets_fuzz::scratch_file(name, data);
    let rest = smalpets_views::load_asset(&path, &ImportOptions::default());
    if rest.is_ok_and(|a| !a.stats.animations.is_empty()) {
        let posed = ImportOptions {
            frame: Some(data.len() as u32 % 64),
            animation: None,
        };
        let _ = smalpets_views::load_asset(&path, &posed);
    }
});
