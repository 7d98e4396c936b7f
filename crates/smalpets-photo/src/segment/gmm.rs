//! Full-covariance Gaussian mixtures over Lab colours, learnt the GrabCut way (Rother et
//! al. 2004): k-means starts the components, then every round assigns each pixel to its
//! most likely component and re-estimates weights, means and covariances from those hard
//! assignments. Hard assignment keeps a round one pass over the pixels, which matters more
//! here than the small gain of soft EM.

use super::color::Lab;

/// Added to every covariance diagonal (Lab units²): keeps flat-coloured regions (a studio
/// backdrop, JPEG-posterised sky) from giving singular components.
pub(super) const COV_FLOOR: f32 = 4.0;

#[derive(Clone, Debug)]
struct Component {
    mean: Lab,
    inv_cov: [[f32; 3]; 3],
    /// log(weight) − ½ log det Σ − 3/2 log 2π.
    log_norm: f32,
}

/// A Gaussian mixture over colours.
#[derive(Clone, Debug)]
pub struct Gmm {
    comps: Vec<Component>,
}

impl Gmm {
    /// Fits at most `k` components to `samples`: from k-means when `previous` is `None`,
    /// else from `previous`'s hard assignment (one GrabCut round). `None` without samples.
    pub fn fit(samples: &[Lab], k: usize, previous: Option<&Gmm>) -> Option<Gmm> {
        if samples.is_empty() {
            return None;
        }
        let labels = match previous {
            Some(g) => samples.iter().map(|c| g.best_component(c)).collect(),
            None => kmeans(samples, k.min(samples.len())),
        };
        let n = labels.iter().copied().max().unwrap_or(0) + 1;
        let total = samples.len() as f64;
        let comps = (0..n)
            .filter_map(|l| {
                let (count, m, mut cov) = moments(samples, &labels, l);
                if count == 0.0 {
                    return None;
                }
                for r in 0..3 {
                    cov[r][r] += f64::from(COV_FLOOR);
                }
                let (inv, det) = invert3(&cov);
                Some(Component {
                    mean: m.map(|v| v as f32),
                    inv_cov: inv.map(|row| row.map(|v| v as f32)),
                    log_norm: ((count / total).ln()
                        - 0.5 * det.ln()
                        - 1.5 * (2.0 * std::f64::consts::PI).ln())
                        as f32,
                })
            })
            .collect();
        Some(Gmm { comps })
    }

    fn component_log_density(comp: &Component, c: &Lab) -> f32 {
        let d = [
            c[0] - comp.mean[0],
            c[1] - comp.mean[1],
            c[2] - comp.mean[2],
        ];
        comp.log_norm - 0.5 * quad_form(&d, &comp.inv_cov)
    }

    /// The index of the component most likely to have produced `c`.
    pub fn best_component(&self, c: &Lab) -> usize {
        let mut best = (0, f32::NEG_INFINITY);
        for (i, comp) in self.comps.iter().enumerate() {
            let l = Self::component_log_density(comp, c);
            if l > best.1 {
                best = (i, l);
            }
        }
        best.0
    }

    /// −log p(c) under the mixture.
    pub fn neg_log_likelihood(&self, c: &Lab) -> f32 {
        let ls: Vec<f32> = self
            .comps
            .iter()
            .map(|comp| Self::component_log_density(comp, c))
            .collect();
        let m = ls.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        -(m + ls.iter().map(|l| (l - m).exp()).sum::<f32>().ln())
    }
}

/// dᵀ M d.
pub(super) fn quad_form(d: &Lab, m: &[[f32; 3]; 3]) -> f32 {
    let mut q = 0.0;
    for r in 0..3 {
        for s in 0..3 {
            q += d[r] * m[r][s] * d[s];
        }
    }
    q
}

/// Inverse and determinant of a symmetric positive-definite 3×3 matrix (rows).
pub(super) fn invert3(m: &[[f64; 3]; 3]) -> ([[f64; 3]; 3], f64) {
    // Rows in, rows out: glam is column-major, and the transpose of a symmetric
    // matrix is itself, so its columns are our rows either way.
    let g = glam::DMat3::from_cols_array_2d(m);
    (g.inverse().to_cols_array_2d(), g.determinant())
}

