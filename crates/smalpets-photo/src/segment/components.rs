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

/// A box (x0, y0, x1, y1) of grid pixels, inclusive.
type Bbox = (usize, usize, usize, usize);

/// A foreground component: its pixel count and bounding box.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Blob {
    pub area: usize,
    pub bbox: Bbox,
}

/// The bounding box (x0, y0, x1, y1, inclusive) of each of `count` labels of a `w`-wide
/// labelling, and the sum of `weight` over its pixels.
fn extents(lab: &[u32], count: usize, w: usize, weight: impl Fn(usize) -> f32) -> Vec<(Bbox, f32)> {
    let mut out = vec![((usize::MAX, usize::MAX, 0, 0), 0.0); count];
    for (p, &l) in lab.iter().enumerate() {
        if l != u32::MAX {
            let (b, mass) = &mut out[l as usize];
            let (x, y) = (p % w, p / w);
            *b = (b.0.min(x), b.1.min(y), b.2.max(x), b.3.max(y));
            *mass += weight(p);
        }
    }
    out
}

/// The foreground components, largest first.
fn blobs(fg: &[bool], w: usize, h: usize) -> Vec<Blob> {
    let (lab, sizes) = label(fg, w, h, true);
    let mut out: Vec<Blob> = extents(&lab, sizes.len(), w, |_| 0.0)
        .into_iter()
        .zip(&sizes)
        .map(|((bbox, _), &area)| Blob { area, bbox })
        .collect();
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
    !near(a.bbox, b.bbox, false)
}

/// Keeps only the largest foreground component and fills its holes (background regions
/// that do not reach the image border).
pub fn largest_filled(fg: &[bool], w: usize, h: usize) -> Vec<bool> {
    let (lab, sizes) = label(fg, w, h, true);
    let Some(best) = (0..sizes.len()).max_by_key(|&i| sizes[i]) else {
        return vec![false; w * h];
    };
    filled(lab.iter().map(|&l| l == best as u32).collect(), w, h)
}

/// `keep` with its holes (background regions that do not reach the border) filled.
fn filled(keep: Vec<bool>, w: usize, h: usize) -> Vec<bool> {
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

/// What a labelling holds, by [`animal`].
#[derive(Debug, PartialEq)]
pub enum Found {
    Nothing,
    /// The animal's pixels, holes filled.
    One(Vec<bool>),
    /// Another component, far from the animal, is as large as it.
    Several,
}

/// The one animal of a labelling: the component with the most `weight` (a network's
/// foreground probability: what it is surest of, not what is largest) and every
/// component near it, an animal being cut in pieces by a post, a leash or a fence wire.
/// Small far components are scene and dropped; a far one as large as the animal is a
/// second animal, unless `one_seen` (a detector saw a single animal: the rival is a
/// person or a thing, and is dropped too).
pub fn animal(fg: &[bool], weight: &[f32], w: usize, h: usize, one_seen: bool) -> Found {
    let (lab, sizes) = label(fg, w, h, true);
    let (boxes, mass): (Vec<Bbox>, Vec<f32>) = extents(&lab, sizes.len(), w, |p| weight[p])
        .into_iter()
        .unzip();
    let Some(best) = (0..sizes.len()).max_by(|&a, &b| mass[a].total_cmp(&mass[b])) else {
        return Found::Nothing;
    };
    let mut kept = vec![false; sizes.len()];
    kept[best] = true;
    let (mut group, mut area) = (boxes[best], sizes[best]);
    // Grow the group until no component is near it (joining one can bring others near).
    loop {
        let near = (0..sizes.len()).find(|&i| !kept[i] && near(group, boxes[i], true));
        let Some(i) = near else { break };
        kept[i] = true;
        area += sizes[i];
        let b = boxes[i];
        group = (
            group.0.min(b.0),
            group.1.min(b.1),
            group.2.max(b.2),
            group.3.max(b.3),
        );
    }
    let rival = !one_seen
        && (0..sizes.len()).any(|i| !kept[i] && sizes[i] * 2 >= area && sizes[i] * 50 >= w * h);
    if rival {
        return Found::Several;
    }
    Found::One(filled(
        lab.iter()
            .map(|&l| l != u32::MAX && kept[l as usize])
            .collect(),
        w,
        h,
    ))
}

/// Whether box `b` (inclusive) lies within a fifth of its own extent of box `a` (of the
/// larger of the two extents, with `either`): a piece of the same animal, not a thing
/// beside it.
fn near(a: Bbox, b: Bbox, either: bool) -> bool {
    let gap = |a0: usize, a1: usize, b0: usize, b1: usize| {
        (b0 as isize - a1 as isize).max(a0 as isize - b1 as isize) - 1
    };
    let gap = gap(a.0, a.2, b.0, b.2).max(gap(a.1, a.3, b.1, b.3));
    let extent = |b: Bbox| (b.2 - b.0).max(b.3 - b.1) as isize + 1;
    let extent = if either {
        extent(a).max(extent(b))
    } else {
        extent(b)
    };
    gap * 5 <= extent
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

    #[test]
    fn the_animal_is_the_surest_component_with_the_pieces_beside_it() {
        // A body cut by a post (column 5), a far speck of scene, and a far larger blob
        // the network is unsure of (weight 0.1 against 0.9).
        let (fg, w, h) = parse(&[
            "#####.#####.........###########", //
            "#####.#####.........###########", //
            "#####.#####.........###########", //
            "...............................", //
            "................#..............", //
        ]);
        let weight: Vec<f32> = (0..w * h)
            .map(|p| if p % w >= 20 { 0.1 } else { 0.9 })
            .collect();
        let (want, _, _) = parse(&[
            "#####.#####....................", //
            "#####.#####....................", //
            "#####.#####....................", //
            "...............................", //
            "...............................", //
        ]);
        assert_eq!(
            animal(&fg, &weight, w, h, false),
            Found::Several,
            "the unsure blob is as large as the animal: a second animal"
        );
        assert_eq!(
            animal(&fg, &weight, w, h, true),
            Found::One(want.clone()),
            "a detector saw one animal: the blob is scene"
        );
        let small: Vec<bool> = fg
            .iter()
            .enumerate()
            .map(|(p, &f)| f && (p % w < 20 || p / w == 0))
            .collect();
        assert_eq!(animal(&small, &weight, w, h, false), Found::One(want));
        assert_eq!(animal(&[false; 6], &[0.5; 6], 3, 2, false), Found::Nothing);
    }
}
