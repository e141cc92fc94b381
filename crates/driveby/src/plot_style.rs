//! The bundled font `driveby report` draws its PNGs with. With the `studies` feature it is the
//! study crate's plot style (`driveby_study::plot_style`, the one definition of the look every
//! PNG shares); a build without the studies registers the same font file under the same name.

#[cfg(feature = "studies")]
pub use driveby_study::plot_style::ensure_font;

/// Registers the bundled font once per process.
#[cfg(all(feature = "plots", not(feature = "studies")))]
pub fn ensure_font() -> anyhow::Result<()> {
    use plotters::style::{FontStyle, register_font};
    use std::sync::OnceLock;

    const FONT_BYTES: &[u8] = include_bytes!("../../study/assets/DejaVuSans.ttf");
    static DONE: OnceLock<bool> = OnceLock::new();
    if *DONE.get_or_init(|| register_font("sans-serif", FontStyle::Normal, FONT_BYTES).is_ok()) {
        Ok(())
    } else {
        Err(anyhow::anyhow!("the bundled font could not be loaded"))
    }
}
