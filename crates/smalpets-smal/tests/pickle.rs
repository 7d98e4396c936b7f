//! The official-layout SMAL pickles in `shared/data/smal-pickle-layout/` (a Python 2
//! protocol-2 file and its Python 3 re-save) against `expected.npz`: the raw f64 arrays must
//! match bit for bit and the `BodyModel` must equal the expected arrays cast to f32 in our
//! layouts. Damaged variants are made in memory from the real bytes (a renamed key, a
//! swapped global, every truncation, flipped bytes) — none may panic, each must say why.

use std::path::{Path, PathBuf};

use smalpets_core::testdata::shared;
use smalpets_smal::pickle::{self, ArrayData, NdArray};
use smalpets_smal::{BodyModel, SMAL_JOINT_NAMES, SMAL_PARENTS};

const DIR: &str = "data/smal-pickle-layout";

fn fixture(name: &str) -> PathBuf {
    shared(&format!("{DIR}/{name}"))
}

/// An array of expected.npz as (shape, f64 values in C order).
fn expected(name: &str) -> (Vec<usize>, Vec<f64>) {
    let mut npz = npyz::npz::NpzArchive::open(fixture("expected.npz")).unwrap();
    let npy = npz
        .by_name(name)
        .unwrap()
        .unwrap_or_else(|| panic!("{name}"));
    let shape: Vec<usize> = npy.shape().iter().map(|&d| d as usize).collect();
    let fortran = npy.order() == npyz::Order::Fortran;
    let vals: Vec<f64> = match npy.dtype() {
        npyz::DType::Plain(t) if t.type_char() == npyz::TypeChar::Float => npy.into_vec().unwrap(),
        _ => npy
            .into_vec::<u32>()
            .unwrap()
            .into_iter()
            .map(f64::from)
            .collect(),
    };
    let vals = if fortran && shape.len() == 2 {
        let (r, c) = (shape[0], shape[1]);
        (0..r * c).map(|i| vals[(i % c) * r + i / c]).collect()
    } else {
        vals
    };
    (shape, vals)
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn f32s(v: &[f64]) -> Vec<f32> {
    v.iter().map(|&x| x as f32).collect()
}

fn assert_array(got: &NdArray, name: &str) {
    let (shape, want) = expected(name);
    assert_eq!(got.shape, shape, "{name} shape");
    assert_eq!(bits(&got.to_f64()), bits(&want), "{name} values");
}

/// `V × 3 × N` (C order) to `N × V × 3`.
fn move_last_axis_first(v: &[f64], n: usize) -> Vec<f64> {
    let m = v.len() / n;
    (0..n * m).map(|i| v[(i % m) * n + i / m]).collect()
}

fn check_model(m: &BodyModel) {
    let (_, vt) = expected("v_template");
    let nv = vt.len() / 3;
    assert_eq!(m.v_template, f32s(&vt));
    let (_, f) = expected("f");
    let faces: Vec<f64> = m.faces.iter().flatten().map(|&i| i as f64).collect();
    assert_eq!(faces, f);
    let (sd_shape, sd) = expected("shapedirs");
    assert_eq!(m.num_betas(), sd_shape[2]);
    assert_eq!(m.shapedirs, f32s(&move_last_axis_first(&sd, sd_shape[2])));
    let (pd_shape, pd) = expected("posedirs");
    let posedirs = m.posedirs.as_ref().expect("posedirs");
    assert_eq!(*posedirs, f32s(&move_last_axis_first(&pd, pd_shape[2])));
    let (_, jr) = expected("J_regressor_dense");
    assert_eq!(m.j_regressor.to_dense(nv), f32s(&jr));
    let (_, w) = expected("weights");
    assert_eq!(m.weights.to_dense(35), f32s(&w));
    let zeros = w.iter().filter(|&&x| x == 0.0).count();
    assert_eq!(
        m.weights.values.len(),
        w.len() - zeros,
        "exact zeros dropped"
    );
    assert_eq!(m.parents, SMAL_PARENTS);
    let (_, kt) = expected("kintree_table");
    assert_eq!(kt[0], 4294967295.0);
    for (j, &p) in m.parents.iter().enumerate().skip(1) {
        assert_eq!(p as f64, kt[j]);
    }
    assert_eq!(m.joint_names, SMAL_JOINT_NAMES);
    assert!(m.sym_idx.is_none() && m.families.is_empty() && m.pose_prior.is_none());
}

#[test]
fn both_pickles_reproduce_expected_npz_bit_exactly() {
    smalpets_core::needs_shared!();
    for file in ["smal_layout_py2.pkl", "smal_layout_py3.pkl"] {
        let a = pickle::read_smal_arrays(&fixture(file)).unwrap();
        assert_array(&a.v_template, "v_template");
        assert_array(&a.f, "f");
        assert_array(&a.shapedirs, "shapedirs");
        assert_array(&a.posedirs, "posedirs");
        assert_array(&a.weights, "weights");
        assert_array(&a.kintree_table, "kintree_table");
        assert_array(a.j.as_ref().unwrap(), "J");
        assert!(matches!(a.f.data, ArrayData::UInt(_)), "f is uint32");
        let (shape, jr) = expected("J_regressor_dense");
        assert_eq!([a.j_regressor.rows, a.j_regressor.cols], shape[..]);
        assert!(a.j_regressor.by_column, "csc_matrix");
        assert_eq!(bits(&a.j_regressor.to_dense()), bits(&jr));
        assert_eq!(a.bs_style.as_deref(), Some("lbs"));
        assert_eq!(a.bs_type.as_deref(), Some("lrotmin"));
        assert!(a.other_keys.is_empty(), "{:?}", a.other_keys);
    }
}

#[test]
fn both_pickles_load_as_the_same_body_model() {
    smalpets_core::needs_shared!();
    let py2 = pickle::load_smal_pickle(&fixture("smal_layout_py2.pkl")).unwrap();
    let mut py3 = pickle::load_smal_pickle(&fixture("smal_layout_py3.pkl")).unwrap();
    assert_eq!(py2.name, "smal_layout_py2");
    check_model(&py2);
    check_model(&py3);
    py3.name = py2.name.clone();
    assert_eq!(py2, py3);
}

fn bytes(file: &str) -> Vec<u8> {
    std::fs::read(fixture(file)).unwrap()
}

fn replace(haystack: &[u8], from: &[u8], to: &[u8]) -> Vec<u8> {
    let at = haystack
        .windows(from.len())
        .position(|w| w == from)
        .expect("pattern in fixture");
    [&haystack[..at], to, &haystack[at + from.len()..]].concat()
}

#[test]
fn a_missing_key_is_named() {
    smalpets_core::needs_shared!();
    for file in ["smal_layout_py2.pkl", "smal_layout_py3.pkl"] {
        // Same length, so no offsets move: the dict now has `posedirz` and no `posedirs`.
        let b = replace(&bytes(file), b"posedirs", b"posedirz");
        let p = Path::new(file);
        let e = pickle::smal_pickle_from_bytes(&b, p).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!("{file}: the SMAL pickle has no `posedirs` key")
        );
        let b = replace(&bytes(file), b"J_regressor", b"J_regressorX");
        let b = match file {
            // Fix up the one-byte length of the py2 SHORT_BINSTRING / 4-byte py3 BINUNICODE.
            "smal_layout_py2.pkl" => replace(&b, b"U\x0bJ_regressorX", b"U\x0cJ_regressorX"),
            _ => replace(&b, b"X\x0b\0\0\0J_regressorX", b"X\x0c\0\0\0J_regressorX"),
        };
        let e = pickle::smal_arrays_from_bytes(&b, p).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!("{file}: the SMAL pickle has no `J_regressor` key")
        );
    }
}

