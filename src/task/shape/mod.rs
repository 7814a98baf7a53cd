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
//! Files: `bitmap.rs` and `polygon.rs` load the two sources, `raster.rs` decides which grid cells a polygon
//! covers, `placement.rs` places a shape for an episode, `placed.rs` answers the queries through the
//! bucket grid of [`crate::spatial::BucketGrid`], and `outline.rs` traces the boundary of a placed shape's cells.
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

mod bitmap;
mod outline;

use crate::spatial::bounds;
mod placed;
mod placement;
mod polygon;
mod raster;

pub use bitmap::{HeightOf, PngOptions};
pub use placed::PlacedShape;
pub use placement::{RandomPlacement, ShapePlacement};

use crate::error::{Error, Result};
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
}

/// The file stem of `path`, or "shape".
pub(super) fn file_stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "shape".to_string())
}
