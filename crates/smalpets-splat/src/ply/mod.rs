//! A general PLY reader: any format (ASCII, binary little- or big-endian), any
//! elements, scalar and list properties of every PLY type, decoded into one column per
//! property. Both the 3DGS splat reader and the mesh importers (assets, mesh sequences)
//! build on it, so there is one place that knows the format and guards against lying
//! headers.
//!
//! Our own rather than a crate's (`ply-rs`, `serde-ply`) because PLY files reach us
//! from users and from other tools, and their headers state counts the data may not
//! hold: the body is checked against the bytes actually left before anything is
//! allocated ([`SplatError::CountTooLarge`], [`SplatError::Truncated`]), every error
//! names the file and the element, and the reader runs under the `ply` and `splat_ply`
//! fuzz targets (`fuzz/`). Decoding into one column per property also lets the 3DGS
//! reader copy whole columns instead of walking a map per vertex.
//!
//! ```
//! use smalpets_splat::ply::Ply;
//! let text = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty uchar red\n\
//!             element face 1\nproperty list uchar int vertex_indices\nend_header\n\
//!             0.5 255\n-1 0\n3 0 1 1\n";
//! let ply = Ply::parse(text.as_bytes(), "mesh.ply".as_ref()).unwrap();
//! let v = ply.element("vertex").unwrap();
//! assert_eq!(v.f32("x").unwrap().as_ref(), [0.5, -1.0]);
//! assert_eq!(v.scalar("red").unwrap().to_unit_f32(), [1.0, 0.0]);
//! let faces = ply.element("face").unwrap().list("vertex_indices").unwrap();
//! assert_eq!(faces.values_u32().unwrap()[faces.row(0)], [0, 1, 1]);
//! ```

mod body;
mod column;
mod header;

use std::borrow::Cow;
use std::path::Path;

pub use column::{Column, ListColumn, ScalarColumn};
pub use header::{ElementDef, Format, Header, PropertyDef, PropertyKind, ScalarType};

use crate::SplatError;

/// A decoded PLY file: its header and one [`ElementData`] per element, in file order.
#[derive(Debug, Clone, PartialEq)]
pub struct Ply {
    pub header: Header,
    pub elements: Vec<ElementData>,
}

impl Ply {
    /// Reads and decodes the PLY file at `path`.
    pub fn read(path: impl AsRef<Path>) -> Result<Self, SplatError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| SplatError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&bytes, path)
    }

    /// Decodes a PLY file held in memory; `path` only names it in errors.
    pub fn parse(bytes: &[u8], path: &Path) -> Result<Self, SplatError> {
        let header = Header::parse(bytes, path)?;
        let elements = body::decode(bytes, &header, path)?;
        Ok(Self { header, elements })
    }

    /// The first element called `name`.
    pub fn element(&self, name: &str) -> Option<&ElementData> {
        self.elements.iter().find(|e| e.name == name)
    }

    /// The triangle mesh of the `vertex` element's x, y, z and the `face` element's
    /// `vertex_indices` (or `vertex_index`) lists, polygons fan-triangulated; no faces
    /// when there is no `face` element. The error is the problem as a phrase, for the
    /// caller's error naming the file (the mesh importer's, a mesh sequence's).
    pub fn triangle_mesh(&self) -> Result<TriangleMesh, String> {
        let v = self.element("vertex").ok_or("it has no vertex element")?;
        let coord = |name: &str| {
            v.f32(name)
                .ok_or_else(|| format!("its vertices have no {name} property"))
        };
        let (x, y, z) = (coord("x")?, coord("y")?, coord("z")?);
        let positions = (0..v.len()).map(|i| [x[i], y[i], z[i]]).collect();
        let mut triangles = Vec::new();
        if let Some(f) = self.element("face") {
            let list = f
                .list("vertex_indices")
                .or_else(|| f.list("vertex_index"))
                .ok_or("its faces have no vertex_indices list")?;
            let idx = list
                .values_u32()
                .ok_or("a face index is negative or not an integer")?;
            for w in list.offsets.windows(2) {
                let face = &idx[w[0]..w[1]];
                for k in 1..face.len().saturating_sub(1) {
                    triangles.push([face[0], face[k], face[k + 1]]);
                }
            }
        }
        Ok(TriangleMesh {
            positions,
            triangles,
        })
    }
}

/// Vertex positions and triangles of a PLY mesh ([`Ply::triangle_mesh`]).
#[derive(Debug, Clone, PartialEq)]
pub struct TriangleMesh {
    pub positions: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

impl Header {
    /// The raw rows of binary element `element`, found without decoding the body, when
    /// it and every element before it hold scalars only (so rows have a fixed size);
    /// `Ok(None)` for ASCII files, list properties on the way, or no such element.
    /// For readers that copy straight into their own layout; checks only that the
    /// element's declared size fits the data, not what follows it.
    pub fn raw_rows<'a>(
        &'a self,
        bytes: &'a [u8],
        element: &str,
        path: &Path,
    ) -> Result<Option<RawRows<'a>>, SplatError> {
        body::raw_rows(bytes, self, element, path)
    }
}

