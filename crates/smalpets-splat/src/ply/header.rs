//! The PLY header: the text block that says how the body is encoded and which
//! elements and properties it holds. Parsed on its own so readers can check what a
//! file holds before decoding, and written back by the writers.

use std::fmt;
use std::path::Path;

use crate::SplatError;

/// How the body after `end_header` is encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Ascii,
    BinaryLittleEndian,
    BinaryBigEndian,
}

impl Format {
    fn keyword(self) -> &'static str {
        match self {
            Format::Ascii => "ascii",
            Format::BinaryLittleEndian => "binary_little_endian",
            Format::BinaryBigEndian => "binary_big_endian",
        }
    }
}

/// A PLY number type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScalarType {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl ScalarType {
    /// The type for a header name, accepting both the classic names (`uchar`, `float`)
    /// and the sized aliases (`uint8`, `float32`).
    pub fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "char" | "int8" => Self::I8,
            "uchar" | "uint8" => Self::U8,
            "short" | "int16" => Self::I16,
            "ushort" | "uint16" => Self::U16,
            "int" | "int32" => Self::I32,
            "uint" | "uint32" => Self::U32,
            "float" | "float32" => Self::F32,
            "double" | "float64" => Self::F64,
            _ => return None,
        })
    }

    /// The classic header name (what the writers emit, as the original 3DGS code does).
    pub fn name(self) -> &'static str {
        match self {
            Self::I8 => "char",
            Self::U8 => "uchar",
            Self::I16 => "short",
            Self::U16 => "ushort",
            Self::I32 => "int",
            Self::U32 => "uint",
            Self::F32 => "float",
            Self::F64 => "double",
        }
    }

    /// Bytes per value in a binary body.
    pub fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }

    pub fn is_float(self) -> bool {
        matches!(self, Self::F32 | Self::F64)
    }
}

/// Whether a property holds one number per element or a counted list of numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PropertyKind {
    Scalar(ScalarType),
    /// `property list <count> <item> name`; `count` is an integer type.
    List {
        count: ScalarType,
        item: ScalarType,
    },
}

/// One `property` line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PropertyDef {
    pub name: String,
    pub kind: PropertyKind,
}

/// One `element` line and the properties that follow it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ElementDef {
    pub name: String,
    pub count: usize,
    pub properties: Vec<PropertyDef>,
}

impl ElementDef {
    /// Bytes per row when every property is a scalar (binary bodies), else `None`.
    pub fn fixed_row_size(&self) -> Option<usize> {
        self.properties
            .iter()
            .map(|p| match p.kind {
                PropertyKind::Scalar(t) => Some(t.size()),
                PropertyKind::List { .. } => None,
            })
            .sum()
    }
}

/// A parsed header; `body_offset` is where the body starts in the file's bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Header {
    pub format: Format,
    pub elements: Vec<ElementDef>,
    pub comments: Vec<String>,
    pub obj_info: Vec<String>,
    pub body_offset: usize,
}

impl Header {
    /// A header with no comments for `elements` in `format` (for writers).
    pub fn new(format: Format, elements: Vec<ElementDef>) -> Self {
        Self {
            format,
            elements,
            comments: Vec::new(),
            obj_info: Vec::new(),
            body_offset: 0,
        }
    }

