//! Target shapes of the shape-assembly task.
//!
//! A [`Shape`] is a set of square cells of side `l_cell` whose centres lie on a regular lattice, centred on
//! the origin. Shapes come from two sources:
//!
//! - a bitmap ([`Shape::from_png`]), following the reference pipeline (MARL-LLM `assembly.py`): Otsu
//!   threshold, crop to the black pixels, flip vertically, lay a grid of `cell_px` x `cell_px`-pixel cells,
//!   keep the cells that are entirely black, centre the shape and scale it so that it is `height_m` tall
//!   (by default from its lowest to its highest cell centre, see [`HeightOf`]); `l_cell` is `cell_px` times
//!   the scale;
//! - a polygon file ([`Shape::from_polygon_file`]): a TOML file with an outer polygon and optional holes,
//!   scaled so that the outer polygon is `height_m` tall and rasterised onto a grid of `cells_tall` rows; a
//!   cell is kept when its whole square lies inside the outer polygon and outside every hole.
//!
//! Both loaders centre the shape on the centre of the bounding box of its cell squares.
//!
//! Per episode the shape is rotated and moved ([`ShapePlacement`], [`RandomPlacement`]) into a
//! [`PlacedShape`], which answers the per-step queries ([`PlacedShape::nearest_cell`],
//! [`PlacedShape::is_inside`], [`PlacedShape::for_each_cell_within`]) through a uniform bucket grid without
//! allocating.
//!
//! # Polygon file format
//!
//! ```toml
//! name = "star"           # optional; default: the file stem
//! height_m = 2.2          # optional; default 2.2: height of the outer polygon in metres
//! cells_tall = 36         # optional; default 36: grid rows over the height, l_cell = height_m / cells_tall
//! outer = [[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]]      # any units; scaled to height_m
//! holes = [[[0.4, 0.2], [0.6, 0.2], [0.5, 0.4]]]    # optional
//! ```

use crate::error::{Error, Result};
use std::collections::{BTreeMap, HashSet};
use std::f64::consts::PI;
use std::path::Path;

/// Default pixel size of a grid cell in a bitmap shape (reference: 36).
pub const DEFAULT_CELL_PX: u32 = 36;
/// Default height of a shape in metres (reference: 2.2).
pub const DEFAULT_HEIGHT_M: f64 = 2.2;
/// Default number of grid rows over the height of a polygon shape.
pub const DEFAULT_CELLS_TALL: u32 = 36;
/// Largest grid (rows x columns) a polygon shape file may ask for.
pub const MAX_GRID_CELLS: usize = 4_000_000;

/// A target shape: square cells of side `l_cell`, centres in metres, centred on the origin.
///
/// The loaders guarantee at least one cell, finite centres on a lattice of spacing `l_cell`, and a finite
/// positive `l_cell`; [`Shape::new`] checks the same for hand-made shapes.
#[derive(Debug, Clone, PartialEq)]
pub struct Shape {
    /// Name (the polygon file's `name`, or the file stem).
    pub name: String,
    /// Cell centres in metres.
    pub cells: Vec<[f64; 2]>,
    /// Side of a cell in metres.
    pub l_cell: f64,
}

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

/// The contents of a polygon shape file (keys are checked, and each value converted, one by one so that
/// errors name the key).
#[derive(Debug, Clone)]
struct PolygonFile {
    name: Option<String>,
    height_m: Option<f64>,
    cells_tall: Option<i64>,
    outer: Vec<[f64; 2]>,
    holes: Vec<Vec<[f64; 2]>>,
}

/// The keys a polygon file may hold.
const POLYGON_KEYS: [&str; 5] = ["name", "height_m", "cells_tall", "outer", "holes"];

impl Shape {
    /// A shape from cell centres, checking that there is at least one cell, that every centre is finite and
    /// that `l_cell` is finite and positive. The cells are taken as given (not re-centred).
    pub fn new(name: impl Into<String>, cells: Vec<[f64; 2]>, l_cell: f64) -> Result<Shape> {
        let name = name.into();
        if !(l_cell.is_finite() && l_cell > 0.0) {
            return Err(Error::Invalid(format!(
                "shape {name}: l_cell must be finite and positive, got {l_cell}"
            )));
        }
        if cells.is_empty() {
            return Err(Error::Invalid(format!("shape {name}: no cells")));
        }
        if let Some(i) = cells
            .iter()
            .position(|c| !(c[0].is_finite() && c[1].is_finite()))
        {
            return Err(Error::Invalid(format!(
                "shape {name}: cell {i} has a non-finite centre"
            )));
        }
        Ok(Shape {
            name,
            cells,
            l_cell,
        })
    }