#[test]
fn an_unexpected_global_is_refused() {
    smalpets_core::needs_shared!();
    for file in ["smal_layout_py2.pkl", "smal_layout_py3.pkl"] {
        let b = replace(&bytes(file), b"chumpy.ch\nCh\n", b"os\nsystem\n");
        let e = pickle::smal_pickle_from_bytes(&b, Path::new("m.pkl")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "m.pkl: unexpected Python global `os.system` in the pickle; refusing to load it"
        );
    }
    // A classic exploit: `posix.system('echo pwned')` via REDUCE; it must be refused before
    // anything could be called.
    let evil = b"\x80\x02cposix\nsystem\nq\x00U\x0aecho pwnedq\x01\x85q\x02Rq\x03.";
    let e = pickle::smal_arrays_from_bytes(evil, Path::new("evil.pkl")).unwrap_err();
    assert_eq!(
        e.to_string(),
        "evil.pkl: unexpected Python global `posix.system` in the pickle; refusing to load it"
    );
}

#[test]
fn a_pickle_of_something_else_is_not_a_model() {
    smalpets_core::needs_shared!();
    let e = pickle::smal_arrays_from_bytes(b"\x80\x02]q\x00.", Path::new("l.pkl")).unwrap_err();
    assert_eq!(
        e.to_string(),
        "l.pkl: the pickle holds a list, not the dict of a SMAL model"
    );
    // A wrongly shaped array names the key.
    let b = replace(
        &bytes("smal_layout_py2.pkl"),
        b"K\x01K\x18K\x03\x86",
        b"K\x01K\x03K\x18\x86",
    );
    let e = pickle::smal_arrays_from_bytes(&b, Path::new("s.pkl")).unwrap_err();
    assert_eq!(
        e.to_string(),
        "s.pkl: `v_template` in the SMAL pickle has shape [3, 24], expected (_, 3)"
    );
}

