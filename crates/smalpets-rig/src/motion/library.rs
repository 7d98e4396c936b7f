//! The shipped motion library: TOML files under `crates/smalpets-rig/motions/`,
//! embedded at build time so the program carries them.

use std::path::Path;

use super::Motion;

/// Every library motion: name and file text, in listing order.
pub const LIBRARY: &[(&str, &str)] = &[
    ("walk", include_str!("../../motions/walk.toml")),
    ("trot", include_str!("../../motions/trot.toml")),
    ("gallop", include_str!("../../motions/gallop.toml")),
    ("gart_walk", include_str!("../../motions/gart_walk.toml")),
    ("sit", include_str!("../../motions/sit.toml")),
    ("lie_down", include_str!("../../motions/lie_down.toml")),
    ("give_paw", include_str!("../../motions/give_paw.toml")),
    ("wag_tail", include_str!("../../motions/wag_tail.toml")),
    ("head_tilt", include_str!("../../motions/head_tilt.toml")),
    ("jump", include_str!("../../motions/jump.toml")),
    ("play_bow", include_str!("../../motions/play_bow.toml")),
    ("dig", include_str!("../../motions/dig.toml")),
    ("shake_off", include_str!("../../motions/shake_off.toml")),
    ("stretch", include_str!("../../motions/stretch.toml")),
    ("roll_over", include_str!("../../motions/roll_over.toml")),
];

/// The library, parsed. The files are part of the program, so a bad one is a bug
/// (and the tests parse every one).
pub fn library() -> Vec<Motion> {
    LIBRARY
        .iter()
        .map(|(name, text)| {
            let path = format!("motions/{name}.toml");
            Motion::from_toml(name, text, Path::new(&path))
                .unwrap_or_else(|e| panic!("shipped motion {name} is broken: {e}"))
        })
        .collect()
}

/// The library motion called `name` (case-insensitive, `-` as `_`).
pub fn named(name: &str) -> Option<Motion> {
    let key = name.trim().to_ascii_lowercase().replace('-', "_");
    library().into_iter().find(|m| m.name() == key)
}
