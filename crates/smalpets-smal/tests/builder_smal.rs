//! The model builder on real SMAL topology (`../shared/data/smal`, read in place, never
//! copied): template, faces, part labels, the reconstructed kinematic tree and the five
//! family meshes go in through the same file reader `smalpets model build` uses; the
//! built model must pose like a SMAL model should (issue 2, item 5).

mod common;

use common::pose;
use smalpets_core::testdata::shared;
use smalpets_smal::BodyModel;
use smalpets_smal::builder::inputs::{BuildFiles, read_build_input};
use smalpets_smal::builder::{BuildOptions, BuildReport, ShapeBasis, build_model};

fn build() -> (BodyModel, BuildReport, smalpets_smal::builder::BuildInput) {
    let files = BuildFiles {
        template: shared("data/smal/smal_template_topology.npz"),
        parents: shared("data/smal/smal_kintree_reconstructed.npz"),
        name: "smal test build".into(),
        ..Default::default()
    };
    let input = read_build_input(&files).expect("read the shared SMAL arrays");
    let (model, report) = build_model(&input, &BuildOptions::default()).expect("build");
    model
        .validate(&files.template)
        .expect("the built model passes the model-file validation");
    (model, report, input)
}

fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

#[test]
fn smal_build_reproduces_template_families_and_bends_locally_and_symmetrically() {
    smalpets_core::needs_shared!();
    let (model, report, input) = build();
    let nv = model.num_verts();
    let nj = model.num_joints();
    assert_eq!((nv, model.num_faces(), nj), (3889, 7774, 35));
    let size = report.body_size;

    // Zero pose, zero β: the template.
    let rest = pose(&model, &[], &vec![0.0; 3 * nj]);
    let e0 = max_abs_diff(&rest, &model.v_template);
    println!("zero pose vs template: max error {e0:.3e} (body size {size:.3})");
    assert!(e0 <= 1e-6 * size);

    // Every family mesh is some β: least squares against the model's shapedirs.
    let ShapeBasis::Examples(examples) = &input.shapes else {
        panic!("the topology file's family meshes were not picked up")
    };
    assert_eq!(examples.len(), 5);
    let k = model.num_betas();
    assert_eq!(k, 5, "five independent family meshes give five directions");
    let dim = 3 * nv;
    let s = &model.shapedirs;
    for ex in examples {
        let mut ata = vec![0f64; k * k];
        let mut atb = vec![0f64; k];
        for a in 0..k {
            for b in 0..k {
                ata[a * k + b] = (0..dim)
                    .map(|x| s[a * dim + x] as f64 * s[b * dim + x] as f64)
                    .sum();
            }
            atb[a] = (0..dim)
                .map(|x| s[a * dim + x] as f64 * (ex.vertices[x] - model.v_template[x]) as f64)
                .sum();
        }
        let beta: Vec<f32> = solve(&mut ata, &mut atb, k)
            .iter()
            .map(|&x| x as f32)
            .collect();
        let posed = pose(&model, &beta, &vec![0.0; 3 * nj]);
        let e = max_abs_diff(&posed, &ex.vertices);
        println!(
            "family {:?}: β = {beta:.3?}, max vertex error {e:.3e} = {:.2e} × body size",
            ex.name,
            e / size
        );
        assert!(e < 1e-4 * size);
    }

    common::assert_left_front_leg_bends_alone(&model);

    // Mirror-symmetric poses give mirror-symmetric meshes under the detected sym_idx,
    // which equals the one shipped with the topology.
    let sym = model
        .sym_idx
        .as_ref()
        .expect("the SMAL template is mirror-symmetric");
    let shipped = shipped_sym_idx();
    let mismatched = sym.iter().zip(&shipped).filter(|(a, b)| a != b).count();
    println!(
        "detected sym_idx: max mirror error {:.3e}, {mismatched} entries differ from the shipped map",
        report.symmetry.as_ref().unwrap().max_error
    );
    assert_eq!(mismatched, 0);
    let e = common::mirrored_pose_error(&model, &[], 11);
    println!(
        "mirrored pose vs mirrored mesh, β = 0: max error {e:.3e} = {:.2e} × body size",
        e / size
    );
    // The template is mirror-symmetric only to 1.5e-4 (7e-5 of its size); every joint
    // of a chain (up to 8 deep, random angles up to 0.4 rad each) adds its own offset
    // rotated, so the posed mismatch grows to about ten times that. The quadruped's test
    // shows the same check at 1e-4 of body size for an exactly symmetric template.
    assert!(e < 1e-3 * size);
}

fn shipped_sym_idx() -> Vec<u32> {
    let mut z =
        npyz::npz::NpzArchive::open(shared("data/smal/smal_template_topology.npz")).unwrap();
    let f = z.by_name("sym_idx").unwrap().unwrap();
    f.into_vec::<i32>()
        .unwrap()
        .into_iter()
        .map(|x| x as u32)
        .collect()
}

/// Solves the small SPD system `a x = b` by Gaussian elimination with partial pivoting.
fn solve(a: &mut [f64], b: &mut [f64], n: usize) -> Vec<f64> {
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &k| a[i * n + c].abs().total_cmp(&a[k * n + c].abs()))
            .unwrap();
        for k in 0..n {
            a.swap(c * n + k, p * n + k);
        }
        b.swap(c, p);
        for r in c + 1..n {
            let f = a[r * n + c] / a[c * n + c];
            for k in c..n {
                a[r * n + k] -= f * a[c * n + k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|k| a[r * n + k] * x[k]).sum();
        x[r] = (b[r] - s) / a[r * n + r];
    }
    x
}