#[test]
fn every_truncation_is_an_error() {
    smalpets_core::needs_shared!();
    for file in ["smal_layout_py2.pkl", "smal_layout_py3.pkl"] {
        let b = bytes(file);
        let cuts = (0..600)
            .chain((600..b.len()).step_by(89))
            .chain([b.len() - 1]);
        for n in cuts {
            let e = pickle::smal_pickle_from_bytes(&b[..n], Path::new(file)).unwrap_err();
            let msg = e.to_string();
            assert!(
                msg.starts_with(&format!("{file}: the pickle is truncated or corrupt")),
                "cut at {n}: {msg}"
            );
        }
    }
}

#[test]
fn flipped_bytes_never_panic() {
    smalpets_core::needs_shared!();
    let b = bytes("smal_layout_py2.pkl");
    // The first 158 bytes are opcodes and headers (the first array's data starts there).
    let head = 158;
    let mut head_errors = 0;
    let positions = (0..head).chain((head..b.len()).step_by(97));
    for i in positions {
        for x in [0xff, 0x01, 0x80] {
            let mut c = b.clone();
            c[i] ^= x;
            // Ok (e.g. a flip inside array data or a memo index) or a sentence naming the
            // file; never a panic.
            if let Err(e) = pickle::smal_pickle_from_bytes(&c, Path::new("f.pkl")) {
                assert!(e.to_string().starts_with("f.pkl"), "{e}");
                head_errors += usize::from(i < head);
            }
        }
    }
    // Most flips among the opcodes must be caught.
    assert!(
        head_errors > 3 * head / 2,
        "{head_errors} of {} caught",
        3 * head
    );
}

