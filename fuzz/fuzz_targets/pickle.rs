//! Python pickles: the data-only VM, the SMAL model mapping (`smal_pickle_from_bytes`, which
//! also validates) and the shape-family / pose-prior pickles that come with the model.
#![no_main]

use std::path::Path;

use smalpets_smal::pickle;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = pickle::smal_pickle_from_bytes(data, Path::new("fuzz.pkl"));
    let path = smalpets_fuzz::scratch_file("prior.pkl", data);
    let _ = pickle::load_smal_families(&path);
    let _ = pickle::load_smal_pose_prior(&path);
});
