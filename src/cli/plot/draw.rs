//! Drawing a [`Figure`] with plotters: the grid, each panel's mesh, lines (cut at the plotting area,
//! thinned, broken at non-finite values), off-scale markers, legends in the emptiest corner, and tick
//! labels with the decimals their spacing needs.

use plotters::chart::SeriesAnno;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{FONT, Figure, Legend, Mark, Panel, Series, log, padded};

/// Most points drawn per series; longer series are thinned keeping each bucket's extremes.
const MAX_DRAWN_POINTS: usize = 4000;

const TITLE_HEIGHT: u32 = 44;
const NOTE_HEIGHT: u32 = 24;
const X_LABELS: usize = 9;
const Y_LABELS: usize = 8;

impl Figure {
    fn columns(&self) -> usize {
        self.columns.clamp(1, self.panels.len().max(1))
    }

    fn header_height(&self) -> u32 {
        TITLE_HEIGHT + NOTE_HEIGHT * self.notes.len() as u32 + if self.notes.is_empty() { 0 } else { 6 }
    }

    pub(super) fn size(&self) -> (u32, u32) {
        let cols = self.columns();
        let rows = self.panels.len().div_ceil(cols);
        (self.panel_size.0 * cols as u32, self.panel_size.1 * rows as u32 + self.header_height())
    }
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

fn draw_line<'a, 'c, DB: DrawingBackend + 'a>(
    chart: &'c mut Chart<'a, DB>,
    points: Vec<(f64, f64)>,
    style: ShapeStyle,
    dashed: bool,
) -> Result<&'c mut SeriesAnno<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    if dashed {
        chart.draw_series(DashedLineSeries::new(points, 9, 6, style))
    } else {
        chart.draw_series(LineSeries::new(points, style))
    }
}

