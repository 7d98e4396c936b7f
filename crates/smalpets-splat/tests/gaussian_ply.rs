//! The 3DGS PLY against files built here by hand (so the property mapping is checked
//! against a second, independent formula), other formats and orders, a real
//! DreamGaussian output, and every kind of bad input.

mod common;

use std::path::Path;

use common::{assert_bit_equal, random_cloud, standard_names, value};
use smalpets_core::rng::{Rng, seeded};
use smalpets_splat::gaussian_ply::gaussians_from_ply;
use smalpets_splat::ply::Ply;
use smalpets_splat::{Gaussians, SplatError, read_ply, read_ply_bytes, write_ply, write_ply_to};

/// `g` as a PLY in `format` with the properties `names` in that order, plus two extra
/// properties (a uchar first, a double last) that a reader must skip.
fn encode(g: &Gaussians, names: &[String], format: &str) -> Vec<u8> {
    let mut out = format!(
        "ply\nformat {format} 1.0\ncomment by hand\nelement vertex {}\nproperty uchar red\n",
        g.len()
    );
    for n in names {
        out += &format!("property float {n}\n");
    }
    out += "property double extra\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
    let mut out = out.into_bytes();
    for i in 0..g.len() {
        let values = names.iter().map(|n| value(g, n, i));
        match format {
            "ascii" => {
                let row: Vec<String> = values.map(|v| v.to_string()).collect();
                out.extend(format!("{} {} {}\n", i % 256, row.join(" "), i as f64 * 0.5).bytes());
            }
            "binary_big_endian" => {
                out.push((i % 256) as u8);
                values.for_each(|v| out.extend(v.to_be_bytes()));
                out.extend((i as f64 * 0.5).to_be_bytes());
            }
            _ => unreachable!(),
        }
    }
    match format {
        "ascii" => out.extend(b"3 0 1 2\n"),
        _ => out.extend([3, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 2]),
    }
    out
}

#[test]
fn round_trip_is_bit_exact_for_every_degree() {
    let dir = tempfile::tempdir().unwrap();
    for degree in 0..=3 {
        let g = random_cloud(300, degree, degree as u64);
        let path = dir.path().join(format!("d{degree}.ply"));
        write_ply(&path, &g).unwrap();
        assert_bit_equal(&read_ply(&path).unwrap(), &g);
        // The in-memory writer and reader agree with the file ones.
        let mut bytes = Vec::new();
        write_ply_to(&mut bytes, &g).unwrap();
        assert_eq!(bytes, std::fs::read(&path).unwrap());
        assert_bit_equal(&read_ply_bytes(&bytes, &path).unwrap(), &g);
        // The general reader (used for other formats) agrees with the direct copy.
        let ply = Ply::parse(&bytes, &path).unwrap();
        assert_bit_equal(&gaussians_from_ply(&ply, &path).unwrap(), &g);
    }
    let empty = Gaussians::new(3);
    let path = dir.path().join("empty.ply");
    write_ply(&path, &empty).unwrap();
    assert_bit_equal(&read_ply(&path).unwrap(), &empty);
}

#[test]
fn written_file_has_the_standard_layout() {
    for degree in 0..=3 {
        let g = random_cloud(50, degree, 10 + degree as u64);
        let mut bytes = Vec::new();
        write_ply_to(&mut bytes, &g).unwrap();
        let ply = Ply::parse(&bytes, Path::new("w.ply")).unwrap();
        assert_eq!(
            ply.header.format,
            smalpets_splat::ply::Format::BinaryLittleEndian
        );
        assert_eq!(ply.elements.len(), 1);
        let v = &ply.elements[0];
        let names: Vec<&str> = v.columns().map(|(n, _)| n).collect();
        assert_eq!(names, standard_names(degree));
        for name in &names {
            let col = v.scalar(name).unwrap();
            assert_eq!(col.scalar_type(), smalpets_splat::ply::ScalarType::F32);
            let col = col.to_f32();
            for i in 0..g.len() {
                assert_eq!(
                    col[i].to_bits(),
                    value(&g, name, i).to_bits(),
                    "{name} of {i}"
                );
            }
        }
    }
}

#[test]
fn reads_ascii_big_endian_reordered_and_extra_properties() {
    let g = random_cloud(120, 2, 7);
    let mut names = standard_names(2);
    names.retain(|n| !n.starts_with('n')); // normals are optional
    let mut rng = seeded(1);
    for i in (1..names.len()).rev() {
        names.swap(i, rng.random_range(0..=i));
    }
    for format in ["ascii", "binary_big_endian"] {
        let bytes = encode(&g, &names, format);
        let read = read_ply_bytes(&bytes, Path::new("other.ply")).unwrap();
        assert_bit_equal(&read, &g);
    }
}

#[test]
fn reads_the_dreamgaussian_output() {
    smalpets_core::needs_shared!();
    let path =
        smalpets_core::testdata::shared("testdata/generated/dreamgaussian_catstatue_3dgs.ply");
    let g = read_ply(&path).unwrap();
    assert_eq!(g.len(), 46493);
    assert_eq!(g.sh_degree, 0);
    // The first Gaussian's x is the first float after the header.
    let bytes = std::fs::read(&path).unwrap();
    let body = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .unwrap()
        + 11;
    assert_eq!(g.means[0].to_le_bytes(), bytes[body..body + 4]);
    // A plausible object: centred near the origin, mostly small splats.
    let n = g.len() as f32;
    for axis in 0..3 {
        let mean = (0..g.len()).map(|i| g.means[3 * i + axis]).sum::<f32>() / n;
        assert!(mean.abs() < 1.0, "axis {axis} mean {mean}");
    }
    let median_log_scale = {
        let mut s = g.log_scales.clone();
        s.sort_by(f32::total_cmp);
        s[s.len() / 2]
    };
    assert!(
        (-10.0..0.0).contains(&median_log_scale),
        "{median_log_scale}"
    );
}