    /// Load a shape, by extension: `.png` ([`Shape::from_png`] with default options) or `.toml`
    /// ([`Shape::from_polygon_file`]).
    pub fn load(path: impl AsRef<Path>) -> Result<Shape> {
        let path = path.as_ref();
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        match ext.as_str() {
            "png" => Shape::from_png(path, PngOptions::default()),
            "toml" => Shape::from_polygon_file(path),
            _ => Err(Error::input(
                path,
                "shape file",
                "extension",
                format!("expected .png or .toml, got {:?}", ext),
            )),
        }
    }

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

    /// Rasterise a polygon shape file; see the module documentation for the format.
    pub fn from_polygon_file(path: impl AsRef<Path>) -> Result<Shape> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let table: toml::Table = toml::from_str(&text)
            .map_err(|e| Error::input(path, "toml", "syntax", toml_message(&e)))?;
        if let Some(key) = table.keys().find(|k| !POLYGON_KEYS.contains(&k.as_str())) {
            return Err(Error::input(
                path,
                "shape file",
                key.as_str(),
                format!("unknown key (expected one of {})", POLYGON_KEYS.join(", ")),
            ));
        }
        let file = PolygonFile {
            name: field_value(path, &table, "name")?,
            height_m: field_value(path, &table, "height_m")?,
            cells_tall: field_value(path, &table, "cells_tall")?,
            outer: field_value(path, &table, "outer")?
                .ok_or_else(|| Error::input(path, "shape file", "outer", "missing"))?,
            holes: field_value(path, &table, "holes")?.unwrap_or_default(),
        };
        let name = match file.name {
            Some(n) if n.trim().is_empty() => {
                return Err(Error::input(path, "shape file", "name", "empty"))
            }
            Some(n) => n,
            None => file_stem(path),
        };
        let height_m = file.height_m.unwrap_or(DEFAULT_HEIGHT_M);
        if !(height_m.is_finite() && height_m > 0.0) {
            return Err(Error::input(
                path,
                "shape file",
                "height_m",
                format!("must be finite and positive, got {height_m}"),
            ));
        }
        let cells_tall = file.cells_tall.unwrap_or(DEFAULT_CELLS_TALL as i64);
        if !(1..=100_000).contains(&cells_tall) {
            return Err(Error::input(
                path,
                "shape file",
                "cells_tall",
                format!("must be between 1 and 100000, got {cells_tall}"),
            ));
        }
        let outer = clean_polygon(path, "outer", &file.outer)?;
        let holes = file
            .holes
            .iter()
            .enumerate()
            .map(|(k, h)| clean_polygon(path, &format!("holes[{k}]"), h))
            .collect::<Result<Vec<_>>>()?;

        // Scale so that the outer polygon is height_m tall, bottom-left of its bounding box at the origin.
        let (lo, hi) = bounds(&outer);
        if hi[1] - lo[1] <= 0.0 || hi[0] - lo[0] <= 0.0 {
            return Err(Error::input(
                path,
                "outer",
                "outer",
                "degenerate: zero height or width",
            ));
        }
        let s = height_m / (hi[1] - lo[1]);
        let tf = |p: &[f64; 2]| [(p[0] - lo[0]) * s, (p[1] - lo[1]) * s];
        let outer: Vec<[f64; 2]> = outer.iter().map(tf).collect();
        let holes: Vec<Vec<[f64; 2]>> = holes.iter().map(|h| h.iter().map(tf).collect()).collect();
        let width = (hi[0] - lo[0]) * s;