/// An undecoded binary element of scalars: row `i` is
/// `bytes[i * row_size..(i + 1) * row_size]`, in `format`'s byte order.
#[derive(Debug, Clone, Copy)]
pub struct RawRows<'a> {
    pub element: &'a ElementDef,
    /// `element.count × row_size` bytes.
    pub bytes: &'a [u8],
    pub row_size: usize,
    pub format: Format,
}

impl RawRows<'_> {
    /// The byte offset within a row and the type of property `name`.
    pub fn property(&self, name: &str) -> Option<(usize, ScalarType)> {
        let mut offset = 0;
        for p in &self.element.properties {
            let PropertyKind::Scalar(t) = p.kind else {
                unreachable!("raw rows hold scalars only")
            };
            if p.name == name {
                return Some((offset, t));
            }
            offset += t.size();
        }
        None
    }
}

/// The rows of one element, as one column per property.
#[derive(Debug, Clone, PartialEq)]
pub struct ElementData {
    pub name: String,
    len: usize,
    names: Vec<String>,
    columns: Vec<Column>,
}

impl ElementData {
    /// Number of rows (the header's count).
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The properties in file order, with their values.
    pub fn columns(&self) -> impl Iterator<Item = (&str, &Column)> {
        self.names.iter().map(String::as_str).zip(&self.columns)
    }

    /// The column of property `name`.
    pub fn column(&self, name: &str) -> Option<&Column> {
        self.columns().find(|(n, _)| *n == name).map(|(_, c)| c)
    }

    pub fn has(&self, name: &str) -> bool {
        self.column(name).is_some()
    }

    /// The scalar property `name` (`None` if absent or a list).
    pub fn scalar(&self, name: &str) -> Option<&ScalarColumn> {
        match self.column(name)? {
            Column::Scalar(c) => Some(c),
            Column::List(_) => None,
        }
    }

    /// The list property `name` (`None` if absent or a scalar).
    pub fn list(&self, name: &str) -> Option<&ListColumn> {
        match self.column(name)? {
            Column::List(l) => Some(l),
            Column::Scalar(_) => None,
        }
    }

