//! The generic PLY reader (`smalpets_splat::ply::Ply::parse`, every format and type),
//! then the mesh / splat PLY importer of `smalpets_views::load_asset` on the same bytes.
#![no_main]

use std::path::Path;

use smalpets_splat::ply::Ply;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok(ply) = Ply::parse(data, Path::new("fuzz.ply")) {
        for e in &ply.header.elements {
            let d = ply.element(&e.name).expect("a parsed element is present");
            assert_eq!(d.len(), e.count);
        }
    }
    let path = smalpets_fuzz::scratch_file("asset.ply", data);
    let _ = smalpets_views::load_asset(&path, &Default::default());
});
