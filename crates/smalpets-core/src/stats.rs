//! Summary statistics the reports share.

/// The 99th percentile of `v` (sorted in place; NaN sorts last), `empty` when `v` is
/// empty: the value the fit's and the animation guard's reports give beside the worst.
pub fn p99(v: &mut [f32], empty: f32) -> f32 {
    v.sort_by(f32::total_cmp);
    v.get(((v.len() as f32 * 0.99) as usize).min(v.len().saturating_sub(1)))
        .copied()
        .unwrap_or(empty)
}

/// Peak resident set size of this process in MB (Linux `VmHWM`; 0 elsewhere).
pub fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
            line.split_whitespace().nth(1)?.parse::<f64>().ok()
        })
        .map_or(0.0, |kb| kb / 1024.0)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_99th_percentile_of_a_hundred_and_one_values_is_the_hundredth() {
        let mut v: Vec<f32> = (0..=100).rev().map(|i| i as f32).collect();
        assert_eq!(super::p99(&mut v, -1.0), 99.0);
        assert_eq!(super::p99(&mut [], -1.0), -1.0);
    }
}
