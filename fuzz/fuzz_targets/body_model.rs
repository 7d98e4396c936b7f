//! Our body-model file (`smalpets_smal::format::model_from_bytes`, safetensors + validation).
#![no_main]

use std::path::Path;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok(m) = smalpets_smal::format::model_from_bytes(data, Path::new("fuzz.safetensors")) {
        m.validate(Path::new("fuzz.safetensors"))
            .expect("a loaded model is valid");
    }
});
