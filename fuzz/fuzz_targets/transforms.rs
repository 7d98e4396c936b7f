//! Dataset folders (`smalpets_views::read_dataset`): the input is `transforms.json`,
//! optionally followed by the split marker and the bytes of `images/r_0000.png`, which
//! its frames may name.
#![no_main]

use smalpets_fuzz::{SPLIT, scratch_file, split2};

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let (json, image) = split2(data, SPLIT);
    scratch_file("dataset/images/r_0000.png", image);
    let tj = scratch_file("dataset/transforms.json", json);
    let _ = smalpets_views::read_dataset(tj.parent().expect("in the dataset folder"));
});