    /// The scalar property `name` as f32 (see [`ScalarColumn::to_f32`]).
    pub fn f32(&self, name: &str) -> Option<Cow<'_, [f32]>> {
        self.scalar(name).map(ScalarColumn::to_f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The same small mesh in every format: 3 vertices (float x, uchar red, double w)
    /// and 2 faces (uchar-counted int lists) with an extra int property.
    fn encode(format: Format) -> Vec<u8> {
        let name = match format {
            Format::Ascii => "ascii",
            Format::BinaryLittleEndian => "binary_little_endian",
            Format::BinaryBigEndian => "binary_big_endian",
        };
        let mut out = format!(
            "ply\nformat {name} 1.0\ncomment test\nelement vertex 3\nproperty float x\nproperty uchar red\n\
             property double w\nelement face 2\nproperty list uchar int vertex_indices\nproperty int flag\nend_header\n"
        )
        .into_bytes();
        let xs = [0.1f32, -2.5, 1e-30];
        let reds = [0u8, 128, 255];
        let ws = [1.0f64 / 3.0, -0.0, 7.0];
        let faces: [&[i32]; 2] = [&[0, 1, 2], &[2, 1, 0, 1]];
        let flags = [-7i32, 9];
        match format {
            Format::Ascii => {
                for i in 0..3 {
                    out.extend(format!("{} {} {}\n", xs[i], reds[i], ws[i]).bytes());
                }
                for (f, flag) in faces.iter().zip(flags) {
                    let idx: Vec<String> = f.iter().map(|i| i.to_string()).collect();
                    out.extend(format!("{} {} {flag}\n", f.len(), idx.join(" ")).bytes());
                }
            }
            _ => {
                let le = format == Format::BinaryLittleEndian;
                macro_rules! put {
                    ($x:expr) => {
                        if le {
                            out.extend($x.to_le_bytes())
                        } else {
                            out.extend($x.to_be_bytes())
                        }
                    };
                }
                for i in 0..3 {
                    put!(xs[i]);
                    put!(reds[i]);
                    put!(ws[i]);
                }
                for (f, flag) in faces.iter().zip(flags) {
                    put!(f.len() as u8);
                    for &i in *f {
                        put!(i);
                    }
                    put!(flag);
                }
            }
        }
        out
    }

    #[test]
    fn every_format_decodes_to_the_same_columns() {
        let mut decoded = Vec::new();
        for format in [
            Format::Ascii,
            Format::BinaryLittleEndian,
            Format::BinaryBigEndian,
        ] {
            let ply = Ply::parse(&encode(format), Path::new("m.ply")).unwrap();
            assert_eq!(ply.header.format, format);
            assert_eq!(ply.header.comments, ["test"]);
            let v = ply.element("vertex").unwrap();
            assert_eq!(v.len(), 3);
            assert_eq!(
                v.scalar("x"),
                Some(&ScalarColumn::F32(vec![0.1, -2.5, 1e-30]))
            );
            assert_eq!(v.scalar("red"), Some(&ScalarColumn::U8(vec![0, 128, 255])));
            assert_eq!(
                v.scalar("w"),
                Some(&ScalarColumn::F64(vec![1.0 / 3.0, -0.0, 7.0]))
            );
            assert!(v.list("x").is_none() && !v.has("nx"));
            let f = ply.element("face").unwrap();
            let l = f.list("vertex_indices").unwrap();
            assert_eq!(l.offsets, [0, 3, 7]);
            assert_eq!(l.values_u32().unwrap(), [0, 1, 2, 2, 1, 0, 1]);
            assert_eq!(f.scalar("flag"), Some(&ScalarColumn::I32(vec![-7, 9])));
            decoded.push(ply.elements);
        }
        assert_eq!(decoded[0], decoded[1]);
        assert_eq!(decoded[1], decoded[2]);
    }

    #[test]
    fn lying_counts_are_refused_before_allocating() {
        for (count, format) in [
            (
                "element vertex 18446744073709551615",
                "binary_little_endian",
            ),
            ("element vertex 4000000000000", "binary_little_endian"),
            ("element vertex 4000000000000", "ascii"),
        ] {
            for props in ["property float x\n", "property list uint float x\n"] {
                let text = format!("ply\nformat {format} 1.0\n{count}\n{props}end_header\n0 0 0 0");
                let e = Ply::parse(text.as_bytes(), Path::new("big.ply")).unwrap_err();
                assert!(matches!(e, SplatError::CountTooLarge { .. }), "{e}");
                assert!(e.to_string().contains("big.ply"));
            }
        }
        // A list whose length is beyond the data.
        let mut bytes = b"ply\nformat binary_little_endian 1.0\nelement f 1\nproperty list uint int i\nend_header\n".to_vec();
        bytes.extend(u32::MAX.to_le_bytes());
        let e = Ply::parse(&bytes, Path::new("l.ply")).unwrap_err();
        assert!(matches!(e, SplatError::Truncated { .. }), "{e}");
        // A negative list length.
        let text =
            "ply\nformat ascii 1.0\nelement f 1\nproperty list int int i\nend_header\n-3 1 2 3\n";
        let e = Ply::parse(text.as_bytes(), Path::new("n.ply")).unwrap_err();
        assert!(matches!(e, SplatError::BadListLength { .. }), "{e}");
    }

    #[test]
    fn elements_without_properties_cost_nothing() {
        let text = "ply\nformat binary_little_endian 1.0\nelement nothing 18446744073709551615\nend_header\n";
        let ply = Ply::parse(text.as_bytes(), Path::new("e.ply")).unwrap();
        assert_eq!(ply.elements[0].len(), usize::MAX);
    }

    #[test]
    fn bad_ascii_tokens_are_named() {
        let text = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty uchar r\nend_header\n1 2\n3 256\n";
        let e = Ply::parse(text.as_bytes(), Path::new("a.ply"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`256`")
                && e.contains("`r`")
                && e.contains("element 1")
                && e.contains("a.ply"),
            "{e}"
        );
        let text = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nend_header\n1   \n";
        let e = Ply::parse(text.as_bytes(), Path::new("a.ply")).unwrap_err();
        assert!(matches!(e, SplatError::Truncated { index: 1, .. }), "{e}");
    }

    /// Every prefix and many corruptions of valid files give an error or a value, never
    /// a panic.
    #[test]
    fn garbage_never_panics() {
        let mut rng = smalpets_core::rng::seeded(3);
        use smalpets_core::rng::Rng;
        for format in [
            Format::Ascii,
            Format::BinaryLittleEndian,
            Format::BinaryBigEndian,
        ] {
            let good = encode(format);
            for cut in 0..good.len() {
                let _ = Ply::parse(&good[..cut], Path::new("cut.ply"));
            }
            for _ in 0..2000 {
                let mut bad = good.clone();
                for _ in 0..rng.random_range(1..4) {
                    let i = rng.random_range(0..bad.len());
                    bad[i] = rng.random();
                }
                let _ = Ply::parse(&bad, Path::new("bad.ply"));
            }
        }
        for _ in 0..200 {
            let len = rng.random_range(0..300);
            let mut junk: Vec<u8> = (0..len).map(|_| rng.random()).collect();
            let _ = Ply::parse(&junk, Path::new("junk.ply"));
            junk.splice(
                0..0,
                b"ply\nformat binary_little_endian 1.0\n".iter().copied(),
            );
            let _ = Ply::parse(&junk, Path::new("junk.ply"));
        }
    }
}