pub(super) fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, figure: &Figure, bitmap: bool) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let (width, _) = root.dim_in_pixel();
    let (header, body) = root.split_vertically(figure.header_height());
    let centred = Pos::new(HPos::Center, VPos::Center);
    header.draw_text(
        &figure.title,
        &TextStyle::from((FONT, 24).into_font()).color(&BLACK).pos(centred),
        (width as i32 / 2, TITLE_HEIGHT as i32 / 2 + 2),
    )?;
    for (i, note) in figure.notes.iter().enumerate() {
        let y = TITLE_HEIGHT + NOTE_HEIGHT * i as u32 + NOTE_HEIGHT / 2;
        header.draw_text(
            note,
            &TextStyle::from((FONT, 16).into_font()).color(&BLACK.mix(0.75)).pos(centred),
            (width as i32 / 2, y as i32),
        )?;
    }
    let cols = figure.columns();
    let rows = figure.panels.len().div_ceil(cols);
    // One width of the tick-label area for all panels, so that stacked panels line up.
    let y_area = figure.panels.iter().map(y_label_width).max().unwrap_or(40);
    if rows > 0 {
        for (row, area) in figure.panels.chunks(cols).zip(body.split_evenly((rows, 1))) {
            for (cell, panel) in area.split_evenly((1, row.len())).iter().zip(row) {
                draw_panel(cell, panel, bitmap, y_area)?;
            }
        }
    }
    root.present()
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    bitmap: bool,
    y_area: u32,
) -> DrawResult<DB> {
    // Logarithmic axes are drawn as linear ones over the logarithms.
    let in_decades;
    let panel = if panel.log_x || panel.log_y {
        in_decades = log::in_decades(panel);
        &in_decades
    } else {
        panel
    };
    let x_range = panel.x_range.or_else(|| panel.data_range(true)).map_or((0.0, 1.0), |r| padded(r, 0.0));
    let y_range = panel.y_range_or_fit();
    let (x_fmt, x_labels) = axis_ticks(x_range, X_LABELS, panel.log_x);
    let (y_fmt, y_labels) = axis_ticks(y_range, Y_LABELS, panel.log_y);
    let mut builder = ChartBuilder::on(area);
    builder.margin_top(6).margin_bottom(8).margin_left(10).margin_right(24);
    builder.x_label_area_size(54).y_label_area_size(y_area);
    if let Some(title) = &panel.title {
        builder.caption(title, (FONT, 19));
    }
    let mut chart = builder.build_cartesian_2d(x_range.0..x_range.1, y_range.0..y_range.1)?;
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .axis_desc_style((FONT, 17))
        .label_style((FONT, 14))
        .x_labels(x_labels)
        .y_labels(y_labels)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .bold_line_style(BLACK.mix(0.12))
        .light_line_style(BLACK.mix(0.04))
        .x_max_light_lines(if panel.log_x { 0 } else { 10 })
        .y_max_light_lines(if panel.log_y { 0 } else { 10 })
        .axis_style(BLACK.mix(0.7))
        .draw()?;
    // A logarithmic axis has its grid at 2 to 9 times each decade.
    let minor = ShapeStyle { color: BLACK.mix(0.06), filled: false, stroke_width: 1 };
    if panel.log_x {
        let lines =
            log::minor_lines(x_range).into_iter().map(|x| PathElement::new([(x, y_range.0), (x, y_range.1)], minor));
        chart.draw_series(lines)?;
    }
    if panel.log_y {
        let lines =
            log::minor_lines(y_range).into_iter().map(|y| PathElement::new([(x_range.0, y), (x_range.1, y)], minor));
        chart.draw_series(lines)?;
    }
    let mut labelled = false;
    let (width_px, height_px) = chart.plotting_area().dim_in_pixel();
    let pixel =
        ((x_range.1 - x_range.0) / f64::from(width_px.max(1)), (y_range.1 - y_range.0) / f64::from(height_px.max(1)));
    for s in &panel.series {
        let style = ShapeStyle { color: s.color.mix(s.opacity), filled: false, stroke_width: s.width };
        if s.mark != Mark::Line {
            draw_markers(&mut chart, s, style, x_range, y_range)?;
            labelled |= s.label.is_some();
            continue;
        }
        // plotters does not clip to the plotting area, so lines that leave a fixed range are cut here.
        let pieces: Vec<Vec<(f64, f64)>> =
            finite_runs(&s.x, &s.y).iter().flat_map(|run| clip(run, x_range, y_range)).collect();
        // Wide bitmap lines become polygons in plotters, and at a sharp spike (up and straight back
        // down) their inner join lands far outside the chart. Bitmaps get stacked 1 px lines instead;
        // SVG strokes its lines natively.
        let (offsets, line_style) = if bitmap && s.width > 1 {
            (stroke_offsets(s.width), ShapeStyle { stroke_width: 1, ..style })
        } else {
            (vec![(0, 0)], style)
        };
        let mut strokes: Vec<Vec<(f64, f64)>> = Vec::new();
        for piece in &pieces {
            for &(ox, oy) in &offsets {
                let (dx, dy) = (f64::from(ox) * pixel.0, f64::from(oy) * pixel.1);
                strokes.push(piece.iter().map(|&(x, y)| (x + dx, y + dy)).collect());
            }
        }
        // The legend entry hangs on the last stroke drawn (an empty one when nothing is inside).
        let last = strokes.pop().unwrap_or_default();
        for stroke in strokes {
            draw_line(&mut chart, stroke, line_style, s.dashed)?;
        }
        let drawn = draw_line(&mut chart, last, line_style, s.dashed)?;
        if let Some(label) = &s.label {
            labelled = true;
            let legend_style = ShapeStyle { stroke_width: s.width.max(2), ..style };
            let mark = move |(x, y): (i32, i32)| vec![(x, y), (x + 26, y)];
            let entry = drawn.label(label.as_str());
            if s.dashed {
                entry.legend(move |p| DashedPathElement::new(mark(p), 7, 4, legend_style));
            } else {
                entry.legend(move |p| PathElement::new(mark(p), legend_style));
            }
        }
    }
    if labelled {
        let corner = if panel.legend == Legend::Auto { emptiest_corner(panel, x_range, y_range) } else { panel.legend };
        let position = match corner {
            Legend::Auto | Legend::UpperRight => SeriesLabelPosition::UpperRight,
            Legend::UpperLeft => SeriesLabelPosition::UpperLeft,
            Legend::LowerRight => SeriesLabelPosition::LowerRight,
            Legend::LowerLeft => SeriesLabelPosition::LowerLeft,
        };
        chart
            .configure_series_labels()
            .position(position)
            .margin(12)
            .legend_area_size(34)
            .label_font((FONT, 15))
            .background_style(WHITE.mix(0.88))
            .border_style(BLACK.mix(0.35))
            .draw()?;
    }
    Ok(())
}

