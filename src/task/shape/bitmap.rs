//! Bitmap shapes: a PNG rasterised with the reference pipeline (Otsu threshold, crop, flip, cells of
//! `cell_px` pixels kept when entirely black, scaled to a height; see the [module documentation](super)).

use super::raster::centred_cells;
use super::{file_stem, Shape, DEFAULT_CELL_PX, DEFAULT_HEIGHT_M};
use crate::error::{Error, Result};
use std::path::Path;

/// Options of [`Shape::from_png`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PngOptions {
    /// Side of a grid cell in pixels (default 36).
    pub cell_px: u32,
    /// Height of the shape in metres (default 2.2), measured as `height_of` says.
    pub height_m: f64,
    /// What is scaled to `height_m` (default: [`HeightOf::CellCentres`]).
    pub height_of: HeightOf,
}

impl Default for PngOptions {
    fn default() -> Self {
        PngOptions {
            cell_px: DEFAULT_CELL_PX,
            height_m: DEFAULT_HEIGHT_M,
            height_of: HeightOf::CellCentres,
        }
    }
}

/// Which vertical extent of a bitmap shape is scaled to the requested height.
///
/// The reference pipeline scales the shape after its cells are kept; the independent run behind the
/// reference numbers (star: 497 cells of about 0.061 m) matches [`HeightOf::CellCentres`]: 37 rows of
/// cells, 36 cell spacings over 2.2 m. Scaling the crop instead gives 0.052 m for the star, whose thin tips
/// stretch the crop far beyond its cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HeightOf {
    /// From the lowest to the highest cell centre (a shape of one row falls back to [`HeightOf::CellSquares`]).
    #[default]
    CellCentres,
    /// From the bottom of the lowest cell square to the top of the highest.
    CellSquares,
    /// The crop: from the lowest to the highest black pixel.
    Crop,
}

impl Shape {
    /// Rasterise a bitmap (black = inside) with the reference pipeline; see the module documentation.
    pub fn from_png(path: impl AsRef<Path>, opts: PngOptions) -> Result<Shape> {
        let path = path.as_ref();
        if opts.cell_px == 0 {
            return Err(Error::input(
                path,
                "options",
                "cell_px",
                "must be at least 1",
            ));
        }
        if !(opts.height_m.is_finite() && opts.height_m > 0.0) {
            return Err(Error::input(
                path,
                "options",
                "height_m",
                format!("must be finite and positive, got {}", opts.height_m),
            ));
        }
        let reader = image::ImageReader::open(path)
            .map_err(|e| Error::io(path, e))?
            .with_guessed_format()
            .map_err(|e| Error::io(path, e))?;
        if reader.format() != Some(image::ImageFormat::Png) {
            return Err(Error::input(path, "image", "format", "not a PNG image"));
        }
        let img = reader
            .decode()
            .map_err(|e| Error::input(path, "image", "data", e.to_string()))?
            .to_luma8();
        let (w, h) = (img.width() as usize, img.height() as usize);
        let pixels = img.as_raw();
        let threshold = otsu_threshold(pixels);
        // Black: at or below the threshold (OpenCV THRESH_BINARY sends values above it to white).
        let black = |x: usize, y: usize| pixels[y * w + x] <= threshold;

        // Crop to the black pixels.
        let (mut x0, mut x1, mut y0, mut y1) = (usize::MAX, 0usize, usize::MAX, 0usize);
        for y in 0..h {
            for x in 0..w {
                if black(x, y) {
                    x0 = x0.min(x);
                    x1 = x1.max(x);
                    y0 = y0.min(y);
                    y1 = y1.max(y);
                }
            }
        }
        if x0 == usize::MAX {
            return Err(Error::input(path, "image", "pixels", "no black pixels"));
        }
        let (cw, ch) = (x1 - x0 + 1, y1 - y0 + 1);
        let cell = opts.cell_px as usize;
        if cw < cell || ch < cell {
            return Err(Error::input(
                path,
                "image",
                "pixels",
                format!(
                    "the black region ({cw} x {ch} px) is smaller than one cell ({cell} x {cell} px)"
                ),
            ));
        }

        // Summed-area table of black pixels over the crop, flipped vertically (row 0 = bottom row).
        let stride = cw + 1;
        let mut sat = vec![0u32; stride * (ch + 1)];
        for r in 0..ch {
            let y = y1 - r;
            let mut row_sum = 0u32;
            for c in 0..cw {
                row_sum += u32::from(black(x0 + c, y));
                sat[(r + 1) * stride + c + 1] = sat[r * stride + c + 1] + row_sum;
            }
        }
        let count = |r0: usize, c0: usize| {
            let (r1, c1) = (r0 + cell, c0 + cell);
            sat[r1 * stride + c1] + sat[r0 * stride + c0]
                - sat[r0 * stride + c1]
                - sat[r1 * stride + c0]
        };
        let full = (cell * cell) as u32;
        let mut lattice = Vec::new();
        for i in 0..ch / cell {
            for j in 0..cw / cell {
                if count(i * cell, j * cell) == full {
                    lattice.push((j as i64, i as i64));
                }
            }
        }
        if lattice.is_empty() {
            return Err(Error::input(
                path,
                "image",
                "pixels",
                format!("no {cell} x {cell}-pixel cell is entirely black"),
            ));
        }
        let (r0, r1) = lattice
            .iter()
            .fold((i64::MAX, i64::MIN), |(a, b), &(_, r)| (a.min(r), b.max(r)));
        let rows = (r1 - r0) as usize;
        let height_px = match opts.height_of {
            HeightOf::CellCentres if rows > 0 => (rows * cell) as f64,
            HeightOf::CellCentres | HeightOf::CellSquares => ((rows + 1) * cell) as f64,
            HeightOf::Crop => ch as f64,
        };
        let scale = opts.height_m / height_px;
        let l_cell = cell as f64 * scale;
        Ok(Shape {
            name: file_stem(path),
            cells: centred_cells(&lattice, l_cell),
            l_cell,
        })
    }
}

/// Otsu's threshold of 8-bit values: the level t maximising the between-class variance of {<= t} and
/// {> t}. An image of one level gets 127 (so that black-only images are all inside, white-only all outside).
fn otsu_threshold(pixels: &[u8]) -> u8 {
    let mut hist = [0u64; 256];
    for &p in pixels {
        hist[p as usize] += 1;
    }
    if hist.iter().filter(|&&c| c > 0).count() < 2 {
        return 127;
    }
    let total = pixels.len() as f64;
    let sum_all: f64 = hist
        .iter()
        .enumerate()
        .map(|(v, &c)| v as f64 * c as f64)
        .sum();
    let (mut w0, mut sum0) = (0.0f64, 0.0f64);
    let (mut best_t, mut best_var) = (0u8, -1.0f64);
    for (t, &c) in hist.iter().enumerate() {
        w0 += c as f64;
        sum0 += t as f64 * c as f64;
        let w1 = total - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let m0 = sum0 / w0;
        let m1 = (sum_all - sum0) / w1;
        let var = w0 * w1 * (m0 - m1) * (m0 - m1);
        if var > best_var {
            best_var = var;
            best_t = t as u8;
        }
    }
    best_t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn otsu_splits_two_levels() {
        let mut px = vec![10u8; 100];
        px.extend(vec![240u8; 100]);
        let t = otsu_threshold(&px);
        assert!((10..240).contains(&t));
    }
}