        let l_cell = height_m / cells_tall as f64;
        let rows = cells_tall as usize;
        let cols = (width / l_cell + 1e-9).floor() as usize;
        if cols == 0 {
            return Err(Error::input(
                path,
                "outer",
                "outer",
                format!("the shape is narrower ({width:.4} m) than one cell ({l_cell:.4} m)"),
            ));
        }
        if rows.saturating_mul(cols) > MAX_GRID_CELLS {
            return Err(Error::input(
                path,
                "shape file",
                "cells_tall",
                format!("grid of {rows} x {cols} cells is too large"),
            ));
        }
        // Centre the grid horizontally in the bounding box so that symmetric shapes stay symmetric.
        let gx0 = (width - cols as f64 * l_cell) / 2.0;
        let half = l_cell / 2.0;
        let mut lattice = Vec::new();
        for i in 0..rows {
            for j in 0..cols {
                let c = [gx0 + (j as f64 + 0.5) * l_cell, (i as f64 + 0.5) * l_cell];
                if square_inside(c, half, &outer, &holes) {
                    lattice.push((j as i64, i as i64));
                }
            }
        }
        if lattice.is_empty() {
            return Err(Error::input(
                path,
                "outer",
                "outer",
                format!("no cell of {l_cell:.4} m fits inside the shape"),
            ));
        }
        Ok(Shape {
            name,
            cells: centred_cells(&lattice, l_cell),
            l_cell,
        })
    }

    /// The desired spacing of the reference code for `n_robots` robots:
    /// `round(sqrt(4 n_cell / (n_robots pi)) * l_cell, 2)` (30 discs of radius r_avoid / 2 tile the shape).
    pub fn r_avoid(&self, n_robots: usize) -> f64 {
        let n = n_robots.max(1) as f64;
        let r = (4.0 * self.cells.len() as f64 / (n * PI)).sqrt() * self.l_cell;
        (r * 100.0).round() / 100.0
    }

    /// The radius of the smallest origin-centred disc holding every cell square.
    pub fn radius(&self) -> f64 {
        let r = self
            .cells
            .iter()
            .map(|c| c[0].hypot(c[1]))
            .fold(0.0, f64::max);
        r + self.l_cell * std::f64::consts::FRAC_1_SQRT_2
    }

    /// The shape scaled, rotated about the origin and then moved by the placement's offset.
    pub fn placed(&self, placement: &ShapePlacement) -> PlacedShape {
        let l_cell = self.l_cell * placement.scale;
        let (sin, cos) = placement.rotation.sin_cos();
        let local: Vec<[f64; 2]> = self
            .cells
            .iter()
            .map(|c| [c[0] * placement.scale, c[1] * placement.scale])
            .collect();
        let cells = local
            .iter()
            .map(|c| {
                [
                    cos * c[0] - sin * c[1] + placement.offset[0],
                    sin * c[0] + cos * c[1] + placement.offset[1],
                ]
            })
            .collect();
        PlacedShape::build(self.name.clone(), cells, local, l_cell, *placement)
    }

    /// The offset nearest to `placement.offset` for which every cell square of the scaled and rotated shape
    /// (its circumscribed circle) lies inside the square `[-half_width, half_width]^2`. An error when the
    /// shape cannot fit at any offset or the placement is not finite.
    pub fn clip_offset(&self, placement: &ShapePlacement, half_width: f64) -> Result<[f64; 2]> {
        let p = placement;
        if !(p.scale.is_finite()
            && p.scale > 0.0
            && p.rotation.is_finite()
            && p.offset.iter().all(|v| v.is_finite())
            && half_width.is_finite())
        {
            return Err(Error::Invalid(format!(
                "shape {}: placement {p:?} in half-width {half_width} is not finite and positive",
                self.name
            )));
        }
        let r = self.l_cell * p.scale * std::f64::consts::FRAC_1_SQRT_2;
        let (sin, cos) = p.rotation.sin_cos();
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for c in &self.cells {
            let q = [
                (cos * c[0] - sin * c[1]) * p.scale,
                (sin * c[0] + cos * c[1]) * p.scale,
            ];
            for k in 0..2 {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
            }
        }
        let mut out = p.offset;
        for k in 0..2 {
            let min = -half_width + r - lo[k];
            let max = half_width - r - hi[k];
            if min > max {
                return Err(Error::Invalid(format!(
                    "shape {} (scale {}, rotation {:.3} rad) does not fit in a square arena of half-width {}",
                    self.name, p.scale, p.rotation, half_width
                )));
            }
            out[k] = out[k].clamp(min, max);
        }
        Ok(out)
    }

    /// A random placement with the reference ranges ([`RandomPlacement::default`]), clipped into the
    /// square arena of half-width `half_width`.
    pub fn random_placement(
        &self,
        rng: &mut impl rand::Rng,
        half_width: f64,
    ) -> Result<ShapePlacement> {
        RandomPlacement::default().sample(self, rng, half_width)
    }
}