/// Writes a tiny SMAL-style dict (4 vertices, 2 joints) with Python's own pickler at every
/// protocol 0–5, with the awkward array forms numpy produces: Fortran order, big-endian,
/// int64 indices with -1 for the root, `_codecs.encode` (protocols 0–2), `_frombuffer` +
/// `BYTEARRAY8` (protocol 5). Needs python3 with numpy; skipped without it unless checkers
/// are required.
const WRITE_PROTOCOLS: &str = r#"
import numpy as np, pickle, sys
d = {
    'v_template': np.arange(12, dtype='f8').reshape(4, 3) * 0.5,
    'f': np.array([[0, 1, 2], [0, 2, 3]], dtype='i8'),
    'shapedirs': np.arange(24, dtype='f8').reshape(4, 3, 2) * 0.01,
    'posedirs': np.asfortranarray(np.arange(108, dtype='f8').reshape(4, 3, 9) * 0.001),
    'weights': np.array([[1, 0], [0.5, 0.5], [0.25, 0.75], [0, 1]], dtype='>f8'),
    'J_regressor': np.array([[0.5, 0.5, 0, 0], [0, 0, 0.5, 0.5]], dtype='f4'),
    'kintree_table': np.array([[-1, 0], [0, 1]], dtype='i8'),
    'bs_style': 'lbs',
    'extra': {'note': np.float64(1.5), 'flags': {1, 2}},
}
for p in range(6):
    with open(f'{sys.argv[1]}/p{p}.pkl', 'wb') as f:
        pickle.dump(d, f, protocol=p)
"#;

#[test]
fn every_protocol_python_writes_loads_the_same() {
    let dir = tempfile::tempdir().unwrap();
    // Whether python3 with numpy is here is asked on its own, so that a failure of the
    // script itself (a bug in this test) fails the test instead of skipping it.
    let probe = std::process::Command::new("python3")
        .args(["-c", "import numpy, pickle"])
        .output();
    if !probe.is_ok_and(|o| o.status.success()) {
        assert!(
            !smalpets_core::testdata::checkers_required(),
            "python3 with numpy is required"
        );
        eprintln!("skipped: python3 with numpy is not available");
        return;
    }
    let out = std::process::Command::new("python3")
        .args(["-c", WRITE_PROTOCOLS])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "the pickle-writing script failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let want_v: Vec<f32> = (0..12).map(|i| i as f32 * 0.5).collect();
    // shapedirs V×3×K = (i*0.01) at flat index (v*3+c)*2+k, ours is k-major.
    let want_sd: Vec<f32> = (0..24)
        .map(|i| (((i % 12) * 2 + i / 12) as f64 * 0.01) as f32)
        .collect();
    let want_pd: Vec<f32> = (0..108)
        .map(|i| (((i % 12) * 9 + i / 12) as f64 * 0.001) as f32)
        .collect();
    for p in 0..6 {
        let path = dir.path().join(format!("p{p}.pkl"));
        let a = pickle::read_smal_arrays(&path).unwrap_or_else(|e| panic!("protocol {p}: {e}"));
        assert_eq!(a.other_keys, ["extra"], "protocol {p}");
        let m = pickle::load_smal_pickle(&path).unwrap_or_else(|e| panic!("protocol {p}: {e}"));
        assert_eq!(m.v_template, want_v, "protocol {p}");
        assert_eq!(m.faces, [[0, 1, 2], [0, 2, 3]], "protocol {p}");
        assert_eq!(m.shapedirs, want_sd, "protocol {p}");
        assert_eq!(m.posedirs.as_deref(), Some(&want_pd[..]), "protocol {p}");
        assert_eq!(
            m.weights.to_dense(2),
            [1.0, 0.0, 0.5, 0.5, 0.25, 0.75, 0.0, 1.0],
            "protocol {p}"
        );
        assert_eq!(m.weights.values.len(), 6, "protocol {p}: zeros dropped");
        assert_eq!(
            m.j_regressor.to_dense(4),
            [0.5, 0.5, 0.0, 0.0, 0.0, 0.0, 0.5, 0.5],
            "protocol {p}"
        );
        assert_eq!(m.parents, [-1, 0], "protocol {p}");
        assert_eq!(m.joint_names, ["joint0", "joint1"], "protocol {p}");
    }
}

/// A protocol-2 pickle of a dict of float64 arrays, written the way Python 2 numpy writes
/// them (`_reconstruct` + `BUILD`, `BINSTRING` data), optionally wrapping values in a
/// chumpy `Ch` or a list.
enum Val<'a> {
    Array(&'a [usize], &'a [f64]),
    Ch(&'a [usize], &'a [f64]),
    List(Vec<Val<'a>>),
}