    /// Parses the header at the start of `bytes`; `path` only names the file in errors.
    pub fn parse(bytes: &[u8], path: &Path) -> Result<Self, SplatError> {
        let bad = |line: usize, reason: String| SplatError::BadHeader {
            path: path.to_path_buf(),
            line,
            reason,
        };
        let mut lines = Lines { bytes, pos: 0 };
        match lines.next() {
            Some(first) if first.trim_end() == "ply" => {}
            _ => {
                return Err(SplatError::NotPly {
                    path: path.to_path_buf(),
                });
            }
        }
        let mut format = None;
        let mut elements: Vec<ElementDef> = Vec::new();
        let mut comments = Vec::new();
        let mut obj_info = Vec::new();
        let mut line_no = 1;
        loop {
            line_no += 1;
            let Some(line) = lines.next() else {
                return Err(bad(line_no, "the file ends before `end_header`".into()));
            };
            let (keyword, rest) = line
                .trim_start()
                .split_once(|c: char| c.is_ascii_whitespace())
                .unwrap_or((line.trim(), ""));
            let words: Vec<&str> = rest.split_ascii_whitespace().collect();
            match keyword {
                "" => {}
                "comment" => comments.push(rest.trim_end().to_string()),
                "obj_info" => obj_info.push(rest.trim_end().to_string()),
                "format" => {
                    if format.is_some() {
                        return Err(bad(line_no, "a second `format` line".into()));
                    }
                    format = Some(match words.first().copied() {
                        Some("ascii") => Format::Ascii,
                        Some("binary_little_endian") => Format::BinaryLittleEndian,
                        Some("binary_big_endian") => Format::BinaryBigEndian,
                        other => {
                            return Err(SplatError::UnsupportedFormat {
                                path: path.to_path_buf(),
                                format: other.unwrap_or("").to_string(),
                            });
                        }
                    });
                }
                "element" => {
                    let [name, count] = words[..] else {
                        return Err(bad(
                            line_no,
                            format!("expected `element <name> <count>`, found `{}`", line.trim()),
                        ));
                    };
                    let count = count.parse::<usize>().map_err(|_| {
                        bad(line_no, format!("the count `{count}` of element `{name}` is not a non-negative integer"))
                    })?;
                    // Readers look elements up by name, so a second one would be ignored.
                    if elements.iter().any(|e| e.name == name) {
                        return Err(bad(line_no, format!("two elements are named `{name}`")));
                    }
                    elements.push(ElementDef {
                        name: name.to_string(),
                        count,
                        properties: Vec::new(),
                    });
                }
                "property" => {
                    let Some(element) = elements.last_mut() else {
                        return Err(bad(
                            line_no,
                            "a `property` line before any `element` line".into(),
                        ));
                    };
                    let prop = parse_property(&words).map_err(|reason| bad(line_no, reason))?;
                    if element.properties.iter().any(|p| p.name == prop.name) {
                        return Err(bad(
                            line_no,
                            format!(
                                "element `{}` has two properties named `{}`",
                                element.name, prop.name
                            ),
                        ));
                    }
                    element.properties.push(prop);
                }
                "end_header" => break,
                other => return Err(bad(line_no, format!("unknown keyword `{other}`"))),
            }
        }
        let Some(format) = format else {
            return Err(bad(line_no, "no `format` line before `end_header`".into()));
        };
        Ok(Self {
            format,
            elements,
            comments,
            obj_info,
            body_offset: lines.pos,
        })
    }
}

fn parse_property(words: &[&str]) -> Result<PropertyDef, String> {
    let ty = |name: &str| {
        ScalarType::from_name(name).ok_or_else(|| format!("unknown property type `{name}`"))
    };
    match words {
        ["list", count, item, name] => {
            let count = ty(count)?;
            if count.is_float() {
                return Err(format!(
                    "the list `{name}` has the non-integer count type `{}`",
                    count.name()
                ));
            }
            Ok(PropertyDef {
                name: name.to_string(),
                kind: PropertyKind::List {
                    count,
                    item: ty(item)?,
                },
            })
        }
        [t, name] if *t != "list" => Ok(PropertyDef {
            name: name.to_string(),
            kind: PropertyKind::Scalar(ty(t)?),
        }),
        _ => Err(format!(
            "expected `property <type> <name>` or `property list <count type> <item type> <name>`, found `property {}`",
            words.join(" ")
        )),
    }
}

/// Header lines, each ended by `\n` (a `\r` before it is dropped).
struct Lines<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl Lines<'_> {
    fn next(&mut self) -> Option<String> {
        let rest = self.bytes.get(self.pos..)?;
        let end = rest.iter().position(|&b| b == b'\n')?;
        self.pos += end + 1;
        let line = rest[..end].strip_suffix(b"\r").unwrap_or(&rest[..end]);
        Some(String::from_utf8_lossy(line).into_owned())
    }
}

