//! Rectangles of the image: the region a render computes (`render --part`), the row-band
//! partition of an image into parts ([`crate::batch::part`]) and cropping a film to a
//! region.

use super::Film;

/// A rectangle of pixels `[x0, x1) × [y0, y1)` of the full image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Region {
    pub x0: usize,
    pub y0: usize,
    pub x1: usize,
    pub y1: usize,
}

impl Region {
    pub fn width(&self) -> usize {
        self.x1 - self.x0
    }

    pub fn height(&self) -> usize {
        self.y1 - self.y0
    }

    /// Whether pixel `(x, y)` lies inside.
    pub fn contains(&self, x: usize, y: usize) -> bool {
        (self.x0..self.x1).contains(&x) && (self.y0..self.y1).contains(&y)
    }

    /// Whether the rectangle `[x0, x1) × [y0, y1)` meets this region.
    pub fn meets(&self, x0: usize, y0: usize, x1: usize, y1: usize) -> bool {
        x0 < self.x1 && self.x0 < x1 && y0 < self.y1 && self.y0 < y1
    }

    /// Whether row-major pixel index `p` of an image `width` wide lies inside.
    pub fn contains_index(&self, p: usize, width: usize) -> bool {
        width > 0 && self.contains(p % width, p / width)
    }

    /// `x0,y0,x1,y1`, as recorded in the partial EXR.
    pub fn to_text(&self) -> String {
        format!("{},{},{},{}", self.x0, self.y0, self.x1, self.y1)
    }
}

/// Part `k` (0-based) of `n` of a `width × height` image: the row band
/// `[k·h/n, (k+1)·h/n)` over the full width. Row bands (rather than square tiles) keep the
/// partition trivial to check and balance well when `n` divides the height; with
/// `n > height` some parts are empty, which [`crate::batch::part::parse_part`] refuses.
pub fn partition(width: usize, height: usize, k: usize, n: usize) -> Region {
    let n = n.max(1);
    Region {
        x0: 0,
        x1: width,
        y0: k * height / n,
        y1: (k + 1) * height / n,
    }
}

/// Copies `region` of `film` (the full image) into a film of the region's size.
pub fn crop(film: &Film, region: Region) -> Film {
    let mut out = Film::new(region.width(), region.height());
    for y in region.y0..region.y1 {
        let src = &film.pixels[y * film.width + region.x0..y * film.width + region.x1];
        let dst = (y - region.y0) * out.width;
        out.pixels[dst..dst + region.width()].copy_from_slice(src);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crop_takes_the_region() {
        let f = Film::from_pixels(3, 2, (0..6).map(|i| glam::Vec3::splat(i as f32)).collect())
            .expect("size");
        let c = crop(
            &f,
            Region {
                x0: 1,
                y0: 1,
                x1: 3,
                y1: 2,
            },
        );
        assert_eq!(
            c.pixels,
            vec![glam::Vec3::splat(4.0), glam::Vec3::splat(5.0)]
        );
    }
}
