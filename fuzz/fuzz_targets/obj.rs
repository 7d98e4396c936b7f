//! OBJ + MTL through `smalpets_views::load_asset`: the input is the OBJ, optionally
//! followed by the split marker and the MTL it may name as `mtllib m.mtl` (whose
//! `map_Kd t.png` is a fixed tiny texture).
#![no_main]

use smalpets_fuzz::{SPLIT, scratch_file, split2};

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    static TEXTURE: std::sync::Once = std::sync::Once::new();
    TEXTURE.call_once(|| {
        scratch_file("t.png", include_bytes!("../seeds/image/tiny.png"));
    });
    let (obj, mtl) = split2(data, SPLIT);
    scratch_file("m.mtl", mtl);
    let path = scratch_file("asset.obj", obj);
    let _ = smalpets_views::load_asset(&path, &Default::default());
});
