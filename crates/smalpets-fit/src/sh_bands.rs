//! Both stages optimise an SH colour as two Adam groups, the DC band and the higher bands,
//! each with its own learning rate (as 3DGS does), while the rasterizer takes them
//! interleaved per Gaussian (`Gaussians::sh`). These convert between the two layouts
//! into buffers the caller keeps, since they run on every step.

use smalpets_splat::gaussians::sh_coeffs;

/// Interleaves DC and higher bands into `sh`, in the `Gaussians::sh` layout.
pub fn merge(dc: &[f32], rest: &[f32], degree: usize, sh: &mut Vec<f32>) {
    let r = 3 * (sh_coeffs(degree) - 1);
    sh.clear();
    for i in 0..dc.len() / 3 {
        sh.extend_from_slice(&dc[3 * i..3 * i + 3]);
        sh.extend_from_slice(&rest[r * i..r * (i + 1)]);
    }
}

/// Splits a `Gaussians::sh`-layout array into DC and higher bands.
pub fn split(sh: &[f32], degree: usize, dc: &mut Vec<f32>, rest: &mut Vec<f32>) {
    let c = sh_coeffs(degree);
    dc.clear();
    rest.clear();
    for chunk in sh.chunks_exact(3 * c) {
        dc.extend_from_slice(&chunk[..3]);
        rest.extend_from_slice(&chunk[3..]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_then_merge_gives_back_the_interleaved_layout() {
        for degree in 0..=3 {
            let n = 5;
            let sh: Vec<f32> = (0..3 * sh_coeffs(degree) * n).map(|i| i as f32).collect();
            let (mut dc, mut rest, mut back) = (Vec::new(), Vec::new(), vec![7.0]);
            split(&sh, degree, &mut dc, &mut rest);
            assert_eq!(dc.len(), 3 * n);
            assert_eq!(
                dc[3..6],
                sh[3 * sh_coeffs(degree)..3 * sh_coeffs(degree) + 3]
            );
            merge(&dc, &rest, degree, &mut back);
            assert_eq!(back, sh, "degree {degree}");
        }
    }
}
