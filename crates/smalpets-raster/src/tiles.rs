//! Binning: which Gaussians touch which 16×16 tile, front to back.
//!
//! The visible Gaussians are first put in depth order once (a stable LSD radix sort of
//! the keys `depth_bits << 32 | index`; depths are positive, since behind-near Gaussians
//! are culled, so the IEEE bits order like the values, and ties keep index order). A
//! counting sort by tile over that order (count, prefix-sum, scatter; the count and
//! scatter run in parallel over bands of tile rows) then gives each tile a contiguous,
//! already depth-ordered run: no per-tile sort. The order, and everything downstream, is
//! deterministic and independent of the thread count. The splats are copied into depth
//! order once; the scatter reads that copy sequentially and writes each tile's splats
//! into list order, so the tile kernels stream their list instead of chasing indices.

use crate::project::{Splat2d, TileRect, is_visible};
use rayon::prelude::*;

/// The per-tile, depth-sorted Gaussian lists of one render. Buffers are reused.
#[derive(Debug, Default)]
pub(crate) struct TileBins {
    /// `offsets[t]..offsets[t + 1]` is tile t's run in `ids` and `splats`.
    pub offsets: Vec<u32>,
    /// The index of each list entry's Gaussian.
    pub ids: Vec<u32>,
    /// Each list entry's splat.
    pub splats: Vec<Splat2d>,
    /// The visible splats in depth order.
    sorted: Vec<Splat2d>,
    /// The visible Gaussians' sort keys in depth order (the low 32 bits are the index),
    /// and the radix sort's scratch.
    order: Vec<u64>,
    scratch: Vec<u64>,
    /// The tile ranges of `order`, compact for the counting scans.
    rects: Vec<TileRect>,
}

/// Stable LSD radix sort of `keys` by their high 32 bits (8-bit digits; a pass where all
/// keys share the digit is skipped).
fn radix_sort_high_word(keys: &mut Vec<u64>, scratch: &mut Vec<u64>) {
    scratch.resize(keys.len(), 0);
    let mut counts = [[0u32; 256]; 4];
    for &k in keys.iter() {
        for (d, c) in counts.iter_mut().enumerate() {
            c[(k >> (32 + 8 * d)) as usize & 255] += 1;
        }
    }
    for (d, count) in counts.iter_mut().enumerate() {
        if count.iter().any(|&c| c as usize == keys.len()) {
            continue;
        }
        let mut sum = 0;
        for c in count.iter_mut() {
            (*c, sum) = (sum, sum + *c);
        }
        let shift = 32 + 8 * d;
        for &k in keys.iter() {
            let c = &mut count[(k >> shift) as usize & 255];
            scratch[*c as usize] = k;
            *c += 1;
        }
        std::mem::swap(keys, scratch);
    }
}

impl TileBins {
    /// Bins the visible splats (those with a non-empty tile range) of a
    /// `tiles_x × tiles_y` grid.
    pub fn build(
        &mut self,
        splats: &[Splat2d],
        tiles: &[TileRect],
        tiles_x: usize,
        tiles_y: usize,
    ) {
        let n_tiles = tiles_x * tiles_y;
        self.order.clear();
        self.order.extend(
            splats
                .iter()
                .zip(tiles)
                .enumerate()
                .filter(|(_, (_, r))| is_visible(r))
                .map(|(i, (s, _))| (u64::from(s.z.to_bits()) << 32) | i as u64),
        );
        radix_sort_high_word(&mut self.order, &mut self.scratch);
        self.sorted.clear();
        self.sorted
            .par_extend(self.order.par_iter().map(|&k| splats[k as u32 as usize]));
        self.rects.clear();
        self.rects
            .par_extend(self.order.par_iter().map(|&k| tiles[k as u32 as usize]));

        // Bands of whole tile rows, each counted and scattered by one task that scans all
        // rects: no two tasks touch the same tile, so both passes are parallel and safe.
        let n_bands = tiles_y.min(4 * rayon::current_num_threads()).max(1);
        let bands: Vec<(usize, usize)> = (0..n_bands)
            .map(|b| (b * tiles_y / n_bands, (b + 1) * tiles_y / n_bands))
            .collect();
        let band_tiles: Vec<u32> = bands
            .iter()
            .map(|&(r0, _)| (r0 * tiles_x) as u32)
            .chain([n_tiles as u32])
            .collect();
        let rects = &self.rects;

        self.offsets.clear();
        self.offsets.resize(n_tiles + 1, 0);
        split_runs(&mut self.offsets[1..], &band_tiles)
            .into_par_iter()
            .zip(&bands)
            .for_each(|(counts, &(r0, r1))| {
                for &[x0, x1, y0, y1] in rects {
                    for ty in usize::from(y0).max(r0)..usize::from(y1).min(r1) {
                        let row = (ty - r0) * tiles_x;
                        for c in &mut counts[row + usize::from(x0)..row + usize::from(x1)] {
                            *c += 1;
                        }
                    }
                }
            });
        for t in 0..n_tiles {
            self.offsets[t + 1] += self.offsets[t];
        }
        let total = self.offsets[n_tiles] as usize;
        self.ids.resize(total, 0);
        self.splats.resize(total, Splat2d::default());
        let band_entries: Vec<u32> = band_tiles
            .iter()
            .map(|&t| self.offsets[t as usize])
            .collect();
        let (offsets, sorted, order) = (&self.offsets, &self.sorted, &self.order);
        split_runs(&mut self.ids, &band_entries)
            .into_par_iter()
            .zip(split_runs(&mut self.splats, &band_entries))
            .zip(&bands)
            .for_each(|((ids, gathered), &(r0, r1))| {
                let base = offsets[r0 * tiles_x];
                let mut cursor: Vec<u32> = offsets[r0 * tiles_x..r1 * tiles_x]
                    .iter()
                    .map(|o| o - base)
                    .collect();
                for ((&[x0, x1, y0, y1], s), &key) in rects.iter().zip(sorted).zip(order) {
                    for ty in usize::from(y0).max(r0)..usize::from(y1).min(r1) {
                        let row = (ty - r0) * tiles_x;
                        for c in &mut cursor[row + usize::from(x0)..row + usize::from(x1)] {
                            ids[*c as usize] = key as u32;
                            gathered[*c as usize] = *s;
                            *c += 1;
                        }
                    }
                }
            });
    }

    /// Tile t's depth-sorted splats.
    pub fn tile(&self, t: usize) -> &[Splat2d] {
        &self.splats[self.offsets[t] as usize..self.offsets[t + 1] as usize]
    }
}

/// Splits `data` into the consecutive runs `offsets[t]..offsets[t + 1]`.
pub(crate) fn split_runs<'a, T>(mut data: &'a mut [T], offsets: &[u32]) -> Vec<&'a mut [T]> {
    let mut runs = Vec::with_capacity(offsets.len().saturating_sub(1));
    for w in offsets.windows(2) {
        let (run, rest) = data.split_at_mut((w[1] - w[0]) as usize);
        runs.push(run);
        data = rest;
    }
    runs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radix_sort_orders_by_high_word_and_keeps_ties_in_order() {
        let mut rng = smalpets_core::rng::seeded(7);
        use smalpets_core::rng::Rng;
        let mut keys: Vec<u64> = (0..5000u64)
            .map(|i| (u64::from(rng.random_range(0..300_000u32)) << 32) | i)
            .collect();
        let mut want = keys.clone();
        want.sort_unstable();
        radix_sort_high_word(&mut keys, &mut Vec::new());
        assert_eq!(keys, want);
    }
}