/// Scale, rotation (about the origin, radians, counter-clockwise) and offset (metres) of a placed shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShapePlacement {
    /// Scale factor on the shape's size (1: as loaded).
    pub scale: f64,
    /// Rotation in radians.
    pub rotation: f64,
    /// Offset of the shape's origin in metres.
    pub offset: [f64; 2],
}

impl Default for ShapePlacement {
    fn default() -> Self {
        ShapePlacement {
            scale: 1.0,
            rotation: 0.0,
            offset: [0.0, 0.0],
        }
    }
}

/// Ranges of a random placement: rotation U[-max_rotation, max_rotation], offset U[-max_offset,
/// max_offset]^2, clipped so that the shape stays inside the arena.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RandomPlacement {
    /// Half-range of the rotation in radians (reference: pi).
    pub max_rotation: f64,
    /// Half-range of each offset component in metres (reference: 1.4).
    pub max_offset: f64,
    /// Scale of the placed shape (reference: 1).
    pub scale: f64,
}

impl Default for RandomPlacement {
    fn default() -> Self {
        RandomPlacement {
            max_rotation: PI,
            max_offset: 1.4,
            scale: 1.0,
        }
    }
}

impl RandomPlacement {
    /// Draw a placement of `shape` from `rng` and clip its offset into the arena of half-width `half_width`.
    pub fn sample(
        &self,
        shape: &Shape,
        rng: &mut impl rand::Rng,
        half_width: f64,
    ) -> Result<ShapePlacement> {
        if !(self.max_rotation.is_finite()
            && self.max_rotation >= 0.0
            && self.max_offset.is_finite()
            && self.max_offset >= 0.0)
        {
            return Err(Error::Invalid(format!(
                "random placement ranges must be finite and non-negative: {self:?}"
            )));
        }
        let rotation = rng.random_range(-self.max_rotation..=self.max_rotation);
        let offset = [
            rng.random_range(-self.max_offset..=self.max_offset),
            rng.random_range(-self.max_offset..=self.max_offset),
        ];
        let mut placement = ShapePlacement {
            scale: self.scale,
            rotation,
            offset,
        };
        placement.offset = shape.clip_offset(&placement, half_width)?;
        Ok(placement)
    }
}

/// A shape placed in the arena, with a uniform bucket grid over its cells for fast queries.
#[derive(Debug, Clone)]
pub struct PlacedShape {
    name: String,
    cells: Vec<[f64; 2]>,
    /// Scaled, unrotated cell centres (for the outline's lattice).
    local: Vec<[f64; 2]>,
    l_cell: f64,
    placement: ShapePlacement,
    grid: BucketGrid,
}

/// Cells sorted into square buckets (compressed rows: `start[b]..start[b + 1]` indexes `items`).
#[derive(Debug, Clone)]
struct BucketGrid {
    origin: [f64; 2],
    size: f64,
    nx: usize,
    ny: usize,
    start: Vec<u32>,
    items: Vec<u32>,
}

