//! The photo fit's pose terms: how far the body leans off the scene's up, and how far it
//! is from standing on the ground. The silhouette loss itself is
//! [`smalpets_fit::silhouette`]'s, shared with the multi-view body fit.

use smalpets_smal::rotation::{rodrigues, rodrigues_backward};

/// How far a body leans off the scene's up: 1 − u·(R e_z) for global orientation `w`
/// (axis-angle, R its rotation) and the scene's up `u` in the same space; adds `weight`
/// times its gradient with respect to `w` into `grad`. One view leaves a body free to
/// lean towards or away from the camera (its outline barely changes), and a leaning body
/// makes a leaning avatar; animals stand, sit and lie with their back up.
pub fn lean_loss(w: [f32; 3], up: [f32; 3], weight: f32, grad: &mut [f32; 3]) -> f32 {
    let w = w.map(f64::from);
    let r = rodrigues(w);
    let u = up.map(f64::from);
    let loss = 1.0 - (0..3).map(|i| u[i] * r[i][2]).sum::<f64>();
    let mut g = [[0.0; 3]; 3];
    for i in 0..3 {
        g[i][2] = -u[i];
    }
    for (gi, d) in grad.iter_mut().zip(rodrigues_backward(w, &g)) {
        *gi += weight * d as f32;
    }
    weight * loss as f32
}

/// How far a body is from standing on the ground: its foot joints `feet` off one level,
/// and any other joint below that level. With heights h = u·J along the scene's up `u`
/// (posed joints `joints`, flat `J × 3`) and h̄ the feet's mean,
/// `(Σ_feet (h_i − h̄)² + Σ_others max(0, h̄ − h_j)²) / norm`; adds `weight` times its
/// gradient with respect to the joints into `grad`. Standing, sitting and lying, an
/// animal has its feet on the ground and nothing under it; one view does not show it
/// (the far half of a body seen from the front can rise or sink behind the near half
/// without changing the outline), and a body fitted without this term rears up, its hind
/// half and tail hanging behind the chest. `norm` (the feet's squared spread at rest)
/// makes the term scale-free.
pub fn ground_loss(
    joints: &[f32],
    feet: &[usize],
    up: [f32; 3],
    norm: f32,
    weight: f32,
    grad: &mut [f32],
) -> f32 {
    if feet.is_empty() {
        return 0.0;
    }
    let height = |j: usize| (0..3).map(|k| up[k] * joints[3 * j + k]).sum::<f32>();
    let n = feet.len() as f32;
    let ground = feet.iter().map(|&j| height(j)).sum::<f32>() / n;
    let scale = weight / norm;
    let mut add = |j: usize, c: f32| {
        for k in 0..3 {
            grad[3 * j + k] += scale * c * up[k];
        }
    };
    let mut loss = 0.0;
    for &j in feet {
        let d = height(j) - ground;
        loss += d * d;
        // The mean's own share of this sum's gradient is zero over the feet.
        add(j, 2.0 * d);
    }
    for j in (0..joints.len() / 3).filter(|j| !feet.contains(j)) {
        let below = ground - height(j);
        if below > 0.0 {
            loss += below * below;
            add(j, -2.0 * below);
            for &f in feet {
                add(f, 2.0 * below / n);
            }
        }
    }
    scale * loss
}

#[cfg(test)]
mod tests {
    use super::*;
    use smalpets_core::rng::{Rng, seeded};

    #[test]
    fn ground_gradient_matches_finite_differences_and_a_body_standing_on_it_is_free() {
        let mut r = seeded(8);
        let joints: Vec<f32> = (0..24).map(|_| r.random::<f32>() - 0.5).collect();
        let (feet, up) = ([1, 3, 4, 5], [0.0, -0.98, -0.17]);
        let mut g = vec![0.0; joints.len()];
        let l = ground_loss(&joints, &feet, up, 0.3, 0.7, &mut g);
        assert!(l > 0.0);
        let height = |j: usize| (0..3).map(|k| up[k] * joints[3 * j + k]).sum::<f32>();
        let ground = feet.iter().map(|&j| height(j)).sum::<f32>() / 4.0;
        assert!(
            [0, 2, 6, 7].iter().any(|&j| height(j) < ground),
            "some joint is below the feet, so the hinge is tested"
        );
        for i in 0..joints.len() {
            let h = 1e-3;
            let (mut jp, mut jm) = (joints.clone(), joints.clone());
            jp[i] += h;
            jm[i] -= h;
            let mut scratch = vec![0.0; joints.len()];
            let fd = (ground_loss(&jp, &feet, up, 0.3, 0.7, &mut scratch)
                - ground_loss(&jm, &feet, up, 0.3, 0.7, &mut scratch))
                / (2.0 * h);
            assert!((fd - g[i]).abs() < 2e-3, "d/dj{i}: {fd} vs {}", g[i]);
        }
        // Feet anywhere on one plane across the up, the rest above it: free.
        let u = glam::Vec3::from(up).normalize();
        let (a, b) = u.any_orthonormal_pair();
        let on_ground: Vec<f32> = (0..8)
            .flat_map(|i| {
                let lift = if feet.contains(&i) {
                    0.0
                } else {
                    0.1 * i as f32
                };
                ((0.4 + lift) * u + (i as f32 * 0.3) * a - (i as f32 * 0.1) * b).to_array()
            })
            .collect();
        let l = ground_loss(&on_ground, &feet, u.to_array(), 0.3, 1.0, &mut [0.0; 24]);
        assert!(l.abs() < 1e-6, "{l}");
    }

    #[test]
    fn lean_gradient_matches_finite_differences_and_upright_is_free() {
        let up = [0.0, -0.98, -0.17];
        let w = [0.4, -1.1, 0.7];
        let mut g = [0.0; 3];
        let l = lean_loss(w, up, 0.5, &mut g);
        assert!(l > 0.0);
        for k in 0..3 {
            let h = 1e-3;
            let (mut wp, mut wm) = (w, w);
            wp[k] += h;
            wm[k] -= h;
            let fd = (lean_loss(wp, up, 0.5, &mut [0.0; 3])
                - lean_loss(wm, up, 0.5, &mut [0.0; 3]))
                / (2.0 * h);
            assert!((fd - g[k]).abs() < 1e-3, "d/dw{k}: {fd} vs {}", g[k]);
        }
        // A body whose up is the scene's up costs nothing, whatever its heading.
        let upright =
            glam::Quat::from_rotation_arc(glam::Vec3::Z, glam::Vec3::from(up).normalize())
                * glam::Quat::from_rotation_z(1.2);
        let upright = upright.to_scaled_axis().to_array();
        let l = lean_loss(
            upright,
            glam::Vec3::from(up).normalize().to_array(),
            1.0,
            &mut [0.0; 3],
        );
        assert!(l.abs() < 1e-6, "{l}");
    }
}
