//! The GLB container and the accessor bookkeeping every glTF writer here shares.
//!
//! A [`GlbBuilder`] collects binary data into the one buffer of a GLB, one buffer view
//! per accessor (4-byte aligned, tightly packed, so no `byteStride` is ever needed),
//! and assembles the final file from the caller's JSON document. The numbers stay in
//! the SMAL frame (x forward, y left, z up); glTF is y-up, so each writer puts the
//! [`Y_UP`] rotation on its top node instead of rewriting the data.

use glam::{Quat, Vec3};
use serde_json::{Value, json};

use crate::error::ExportError;

/// `(x, y, z, w)` of the rotation from the SMAL frame (z up) to glTF's y-up frame:
/// −90° about x, the convention of every GLB smalpets writes.
pub const Y_UP: [f32; 4] = [
    -std::f32::consts::FRAC_1_SQRT_2,
    0.0,
    0.0,
    std::f32::consts::FRAC_1_SQRT_2,
];

/// glTF's `ARRAY_BUFFER` buffer-view target (vertex attributes).
pub const VERTEX: u32 = 34962;
/// glTF's `ELEMENT_ARRAY_BUFFER` buffer-view target (indices).
pub const INDEX: u32 = 34963;

/// glTF accessor component types.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Component {
    U8,
    U16,
    U32,
    F32,
}

impl Component {
    fn code(self) -> u32 {
        match self {
            Component::U8 => 5121,
            Component::U16 => 5123,
            Component::U32 => 5125,
            Component::F32 => 5126,
        }
    }
}

/// Components per element of an accessor type name.
fn width(ty: &str) -> usize {
    match ty {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        "VEC4" => 4,
        "MAT4" => 16,
        _ => unreachable!("accessor type {ty} is not one the writers use"),
    }
}