impl BucketGrid {
    fn new(cells: &[[f64; 2]], l_cell: f64) -> BucketGrid {
        let (lo, hi) = bounds(cells);
        if cells.is_empty() || !lo.iter().chain(&hi).all(|v| v.is_finite()) {
            // One bucket holding every cell (only for shapes that no loader makes).
            return BucketGrid {
                origin: [0.0, 0.0],
                size: 1.0,
                nx: 1,
                ny: 1,
                start: vec![0, cells.len() as u32],
                items: (0..cells.len() as u32).collect(),
            };
        }
        let mut size = if l_cell.is_finite() && l_cell > 0.0 {
            l_cell
        } else {
            1.0
        };
        let limit = 4 * cells.len() + 16;
        let dims = |size: f64| {
            let nx = ((hi[0] - lo[0]) / size).floor() + 1.0;
            let ny = ((hi[1] - lo[1]) / size).floor() + 1.0;
            (nx, ny)
        };
        loop {
            let (nx, ny) = dims(size);
            if nx * ny <= limit as f64 {
                break;
            }
            size *= 2.0;
        }
        let (nx, ny) = dims(size);
        let (nx, ny) = (nx as usize, ny as usize);
        let mut grid = BucketGrid {
            origin: lo,
            size,
            nx,
            ny,
            start: vec![0; nx * ny + 1],
            items: vec![0; cells.len()],
        };
        let keys: Vec<usize> = cells
            .iter()
            .map(|c| {
                let (bx, by) = grid.bucket_of(*c);
                by * nx + bx
            })
            .collect();
        for &k in &keys {
            grid.start[k + 1] += 1;
        }
        for b in 0..nx * ny {
            grid.start[b + 1] += grid.start[b];
        }
        let mut fill = grid.start.clone();
        for (i, &k) in keys.iter().enumerate() {
            grid.items[fill[k] as usize] = i as u32;
            fill[k] += 1;
        }
        grid
    }

    /// Bucket coordinates of `p`, clamped into the grid.
    fn bucket_of(&self, p: [f64; 2]) -> (usize, usize) {
        let f = |v: f64, o: f64, n: usize| {
            let b = ((v - o) / self.size).floor();
            if b.is_nan() || b < 0.0 {
                0
            } else {
                (b as usize).min(n - 1)
            }
        };
        (
            f(p[0], self.origin[0], self.nx),
            f(p[1], self.origin[1], self.ny),
        )
    }

    fn bucket(&self, bx: usize, by: usize) -> &[u32] {
        let b = by * self.nx + bx;
        &self.items[self.start[b] as usize..self.start[b + 1] as usize]
    }
}

impl PlacedShape {
    fn build(
        name: String,
        cells: Vec<[f64; 2]>,
        local: Vec<[f64; 2]>,
        l_cell: f64,
        placement: ShapePlacement,
    ) -> PlacedShape {
        let grid = BucketGrid::new(&cells, l_cell);
        PlacedShape {
            name,
            cells,
            local,
            l_cell,
            placement,
            grid,
        }
    }