/// The header text, ending with `end_header\n`.
impl fmt::Display for Header {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "ply")?;
        writeln!(f, "format {} 1.0", self.format.keyword())?;
        for c in &self.comments {
            writeln!(f, "comment {c}")?;
        }
        for o in &self.obj_info {
            writeln!(f, "obj_info {o}")?;
        }
        for e in &self.elements {
            writeln!(f, "element {} {}", e.name, e.count)?;
            for p in &e.properties {
                match p.kind {
                    PropertyKind::Scalar(t) => writeln!(f, "property {} {}", t.name(), p.name)?,
                    PropertyKind::List { count, item } => writeln!(
                        f,
                        "property list {} {} {}",
                        count.name(),
                        item.name(),
                        p.name
                    )?,
                }
            }
        }
        writeln!(f, "end_header")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Header, SplatError> {
        Header::parse(text.as_bytes(), Path::new("t.ply"))
    }

    #[test]
    fn parses_aliases_lists_comments_and_obj_info() {
        let text = "ply\r\nformat binary_big_endian 1.0\r\ncomment made by hand\r\nobj_info v1\r\n\
                    element vertex 3\r\nproperty float32 x\r\nproperty uint8 red\r\nproperty double w\r\n\
                    element face 1\r\nproperty list uchar int vertex_indices\r\nend_header\r\nBODY";
        let h = parse(text).unwrap();
        assert_eq!(h.format, Format::BinaryBigEndian);
        assert_eq!(h.comments, ["made by hand"]);
        assert_eq!(h.obj_info, ["v1"]);
        assert_eq!(h.elements.len(), 2);
        let v = &h.elements[0];
        assert_eq!((v.name.as_str(), v.count), ("vertex", 3));
        let kinds: Vec<_> = v.properties.iter().map(|p| p.kind).collect();
        assert_eq!(
            kinds,
            [
                PropertyKind::Scalar(ScalarType::F32),
                PropertyKind::Scalar(ScalarType::U8),
                PropertyKind::Scalar(ScalarType::F64)
            ]
        );
        assert_eq!(v.fixed_row_size(), Some(13));
        let f = &h.elements[1];
        assert_eq!(
            f.properties[0].kind,
            PropertyKind::List {
                count: ScalarType::U8,
                item: ScalarType::I32
            }
        );
        assert_eq!(f.fixed_row_size(), None);
        assert_eq!(&text.as_bytes()[h.body_offset..], b"BODY");
    }

    #[test]
    fn display_round_trips() {
        let text = "ply\nformat ascii 1.0\ncomment c\nelement vertex 2\nproperty float x\n\
                    element face 0\nproperty list uchar uint vertex_indices\nend_header\n";
        let h = parse(text).unwrap();
        assert_eq!(h.to_string(), text);
    }

    #[test]
    fn rejects_bad_headers_with_reasons() {
        assert!(matches!(parse("plx\n"), Err(SplatError::NotPly { .. })));
        assert!(matches!(parse(""), Err(SplatError::NotPly { .. })));
        assert!(matches!(
            parse("ply\nformat binary_middle_endian 1.0\nend_header\n"),
            Err(SplatError::UnsupportedFormat { .. })
        ));
        for (text, needle) in [
            ("ply\nformat ascii 1.0\nelement vertex 1\n", "ends before"),
            ("ply\nend_header\n", "no `format`"),
            (
                "ply\nformat ascii 1.0\nproperty float x\nend_header\n",
                "before any `element`",
            ),
            (
                "ply\nformat ascii 1.0\nelement v -1\nend_header\n",
                "not a non-negative",
            ),
            (
                "ply\nformat ascii 1.0\nelement v 1\nproperty half x\nend_header\n",
                "unknown property type",
            ),
            (
                "ply\nformat ascii 1.0\nelement v 1\nproperty list float int i\nend_header\n",
                "non-integer count",
            ),
            (
                "ply\nformat ascii 1.0\nelement v 1\nproperty float x\nproperty float x\nend_header\n",
                "two properties",
            ),
            (
                "ply\nformat ascii 1.0\nbogus\nend_header\n",
                "unknown keyword",
            ),
            (
                // Found by fuzzing (fuzz/README.md): a second `face` element.
                "ply\nformat ascii 1.0\nelement face 1\nelement face 2\nend_header\n",
                "two elements",
            ),
        ] {
            let e = parse(text).unwrap_err().to_string();
            assert!(e.contains(needle) && e.contains("t.ply"), "{e}");
        }
    }
}