fn error_of(bytes: &[u8]) -> String {
    let e = read_ply_bytes(bytes, Path::new("/data/bad.ply")).unwrap_err();
    let s = e.to_string();
    assert!(s.starts_with("/data/bad.ply: "), "{s}");
    s
}

#[test]
fn bad_files_give_one_clear_error() {
    let g = random_cloud(20, 1, 3);
    let mut good = Vec::new();
    write_ply_to(&mut good, &g).unwrap();
    // Edits the header of the binary file.
    let edit = |from: &str, to: &str| {
        let at = good
            .windows(from.len())
            .position(|w| w == from.as_bytes())
            .unwrap();
        [&good[..at], to.as_bytes(), &good[at + from.len()..]].concat()
    };

    // Missing required properties are all named.
    let names: Vec<String> = standard_names(1)
        .into_iter()
        .filter(|n| n != "opacity" && n != "rot_2")
        .collect();
    let e = error_of(&encode(&g, &names, "ascii"));
    assert!(e.contains("lacks the properties opacity, rot_2"), "{e}");

    // A count larger than the data.
    let e = error_of(&edit("element vertex 20", "element vertex 21"));
    assert!(e.contains("21 `vertex` elements"), "{e}");

    // Truncated data, in binary and in ASCII.
    let e = error_of(&good[..good.len() - 5]);
    assert!(e.contains("truncated"), "{e}");
    let ascii = encode(&g, &standard_names(1), "ascii");
    let e = error_of(&ascii[..ascii.len() * 2 / 3]);
    assert!(e.contains("truncated") || e.contains("more than"), "{e}");

    // Non-finite values name the property and the Gaussian.
    let mut nan = g.clone();
    nan.log_scales[3 * 5 + 1] = f32::NAN;
    let e = error_of(&encode(&nan, &standard_names(1), "binary_big_endian"));
    assert!(e.contains("`scale_1` for Gaussian 5 is NaN"), "{e}");
    let mut bytes = Vec::new();
    write_ply_to(&mut bytes, &nan).unwrap(); // the in-memory writer does not check
    let e = error_of(&bytes);
    assert!(e.contains("`scale_1` for Gaussian 5 is NaN"), "{e}");
    let mut inf = g.clone();
    inf.sh[12 * 4 + 3 * 2] = f32::INFINITY; // Gaussian 4, red, coefficient 2 = f_rest_1
    let e = error_of(&encode(&inf, &standard_names(1), "ascii"));
    assert!(e.contains("`f_rest_1` for Gaussian 4 is inf"), "{e}");

    // Not a PLY, unsupported format, no vertex element, a list where a number belongs.
    assert!(error_of(b"\x89PNG\r\n").contains("not a PLY"));
    let e = error_of(b"ply\nformat binary_pdp_endian 1.0\nend_header\n");
    assert!(e.contains("`binary_pdp_endian` is not supported"), "{e}");
    let e = error_of(b"ply\nformat ascii 1.0\nelement face 0\nend_header\n");
    assert!(e.contains("no `vertex` element"), "{e}");
    let e = error_of(&edit(
        "property float opacity",
        "property list uchar float opacity",
    ));
    assert!(e.contains("truncated") || e.contains("is a list"), "{e}");
    let e = error_of(
        b"ply\nformat ascii 1.0\nelement vertex 1\nproperty list uchar float x\nend_header\n0\n",
    );
    assert!(e.contains("lacks the properties y, z, f_dc_0"), "{e}");
}

#[test]
fn writing_refuses_non_finite_and_leaves_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nan.ply");
    let mut g = random_cloud(10, 3, 4);
    g.sh[3 * 16 * 7 + 3 * 5 + 2] = f32::NEG_INFINITY; // Gaussian 7, blue, coefficient 5
    let e = write_ply(&path, &g).unwrap_err();
    assert!(matches!(e, SplatError::NonFinite { index: 7, .. }), "{e}");
    assert!(e.to_string().contains("`f_rest_34`"), "{e}"); // 2·15 + 5 − 1
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

/// Prefixes and random corruptions of real files reach the splat readers (both the
/// direct binary path and the general one) and give errors or clouds, never panics.
#[test]
fn garbage_never_panics() {
    let g = random_cloud(6, 1, 8);
    let mut binary = Vec::new();
    write_ply_to(&mut binary, &g).unwrap();
    let ascii = encode(&g, &standard_names(1), "ascii");
    let mut splat = Vec::new();
    smalpets_splat::write_splat_to(&mut splat, &g).unwrap();
    let mut rng = seeded(5);
    let p = Path::new("junk");
    for good in [&binary, &ascii, &splat] {
        for cut in 0..good.len() {
            let _ = read_ply_bytes(&good[..cut], p);
            let _ = smalpets_splat::read_splat_bytes(&good[..cut], p);
        }
        for _ in 0..1000 {
            let mut bad = good.clone();
            for _ in 0..rng.random_range(1..4) {
                let i = rng.random_range(0..bad.len());
                bad[i] = rng.random();
            }
            let _ = read_ply_bytes(&bad, p);
            let _ = smalpets_splat::read_splat_bytes(&bad, p);
        }
    }
}
