//! Adam over flat f32 parameter arrays, one learning rate per array ("group").
//!
//! Gaussian trainers keep parameters as structure-of-arrays (`means`, `log_scales`, ...),
//! so each array is a group with its own learning rate, and densification resizes groups
//! row by row ([`Adam::retain_rows`], [`Adam::push_rows`]) keeping the moments of the
//! rows that stay. The update is PyTorch's `torch.optim.Adam` (no weight decay,
//! bias-corrected, eps added to the corrected second-moment root). The update is
//! element-wise, so it runs in parallel over fixed-size chunks with the same result for
//! any thread count.

use rayon::prelude::*;

/// Parameters per parallel task of [`Adam::step`].
const CHUNK: usize = 16 * 1024;

/// Adam hyper-parameters shared by all groups.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AdamConfig {
    pub beta1: f32,
    pub beta2: f32,
    pub eps: f32,
}

impl Default for AdamConfig {
    /// The 3DGS settings: β = (0.9, 0.999), eps = 1e-15.
    fn default() -> Self {
        Self {
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-15,
        }
    }
}

/// The moments of one parameter array.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AdamGroup {
    /// Learning rate of this group (may be changed between steps, e.g. by a schedule).
    pub lr: f32,
    m: Vec<f32>,
    v: Vec<f32>,
}

impl AdamGroup {
    pub fn len(&self) -> usize {
        self.m.len()
    }

    pub fn is_empty(&self) -> bool {
        self.m.is_empty()
    }
}

/// An Adam optimiser over several flat parameter arrays.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Adam {
    pub config: AdamConfig,
    /// Steps taken so far (for the bias correction).
    pub step_count: u32,
    pub groups: Vec<AdamGroup>,
}

impl Adam {
    /// An optimiser with one group per `(learning rate, parameter count)`.
    pub fn new(config: AdamConfig, groups: &[(f32, usize)]) -> Self {
        Self {
            config,
            step_count: 0,
            groups: groups
                .iter()
                .map(|&(lr, len)| AdamGroup {
                    lr,
                    m: vec![0.0; len],
                    v: vec![0.0; len],
                })
                .collect(),
        }
    }

    /// One update of every group: `params[g]` and `grads[g]` must have the length of
    /// group g (a mismatch is a caller bug and panics).
    pub fn step(&mut self, params: &mut [&mut [f32]], grads: &[&[f32]]) {
        assert_eq!(
            params.len(),
            self.groups.len(),
            "one parameter array per group"
        );
        assert_eq!(
            grads.len(),
            self.groups.len(),
            "one gradient array per group"
        );
        self.step_count += 1;
        let AdamConfig { beta1, beta2, eps } = self.config;
        let t = self.step_count as i32;
        let bc1 = 1.0 - beta1.powi(t);
        let bc2_sqrt = (1.0 - beta2.powi(t)).sqrt();
        for ((group, p), g) in self.groups.iter_mut().zip(params.iter_mut()).zip(grads) {
            assert_eq!(p.len(), group.m.len(), "parameter array length");
            assert_eq!(g.len(), group.m.len(), "gradient array length");
            let step = group.lr / bc1;
            p.par_chunks_mut(CHUNK)
                .zip(g.par_chunks(CHUNK))
                .zip(group.m.par_chunks_mut(CHUNK))
                .zip(group.v.par_chunks_mut(CHUNK))
                .for_each(|(((p, g), m), v)| {
                    for (((p, &g), m), v) in p.iter_mut().zip(g).zip(m).zip(v) {
                        *m = beta1 * *m + (1.0 - beta1) * g;
                        *v = beta2 * *v + (1.0 - beta2) * g * g;
                        *p -= step * *m / ((*v).sqrt() / bc2_sqrt + eps);
                    }
                });
        }
    }

    /// Keeps the rows (of `stride` values) of group `g` where `keep[row]` is true.
    pub fn retain_rows(&mut self, g: usize, stride: usize, keep: &[bool]) {
        let group = &mut self.groups[g];
        assert_eq!(group.m.len(), stride * keep.len(), "one keep flag per row");
        for buf in [&mut group.m, &mut group.v] {
            let mut row = 0;
            buf.retain(|_| {
                let k = keep[row / stride];
                row += 1;
                k
            });
        }
    }

    /// Appends `rows × stride` parameters with zero moments to group `g`.
    pub fn push_rows(&mut self, g: usize, stride: usize, rows: usize) {
        let group = &mut self.groups[g];
        let len = group.m.len() + stride * rows;
        group.m.resize(len, 0.0);
        group.v.resize(len, 0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_step_moves_each_parameter_by_lr_against_its_gradient_sign() {
        let mut adam = Adam::new(AdamConfig::default(), &[(0.1, 2), (0.01, 1)]);
        let (mut a, mut b) = (vec![1.0f32, 1.0], vec![0.0f32]);
        adam.step(&mut [&mut a, &mut b], &[&[2.0, -3.0], &[0.5]]);
        assert!((a[0] - 0.9).abs() < 1e-6 && (a[1] - 1.1).abs() < 1e-6);
        assert!((b[0] + 0.01).abs() < 1e-6);
    }

    #[test]
    fn minimises_a_quadratic() {
        let mut adam = Adam::new(AdamConfig::default(), &[(0.05, 3)]);
        let mut x = vec![3.0f32, -2.0, 0.5];
        for _ in 0..500 {
            let g: Vec<f32> = x.iter().map(|&x| 2.0 * (x - 1.0)).collect();
            adam.step(&mut [&mut x], &[&g]);
        }
        assert!(x.iter().all(|&x| (x - 1.0).abs() < 1e-2), "{x:?}");
    }

    #[test]
    fn retain_and_push_rows_keep_the_right_moments() {
        let mut adam = Adam::new(AdamConfig::default(), &[(0.1, 6)]);
        let mut p = vec![0.0f32; 6];
        adam.step(&mut [&mut p], &[&[1.0, 1.0, 2.0, 2.0, 3.0, 3.0]]);
        adam.retain_rows(0, 2, &[true, false, true]);
        assert_eq!(adam.groups[0].m.len(), 4);
        assert!((adam.groups[0].m[2] - 0.3).abs() < 1e-6);
        adam.push_rows(0, 2, 1);
        assert_eq!(adam.groups[0].len(), 6);
        assert_eq!(adam.groups[0].m[5], 0.0);
    }
}
