//! Plots as data: a [`Figure`] is a title, notes and a grid of [`Panel`]s of line [`Series`], drawn by
//! one function for PNG (plotters' bitmap backend) and SVG (`draw.rs`); axis ranges that fit the data
//! robustly are in `ranges.rs`.
//!
//! The grid has no empty cells: a last row with fewer panels spreads them over the whole width. A
//! panel whose data has a far tail (an output that goes to infinity inside the range) can take a robust
//! vertical range ([`Panel::clip_far_tails`]); the points beyond it are drawn as triangles on the edge
//! they leave by, and the line is broken where it jumps from one edge to the other.
//!
//! Text goes through plotters' pure-Rust `ab_glyph` path, which has no system font: DejaVu Sans is
//! compiled into the binary (`assets/fonts`, Bitstream Vera licence) and registered on first use.

use std::io::Write;
use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

use super::CliError;
use super::output::Output;

mod draw;
mod log;
mod ranges;

pub use ranges::{constant_value, finite_range, padded, robust_range};

/// The font family every text is drawn in.
const FONT: &str = "sans-serif";
static DEJAVU_SANS: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// Line colours (the Tableau 10 palette, which stays distinct for colour-blind readers).
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// A neutral colour for reference curves (road input, other models).
pub const GREY: RGBColor = RGBColor(150, 150, 150);

/// The file formats a plot can be written in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlotFormat {
    /// Portable Network Graphics, drawn by plotters' bitmap backend.
    Png,
    /// Scalable Vector Graphics.
    Svg,
}

impl PlotFormat {
    /// The format named by `path`'s extension.
    pub fn of(path: &Path) -> Result<Self, CliError> {
        let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
        match ext.as_deref() {
            Some("png") => Ok(Self::Png),
            Some("svg") => Ok(Self::Svg),
            _ => Err(CliError::Input(format!("cannot plot to {}: use a .png or .svg file name", path.display()))),
        }
    }
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mark {
    /// A polyline through the points, broken at non-finite values.
    Line,
    /// Points above the vertical range: triangles on the top edge at their abscissae.
    Above,
    /// Points below the vertical range: triangles on the bottom edge at their abscissae.
    Below,
}

/// One line of a panel.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend entry (`None`: not in the legend).
    pub label: Option<String>,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates.
    pub y: Vec<f64>,
    /// Line colour.
    pub color: RGBColor,
    /// Opacity, 1 for opaque.
    pub opacity: f64,
    /// Line width (px).
    pub width: u32,
    /// Dashed instead of solid.
    pub dashed: bool,
    /// Line or off-scale markers.
    pub mark: Mark,
}

impl Series {
    /// A solid line of width 2.
    pub fn line(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>, color: RGBColor) -> Self {
        Self { label: Some(label.into()), x, y, color, opacity: 1.0, width: 2, dashed: false, mark: Mark::Line }
    }

    /// The same line, dashed.
    pub fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }

    /// The same line, faint (for reference curves behind the main ones).
    pub fn faint(mut self) -> Self {
        self.opacity = 0.45;
        self.width = 1;
        self
    }

    /// The same line with another width.
    pub fn width(mut self, width: u32) -> Self {
        self.width = width;
        self
    }
}

/// Where a panel's legend goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Legend {
    /// The corner with the fewest data points under it (top right on a tie).
    Auto,
    /// Top right corner.
    UpperRight,
    /// Top left corner.
    UpperLeft,
    /// Bottom right corner.
    LowerRight,
    /// Bottom left corner.
    LowerLeft,
}

/// One chart of a figure.
#[derive(Clone, Debug)]
pub struct Panel {
    /// Caption above the chart.
    pub title: Option<String>,
    /// Horizontal axis description, with unit.
    pub x_label: String,
    /// Vertical axis description, with unit.
    pub y_label: String,
    /// Horizontal range; `None` fits the data.
    pub x_range: Option<(f64, f64)>,
    /// Vertical range; `None` fits the data with a margin.
    pub y_range: Option<(f64, f64)>,
    /// The lines, drawn in order (later ones on top).
    pub series: Vec<Series>,
    /// Legend position.
    pub legend: Legend,
    /// A logarithmic horizontal axis (values that are not positive are left out).
    pub log_x: bool,
    /// A logarithmic vertical axis (values that are not positive are left out).
    pub log_y: bool,
}

impl Panel {
    /// An empty panel with axis labels.
    pub fn new(x_label: impl Into<String>, y_label: impl Into<String>) -> Self {
        Self {
            title: None,
            x_label: x_label.into(),
            y_label: y_label.into(),
            x_range: None,
            y_range: None,
            series: Vec::new(),
            legend: Legend::Auto,
            log_x: false,
            log_y: false,
        }
    }

    /// The smallest and largest finite ordinate (or abscissa with `x`) of all lines.
    pub fn data_range(&self, x: bool) -> Option<(f64, f64)> {
        let lines = self.series.iter().filter(|s| s.mark == Mark::Line);
        finite_range(lines.flat_map(|s| if x { &s.x } else { &s.y }).copied())
    }

    /// The vertical range drawn: the one set, or the data's with a margin.
    fn y_range_or_fit(&self) -> (f64, f64) {
        self.y_range.unwrap_or_else(|| self.data_range(false).map_or((-1.0, 1.0), |r| padded(r, 0.06)))
    }
}

/// A titled grid of panels.
#[derive(Clone, Debug)]
pub struct Figure {
    /// Title above the grid.
    pub title: String,
    /// Lines of smaller text under the title (what the panels leave out, such as constant values).
    pub notes: Vec<String>,
    /// Grid columns (rows follow from the number of panels; a last row with fewer panels spreads them
    /// over the whole width).
    pub columns: usize,
    /// Size of one panel (px).
    pub panel_size: (u32, u32),
    /// The panels, row by row.
    pub panels: Vec<Panel>,
}

impl Figure {
    /// A figure without notes.
    pub fn new(title: impl Into<String>, columns: usize, panel_size: (u32, u32), panels: Vec<Panel>) -> Self {
        Self { title: title.into(), notes: Vec::new(), columns, panel_size, panels }
    }
}

/// Writes `figure` to `out` in the format of its extension.
pub fn save(figure: &Figure, out: &mut Output) -> Result<(), CliError> {
    register_fonts();
    let format = PlotFormat::of(out.path())?;
    let size = figure.size();
    let fail = |e: String| CliError::Input(format!("cannot draw {}: {e}", out.path().display()));
    match format {
        PlotFormat::Png => {
            let root = BitMapBackend::new(out.temp_path(), size).into_drawing_area();
            draw::draw(&root, figure, true).map_err(|e| fail(e.to_string()))?;
        }
        PlotFormat::Svg => {
            let mut text = String::new();
            {
                let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
                draw::draw(&root, figure, false).map_err(|e| fail(e.to_string()))?;
            }
            out.write_with(|f| f.write_all(text.as_bytes()))?;
        }
    }
    Ok(())
}

fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is compiled in and known to parse (a test checks it), so failure cannot happen at
        // run time; if it ever did, plotters would report the missing font as a drawing error.
        let _ = register_font(FONT, FontStyle::Normal, DEJAVU_SANS);
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_font_parses() {
        assert!(ab_glyph_parses(DEJAVU_SANS));
    }

    fn ab_glyph_parses(bytes: &'static [u8]) -> bool {
        register_font("mechgen-test", FontStyle::Normal, bytes).is_ok()
    }
}