/// The binary chunk, buffer views and accessors of a GLB being written.
#[derive(Debug, Default)]
pub struct GlbBuilder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl GlbBuilder {
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends `bytes` as a new buffer view, returning its index.
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let mut v = json!({ "buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len() });
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(v);
        self.views.len() - 1
    }

    fn accessor(
        &mut self,
        bytes: &[u8],
        component: Component,
        ty: &str,
        count: usize,
        target: Option<u32>,
        extra: Value,
    ) -> usize {
        let view = self.view(bytes, target);
        let mut a = json!({
            "bufferView": view, "componentType": component.code(), "count": count, "type": ty,
        });
        if let (Value::Object(a), Value::Object(extra)) = (&mut a, extra) {
            a.extend(extra);
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    /// A float accessor of type `ty` over `data`; `bounds` adds the per-component
    /// `min`/`max` that POSITION and animation inputs require.
    pub fn f32s(&mut self, data: &[f32], ty: &str, target: Option<u32>, bounds: bool) -> usize {
        let n = width(ty);
        debug_assert_eq!(data.len() % n, 0);
        let extra = if bounds && !data.is_empty() {
            let mut lo = vec![f32::INFINITY; n];
            let mut hi = vec![f32::NEG_INFINITY; n];
            for e in data.chunks_exact(n) {
                for c in 0..n {
                    lo[c] = lo[c].min(e[c]);
                    hi[c] = hi[c].max(e[c]);
                }
            }
            json!({ "min": lo, "max": hi })
        } else {
            json!({})
        };
        let bytes: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.accessor(&bytes, Component::F32, ty, data.len() / n, target, extra)
    }

    /// An integer accessor of type `ty` over `data`, stored as `component` (values must
    /// fit it); `normalized` marks colours and the like stored as fixed point.
    pub fn ints(
        &mut self,
        data: &[u32],
        component: Component,
        ty: &str,
        target: Option<u32>,
        normalized: bool,
    ) -> usize {
        let n = width(ty);
        debug_assert_eq!(data.len() % n, 0);
        let bytes: Vec<u8> = match component {
            Component::U8 => data.iter().map(|&x| x as u8).collect(),
            Component::U16 => data
                .iter()
                .flat_map(|&x| (x as u16).to_le_bytes())
                .collect(),
            Component::U32 => data.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Component::F32 => unreachable!("integers are not stored as floats"),
        };
        let extra = if normalized {
            json!({ "normalized": true })
        } else {
            json!({})
        };
        self.accessor(&bytes, component, ty, data.len() / n, target, extra)
    }

    /// Triangle indices as the smallest unsigned type that holds `vertex_count`.
    pub fn indices(&mut self, faces: &[[u32; 3]], vertex_count: usize) -> usize {
        let flat: Vec<u32> = faces.iter().flatten().copied().collect();
        let component = if vertex_count <= u16::MAX as usize {
            Component::U16
        } else {
            Component::U32
        };
        self.ints(&flat, component, "SCALAR", Some(INDEX), false)
    }

    /// The GLB file: `doc` (everything but buffers, bufferViews and accessors, which
    /// are filled in here) as the JSON chunk, the collected data as the binary chunk.
    pub fn finish(mut self, mut doc: Value) -> Vec<u8> {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        doc["buffers"] = json!([{ "byteLength": self.bin.len() }]);
        doc["bufferViews"] = Value::Array(self.views);
        doc["accessors"] = Value::Array(self.accessors);
        let mut js = serde_json::to_vec(&doc).expect("a JSON value serialises");
        while !js.len().is_multiple_of(4) {
            js.push(b' ');
        }
        let total = 12 + 8 + js.len() + 8 + self.bin.len();
        let mut out = Vec::with_capacity(total);
        out.extend(b"glTF");
        out.extend(2u32.to_le_bytes());
        out.extend((total as u32).to_le_bytes());
        out.extend((js.len() as u32).to_le_bytes());
        out.extend(b"JSON");
        out.extend(js);
        out.extend((self.bin.len() as u32).to_le_bytes());
        out.extend(b"BIN\0");
        out.extend(self.bin);
        out
    }
}

/// The `asset` object every writer puts first.
pub fn asset() -> Value {
    json!({ "version": "2.0", "generator": concat!("smalpets ", env!("CARGO_PKG_VERSION")) })
}

/// Area-weighted vertex normals of a flat `V × 3` mesh.
pub fn vertex_normals(verts: &[f32], faces: &[[u32; 3]]) -> Vec<Vec3> {
    let pos: Vec<Vec3> = verts.chunks_exact(3).map(Vec3::from_slice).collect();
    let mut n = vec![Vec3::ZERO; pos.len()];
    for f in faces {
        let [a, b, c] = f.map(|i| pos[i as usize]);
        let fn_ = (b - a).cross(c - a);
        for &i in f {
            n[i as usize] += fn_;
        }
    }
    // A vertex on no face (or only degenerate ones) still needs a unit normal.
    n.iter()
        .map(|v| v.try_normalize().unwrap_or(Vec3::Z))
        .collect()
}

/// A static mesh as GLB: positions, normals and indices, plus linear RGBA vertex
/// colours (COLOR_0) when given. `what` names the mesh in error messages.
pub fn mesh_glb(
    what: &str,
    verts: &[f32],
    faces: &[[u32; 3]],
    colours: Option<&[[f32; 4]]>,
) -> Result<Vec<u8>, ExportError> {
    let nv = verts.len() / 3;
    if nv == 0 || faces.is_empty() {
        return Err(ExportError::EmptyMesh { what: what.into() });
    }
    if let Some(f) = faces.iter().flatten().find(|&&i| i as usize >= nv) {
        return Err(ExportError::BadMesh {
            what: what.into(),
            problem: format!("a face uses vertex {f} of only {nv}"),
        });
    }
    let mut b = GlbBuilder::new();
    let pos = b.f32s(verts, "VEC3", Some(VERTEX), true);
    let normals: Vec<f32> = vertex_normals(verts, faces)
        .iter()
        .flat_map(|n| n.to_array())
        .collect();
    let nrm = b.f32s(&normals, "VEC3", Some(VERTEX), false);
    let idx = b.indices(faces, nv);
    let mut attributes = json!({ "POSITION": pos, "NORMAL": nrm });
    if let Some(c) = colours {
        if c.len() != nv {
            return Err(ExportError::BadMesh {
                what: what.into(),
                problem: format!("{} colours for {nv} vertices", c.len()),
            });
        }
        let flat: Vec<f32> = c.iter().flatten().copied().collect();
        attributes["COLOR_0"] = json!(b.f32s(&flat, "VEC4", Some(VERTEX), false));
    }
    let doc = json!({
        "asset": asset(),
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0, "name": what, "rotation": Y_UP }],
        "meshes": [{
            "name": what,
            "primitives": [{ "attributes": attributes, "indices": idx, "mode": 4 }],
        }],
    });
    Ok(b.finish(doc))
}

/// `(x, y, z, w)` of a glam quaternion, the order glTF stores.
pub fn xyzw(q: Quat) -> [f32; 4] {
    [q.x, q.y, q.z, q.w]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tetrahedron_glb_is_well_formed() {
        let v = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        let f = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        let b = mesh_glb("t", &v, &f, None).unwrap();
        assert_eq!(b.len() % 4, 0);
        assert_eq!(&b[..4], b"glTF");
        assert_eq!(
            u32::from_le_bytes(b[8..12].try_into().unwrap()) as usize,
            b.len()
        );
        let c = [[0.5f32; 4]; 3];
        assert!(matches!(
            mesh_glb("t", &v, &f, Some(&c)),
            Err(ExportError::BadMesh { .. })
        ));
        assert!(matches!(
            mesh_glb("t", &v, &[[0, 1, 9]], None),
            Err(ExportError::BadMesh { .. })
        ));
        assert!(matches!(
            mesh_glb("t", &[], &f, None),
            Err(ExportError::EmptyMesh { .. })
        ));
    }

    #[test]
    fn y_up_turns_smal_up_into_gltf_up() {
        let q = Quat::from_xyzw(Y_UP[0], Y_UP[1], Y_UP[2], Y_UP[3]);
        assert!((q * Vec3::Z - Vec3::Y).length() < 1e-6);
        assert!((q * Vec3::X - Vec3::X).length() < 1e-6);
    }
}
