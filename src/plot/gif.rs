//! Animated GIFs of runs: one frame per recorded step, agents as [`Marker`]s over the arena, with an optional
//! target-shape outline and a caption (e.g. the time).
//!
//! Frames stream into a temporary file beside the target; [`GifWriter::finish`] completes it and renames
//! it over the target, and a writer dropped without `finish` removes its temporary file. GIF stores frame
//! delays in hundredths of a second, so delays are rounded to 10 ms.

use super::overlay::{self, Extent, Marker, Segment};
use super::{check_size, draw_err, font};
use crate::error::{Error, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// One frame of an animation.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Frame {
    /// Text above the arena, e.g. `t = 12.3 s` (empty: none).
    pub caption: String,
    /// Agents.
    pub markers: Vec<Marker>,
    /// Target-shape outline segments.
    pub outline: Vec<Segment>,
}

/// Arena background in animations.
const ARENA: RGBColor = RGBColor(38, 38, 56);

/// Distinguishes the temporary files of writers in one process.
static NEXT_TEMP: AtomicU64 = AtomicU64::new(0);

/// Writes an animated GIF frame by frame.
pub struct GifWriter {
    area: Option<DrawingArea<BitMapBackend<'static>, Shift>>,
    path: PathBuf,
    temp: PathBuf,
    extent: Extent,
    frames: usize,
}

impl GifWriter {
    /// Start an animation of `extent` at `size` pixels (width, height), each frame shown `frame_delay_ms`.
    pub fn create(
        path: impl AsRef<Path>,
        extent: Extent,
        size: (u32, u32),
        frame_delay_ms: u32,
    ) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        check_size(&path, size)?;
        if size.0 > u32::from(u16::MAX) || size.1 > u32::from(u16::MAX) {
            return Err(Error::Invalid(format!(
                "{}: GIF size {}x{} px is too large",
                path.display(),
                size.0,
                size.1
            )));
        }
        extent.check(&path)?;
        font::register()?;
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let temp = path.with_file_name(format!(
            ".{name}.{}.{}.tmp",
            std::process::id(),
            NEXT_TEMP.fetch_add(1, Ordering::Relaxed)
        ));
        let backend = BitMapBackend::gif(&temp, size, frame_delay_ms).map_err(|e| {
            let _ = std::fs::remove_file(&temp);
            Error::io(&path, e)
        })?;
        Ok(GifWriter {
            area: Some(backend.into_drawing_area()),
            path,
            temp,
            extent,
            frames: 0,
        })
    }

    /// Frames written so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Draw `frame` and append it to the animation.
    pub fn push(&mut self, frame: &Frame) -> Result<()> {
        let path = self.path.as_path();
        let Some(root) = &self.area else {
            return Err(Error::Invalid(format!(
                "{}: GIF already finished",
                path.display()
            )));
        };
        draw_frame(root, &self.extent, frame, path)?;
        root.present().map_err(draw_err(path))?;
        self.frames += 1;
        Ok(())
    }

    /// Complete the file and rename it over the target. Errors if no frame was pushed.
    pub fn finish(mut self) -> Result<()> {
        let path = self.path.clone();
        if self.frames == 0 {
            return Err(Error::Invalid(format!(
                "{}: GIF has no frames",
                path.display()
            )));
        }
        // Dropping the backend writes the GIF trailer and closes the file.
        drop(self.area.take());
        let result = (|| -> std::io::Result<()> {
            let mut file = std::fs::File::open(&self.temp)?;
            file.sync_all()?;
            let (mut magic, mut trailer) = ([0u8; 6], [0u8; 1]);
            file.read_exact(&mut magic)?;
            file.seek(SeekFrom::End(-1))?;
            file.read_exact(&mut trailer)?;
            if &magic != b"GIF89a" || trailer != [0x3B] {
                return Err(std::io::Error::other("incomplete GIF stream"));
            }
            std::fs::rename(&self.temp, &path)
        })();
        result.map_err(|e| Error::io(&path, e))
    }
}

/// One frame drawn at `size` pixels (width, height) as RGB bytes, row-major from the top-left: what a
/// [`GifWriter`] appends, for a caller that shows frames itself (a Python environment's `render`).
pub fn render_rgb(frame: &Frame, extent: Extent, size: (u32, u32)) -> Result<Vec<u8>> {
    let path = Path::new("frame");
    check_size(path, size)?;
    extent.check(path)?;
    font::register()?;
    let mut buf = vec![0u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        draw_frame(&root, &extent, frame, path)?;
        root.present().map_err(draw_err(path))?;
    }
    Ok(buf)
}

/// `frame` over `extent` on `root`: the caption, the arena, the outline and the agents.
fn draw_frame(root: &super::Canvas, e: &Extent, frame: &Frame, path: &Path) -> Result<()> {
    root.fill(&WHITE).map_err(draw_err(path))?;
    let body = if frame.caption.is_empty() {
        root.clone()
    } else {
        root.titled(&frame.caption, ("sans-serif", 18))
            .map_err(draw_err(path))?
    };
    let mut chart = overlay::arena_chart(&body, e, "x (m)", "y (m)", path)?;
    chart.plotting_area().fill(&ARENA).map_err(draw_err(path))?;
    overlay::draw_outline(&mut chart, e, &frame.outline, path)?;
    overlay::draw_markers(&chart, e, &frame.markers, path)
}

impl Drop for GifWriter {
    fn drop(&mut self) {
        drop(self.area.take());
        // After a successful `finish` the temporary file has been renamed away and this finds nothing.
        let _ = std::fs::remove_file(&self.temp);
    }
}