    /// The shape's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Cell centres in arena coordinates (metres).
    pub fn cells(&self) -> &[[f64; 2]] {
        &self.cells
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// Whether the shape has no cells (never for shapes from the loaders).
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// Side of a cell in metres (scaled).
    pub fn l_cell(&self) -> f64 {
        self.l_cell
    }

    /// The placement this shape was made with.
    pub fn placement(&self) -> &ShapePlacement {
        &self.placement
    }

    /// Distance from a cell centre within which a point counts as inside: sqrt(2) l_cell / 2.
    pub fn inside_radius(&self) -> f64 {
        self.l_cell * std::f64::consts::FRAC_1_SQRT_2
    }

    /// The index of the cell whose centre is nearest to `p`, and its distance. For an empty shape (never
    /// from the loaders): `(0, f64::INFINITY)`.
    pub fn nearest_cell(&self, p: [f64; 2]) -> (usize, f64) {
        let g = &self.grid;
        let (bx, by) = g.bucket_of(p);
        let (bx, by) = (bx as isize, by as isize);
        let (nx, ny) = (g.nx as isize, g.ny as isize);
        let mut best = (0usize, f64::INFINITY);
        let visit = |x: isize, y: isize, best: &mut (usize, f64)| {
            if x < 0 || y < 0 || x >= nx || y >= ny {
                return;
            }
            for &i in g.bucket(x as usize, y as usize) {
                let c = self.cells[i as usize];
                let d2 = (c[0] - p[0]).powi(2) + (c[1] - p[1]).powi(2);
                if d2 < best.1 || (d2 == best.1 && (i as usize) < best.0) {
                    *best = (i as usize, d2);
                }
            }
        };
        // p's squared distance to the grid's box: for a point outside it (most of an ARM's grid around a
        // small shape), every cell c satisfies |c - p|^2 >= |c - p'|^2 + |p - p'|^2, p' the projection
        // of p onto the box (a convex set holding every cell).
        let out2: f64 = (0..2)
            .map(|a| {
                let (lo, hi) = (g.origin[a], g.origin[a] + g.size * [g.nx, g.ny][a] as f64);
                let d = (lo - p[a]).max(p[a] - hi).max(0.0);
                d * d
            })
            .sum();
        let max_ring = nx.max(ny);
        for k in 0..=max_ring {
            // Every point of a bucket in ring k is at least (k - 1) bucket sizes from p' (p itself when it
            // is inside the box), which lies in p's clamped bucket.
            if k > 0 {
                let bound = (k - 1) as f64 * g.size;
                if bound * bound + out2 > best.1 {
                    break;
                }
            }
            if k == 0 {
                visit(bx, by, &mut best);
                continue;
            }
            for x in bx - k..=bx + k {
                visit(x, by - k, &mut best);
                visit(x, by + k, &mut best);
            }
            for y in by - k + 1..=by + k - 1 {
                visit(bx - k, y, &mut best);
                visit(bx + k, y, &mut best);
            }
        }
        (best.0, best.1.sqrt())
    }

    /// Whether `p` is inside the shape: the nearest cell centre is within sqrt(2) l_cell / 2.
    pub fn is_inside(&self, p: [f64; 2]) -> bool {
        self.nearest_cell(p).1 <= self.inside_radius()
    }

    /// Call `f(index, distance)` for every cell whose centre is within `radius` of `p`, in no particular
    /// order; allocates nothing.
    pub fn for_each_cell_within(&self, p: [f64; 2], radius: f64, mut f: impl FnMut(usize, f64)) {
        let g = &self.grid;
        if self.cells.is_empty()
            || radius.is_nan()
            || radius < 0.0
            || !p[0].is_finite()
            || !p[1].is_finite()
        {
            return;
        }
        let (x0, y0) = g.bucket_of([p[0] - radius, p[1] - radius]);
        let (x1, y1) = g.bucket_of([p[0] + radius, p[1] + radius]);
        let r2 = radius * radius;
        for y in y0..=y1 {
            for x in x0..=x1 {
                for &i in g.bucket(x, y) {
                    let c = self.cells[i as usize];
                    let d2 = (c[0] - p[0]).powi(2) + (c[1] - p[1]).powi(2);
                    if d2 <= r2 {
                        f(i as usize, d2.sqrt());
                    }
                }
            }
        }
    }

    /// The boundary of the union of the cell squares, as segments in arena coordinates (collinear
    /// neighbouring edges merged). The cells are assumed to lie on a lattice of spacing `l_cell`, as the
    /// loaders' cells do.
    pub fn outline(&self) -> Vec<[[f64; 2]; 2]> {
        let Some(&base) = self.local.first() else {
            return Vec::new();
        };
        let l = self.l_cell;
        let keys: Vec<(i64, i64)> = self
            .local
            .iter()
            .map(|c| {
                (
                    ((c[0] - base[0]) / l).round() as i64,
                    ((c[1] - base[1]) / l).round() as i64,
                )
            })
            .collect();
        let set: HashSet<(i64, i64)> = keys.iter().copied().collect();
        // Corner lattice: cell (i, j) spans corners i..i+1 by j..j+1.
        let mut vertical: BTreeMap<i64, Vec<i64>> = BTreeMap::new();
        let mut horizontal: BTreeMap<i64, Vec<i64>> = BTreeMap::new();
        for &(i, j) in &set {
            if !set.contains(&(i - 1, j)) {
                vertical.entry(i).or_default().push(j);
            }
            if !set.contains(&(i + 1, j)) {
                vertical.entry(i + 1).or_default().push(j);
            }
            if !set.contains(&(i, j - 1)) {
                horizontal.entry(j).or_default().push(i);
            }
            if !set.contains(&(i, j + 1)) {
                horizontal.entry(j + 1).or_default().push(i);
            }
        }
        let (sin, cos) = self.placement.rotation.sin_cos();
        let off = self.placement.offset;
        let world = |ci: f64, cj: f64| {
            let x = base[0] + (ci - 0.5) * l;
            let y = base[1] + (cj - 0.5) * l;
            [cos * x - sin * y + off[0], sin * x + cos * y + off[1]]
        };
        let mut out = Vec::new();
        let mut runs = |lines: BTreeMap<i64, Vec<i64>>, vertical: bool| {
            for (line, mut starts) in lines {
                starts.sort_unstable();
                starts.dedup();
                let mut k = 0;
                while k < starts.len() {
                    let a = starts[k];
                    let mut b = a + 1;
                    k += 1;
                    while k < starts.len() && starts[k] == b {
                        b += 1;
                        k += 1;
                    }
                    let (p, q) = if vertical {
                        (world(line as f64, a as f64), world(line as f64, b as f64))
                    } else {
                        (world(a as f64, line as f64), world(b as f64, line as f64))
                    };
                    out.push([p, q]);
                }
            }
        };
        runs(vertical, true);
        runs(horizontal, false);
        out
    }
}

/// The file stem of `path`, or "shape".
fn file_stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "shape".to_string())
}