/// Triangles on the top (or bottom) edge at the abscissae of the points above (or below) the range.
fn draw_markers<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    s: &Series,
    style: ShapeStyle,
    x_range: (f64, f64),
    y_range: (f64, f64),
) -> DrawResult<DB> {
    let above = s.mark == Mark::Above;
    let edge = if above { y_range.1 } else { y_range.0 };
    let xs: Vec<f64> = s.x.iter().copied().filter(|x| (x_range.0..=x_range.1).contains(x)).collect();
    let stride = xs.len().div_ceil(MAX_MARKERS).max(1);
    let fill = ShapeStyle { filled: true, ..style };
    let drawn = chart.draw_series(
        xs.iter().step_by(stride).map(|&x| EmptyElement::at((x, edge)) + Polygon::new(triangle(above, 0), fill)),
    )?;
    if let Some(label) = &s.label {
        drawn.label(label.as_str()).legend(move |p| {
            EmptyElement::at(p) + Polygon::new(triangle(true, 6), fill) + Polygon::new(triangle(false, 20), fill)
        });
    }
    Ok(())
}

/// Most off-scale markers drawn per series; more are thinned evenly.
const MAX_MARKERS: usize = 400;

/// A triangle pointing up (or down) with its tip at the origin shifted `dx` px right, for the top (or
/// bottom) edge: its body lies inside the plotting area.
fn triangle(up: bool, dx: i32) -> Vec<(i32, i32)> {
    let s = if up { 1 } else { -1 };
    vec![(dx, -4 * s), (dx - 5, 5 * s), (dx + 5, 5 * s)]
}

/// The stretches of `(x, y)` between non-finite values, each thinned to its share of
/// [`MAX_DRAWN_POINTS`].
fn finite_runs(x: &[f64], y: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let finite = |i: usize| x[i].is_finite() && y[i].is_finite();
    let n = x.len().min(y.len());
    let mut runs = Vec::new();
    let mut start = 0;
    while start < n {
        while start < n && !finite(start) {
            start += 1;
        }
        let mut end = start;
        while end < n && finite(end) {
            end += 1;
        }
        if end > start {
            let share = (MAX_DRAWN_POINTS * (end - start)).div_ceil(n).max(8);
            runs.push(thin(&x[start..end], &y[start..end], share));
        }
        start = end;
    }
    runs
}

/// The corner of the plotted ranges that the fewest points fall in (the legend box covers about 40 % of
/// the width and 30 % of the height there).
fn emptiest_corner(panel: &Panel, (x0, x1): (f64, f64), (y0, y1): (f64, f64)) -> Legend {
    let (w, h) = (x1 - x0, y1 - y0);
    let corners = [
        (Legend::UpperRight, x1 - 0.4 * w, x1, y1 - 0.3 * h, y1),
        (Legend::UpperLeft, x0, x0 + 0.4 * w, y1 - 0.3 * h, y1),
        (Legend::LowerRight, x1 - 0.4 * w, x1, y0, y0 + 0.3 * h),
        (Legend::LowerLeft, x0, x0 + 0.4 * w, y0, y0 + 0.3 * h),
    ];
    // Off-scale markers sit on the edges.
    let at = |s: &Series, y: f64| match s.mark {
        Mark::Line => y,
        Mark::Above => y1,
        Mark::Below => y0,
    };
    let count = |&(_, a, b, c, d): &(Legend, f64, f64, f64, f64)| {
        panel
            .series
            .iter()
            .flat_map(|s| thin(&s.x, &s.y, MAX_DRAWN_POINTS).into_iter().map(move |(x, y)| (x, at(s, y))))
            .filter(|&(x, y)| x >= a && x <= b && y >= c && y <= d)
            .count()
    };
    let counts: Vec<usize> = corners.iter().map(count).collect();
    let best = (0..corners.len()).min_by_key(|&i| (counts[i], i)).unwrap_or(0);
    corners[best].0
}

