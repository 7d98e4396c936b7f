//! Clean-up of a binary labelling into one animal: connected components (8-neighbour for
//! the foreground, 4-neighbour for the background, the dual pair that makes holes
//! well-defined), the largest kept and its holes filled. The components are also the
//! evidence for "more than one animal".

/// Labels of the connected components of `on` pixels (`u32::MAX` where off) and each
/// component's pixel count.
fn label(on: &[bool], w: usize, h: usize, eight: bool) -> (Vec<u32>, Vec<usize>) {
    let mut lab = vec![u32::MAX; w * h];
    let mut sizes = Vec::new();
    let mut stack = Vec::new();
    for start in 0..w * h {
        if !on[start] || lab[start] != u32::MAX {
            continue;
        }
        let id = sizes.len() as u32;
        lab[start] = id;
        stack.push(start);
        let mut n = 0;
        while let Some(p) = stack.pop() {
            n += 1;
            let (x, y) = ((p % w) as isize, (p / w) as isize);
            for dy in -1..=1isize {
                for dx in -1..=1isize {
                    if (dx == 0 && dy == 0) || (!eight && dx != 0 && dy != 0) {
                        continue;
                    }
                    let (qx, qy) = (x + dx, y + dy);
                    if qx < 0 || qy < 0 || qx as usize >= w || qy as usize >= h {
                        continue;
                    }
                    let q = qy as usize * w + qx as usize;
                    if on[q] && lab[q] == u32::MAX {
                        lab[q] = id;
                        stack.push(q);
                    }
                }
            }
        }
        sizes.push(n);
    }
    (lab, sizes)
}

/// A foreground component: its pixel count and bounding box (x0, y0, x1, y1), inclusive.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Blob {
    pub area: usize,
    pub bbox: (usize, usize, usize, usize),
}

/// The foreground components, largest first.
fn blobs(fg: &[bool], w: usize, h: usize) -> Vec<Blob> {
    let (lab, sizes) = label(fg, w, h, true);
    let mut out: Vec<Blob> = sizes
        .iter()
        .map(|&area| Blob {
            area,
            bbox: (usize::MAX, usize::MAX, 0, 0),
        })
        .collect();
    for (p, &l) in lab.iter().enumerate() {
        if l != u32::MAX {
            let b = &mut out[l as usize].bbox;
            let (x, y) = (p % w, p / w);
            *b = (b.0.min(x), b.1.min(y), b.2.max(x), b.3.max(y));
        }
    }
    out.sort_by_key(|b| std::cmp::Reverse(b.area));
    out
}

/// Whether the two largest foreground components look like two animals rather than one
/// animal cut in two by an occluder (a tree, a fence post): each a sizeable part of the
/// photo (2 %), the smaller at least half the larger, and apart by more than a fifth of the
/// smaller one's extent.
pub fn several_animals(fg: &[bool], w: usize, h: usize) -> bool {
    let [a, b, ..] = blobs(fg, w, h)[..] else {
        return false;
    };
    if b.area * 2 < a.area || b.area * 50 < w * h {
        return false;
    }
    // Empty pixels between the boxes along an axis (negative when they overlap there).
    let gap = |a0: usize, a1: usize, b0: usize, b1: usize| {
        (b0 as isize - a1 as isize).max(a0 as isize - b1 as isize) - 1
    };
    let gap = gap(a.bbox.0, a.bbox.2, b.bbox.0, b.bbox.2)
        .max(gap(a.bbox.1, a.bbox.3, b.bbox.1, b.bbox.3));
    let extent = (b.bbox.2 - b.bbox.0).max(b.bbox.3 - b.bbox.1) as isize + 1;
    gap * 5 > extent
}

/// Keeps only the largest foreground component and fills its holes (background regions
/// that do not reach the image border).
pub fn largest_filled(fg: &[bool], w: usize, h: usize) -> Vec<bool> {
    let (lab, sizes) = label(fg, w, h, true);
    let Some(best) = (0..sizes.len()).max_by_key(|&i| sizes[i]) else {
        return vec![false; w * h];
    };
    let keep: Vec<bool> = lab.iter().map(|&l| l == best as u32).collect();
    let bg: Vec<bool> = keep.iter().map(|k| !k).collect();
    let (blab, bsizes) = label(&bg, w, h, false);
    let mut touches = vec![false; bsizes.len()];
    for y in 0..h {
        for x in 0..w {
            if (x == 0 || y == 0 || x == w - 1 || y == h - 1) && bg[y * w + x] {
                touches[blab[y * w + x] as usize] = true;
            }
        }
    }
    (0..w * h)
        .map(|p| keep[p] || !touches[blab[p] as usize])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(rows: &[&str]) -> (Vec<bool>, usize, usize) {
        let v = rows
            .iter()
            .flat_map(|r| r.chars().map(|c| c == '#'))
            .collect();
        (v, rows[0].len(), rows.len())
    }

    #[test]
    fn keeps_the_largest_component_and_fills_its_holes_only() {
        let (fg, w, h) = parse(&[
            "#.......", //
            "..#####.", //
            "..#..#..", //
            "..#####.", //
            ".......#", //
        ]);
        let (want, _, _) = parse(&[
            "........", //
            "..#####.", //
            "..####..", //
            "..#####.", //
            ".......#", // diagonal neighbour: part of the same 8-connected component
        ]);
        assert_eq!(largest_filled(&fg, w, h), want);
        let b = blobs(&fg, w, h);
        assert_eq!(b.len(), 2);
        assert_eq!(
            b[0],
            Blob {
                area: 13,
                bbox: (2, 1, 7, 4)
            }
        );
        assert_eq!(
            b[1],
            Blob {
                area: 1,
                bbox: (0, 0, 0, 0)
            }
        );
        assert!(
            !several_animals(&fg, w, h),
            "a single pixel is no second animal"
        );
    }

    #[test]
    fn two_far_apart_blobs_of_similar_size_are_two_animals_and_near_ones_are_not() {
        let (far, w, h) = parse(&[
            "##......##", //
            "##......##", //
            "..........", //
        ]);
        assert!(several_animals(&far, w, h));
        let (near, w, h) = parse(&[
            "########.########", //
            "########.########", //
            ".................", //
        ]);
        assert!(
            !several_animals(&near, w, h),
            "split by a thin post: one animal"
        );
    }
}