/// The value of top-level `key` of a shape file, converted to `T`; `None` when absent.
fn field_value<T: serde::de::DeserializeOwned>(
    path: &Path,
    table: &toml::Table,
    key: &str,
) -> Result<Option<T>> {
    match table.get(key) {
        None => Ok(None),
        Some(v) => v
            .clone()
            .try_into()
            .map(Some)
            .map_err(|e: toml::de::Error| Error::input(path, "shape file", key, toml_message(&e))),
    }
}

/// A TOML error as one line.
fn toml_message(e: &toml::de::Error) -> String {
    e.to_string()
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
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

/// Cell centres in metres for lattice cells `(column, row)`, centred on the centre of their bounding box.
fn centred_cells(lattice: &[(i64, i64)], l_cell: f64) -> Vec<[f64; 2]> {
    let (mut c0, mut c1, mut r0, mut r1) = (i64::MAX, i64::MIN, i64::MAX, i64::MIN);
    for &(c, r) in lattice {
        c0 = c0.min(c);
        c1 = c1.max(c);
        r0 = r0.min(r);
        r1 = r1.max(r);
    }
    let cc = (c0 + c1) as f64 / 2.0;
    let cr = (r0 + r1) as f64 / 2.0;
    lattice
        .iter()
        .map(|&(c, r)| [(c as f64 - cc) * l_cell, (r as f64 - cr) * l_cell])
        .collect()
}

/// Bounding box of points (`lo`, `hi`).
fn bounds(points: &[[f64; 2]]) -> ([f64; 2], [f64; 2]) {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in points {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

/// Check a polygon from a shape file: finite vertices, a closing duplicate and repeated vertices dropped, at
/// least 3 vertices, non-zero area, no crossing edges.
fn clean_polygon(path: &Path, field: &str, raw: &[[f64; 2]]) -> Result<Vec<[f64; 2]>> {
    if let Some(i) = raw
        .iter()
        .position(|v| !(v[0].is_finite() && v[1].is_finite()))
    {
        return Err(Error::input(
            path,
            field,
            format!("{field}[{i}]"),
            format!("vertex [{}, {}] is not finite", raw[i][0], raw[i][1]),
        ));
    }
    let mut poly: Vec<[f64; 2]> = Vec::with_capacity(raw.len());
    for v in raw {
        if poly.last() != Some(v) {
            poly.push(*v);
        }
    }
    while poly.len() > 1 && poly.first() == poly.last() {
        poly.pop();
    }
    if poly.len() < 3 {
        return Err(Error::input(
            path,
            field,
            field,
            format!(
                "degenerate: {} distinct vertices, need at least 3",
                poly.len()
            ),
        ));
    }
    let (lo, hi) = bounds(&poly);
    let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    let area = signed_area(&poly).abs();
    if area.is_nan() || area <= 1e-12 * extent * extent {
        return Err(Error::input(path, field, field, "degenerate: zero area"));
    }
    let n = poly.len();
    if n <= 2000 {
        for a in 0..n {
            for b in a + 1..n {
                // Skip neighbouring edges (which share a vertex).
                if b == a + 1 || (a == 0 && b == n - 1) {
                    continue;
                }
                if segments_cross(poly[a], poly[(a + 1) % n], poly[b], poly[(b + 1) % n]) {
                    return Err(Error::input(
                        path,
                        field,
                        field,
                        format!("degenerate: edges {a} and {b} cross"),
                    ));
                }
            }
        }
    }
    Ok(poly)
}

fn signed_area(poly: &[[f64; 2]]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| {
            let (p, q) = (poly[i], poly[(i + 1) % n]);
            p[0] * q[1] - q[0] * p[1]
        })
        .sum::<f64>()
        / 2.0
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Whether segments pq and rs intersect (touching included).
fn segments_cross(p: [f64; 2], q: [f64; 2], r: [f64; 2], s: [f64; 2]) -> bool {
    let d1 = cross(r, s, p);
    let d2 = cross(r, s, q);
    let d3 = cross(p, q, r);
    let d4 = cross(p, q, s);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    let on = |a: [f64; 2], b: [f64; 2], c: [f64; 2], d: f64| {
        d == 0.0
            && c[0] >= a[0].min(b[0])
            && c[0] <= a[0].max(b[0])
            && c[1] >= a[1].min(b[1])
            && c[1] <= a[1].max(b[1])
    };
    on(r, s, p, d1) || on(r, s, q, d2) || on(p, q, r, d3) || on(p, q, s, d4)
}

/// Even-odd point-in-polygon test.
fn point_in_polygon(p: [f64; 2], poly: &[[f64; 2]]) -> bool {
    let n = poly.len();
    let mut inside = false;
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (poly[i], poly[j]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
            if p[0] < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

/// Whether segment ab meets the closed axis-aligned square of centre c and half-side h (Liang-Barsky).
fn segment_meets_square(a: [f64; 2], b: [f64; 2], c: [f64; 2], h: f64) -> bool {
    let d = [b[0] - a[0], b[1] - a[1]];
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..2 {
        let lo = c[k] - h - a[k];
        let hi = c[k] + h - a[k];
        if d[k] == 0.0 {
            if lo > 0.0 || hi < 0.0 {
                return false;
            }
        } else {
            let (mut ta, mut tb) = (lo / d[k], hi / d[k]);
            if ta > tb {
                std::mem::swap(&mut ta, &mut tb);
            }
            t0 = t0.max(ta);
            t1 = t1.min(tb);
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

/// Whether the square of centre c and half-side `half` lies inside `outer` and outside every hole: its
/// centre and corners are, and no polygon edge meets it. The square is shrunk by a hair so that edges lying
/// exactly on grid lines do not exclude the cells they bound.
fn square_inside(c: [f64; 2], half: f64, outer: &[[f64; 2]], holes: &[Vec<[f64; 2]>]) -> bool {
    let h = half * (1.0 - 1e-7);
    let inside = |p: [f64; 2]| {
        point_in_polygon(p, outer) && !holes.iter().any(|hole| point_in_polygon(p, hole))
    };
    let points = [
        c,
        [c[0] - h, c[1] - h],
        [c[0] + h, c[1] - h],
        [c[0] + h, c[1] + h],
        [c[0] - h, c[1] + h],
    ];
    if !points.iter().all(|&p| inside(p)) {
        return false;
    }
    let edges_clear = |poly: &[[f64; 2]]| {
        let n = poly.len();
        (0..n).all(|i| !segment_meets_square(poly[i], poly[(i + 1) % n], c, h))
    };
    edges_clear(outer) && holes.iter().all(|hole| edges_clear(hole))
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

    #[test]
    fn square_on_grid_lines_is_inside() {
        let outer = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]];
        assert!(square_inside([0.5, 0.5], 0.5, &outer, &[]));
        assert!(!square_inside([2.5, 0.5], 0.5, &outer, &[]));
    }

    #[test]
    fn outline_of_two_cells() {
        let shape = Shape::new("two", vec![[0.0, 0.0], [1.0, 0.0]], 1.0).unwrap();
        let placed = shape.placed(&ShapePlacement::default());
        let segs = placed.outline();
        // Two vertical ends, two merged horizontal sides.
        assert_eq!(segs.len(), 4);
        let perimeter: f64 = segs
            .iter()
            .map(|s| (s[1][0] - s[0][0]).hypot(s[1][1] - s[0][1]))
            .sum();
        assert!((perimeter - 6.0).abs() < 1e-12);
    }
}
