//! A posed frame of the avatar as glTF with the `KHR_gaussian_splatting` extension.
//!
//! Follows the extension as published in KhronosGroup/glTF at commit `63770cc7`
//! ("KHR_gaussian_splatting: Editorial review", 2026-04-15; status Release Candidate):
//! a `POINTS` primitive whose `POSITION` holds the means and whose attributes
//! `KHR_gaussian_splatting:ROTATION` (unit quaternions, x y z w), `:SCALE` (linear
//! scales), `:OPACITY` (linear, in [0, 1]) and `:SH_DEGREE_l_COEF_n` (RGB coefficients;
//! degree 0 always, higher degrees complete) hold the rest, all as floats; the
//! extension object names the `ellipse` kernel and the `srgb_rec709_display` colour
//! space (3DGS trains on display colours). `COLOR_0` carries the spec's fallback
//! colour (band-0 colour decoded to linear, alpha = opacity) for viewers that draw a
//! point cloud instead. SH coefficient n of degree l is 3DGS coefficient l² + n: both
//! order by m from −l to l with the Condon–Shortley phase.

use serde_json::{Value, json};
use smalpets_splat::Gaussians;
use smalpets_splat::gaussians::{SH_C0, sigmoid};

use crate::colour::srgb_to_linear;
use crate::error::ExportError;
use crate::glb::{GlbBuilder, VERTEX, Y_UP, asset};

/// The extension's name, also the prefix of its attribute semantics.
pub const EXTENSION: &str = "KHR_gaussian_splatting";

/// The GLB of `g` (in the SMAL frame; the node turns it y-up).
pub fn splat_glb(g: &Gaussians) -> Result<Vec<u8>, ExportError> {
    if g.is_empty() {
        return Err(ExportError::NoGaussians);
    }
    let n = g.len();
    let mut b = GlbBuilder::new();
    let mut attributes = serde_json::Map::new();
    let mut attr = |name: &str, accessor: usize| {
        attributes.insert(name.to_string(), json!(accessor));
    };
    attr("POSITION", b.f32s(&g.means, "VEC3", Some(VERTEX), true));
    let rotations: Vec<f32> = g
        .quats
        .chunks_exact(4)
        .flat_map(|q| {
            let v = glam::Vec4::new(q[1], q[2], q[3], q[0]);
            v.try_normalize().unwrap_or(glam::Vec4::W).to_array()
        })
        .collect();
    attr(
        &format!("{EXTENSION}:ROTATION"),
        b.f32s(&rotations, "VEC4", Some(VERTEX), false),
    );
    let scales: Vec<f32> = g.log_scales.iter().map(|s| s.exp()).collect();
    attr(
        &format!("{EXTENSION}:SCALE"),
        b.f32s(&scales, "VEC3", Some(VERTEX), false),
    );
    let opacity: Vec<f32> = g.opacity_logits.iter().map(|&o| sigmoid(o)).collect();
    attr(
        &format!("{EXTENSION}:OPACITY"),
        b.f32s(&opacity, "SCALAR", Some(VERTEX), false),
    );
    let coeffs = g.coeffs();
    for l in 0..=g.sh_degree {
        for m in 0..2 * l + 1 {
            let k = l * l + m;
            let c: Vec<f32> = (0..n)
                .flat_map(|i| {
                    let at = i * 3 * coeffs + 3 * k;
                    [g.sh[at], g.sh[at + 1], g.sh[at + 2]]
                })
                .collect();
            attr(
                &format!("{EXTENSION}:SH_DEGREE_{l}_COEF_{m}"),
                b.f32s(&c, "VEC3", Some(VERTEX), false),
            );
        }
    }
    let fallback: Vec<f32> = (0..n)
        .flat_map(|i| {
            let dc = &g.sh[i * 3 * coeffs..i * 3 * coeffs + 3];
            let c = |v: f32| srgb_to_linear((v * SH_C0 + 0.5).clamp(0.0, 1.0));
            [c(dc[0]), c(dc[1]), c(dc[2]), opacity[i]]
        })
        .collect();
    attr("COLOR_0", b.f32s(&fallback, "VEC4", Some(VERTEX), false));
    let doc = json!({
        "asset": asset(),
        "extensionsUsed": [EXTENSION],
        "scene": 0,
        "scenes": [{ "name": "avatar", "nodes": [0] }],
        "nodes": [{ "name": "gaussians", "mesh": 0, "rotation": Y_UP }],
        "meshes": [{ "name": "gaussians", "primitives": [{
            "attributes": Value::Object(attributes),
            "mode": 0,
            "extensions": { EXTENSION: {
                "kernel": "ellipse",
                "colorSpace": "srgb_rec709_display",
                "projection": "perspective",
                "sortingMethod": "cameraDistance",
            } },
        }] }],
    });
    Ok(b.finish(doc))
}

