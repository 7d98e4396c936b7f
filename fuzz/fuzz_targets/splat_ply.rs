//! 3DGS PLY (`smalpets_splat::read_ply_bytes`: the fast raw-row path and the general one)
//! and antimatter15 `.splat` files.
#![no_main]

use std::path::Path;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let path = Path::new("fuzz.ply");
    if let Ok(g) = smalpets_splat::read_ply_bytes(data, path) {
        assert_eq!(g.means.len(), 3 * g.len());
        assert_eq!(g.sh.len(), 3 * g.coeffs() * g.len());
    }
    let _ = smalpets_splat::read_splat_bytes(data, Path::new("fuzz.splat"));
});
