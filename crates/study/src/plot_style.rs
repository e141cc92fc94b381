//! The look every PNG driveby draws shares: the bundled font and the series colours.
//!
//! Text is drawn with plotters' pure-Rust `ab_glyph` renderer and the DejaVu Sans font shipped in
//! `assets/` (Bitstream Vera licence, see `assets/DejaVuSans-LICENSE.txt`), so no system font
//! library is needed.

use std::sync::OnceLock;

use anyhow::{Result, anyhow};
use plotters::style::{FontStyle, RGBColor, register_font};

/// The family name the bundled font is registered under.
pub const FONT: &str = "sans-serif";
const FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Colours of successive series (damping 0 % .. 5 % and the like), readable on white.
const COLOURS: [RGBColor; 8] = [
    RGBColor(0, 0, 0),
    RGBColor(0, 90, 200),
    RGBColor(0, 160, 70),
    RGBColor(230, 120, 0),
    RGBColor(200, 0, 40),
    RGBColor(140, 60, 180),
    RGBColor(120, 120, 120),
    RGBColor(0, 170, 180),
];

/// The colour of series `i`.
pub fn colour(i: usize) -> RGBColor {
    COLOURS[i % COLOURS.len()]
}

/// Registers the bundled font once per process.
pub fn ensure_font() -> Result<()> {
    static DONE: OnceLock<bool> = OnceLock::new();
    if *DONE.get_or_init(|| register_font(FONT, FontStyle::Normal, FONT_BYTES).is_ok()) {
        Ok(())
    } else {
        Err(anyhow!("the bundled font could not be loaded"))
    }
}
