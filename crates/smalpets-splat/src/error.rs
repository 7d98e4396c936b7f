//! The crate's one error type. Splat and mesh files come from users and from other
//! tools, so every failure to read one is a sentence naming the file first and then
//! the problem (`PATH: what failed`), instead of a panic or a bare I/O error; an I/O
//! cause is the error's source, which the CLI prints once after a colon.

use std::path::PathBuf;

use smalpets_core::atomic::WriteError;

/// Why a PLY or `.splat` file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum SplatError {
    #[error("{}: cannot read the file", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    #[error(transparent)]
    Write(#[from] WriteError),

    #[error("{}: not a PLY file (it does not begin with the line `ply`)", path.display())]
    NotPly { path: PathBuf },

    #[error("{}: the PLY header is invalid at line {line}: {reason}", path.display())]
    BadHeader {
        path: PathBuf,
        line: usize,
        reason: String,
    },

    #[error("{}: the PLY format `{format}` is not supported (smalpets reads ascii, binary_little_endian and binary_big_endian)", path.display())]
    UnsupportedFormat { path: PathBuf, format: String },

    #[error("{}: the PLY header declares {count} `{element}` elements, more than the {available} bytes of data left for them can hold (the file is truncated or the count is wrong)", path.display())]
    CountTooLarge {
        path: PathBuf,
        element: String,
        count: usize,
        available: usize,
    },

    #[error("{}: the PLY data ends inside `{element}` element {index} of {count} (the file is truncated)", path.display())]
    Truncated {
        path: PathBuf,
        element: String,
        index: usize,
        count: usize,
    },

    #[error("{}: the ASCII PLY value `{token}` of property `{property}` in `{element}` element {index} is not a valid {ty}", path.display())]
    BadValue {
        path: PathBuf,
        element: String,
        index: usize,
        property: String,
        token: String,
        ty: &'static str,
    },

    #[error("{}: the list property `{property}` in `{element}` element {index} has the invalid length {len}", path.display())]
    BadListLength {
        path: PathBuf,
        element: String,
        index: usize,
        property: String,
        len: f64,
    },

    #[error("{}: the PLY has no `{element}` element", path.display())]
    MissingElement { path: PathBuf, element: String },

    #[error("{}: the `{element}` element lacks the properties {names} that a 3DGS PLY needs", path.display())]
    MissingProperties {
        path: PathBuf,
        element: String,
        names: String,
    },

    #[error("{}: the property `{property}` of the `{element}` element is a list, where a number is expected", path.display())]
    NotScalar {
        path: PathBuf,
        element: String,
        property: String,
    },

    #[error("{}: the f_rest_* properties ({found}) are not f_rest_0 .. f_rest_{{n-1}} with n = 0, 9, 24 or 45 (SH degree 0 to 3)", path.display())]
    ShRest { path: PathBuf, found: String },

    #[error("{}: the value of `{property}` for Gaussian {index} is {value}, not a finite number", path.display())]
    NonFinite {
        path: PathBuf,
        property: String,
        index: usize,
        value: f32,
    },

    #[error("{}: a .splat file holds 32 bytes per splat, but this one has {len} bytes", path.display())]
    SplatLength { path: PathBuf, len: usize },
}
