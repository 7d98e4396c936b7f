//! The avatar file (`smalpets_rig::avatar::Avatar::load`).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let path = smalpets_fuzz::scratch_file("avatar.safetensors", data);
    let _ = smalpets_rig::avatar::Avatar::load(&path);
});