/// Tick labels with as many decimals as the tick spacing needs, and no `-0`; in scientific notation
/// (`-8.0e-10`) when that would take more than 6 decimals or the values reach 1e7.
fn tick_formatter(range: (f64, f64), labels: usize) -> impl Fn(&f64) -> String {
    let step = tick_step(range, labels);
    let decimals = if step > 0.0 && step.is_finite() { (-step.log10() - 1e-9).ceil().clamp(0.0, 12.0) } else { 3.0 };
    let largest = range.0.abs().max(range.1.abs());
    let scientific = step.is_finite() && (decimals > 6.0 || largest >= 1e7);
    // Mantissa digits: as many as the spacing needs below the largest value's power of ten.
    let digits = if scientific { (largest.log10().floor() - step.log10().floor()).clamp(0.0, 6.0) as usize } else { 0 };
    let decimals = decimals as usize;
    move |v: &f64| {
        if scientific {
            return if v.abs() < 0.5 * step { "0".to_string() } else { format!("{v:.digits$e}") };
        }
        let s = format!("{v:.decimals$}");
        if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') { s[1..].to_string() } else { s }
    }
}

/// The spacing plotters gives at most `max_points` ticks over `range`: the smallest of 1, 2 and 5
/// times a power of ten that fits (the rule of its `compute_f64_key_points`, replayed here because
/// a label formatter sees one value at a time).
fn tick_step((lo, hi): (f64, f64), max_points: usize) -> f64 {
    let width = hi - lo;
    if !(width > 0.0 && width.is_finite()) || max_points == 0 {
        return f64::NAN;
    }
    let rem = |a: f64, b: f64| {
        let r = a - (a / b).floor() * b;
        if (r - b).abs() < f64::EPSILON { 0.0 } else { r }
    };
    let mut scale = 10f64.powf(width.log10().floor());
    if 1 + (width / scale).floor() as usize > max_points {
        scale *= 10.0;
    }
    'outer: for _ in 0..64 {
        let old = scale;
        for nxt in [2.0, 5.0, 10.0] {
            let step = old / nxt;
            let mut left = lo - rem(lo, step);
            if left < lo {
                left += step;
            }
            let right = hi - rem(hi, step);
            if (1.0 + (right - left) / step).round() as usize > max_points {
                break 'outer;
            }
            scale = step;
        }
    }
    scale
}

/// The width of the area for the description and tick labels of `panel`'s vertical axis.
fn y_label_width(panel: &Panel) -> u32 {
    let range = if panel.log_y { log::in_decades(panel).y_range_or_fit() } else { panel.y_range_or_fit() };
    let (fmt, _) = axis_ticks(range, Y_LABELS, panel.log_y);
    let longest = [range.0, range.1, 0.5 * (range.0 + range.1)].iter().map(|v| fmt(v).len()).max().unwrap_or(4);
    40 + 9 * longest as u32
}

/// A tick label of an axis, from the tick's position.
type TickLabel = Box<dyn Fn(&f64) -> String>;

/// The tick labels of an axis over `range` and how many it asks for: by [`tick_formatter`], or in
/// decades on a logarithmic axis.
fn axis_ticks(range: (f64, f64), labels: usize, logarithmic: bool) -> (TickLabel, usize) {
    if logarithmic {
        (Box::new(|v: &f64| log::label(*v)), log::labels(range, labels))
    } else {
        (Box::new(tick_formatter(range, labels)), labels)
    }
}

