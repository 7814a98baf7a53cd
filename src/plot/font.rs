//! The embedded font: DejaVu Sans (Bitstream Vera licence, `assets/fonts/LICENSE`), registered with
//! plotters' ab_glyph text renderer under the family names plotters asks for, so that every figure has text
//! on a machine without system fonts.

use crate::error::{Error, Result};
use plotters::style::{register_font, FontStyle};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Once;

/// DejaVu Sans, the only font swarmlens draws with.
pub static DEJAVU_SANS: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// The family names registered; plotters' default text styles use `sans-serif`.
const FAMILIES: [&str; 3] = ["sans-serif", "serif", "monospace"];

static REGISTER: Once = Once::new();
static REGISTERED: AtomicBool = AtomicBool::new(false);

/// Register the embedded font with plotters (once per process; later calls only report the outcome).
///
/// Every figure function calls this before drawing; call it yourself before drawing with plotters directly.
pub fn register() -> Result<()> {
    REGISTER.call_once(|| {
        let ok = FAMILIES.iter().all(|family| {
            [FontStyle::Normal, FontStyle::Bold]
                .into_iter()
                .all(|style| register_font(family, style, DEJAVU_SANS).is_ok())
        });
        REGISTERED.store(ok, Ordering::Release);
    });
    if REGISTERED.load(Ordering::Acquire) {
        Ok(())
    } else {
        Err(Error::Invalid(
            "the embedded font DejaVuSans.ttf could not be parsed".into(),
        ))
    }
}
