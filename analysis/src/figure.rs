//! What every figure shares: the font it is set in (DejaVu Sans, embedded in the binary, so
//! figures look the same on every machine) and its two files, PNG and SVG, drawn alike.

use std::sync::Once;

use plotters::style::FontStyle;

static DEJAVU_SANS: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// The family name figures ask plotters for.
pub const FAMILY: &str = "sans-serif";

/// Registers the bundled font with plotters as [`FAMILY`] (once; later calls do nothing).
pub fn register() {
    REGISTER.call_once(|| {
        // The font is a fixed asset of this crate: failing to parse it is a build defect.
        plotters::style::register_font(FAMILY, FontStyle::Normal, DEJAVU_SANS)
            .map_err(|_| ())
            .expect("the embedded DejaVu Sans font parses");
    });
}

/// Draws the same figure to `DIR/STEM.png` and `DIR/STEM.svg` (each written atomically) and
/// evaluates to the two paths; `$draw` is drawn once per backend on the drawing area `$root`.
macro_rules! png_and_svg {
    ($dir:expr, $stem:expr, $size:expr, |$root:ident| $draw:expr) => {{
        use plotters::prelude::IntoDrawingArea as _;
        let png = $dir.join(format!("{}.png", $stem));
        let svg = $dir.join(format!("{}.svg", $stem));
        let fail = |path: &std::path::Path, e: String| $crate::error::AnalysisError::Output {
            path: path.to_owned(),
            message: e,
        };
        {
            let (w, h): (u32, u32) = $size;
            let mut buf = vec![255u8; w as usize * h as usize * 3];
            {
                let $root = plotters::prelude::BitMapBackend::with_buffer(&mut buf, (w, h))
                    .into_drawing_area();
                $draw.map_err(|e| fail(&png, e.to_string()))?;
                $root.present().map_err(|e| fail(&png, e.to_string()))?;
            }
            $crate::atomic_write::png(
                &png,
                &image::RgbImage::from_raw(w, h, buf).expect("buffer of the figure's size"),
            )?;
        }
        {
            let tmp = renderer::output::temporary_sibling(&svg);
            {
                let $root = plotters::prelude::SVGBackend::new(&tmp, $size).into_drawing_area();
                $draw.map_err(|e| fail(&svg, e.to_string()))?;
                $root.present().map_err(|e| fail(&svg, e.to_string()))?;
            }
            std::fs::rename(&tmp, &svg).map_err(|e| $crate::error::AnalysisError::io(&svg, e))?;
        }
        vec![png, svg]
    }};
}
pub(crate) use png_and_svg;