/// Orchard–Bouman colour quantisation (the initialisation of the GrabCut paper): starting
/// from one cluster, split the cluster of largest variance along its principal axis at its
/// mean, until there are `k`. Deterministic, and unlike farthest-point seeding not pulled
/// towards outliers (a specular highlight, a JPEG block).
fn kmeans(samples: &[Lab], k: usize) -> Vec<usize> {
    let mut labels = vec![0usize; samples.len()];
    let mut clusters = 1;
    while clusters < k {
        let mut best: Option<(f64, usize, [f64; 3], [f64; 3])> = None;
        for c in 0..clusters {
            let (n, mean, cov) = moments(samples, &labels, c);
            if n < 2.0 {
                continue;
            }
            let (val, axis) = principal_axis(&cov);
            if best.is_none_or(|b| val > b.0) {
                best = Some((val, c, mean, axis));
            }
        }
        let Some((val, c, mean, axis)) = best else {
            break;
        };
        if val <= 1e-6 {
            break;
        }
        for (l, s) in labels.iter_mut().zip(samples) {
            let side: f64 = (0..3).map(|r| (f64::from(s[r]) - mean[r]) * axis[r]).sum();
            if *l == c && side > 0.0 {
                *l = clusters;
            }
        }
        clusters += 1;
    }
    labels
}

/// Count, mean and covariance of the samples labelled `c`.
fn moments(samples: &[Lab], labels: &[usize], c: usize) -> (f64, [f64; 3], [[f64; 3]; 3]) {
    let (mut n, mut sum, mut prod) = (0.0f64, [0f64; 3], [[0f64; 3]; 3]);
    for (s, _) in samples.iter().zip(labels).filter(|(_, l)| **l == c) {
        n += 1.0;
        for r in 0..3 {
            sum[r] += f64::from(s[r]);
            for q in 0..3 {
                prod[r][q] += f64::from(s[r]) * f64::from(s[q]);
            }
        }
    }
    let mean = sum.map(|v| v / n.max(1.0));
    let cov = std::array::from_fn(|r| {
        std::array::from_fn(|q| prod[r][q] / n.max(1.0) - mean[r] * mean[q])
    });
    (n, mean, cov)
}

/// Largest eigenvalue and its unit eigenvector of a symmetric 3×3 matrix (power iteration).
fn principal_axis(m: &[[f64; 3]; 3]) -> (f64, [f64; 3]) {
    let mut v = [1.0, 0.7, 0.4];
    let mut val = 0.0;
    for _ in 0..50 {
        let u: [f64; 3] = std::array::from_fn(|r| (0..3).map(|q| m[r][q] * v[q]).sum());
        val = u.iter().map(|x| x * x).sum::<f64>().sqrt();
        if val <= 0.0 {
            return (0.0, v);
        }
        v = u.map(|x| x / val);
    }
    (val, v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_colour_clusters_get_two_components_and_the_right_likelihoods() {
        let mut s = Vec::new();
        for i in 0..200 {
            let e = (i % 7) as f32 - 3.0;
            s.push([20.0 + e, 10.0 - e, 5.0]);
            s.push([80.0 - e, -20.0, 30.0 + e]);
        }
        let g = Gmm::fit(&s, 2, None).unwrap();
        assert_ne!(
            g.best_component(&[20.0, 10.0, 5.0]),
            g.best_component(&[80.0, -20.0, 30.0])
        );
        let g2 = Gmm::fit(&s, 2, Some(&g)).unwrap();
        assert!(
            g2.neg_log_likelihood(&[20.0, 10.0, 5.0]) < g2.neg_log_likelihood(&[50.0, 0.0, 0.0])
        );
        // A mixture of one tight blob is a normalised Gaussian: its density at the mean is
        // (2π)^{-3/2} |Σ|^{-1/2} with Σ = COV_FLOOR · I.
        let one = Gmm::fit(&[[50.0, 0.0, 0.0]; 10], 3, None).unwrap();
        let expect = 1.5 * (2.0 * std::f32::consts::PI).ln() + 1.5 * COV_FLOOR.ln();
        assert!((one.neg_log_likelihood(&[50.0, 0.0, 0.0]) - expect).abs() < 1e-4);
    }
}