#[cfg(test)]
mod tests {
    use super::*;
    use smalpets_splat::gaussians::logit;

    /// The JSON chunk and the floats of every accessor of a GLB written by `GlbBuilder`.
    fn decode(glb: &[u8]) -> (Value, Vec<Vec<f32>>) {
        let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
        let doc: Value = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
        let bin = &glb[20 + json_len + 8..];
        let accessors = doc["accessors"]
            .as_array()
            .unwrap()
            .iter()
            .map(|a| {
                let v = &doc["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
                let at = v["byteOffset"].as_u64().unwrap() as usize;
                let len = v["byteLength"].as_u64().unwrap() as usize;
                bin[at..at + len]
                    .chunks_exact(4)
                    .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
                    .collect()
            })
            .collect();
        (doc, accessors)
    }

    #[test]
    fn attributes_hold_the_activated_values_in_spec_order() {
        let mut g = Gaussians::new(1);
        let sh: Vec<f32> = (0..12).map(|i| i as f32 * 0.1).collect();
        g.push(
            [1.0, 2.0, 3.0],
            [-2.0, -3.0, -4.0],
            [2.0, 0.0, 0.0, 0.0],
            logit(0.25),
            &sh,
        );
        g.push([0.0; 3], [0.0; 3], [0.0, 0.0, 0.0, 1.0], 0.0, &[0.0; 12]);
        let (doc, acc) = decode(&splat_glb(&g).unwrap());
        let prim = &doc["meshes"][0]["primitives"][0];
        assert_eq!(prim["mode"], 0);
        assert_eq!(prim["extensions"][EXTENSION]["kernel"], "ellipse");
        assert_eq!(doc["extensionsUsed"][0], EXTENSION);
        let attr = |name: &str| &acc[prim["attributes"][name].as_u64().unwrap() as usize];
        assert_eq!(attr("POSITION")[..3], [1.0, 2.0, 3.0]);
        let s = attr("KHR_gaussian_splatting:SCALE");
        assert!((s[0] - (-2.0f32).exp()).abs() < 1e-7 && (s[3] - 1.0).abs() < 1e-7);
        // (w, x, y, z) = (2, 0, 0, 0) is the identity, stored unit and x y z w.
        assert_eq!(
            attr("KHR_gaussian_splatting:ROTATION")[..8],
            [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0]
        );
        let o = attr("KHR_gaussian_splatting:OPACITY");
        assert!((o[0] - 0.25).abs() < 1e-6 && (o[1] - 0.5).abs() < 1e-6);
        // Degree 1, coefficient n is 3DGS coefficient 1 + n: RGB at 3 (1 + n).
        for n in 0..3 {
            let c = attr(&format!("KHR_gaussian_splatting:SH_DEGREE_1_COEF_{n}"));
            assert_eq!(c[..3], sh[3 * (1 + n)..3 * (2 + n)]);
        }
        assert_eq!(
            attr("KHR_gaussian_splatting:SH_DEGREE_0_COEF_0")[..3],
            sh[..3]
        );
        assert!(prim["attributes"]["KHR_gaussian_splatting:SH_DEGREE_2_COEF_0"].is_null());
        let fallback = attr("COLOR_0");
        assert!((fallback[3] - 0.25).abs() < 1e-6);
        assert!((fallback[4] - srgb_to_linear(0.5)).abs() < 1e-6);
    }
}