/// Pixel offsets of the 1 px lines that together draw a line `width` px wide (a cross around the
/// line, so that steep and flat stretches look equally thick).
fn stroke_offsets(width: u32) -> Vec<(i32, i32)> {
    let mut offsets = vec![(0, 0)];
    for k in 1..width as i32 {
        let d = if k % 2 == 1 { (k + 1) / 2 } else { -(k / 2) };
        offsets.push((d, 0));
        offsets.push((0, d));
    }
    offsets
}

/// The parts of a polyline inside the rectangle `x` × `y`, as separate polylines.
pub fn clip(points: &[(f64, f64)], x: (f64, f64), y: (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let inside = |p: &(f64, f64)| p.0 >= x.0 && p.0 <= x.1 && p.1 >= y.0 && p.1 <= y.1;
    if points.len() == 1 {
        return if inside(&points[0]) { vec![points.to_vec()] } else { Vec::new() };
    }
    let mut pieces = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    for w in points.windows(2) {
        match clip_segment(w[0], w[1], x, y) {
            Some((a, b)) => {
                if current.last() != Some(&a) {
                    if !current.is_empty() {
                        pieces.push(std::mem::take(&mut current));
                    }
                    current.push(a);
                }
                current.push(b);
                if b != w[1] {
                    pieces.push(std::mem::take(&mut current));
                }
            }
            None if !current.is_empty() => pieces.push(std::mem::take(&mut current)),
            None => {}
        }
    }
    if !current.is_empty() {
        pieces.push(current);
    }
    pieces
}

/// The part of segment `p`–`q` inside the rectangle (Liang–Barsky), if any.
fn clip_segment(p: (f64, f64), q: (f64, f64), x: (f64, f64), y: (f64, f64)) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (pk, qk) in [(-dx, p.0 - x.0), (dx, x.1 - p.0), (-dy, p.1 - y.0), (dy, y.1 - p.1)] {
        if pk == 0.0 {
            if qk < 0.0 {
                return None;
            }
        } else {
            let r = qk / pk;
            if pk < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    let a = if t0 > 0.0 { (p.0 + t0 * dx, p.1 + t0 * dy) } else { p };
    let b = if t1 < 1.0 { (p.0 + t1 * dx, p.1 + t1 * dy) } else { q };
    Some((a, b))
}

/// At most about `max` points of `(x, y)`, keeping the first and last point of each bucket and its
/// extremes in time order, so peaks survive the thinning. Non-finite points are dropped.
pub fn thin(x: &[f64], y: &[f64], max: usize) -> Vec<(f64, f64)> {
    let points: Vec<(f64, f64)> =
        x.iter().zip(y).map(|(&a, &b)| (a, b)).filter(|(a, b)| a.is_finite() && b.is_finite()).collect();
    let buckets = (max / 4).max(1);
    if points.len() <= max {
        return points;
    }
    let size = points.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(4 * buckets);
    for chunk in points.chunks(size) {
        let (mut lo, mut hi) = (0, 0);
        for (i, p) in chunk.iter().enumerate() {
            if p.1 < chunk[lo].1 {
                lo = i;
            }
            if p.1 > chunk[hi].1 {
                hi = i;
            }
        }
        let mut keep = [0, lo.min(hi), lo.max(hi), chunk.len() - 1];
        keep.sort_unstable();
        let mut last = usize::MAX;
        for k in keep {
            if k != last {
                out.push(chunk[k]);
                last = k;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::plot::GREY;

    #[test]
    fn thinning_keeps_the_extremes_and_the_ends() {
        let x: Vec<f64> = (0..100_000).map(|i| i as f64 * 1e-3).collect();
        let mut y: Vec<f64> = x.iter().map(|t| (t * 3.0).sin()).collect();
        y[54_321] = 7.0;
        y[777] = -9.0;
        let p = thin(&x, &y, 1000);
        assert!(p.len() <= 1000, "{}", p.len());
        assert_eq!(p.first(), Some(&(0.0, 0.0)));
        assert_eq!(p.last().map(|q| q.0), x.last().copied());
        assert!(p.iter().any(|q| q.1 == 7.0) && p.iter().any(|q| q.1 == -9.0));
        assert!(p.windows(2).all(|w| w[0].0 < w[1].0));
    }

    #[test]
    fn lines_are_cut_where_they_leave_the_plotting_area() {
        let zigzag = [(0.0, 0.0), (1.0, 2.0), (2.0, 0.0), (3.0, 0.5)];
        let pieces = clip(&zigzag, (0.0, 3.0), (0.0, 1.0));
        assert_eq!(pieces, vec![vec![(0.0, 0.0), (0.5, 1.0)], vec![(1.5, 1.0), (2.0, 0.0), (3.0, 0.5)]]);
        assert!(clip(&[(5.0, 5.0), (6.0, 6.0)], (0.0, 1.0), (0.0, 1.0)).is_empty());
        assert_eq!(clip(&zigzag[..1], (0.0, 1.0), (0.0, 1.0)), vec![vec![(0.0, 0.0)]]);
    }

    #[test]
    fn the_legend_goes_where_the_data_is_not() {
        let mut p = Panel::new("x", "y");
        // A line from the lower left to the upper right leaves the other two corners free.
        p.series.push(Series::line("a", vec![0.0, 1.0], vec![0.0, 1.0], GREY));
        p.series[0].x = (0..=100).map(|i| i as f64 / 100.0).collect();
        p.series[0].y = p.series[0].x.clone();
        assert_eq!(emptiest_corner(&p, (0.0, 1.0), (0.0, 1.0)), Legend::UpperLeft);
        p.series[0].y = p.series[0].x.iter().map(|x| 1.0 - x).collect();
        assert_eq!(emptiest_corner(&p, (0.0, 1.0), (0.0, 1.0)), Legend::UpperRight);
    }

    #[test]
    fn the_last_row_of_a_grid_has_no_empty_cells() {
        let panels = vec![Panel::new("x", "y"); 5];
        let figure = Figure::new("five", 3, (100, 50), panels);
        assert_eq!(figure.size(), (300, 100 + TITLE_HEIGHT));
        let figure = Figure::new("two", 3, (100, 50), vec![Panel::new("x", "y"); 2]);
        assert_eq!(figure.size(), (200, 50 + TITLE_HEIGHT), "two panels make two columns, not three");
        let mut figure = Figure::new("none", 2, (100, 50), Vec::new());
        figure.notes.push("nothing to draw".to_string());
        assert_eq!(figure.size(), (100, TITLE_HEIGHT + NOTE_HEIGHT + 6));
    }

    #[test]
    fn ticks_have_the_decimals_the_spacing_needs() {
        assert_eq!(tick_step((-0.03, 0.07), 8), 0.02);
        assert_eq!(tick_step((0.394, 0.433), 8), 0.005);
        assert_eq!(tick_step((-1.7, 4.2), 9), 1.0);
        assert_eq!(tick_step((0.0, 50.0), 9), 10.0);
        assert_eq!(tick_formatter((-0.03, 0.07), 8)(&0.02), "0.02");
        assert_eq!(tick_formatter((-1.7, 4.2), 9)(&-1.0), "-1");
        assert_eq!(tick_formatter((14.8, 17.0), 9)(&15.5), "15.5");
        assert_eq!(tick_formatter((-1.0, 1.0), 8)(&-0.0001), "0.0");
        assert_eq!(tick_formatter((-8e-10, 4e-10), 8)(&-6e-10), "-6e-10");
        assert_eq!(tick_formatter((0.0, 1.05e-8), 8)(&1.5e-9), "1.5e-9");
        assert_eq!(tick_formatter((-8e-10, 4e-10), 8)(&1e-25), "0");
        assert_eq!(tick_formatter((0.0, 3e7), 8)(&2e7), "2.0e7");
    }
}
