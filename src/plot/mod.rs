//! Figures: learning curves and time series with 95% bands, heat maps with contours and agents (the Agent
//! Response Map panels), SHAP bar charts and summary plots, and animated GIFs of runs.
//!
//! Every figure is first described ([`Figure`]: title, axes with units, series or overlays, colour scale,
//! legend entries) and then rendered from that description ([`Figure::render`]), so what a figure says
//! can be checked without its pixels.
//!
//! Everything is drawn with plotters into an in-memory bitmap and written atomically (temporary file beside
//! the target, then rename), so an interrupted run never leaves half a figure behind. Text is set in the
//! embedded DejaVu Sans font ([`font`]), so figures render the same on a bare machine without system fonts.
//!
//! - [`series::line_plot`]: named series, each with an optional lower/upper band, optional log y axis.
//! - [`heatmap::heatmap`]: a grid of values in viridis with a colour bar, level-set contours
//!   ([`contour`]) and overlays (agents, trajectories, shape outlines, Voronoi edges; [`overlay`]).
//! - [`bars::bar_chart`]: horizontal bars with optional error bars, e.g. the top-10 SHAP features.
//! - [`swarm::beeswarm`]: signed values per feature coloured by the feature's value (SHAP summary).
//! - [`legend`]: the entries a figure lists; [`colour`]: sequential and diverging scales, tick labels.
//! - [`gif::GifWriter`]: frames of agents over an arena, written as an animated GIF.
//!
//! Non-finite inputs are skipped (a NaN point breaks a line, a NaN cell stays blank); a figure with nothing
//! finite to draw is an error, never a panic.

pub mod bars;
pub mod colour;
pub mod contour;
pub mod figure;
pub mod font;
pub mod gif;
pub mod heatmap;
pub mod legend;
pub mod overlay;
pub mod series;
pub mod swarm;

pub use bars::{bar_chart, BarChart};
pub use colour::{tick_label, ColourScale};
pub use contour::{contour_lines, ContourLine};
pub use figure::{draw, with_unit, Drawn, Figure};
pub use gif::{render_rgb, Frame, GifWriter};
pub use heatmap::{heatmap, HeatMap};
pub use legend::{Glyph, LegendEntry};
pub use overlay::{square_walls, Extent, Marker, MarkerKind, Segment};
pub use series::{line_plot, Band, Legend, LinePlot, Series};
pub use swarm::{beeswarm, Beeswarm, SwarmRow};

use crate::error::{Error, Result};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::{
    BitMapBackend, Cartesian2d, ChartContext, DrawingArea, IntoDrawingArea, RGBColor, TextStyle,
};
use std::fmt::Display;
use std::path::Path;

/// The largest width or height, in pixels, of any figure.
pub const MAX_SIDE_PX: u32 = 8192;

/// The smallest width or height, in pixels, of any figure.
pub const MIN_SIDE_PX: u32 = 64;

/// The drawing area every figure function draws on.
pub(crate) type Canvas<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// Check a figure size.
pub(crate) fn check_size(path: &Path, (w, h): (u32, u32)) -> Result<()> {
    let ok = |s: u32| (MIN_SIDE_PX..=MAX_SIDE_PX).contains(&s);
    if !ok(w) || !ok(h) {
        return Err(Error::Invalid(format!(
            "{}: figure size {w}x{h} px is outside {MIN_SIDE_PX}..={MAX_SIDE_PX} px per side",
            path.display()
        )));
    }
    Ok(())
}

/// Turn a plotters error into the crate's error, naming the figure.
pub(crate) fn draw_err<E: Display>(path: &Path) -> impl Fn(E) -> Error + '_ {
    move |e| Error::Invalid(format!("{}: drawing failed: {e}", path.display()))
}

/// The width in pixels of the widest of `labels` in `style` (the row labels of bars and beeswarm).
pub(crate) fn widest_label<'a>(
    area: &Canvas,
    labels: impl IntoIterator<Item = &'a str>,
    style: &TextStyle,
    path: &Path,
) -> Result<u32> {
    let mut widest = 0;
    for label in labels {
        let (w, _) = area
            .estimate_text_size(label, style)
            .map_err(draw_err(path))?;
        widest = widest.max(w);
    }
    Ok(widest)
}

/// The mesh of a row chart (one labelled row per entry, values along x): light vertical grid lines, x
/// ticks every `x_step` labelled by [`colour::tick_label`], the x axis named `x_label`, no y axis.
pub(crate) fn draw_row_mesh(
    chart: &mut ChartContext<'_, BitMapBackend<'_>, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    x_label: &str,
    x_step: f64,
    path: &Path,
) -> Result<()> {
    chart
        .configure_mesh()
        .disable_y_mesh()
        .disable_y_axis()
        .x_label_formatter(&|v: &f64| colour::tick_label(*v, x_step))
        .x_desc(x_label)
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 15))
        .light_line_style(RGBColor(240, 240, 240))
        .bold_line_style(RGBColor(220, 220, 220))
        .draw()
        .map_err(draw_err(path))
}

/// Render a `size` RGB bitmap with `draw` and write it to `path` as a PNG, atomically.
pub(crate) fn render_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&Canvas) -> Result<()>,
) -> Result<()> {
    check_size(path, size)?;
    font::register()?;
    let (w, h) = size;
    let mut rgb = vec![0u8; 3 * w as usize * h as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        draw(&root)?;
        root.present().map_err(draw_err(path))?;
    }
    let mut png = Vec::new();
    image::ImageEncoder::write_image(
        image::codecs::png::PngEncoder::new(&mut png),
        &rgb,
        w,
        h,
        image::ExtendedColorType::Rgb8,
    )
    .map_err(|e| Error::io(path, e))?;
    crate::io::write_atomic(path, &png)
}

/// The finite range of `values`, or `None` when none is finite.
pub(crate) fn finite_range(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}
