//! Image decoding as smalpets does it for views, textures and photos: `image`'s format
//! guess and decoder (PNG, JPEG, GIF) under its default memory limits, then RGBA8.
#![no_main]

use std::io::Cursor;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let Ok(reader) = image::ImageReader::new(Cursor::new(data)).with_guessed_format() else {
        return;
    };
    if let Ok(img) = reader.decode() {
        let rgba = img.to_rgba8();
        assert_eq!(
            rgba.len() as u64,
            4 * u64::from(rgba.width()) * u64::from(rgba.height())
        );
    }
});