fn write_val(b: &mut Vec<u8>, v: &Val) {
    match v {
        Val::Array(shape, data) => {
            b.extend_from_slice(b"cnumpy.core.multiarray\n_reconstruct\ncnumpy\nndarray\nK\x00\x85U\x01b\x87R(K\x01(");
            for &d in *shape {
                b.push(b'J');
                b.extend_from_slice(&(d as i32).to_le_bytes());
            }
            b.extend_from_slice(b"tcnumpy\ndtype\nU\x02f8\x89\x88\x87R(K\x03U\x01<NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00tb\x89T");
            b.extend_from_slice(&((data.len() * 8) as u32).to_le_bytes());
            data.iter()
                .for_each(|x| b.extend_from_slice(&x.to_le_bytes()));
            b.extend_from_slice(b"tb");
        }
        Val::Ch(shape, data) => {
            b.extend_from_slice(b"cchumpy.ch\nCh\n)\x81}(U\x01x");
            write_val(b, &Val::Array(shape, data));
            b.extend_from_slice(b"ub");
        }
        Val::List(items) => {
            b.extend_from_slice(b"](");
            items.iter().for_each(|i| write_val(b, i));
            b.push(b'e');
        }
    }
}

fn write_dict(entries: &[(&str, Val)]) -> Vec<u8> {
    let mut b = b"\x80\x02}(".to_vec();
    for (k, v) in entries {
        b.push(b'U');
        b.push(k.len() as u8);
        b.extend_from_slice(k.as_bytes());
        write_val(&mut b, v);
    }
    b.extend_from_slice(b"u.");
    b
}

#[test]
fn shape_family_and_pose_priors_load() {
    let dir = tempfile::tempdir().unwrap();
    // Five families of 2 coefficients: means as one 5×2 array, covariances as a list.
    let means: Vec<f64> = (0..10).map(|i| i as f64 * 0.5).collect();
    let covs: Vec<Vec<f64>> = (0..5)
        .map(|f| vec![1.0 + f as f64, 0.1, 0.1, 2.0])
        .collect();
    let data = write_dict(&[
        ("cluster_means", Val::Array(&[5, 2], &means)),
        (
            "cluster_cov",
            Val::List(covs.iter().map(|c| Val::Array(&[2, 2], c)).collect()),
        ),
    ]);
    let path = dir.path().join("data.pkl");
    std::fs::write(&path, data).unwrap();
    let fams = pickle::load_smal_families(&path).unwrap();
    let names: Vec<&str> = fams.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, pickle::SMAL_FAMILY_NAMES);
    assert_eq!(fams[1].mean, [1.0, 1.5]);
    assert_eq!(fams[4].cov, [5.0, 0.1, 0.1, 2.0]);

    let pic: Vec<f64> = (0..9).map(|i| if i % 4 == 0 { 2.0 } else { 0.0 }).collect();
    let prior = write_dict(&[
        ("mean_pose", Val::Array(&[3], &[0.1, 0.2, 0.3])),
        ("pic", Val::Ch(&[3, 3], &pic)),
    ]);
    let path = dir.path().join("prior.pkl");
    std::fs::write(&path, &prior).unwrap();
    let p = pickle::load_smal_pose_prior(&path).unwrap();
    assert_eq!(p.mean, [0.1, 0.2, 0.3]);
    assert_eq!(p.pic, f32s(&pic));

    // Sizes must agree.
    let bad = write_dict(&[
        ("mean_pose", Val::Array(&[2], &[0.1, 0.2])),
        ("pic", Val::Ch(&[3, 3], &pic)),
    ]);
    std::fs::write(&path, bad).unwrap();
    let e = pickle::load_smal_pose_prior(&path).unwrap_err().to_string();
    assert!(
        e.ends_with("`pic` in the SMAL pickle has 9 values, expected 2 × 2 for a mean of 2"),
        "{e}"
    );
}
