//! The bounding box of a mask. Segmentation grids (`bool`), rendered coverage (`f32`) and
//! photo masks (`GrayImage`) all need one; each caller says which of its pixels are set.

/// The half-open bounding box `(x0, y0, x1, y1)` of the set pixels of a row-major image
/// `w` wide, `None` when none is set.
pub fn bounding_box(
    set: impl IntoIterator<Item = bool>,
    w: usize,
) -> Option<(usize, usize, usize, usize)> {
    set.into_iter()
        .enumerate()
        .filter(|(_, s)| *s)
        .map(|(p, _)| (p % w, p / w))
        .fold(None, |b, (x, y)| {
            let (x0, y0, x1, y1) = b.unwrap_or((x, y, x + 1, y + 1));
            Some((x0.min(x), y0.min(y), x1.max(x + 1), y1.max(y + 1)))
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_box_is_half_open_and_empty_masks_have_none() {
        let mut fg = vec![false; 5 * 4];
        fg[5 + 1] = true;
        fg[2 * 5 + 3] = true;
        assert_eq!(bounding_box(fg, 5), Some((1, 1, 4, 3)));
        assert_eq!(bounding_box([false; 6], 3), None);
    }
}
