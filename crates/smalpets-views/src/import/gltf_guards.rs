//! Checks that keep the `gltf` crate (1.4) away from the files it panics on, each found
//! by fuzzing (fuzz/README.md; the found files are kept in `tests/data/fuzz/`). Some
//! must run on the raw JSON before `gltf::import` (its own validation is what panics),
//! the rest on the imported document before any accessor is read.

use std::path::Path;

use ::gltf::animation::Property;

use crate::error::ViewsError;

/// Checks every accessor of an imported document before anything reads it: its type
/// suits its use, and its bytes lie inside its buffer view.
pub(super) fn check_accessors(
    doc: &::gltf::Document,
    buffers: &[::gltf::buffer::Data],
    path: &Path,
) -> Result<(), ViewsError> {
    check_types(doc, path)?;
    check_ranges(doc, buffers, path)
}

/// Refuses the files `gltf` 1.4 panics on (found by fuzzing, see fuzz/README.md) before
/// `gltf::import` sees them: a GLB declaring a length shorter than its own 12-byte header
/// (an unchecked subtraction), a primitive whose POSITION accessor does not exist
/// (`gltf-json`'s validation indexes it before checking), an image without a source and a
/// relative URI whose percent escapes are not UTF-8.
pub(super) fn refuse_before_import(path: &Path) -> Result<(), ViewsError> {
    use ::gltf::json::mesh::Semantic;
    use ::gltf::json::validation::Checked;
    // Unreadable or unparsable files are left for the import to report.
    let Ok(bytes) = std::fs::read(path) else {
        return Ok(());
    };
    let glb_length = bytes
        .get(8..12)
        .map(|l| u32::from_le_bytes([l[0], l[1], l[2], l[3]]));
    if bytes.starts_with(b"glTF") && glb_length.is_some_and(|l| l < 12) {
        return Err(ViewsError::Malformed {
            path: path.to_path_buf(),
            problem: "the GLB header declares a length shorter than the header itself".into(),
        });
    }
    let Ok(g) = ::gltf::Gltf::from_slice_without_validation(&bytes) else {
        return Ok(());
    };
    let root = g.document.as_json();
    let dangling = root
        .meshes
        .iter()
        .flat_map(|m| &m.primitives)
        .filter_map(|p| p.attributes.get(&Checked::Valid(Semantic::Positions)))
        .any(|i| i.value() >= root.accessors.len());
    if dangling {
        return Err(ViewsError::Malformed {
            path: path.to_path_buf(),
            problem: "a POSITION attribute names an accessor that does not exist".into(),
        });
    }
    // A relative URI is percent-decoded and unwrapped as UTF-8.
    let uris = root.buffers.iter().filter_map(|b| b.uri.as_deref());
    let uris = uris.chain(root.images.iter().filter_map(|i| i.uri.as_deref()));
    if let Some(uri) = uris
        .filter(|u| !u.contains(':'))
        .find(|u| String::from_utf8(percent_decoded(u)).is_err())
    {
        return Err(ViewsError::Malformed {
            path: path.to_path_buf(),
            problem: format!("the URI {uri:?} does not decode to UTF-8 text"),
        });
    }
    // `Image::source` unwraps the URI, or the MIME type of an image in a buffer view.
    let sourceless = root.images.iter().any(|i| match i.buffer_view {
        Some(_) => i.mime_type.is_none(),
        None => i.uri.is_none(),
    });
    if sourceless {
        return Err(ViewsError::Malformed {
            path: path.to_path_buf(),
            problem: "an image has neither a URI nor a buffer view with a MIME type".into(),
        });
    }
    Ok(())
}

