//! The one font every figure uses, vendored so that SVG layout and PNG text are the same
//! on every machine, with no system font library: DejaVu Sans (`assets/fonts/`, licence
//! beside it). plotters measures text with it (ab_glyph), resvg draws PNG text with it.
use std::sync::{Arc, OnceLock};

use super::PlotError;

/// DejaVu Sans, regular.
pub(crate) const DEJAVU_SANS: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// The family name the figures ask for; SVG viewers substitute their own sans-serif.
pub(crate) const FAMILY: &str = "sans-serif";

/// Registers the vendored font with plotters, once per process.
pub(crate) fn register() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FAMILY, plotters::style::FontStyle::Normal, DEJAVU_SANS)
            .is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::render(
            "the vendored DejaVu Sans font does not parse",
        ))
    }
}

/// A font database holding only the vendored font, for resvg.
pub(crate) fn database() -> Arc<resvg::usvg::fontdb::Database> {
    static DB: OnceLock<Arc<resvg::usvg::fontdb::Database>> = OnceLock::new();
    DB.get_or_init(|| {
        let mut db = resvg::usvg::fontdb::Database::new();
        db.load_font_data(DEJAVU_SANS.to_vec());
        db.set_sans_serif_family("DejaVu Sans");
        Arc::new(db)
    })
    .clone()
}