/// `%XY` escapes decoded to bytes, other characters kept (as `gltf` decodes relative URIs).
fn percent_decoded(uri: &str) -> Vec<u8> {
    let b = uri.as_bytes();
    let hex = |i: usize| b.get(i).and_then(|&c| (c as char).to_digit(16));
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if let (b'%', Some(h), Some(l)) = (b[i], hex(i + 1), hex(i + 2)) {
            out.push((16 * h + l) as u8);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    out
}

/// Checks that every accessor the importer reads has a type the glTF spec allows for its
/// use. The `gltf` crate's readers assume it (a debug assertion, or `unreachable!` for an
/// unexpected component type), so such a file would be read as garbage or panic (found
/// by fuzzing, see fuzz/README.md).
fn check_types(doc: &::gltf::Document, path: &Path) -> Result<(), ViewsError> {
    use ::gltf::accessor::{DataType as T, Dimensions as D};
    use ::gltf::mesh::Semantic as S;
    const FLOAT: &[T] = &[T::F32];
    const UNIT: &[T] = &[T::U8, T::U16, T::F32];
    const SIGNED_UNIT: &[T] = &[T::I8, T::U8, T::I16, T::U16, T::F32];
    let check = |a: ::gltf::Accessor, what: &str, dims: &[D], types: &[T]| {
        if dims.contains(&a.dimensions()) && types.contains(&a.data_type()) {
            return Ok(());
        }
        Err(ViewsError::Malformed {
            path: path.to_path_buf(),
            problem: format!(
                "accessor {} ({what}) holds {:?} {:?}, which glTF does not allow there",
                a.index(),
                a.dimensions(),
                a.data_type()
            ),
        })
    };
    for p in doc.meshes().flat_map(|m| m.primitives()) {
        for (semantic, a) in p.attributes() {
            let (dims, types): (&[D], &[T]) = match semantic {
                S::Positions | S::Normals => (&[D::Vec3], FLOAT),
                S::Tangents => (&[D::Vec4], FLOAT),
                S::TexCoords(_) => (&[D::Vec2], UNIT),
                S::Colors(_) => (&[D::Vec3, D::Vec4], UNIT),
                S::Joints(_) => (&[D::Vec4], &[T::U8, T::U16]),
                S::Weights(_) => (&[D::Vec4], UNIT),
                #[allow(unreachable_patterns)]
                _ => continue,
            };
            check(a, &format!("{semantic:?}"), dims, types)?;
        }
        if let Some(a) = p.indices() {
            check(a, "indices", &[D::Scalar], &[T::U8, T::U16, T::U32])?;
        }
        for t in p.morph_targets() {
            for a in [t.positions(), t.normals(), t.tangents()]
                .into_iter()
                .flatten()
            {
                check(a, "morph target", &[D::Vec3], FLOAT)?;
            }
        }
    }
    for a in doc.skins().filter_map(|s| s.inverse_bind_matrices()) {
        check(a, "inverse bind matrices", &[D::Mat4], FLOAT)?;
    }
    // `Target::property` unwraps the path, which `gltf::import` leaves unchecked.
    let unknown_path = doc
        .as_json()
        .animations
        .iter()
        .flat_map(|a| &a.channels)
        .any(|c| !matches!(c.target.path, ::gltf::json::validation::Checked::Valid(_)));
    if unknown_path {
        return Err(ViewsError::Malformed {
            path: path.to_path_buf(),
            problem: "an animation channel targets an unknown property".into(),
        });
    }
    for ch in doc
        .animations()
        .flat_map(|a| a.channels().collect::<Vec<_>>())
    {
        check(ch.sampler().input(), "animation times", &[D::Scalar], FLOAT)?;
        let (dims, types): (&[D], &[T]) = match ch.target().property() {
            Property::Translation | Property::Scale => (&[D::Vec3], FLOAT),
            Property::Rotation => (&[D::Vec4], SIGNED_UNIT),
            Property::MorphTargetWeights => (&[D::Scalar], SIGNED_UNIT),
        };
        check(ch.sampler().output(), "animation values", dims, types)?;
    }
    Ok(())
}

/// Checks that every accessor's elements (and its sparse indices and values) lie inside
/// their buffer views, and the views inside their buffers. The `gltf` readers compute
/// `offset + stride · (count − 1) + size` unchecked, so a zero count or a huge one
/// overflows: a panic in debug builds, a wrapped range in release.
fn check_ranges(
    doc: &::gltf::Document,
    buffers: &[::gltf::buffer::Data],
    path: &Path,
) -> Result<(), ViewsError> {
    let bad = |problem: String| ViewsError::Malformed {
        path: path.to_path_buf(),
        problem,
    };
    let view_fits = |v: &::gltf::buffer::View| {
        let len = buffers.get(v.buffer().index()).map_or(0, |b| b.len());
        v.offset()
            .checked_add(v.length())
            .is_some_and(|end| end <= len)
    };
    // Bytes from `offset` for `count` elements of `size` bytes, `stride` apart.
    let span_fits = |v: &::gltf::buffer::View, offset: usize, count: usize, size: usize| {
        let stride = v.stride().unwrap_or(size);
        count >= 1
            && stride >= size
            && (count - 1)
                .checked_mul(stride)
                .and_then(|s| s.checked_add(offset))
                .and_then(|s| s.checked_add(size))
                .is_some_and(|end| end <= v.length())
    };
    for a in doc.accessors() {
        let i = a.index();
        if a.count() == 0 {
            return Err(bad(format!("accessor {i} has no elements")));
        }
        if let Some(v) = a.view()
            && !(view_fits(&v) && span_fits(&v, a.offset(), a.count(), a.size()))
        {
            return Err(bad(format!(
                "accessor {i} reaches past the end of its buffer view {}",
                v.index()
            )));
        }
        if let Some(s) = a.sparse() {
            let (idx, val) = (s.indices(), s.values());
            let ok = view_fits(&idx.view())
                && view_fits(&val.view())
                && span_fits(
                    &idx.view(),
                    idx.offset(),
                    s.count(),
                    idx.index_type().size(),
                )
                && span_fits(&val.view(), val.offset(), s.count(), a.size());
            if !ok {
                return Err(bad(format!(
                    "accessor {i}'s sparse indices or values reach past their buffer views"
                )));
            }
        }
    }
    Ok(())
}
