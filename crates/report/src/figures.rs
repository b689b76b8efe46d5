//! Figures: line plots with titled panels, axis labels with units and
//! legends, rendered by `plotters` to SVG (inline in the HTML report) and PNG
//! (for the Markdown report). Text is drawn with DejaVu Sans from the `dejavu`
//! crate through `ab_glyph`: no system font library is involved.
//!
//! Long traces are decimated for drawing by keeping, per pixel-sized bucket,
//! the first, minimum and maximum points, so the envelope of fast signals
//! (chatter, noise) is preserved.

use std::path::Path;
use std::sync::Once;

use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::Shift;
use plotters::prelude::*;

/// Pixel size of every figure.
pub const FIGURE_SIZE: (u32, u32) = (960, 720);

/// One line.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// x values.
    pub x: Vec<f64>,
    /// y values.
    pub y: Vec<f64>,
    /// Colour index into the palette.
    pub color: usize,
    /// How it is drawn.
    pub style: Style,
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Style {
    /// A solid line.
    Line,
    /// A dashed line (references).
    Dashed,
    /// A thick solid line (markers: a margin drawn as a segment).
    Thick,
    /// Filled circles (scatter).
    Points,
    /// Crosses (failed samples).
    Crosses,
    /// Bars of this width centred on x, from 0 to y (histograms).
    Bars(f64),
    /// One horizontal bar from x = 0 to the series' x (tornado charts). A
    /// panel whose series are all `HBar` is drawn as a tornado chart:
    /// one row per series, top to bottom in order, each labelled on the
    /// y axis with its series' label (no legend).
    HBar,
}

/// One panel (a chart).
#[derive(Debug, Clone)]
pub struct Panel {
    /// Panel caption.
    pub title: String,
    /// x-axis label with unit.
    pub x_label: String,
    /// y-axis label with unit.
    pub y_label: String,
    /// The lines.
    pub series: Vec<Series>,
    /// Use the same scale on both axes (contour plots).
    pub equal_aspect: bool,
}

/// A figure: a title naming the paper figure it regenerates, and panels
/// stacked vertically.
#[derive(Debug, Clone)]
pub struct Figure {
    /// File stem, e.g. `b-fig10-position`.
    pub name: String,
    /// Title, e.g. "Paper B Fig. 10 — positioning: gap".
    pub title: String,
    /// The panels, top to bottom (or, with `contour_left`, the first on the
    /// left and the rest stacked on the right).
    pub panels: Vec<Panel>,
    /// Put the first panel (a contour) in the left half.
    pub contour_left: bool,
}

/// Colour-blind-safe palette (Okabe–Ito): black, blue, vermillion, bluish
/// green, reddish purple, orange, sky blue.
pub const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 0, 0),
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
];

static FONTS: Once = Once::new();

/// Registers DejaVu Sans as "sans-serif" for the bitmap backend.
pub fn register_fonts() {
    FONTS.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

/// Decimates to about `buckets` buckets, keeping first/min/max per bucket.
pub fn decimate(x: &[f64], y: &[f64], buckets: usize) -> Vec<(f64, f64)> {
    let n = x.len().min(y.len());
    if n <= 3 * buckets || buckets == 0 {
        return x.iter().zip(y).take(n).map(|(a, b)| (*a, *b)).collect();
    }
    let mut out = Vec::with_capacity(3 * buckets + 1);
    let per = n.div_ceil(buckets);
    for start in (0..n).step_by(per) {
        let end = (start + per).min(n);
        let (mut imin, mut imax) = (start, start);
        for i in start..end {
            if y[i] < y[imin] {
                imin = i;
            }
            if y[i] > y[imax] {
                imax = i;
            }
        }
        let mut idx = [start, imin, imax];
        idx.sort_unstable();
        for (k, i) in idx.iter().enumerate() {
            if k == 0 || *i != idx[k - 1] {
                out.push((x[*i], y[*i]));
            }
        }
    }
    out.push((x[n - 1], y[n - 1]));
    out
}

/// Values of a larger magnitude are left out of an axis' range (and drawn
/// beyond the frame): a range as wide as ±1e308 has no finite span, and
/// the tick layout would not end.
pub const MAX_PLOTTED_MAGNITUDE: f64 = 1e300;

/// Whether a value can set an axis' range: finite, within
/// [`MAX_PLOTTED_MAGNITUDE`], and positive on a logarithmic axis.
fn rangeable(v: f64, log: bool) -> bool {
    v.is_finite() && v.abs() <= MAX_PLOTTED_MAGNITUDE && (!log || v > 0.0)
}

/// Data ranges for a panel drawn in a plot area of `plot_px` pixels, on the
/// axes `axes` (a logarithmic axis' range from its positive values, padded
/// by factors), with `headroom` (a fraction of the data's height) added
/// above the data for the legend. A panel with markers (points, crosses) is
/// padded on x too, so that the markers at its ends are not cut by the frame.
fn bounds(panel: &Panel, plot_px: (f64, f64), axes: Axes, headroom: f64) -> ((f64, f64), (f64, f64)) {
    let fwd = |v: f64, log: bool| if log { v.ln() } else { v };
    let inv = |v: f64, log: bool| if log { v.exp() } else { v };
    let mut xr = (f64::INFINITY, f64::NEG_INFINITY);
    let mut yr = (f64::INFINITY, f64::NEG_INFINITY);
    for s in &panel.series {
        let half = if let Style::Bars(w) = s.style { 0.5 * w } else { 0.0 };
        for (&x, &y) in s.x.iter().zip(&s.y) {
            if rangeable(x, axes.log_x) && rangeable(y, axes.log_y) {
                let (u, v) = (fwd(x, axes.log_x), fwd(y, axes.log_y));
                xr = (xr.0.min(u - half), xr.1.max(u + half));
                yr = (yr.0.min(v), yr.1.max(v));
                if half > 0.0 {
                    yr = (yr.0.min(0.0), yr.1);
                }
            }
        }
    }
    let fix = |r: (f64, f64)| {
        if !r.0.is_finite() {
            (0.0, 1.0)
        } else if r.1 - r.0 <= f64::EPSILON * r.0.abs().max(1.0) {
            (r.0 - 0.5 * r.0.abs().max(1e-3), r.1 + 0.5 * r.1.abs().max(1e-3))
        } else {
            r
        }
    };
    let (mut xr, mut yr) = (fix(xr), fix(yr));
    let markers = panel.series.iter().any(|s| matches!(s.style, Style::Points | Style::Crosses) && s.x.len() > 1);
    if markers {
        let pad = SCATTER_X_PAD * (xr.1 - xr.0);
        xr = (xr.0 - pad, xr.1 + pad);
    }
    yr.1 += headroom * (yr.1 - yr.0);
    let pad = 0.05 * (yr.1 - yr.0);
    yr = (yr.0 - pad, yr.1 + pad);
    if panel.equal_aspect {
        // Same data units per pixel on both axes.
        let (cx, cy) = (0.5 * (xr.0 + xr.1), 0.5 * (yr.0 + yr.1));
        let per_px = ((xr.1 - xr.0) / plot_px.0).max((yr.1 - yr.0) / plot_px.1) * 1.05;
        let (hx, hy) = (0.5 * per_px * plot_px.0, 0.5 * per_px * plot_px.1);
        xr = (cx - hx, cx + hx);
        yr = (cy - hy, cy + hy);
    }
    ((inv(xr.0, axes.log_x), inv(xr.1, axes.log_x)), (inv(yr.0, axes.log_y), inv(yr.1, axes.log_y)))
}

/// How many axis spans beyond an axis a far-away coordinate is drawn at.
pub const OFF_CHART: f64 = 10.0;

/// The x range of a panel with markers is widened by this fraction of its
/// span on each side.
pub const SCATTER_X_PAD: f64 = 0.03;

/// Axis options of one panel beyond [`Panel`]'s, for the figures that need
/// them (Bode plots, quantities over decades); every other figure uses the
/// defaults.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Axes {
    /// A logarithmic x axis (points with x ≤ 0 are left out).
    pub log_x: bool,
    /// A logarithmic y axis (points with y ≤ 0 are left out).
    pub log_y: bool,
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, fig: &Figure, axes: &[Axes]) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    register_fonts();
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let body = root.titled(&fig.title, ("sans-serif", 22).into_font().style(FontStyle::Bold)).map_err(e)?;
    let areas: Vec<DrawingArea<DB, Shift>> = if fig.contour_left && fig.panels.len() > 1 {
        let (w, _) = body.dim_in_pixel();
        let (left, right) = body.split_horizontally(w * 9 / 20);
        let mut v = vec![left];
        v.extend(right.split_evenly((fig.panels.len() - 1, 1)));
        v
    } else {
        body.split_evenly((fig.panels.len().max(1), 1))
    };
    for (i, (area, panel)) in areas.iter().zip(&fig.panels).enumerate() {
        let (w, h) = area.dim_in_pixel();
        // Plot area: the panel less the label areas, margins and caption.
        let plot_px = ((w as f64 - 72.0 - 16.0).max(1.0), (h as f64 - 40.0 - 16.0 - 24.0).max(1.0));
        let ax = axes.get(i).copied().unwrap_or_default();
        if is_tornado(panel) {
            draw_tornado(area, panel)?;
            continue;
        }
        let mut builder = ChartBuilder::on(area);
        builder.caption(&panel.title, ("sans-serif", 16)).margin(8).x_label_area_size(40).y_label_area_size(72);
        // On a logarithmic axis only the positive values are drawn.
        let kept;
        let panel = if ax.log_x || ax.log_y {
            let mut p = panel.clone();
            for s in &mut p.series {
                let (x, y) =
                    s.x.iter()
                        .zip(&s.y)
                        .filter(|(x, y)| (!ax.log_x || **x > 0.0) && (!ax.log_y || **y > 0.0))
                        .map(|(a, b)| (*a, *b))
                        .unzip();
                (s.x, s.y) = (x, y);
            }
            kept = p;
            &kept
        } else {
            panel
        };
        let (mut xr, mut yr) = bounds(panel, plot_px, ax, 0.0);
        // The legend goes to the corner the data cross least; when every
        // corner is crossed, the y range grows by the legend's height so that
        // it sits above the data.
        let (mut corner, crossed) = emptiest_corner(panel, xr, yr, ax, plot_px);
        if crossed > 0 {
            let (_, bh) = legend_box(panel, plot_px);
            if bh < 0.5 {
                (xr, yr) = bounds(panel, plot_px, ax, bh / (1.0 - bh) * 1.1);
                corner = emptiest_corner(panel, xr, yr, ax, plot_px).0;
            }
        }
        match (ax.log_x, ax.log_y) {
            (false, false) => {
                let chart = builder.build_cartesian_2d(xr.0..xr.1, yr.0..yr.1).map_err(e)?;
                draw_panel(chart, panel, xr, yr, ax, corner)?;
            }
            (true, false) => {
                let chart = builder.build_cartesian_2d((xr.0..xr.1).log_scale(), yr.0..yr.1).map_err(e)?;
                draw_panel(chart, panel, xr, yr, ax, corner)?;
            }
            (false, true) => {
                let chart = builder.build_cartesian_2d(xr.0..xr.1, (yr.0..yr.1).log_scale()).map_err(e)?;
                draw_panel(chart, panel, xr, yr, ax, corner)?;
            }
            (true, true) => {
                let chart =
                    builder.build_cartesian_2d((xr.0..xr.1).log_scale(), (yr.0..yr.1).log_scale()).map_err(e)?;
                draw_panel(chart, panel, xr, yr, ax, corner)?;
            }
        }
    }
    root.present().map_err(e)?;
    Ok(())
}

/// Draws the mesh, the series and the legend (at `corner`) of one panel on
/// `chart` (linear or logarithmic axes).
fn draw_panel<'a, DB, X, Y>(
    mut chart: ChartContext<'a, DB, Cartesian2d<X, Y>>,
    panel: &Panel,
    xr: (f64, f64),
    yr: (f64, f64),
    axes: Axes,
    corner: SeriesLabelPosition,
) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64> + ValueFormatter<f64> + 'a,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64> + 'a,
{
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    chart
        .configure_mesh()
        .x_label_formatter(&|v| if axes.log_x { tick(*v) } else { tick_on_axis(*v, xr) })
        .y_label_formatter(&|v| if axes.log_y { tick(*v) } else { tick_on_axis(*v, yr) })
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(e)?;
    // Coordinates far outside the axes are pulled in to OFF_CHART spans
    // beyond them (still off the chart, where the frame clips them): the
    // backend's pixel arithmetic overflows on values like 1e308.
    let fit = |v: f64, r: (f64, f64), log: bool| {
        if log {
            let k = (r.1 / r.0).powf(OFF_CHART);
            v.clamp(r.0 / k, r.1 * k)
        } else {
            let span = OFF_CHART * (r.1 - r.0);
            v.clamp(r.0 - span, r.1 + span)
        }
    };
    let on_chart = |x: f64, y: f64| fit(x, xr, axes.log_x) == x && fit(y, yr, axes.log_y) == y;
    for s in &panel.series {
        let color = PALETTE[s.color % PALETTE.len()];
        let anno =
            match s.style {
                Style::Line | Style::Dashed | Style::Thick => {
                    let pts: Vec<(f64, f64)> = decimate(&s.x, &s.y, 1500)
                        .into_iter()
                        .filter(|(x, y)| x.is_finite() && y.is_finite())
                        .map(|(x, y)| (fit(x, xr, axes.log_x), fit(y, yr, axes.log_y)))
                        .collect();
                    let width = match s.style {
                        Style::Dashed => 2,
                        Style::Thick => 3,
                        _ => 1,
                    };
                    let line = color.stroke_width(width);
                    if s.style == Style::Dashed {
                        chart.draw_series(DashedLineSeries::new(pts, 6, 4, line)).map_err(e)?
                    } else {
                        chart.draw_series(LineSeries::new(pts, line)).map_err(e)?
                    }
                }
                Style::Points => chart
                    .draw_series(
                        s.x.iter()
                            .zip(&s.y)
                            .filter(|(x, y)| on_chart(**x, **y))
                            .map(|(x, y)| Circle::new((*x, *y), 3, color.mix(0.75).filled())),
                    )
                    .map_err(e)?,
                Style::Crosses => chart
                    .draw_series(
                        s.x.iter()
                            .zip(&s.y)
                            .filter(|(x, y)| on_chart(**x, **y))
                            .map(|(x, y)| Cross::new((*x, *y), 5, color.stroke_width(2))),
                    )
                    .map_err(e)?,
                Style::Bars(w) => chart
                    .draw_series(s.x.iter().zip(&s.y).filter(|(x, y)| on_chart(**x, **y)).map(|(x, y)| {
                        Rectangle::new([(*x - 0.45 * w, 0.0), (*x + 0.45 * w, *y)], color.mix(0.7).filled())
                    }))
                    .map_err(e)?,
                // Mixed with other styles (not a tornado panel): a bar of
                // height 0.8 around y.
                Style::HBar => chart
                    .draw_series(
                        s.x.iter()
                            .zip(&s.y)
                            .filter(|(x, y)| on_chart(**x, **y))
                            .map(|(x, y)| Rectangle::new([(0.0, *y - 0.4), (*x, *y + 0.4)], color.mix(0.7).filled())),
                    )
                    .map_err(e)?,
            };
        // A series with an empty label (a reference line, a continuation)
        // has no legend entry.
        if s.label.is_empty() {
            continue;
        }
        // The legend glyph is the series' own mark: two strokes and a
        // dot, used or left empty by each style (one element type).
        let style = s.style;
        anno.label(s.label.clone()).legend(move |(x, y)| {
            let none = ShapeStyle { color: TRANSPARENT, filled: false, stroke_width: 0 };
            let line = color.stroke_width(2);
            type Stroke = Vec<(i32, i32)>;
            let (a, b, dot): (Stroke, Stroke, (i32, ShapeStyle)) = match style {
                Style::Line => (vec![(0, 0), (22, 0)], vec![], (0, none)),
                Style::Thick => (vec![(0, 0), (22, 0)], vec![], (0, none)),
                Style::Dashed => (vec![(0, 0), (8, 0)], vec![(14, 0), (22, 0)], (0, none)),
                Style::Points => (vec![], vec![], (4, color.filled())),
                Style::Crosses => (vec![(6, -5), (16, 5)], vec![(6, 5), (16, -5)], (0, none)),
                Style::Bars(_) | Style::HBar => (vec![(4, 0), (18, 0)], vec![], (0, none)),
            };
            let a_style = match style {
                Style::Bars(_) | Style::HBar => color.mix(0.7).stroke_width(10),
                Style::Thick => color.stroke_width(4),
                _ => line,
            };
            EmptyElement::at((x, y))
                + PathElement::new(a, a_style)
                + PathElement::new(b, line)
                + Circle::new((11, 0), dot.0, dot.1)
        });
    }
    if panel.series.iter().any(|s| !s.label.is_empty()) {
        chart
            .configure_series_labels()
            .position(corner)
            .label_font(("sans-serif", 13))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .draw()
            .map_err(e)?;
    }
    Ok(())
}

/// True when every series of `panel` is an [`Style::HBar`] (a tornado chart).
fn is_tornado(panel: &Panel) -> bool {
    !panel.series.is_empty() && panel.series.iter().all(|s| s.style == Style::HBar)
}

/// The y-label area of a tornado chart: wide enough for its longest label
/// at 13 px (about 7.5 px a character), within 72 … 320 px.
fn tornado_label_px(panel: &Panel) -> u32 {
    let longest = panel.series.iter().map(|s| s.label.chars().count()).max().unwrap_or(0) as f64;
    (LEGEND_CHAR_W_PX * longest + 16.0).clamp(72.0, 320.0) as u32
}

/// A tornado chart: one horizontal bar per series (its first x), the first
/// series on top, its label on the y axis, a line at x = 0.
fn draw_tornado<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, panel: &Panel) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    use plotters::coord::ranged1d::SegmentValue;
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let n = panel.series.len() as i32;
    let value = |s: &Series| s.x.first().copied().filter(|x| x.is_finite()).unwrap_or(0.0);
    let (lo, hi) = panel.series.iter().map(value).fold((0.0f64, 0.0f64), |(a, b), x| (a.min(x), b.max(x)));
    let pad = 0.05 * (hi - lo).max(1e-3);
    let (lo, hi) = (lo - pad, hi + pad);
    let labels: Vec<String> = panel.series.iter().map(|s| s.label.clone()).collect();
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(40)
        .y_label_area_size(tornado_label_px(panel))
        .build_cartesian_2d(lo..hi, (0..n).into_segmented())
        .map_err(e)?;
    // Row k (from the bottom) shows series n − 1 − k.
    let label = |v: &SegmentValue<i32>| match v {
        SegmentValue::CenterOf(k) if (0..n).contains(k) => labels[(n - 1 - k) as usize].clone(),
        _ => String::new(),
    };
    chart
        .configure_mesh()
        .disable_y_mesh()
        .y_labels(n as usize)
        .y_label_formatter(&label)
        .x_label_formatter(&|v| tick_on_axis(*v, (lo, hi)))
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(e)?;
    for (i, s) in panel.series.iter().enumerate() {
        let row = n - 1 - i as i32;
        let color = PALETTE[s.color % PALETTE.len()];
        let corners = || [(0.0, SegmentValue::Exact(row)), (value(s), SegmentValue::Exact(row + 1))];
        chart.draw_series([Rectangle::new(corners(), color.mix(0.75).filled())]).map_err(e)?;
        // A white frame separates neighbouring rows.
        chart.draw_series([Rectangle::new(corners(), WHITE.stroke_width(3))]).map_err(e)?;
    }
    chart
        .draw_series(LineSeries::new(
            [(0.0, SegmentValue::Exact(0)), (0.0, SegmentValue::Exact(n))],
            BLACK.stroke_width(1),
        ))
        .map_err(e)?;
    Ok(())
}

/// The corner of the plot whose legend box the data cross least (so that
/// the legend covers as little data as possible), and how many times the
/// data cross it (0 without a legend). The box is [`legend_box`] in the
/// `plot_px` plotting area, and a series counts once per segment of its
/// (decimated) polyline that enters the box, so a spike crossing a corner
/// counts even when none of its vertices lies inside it.
fn emptiest_corner(
    panel: &Panel,
    xr: (f64, f64),
    yr: (f64, f64),
    axes: Axes,
    plot_px: (f64, f64),
) -> (SeriesLabelPosition, usize) {
    let (bw, bh) = legend_box(panel, plot_px);
    // Boxes (u0, v0, u1, v1) in the unit square: upper right, upper left,
    // lower right, lower left.
    let boxes =
        [(1.0 - bw, 1.0 - bh, 1.0, 1.0), (0.0, 1.0 - bh, bw, 1.0), (1.0 - bw, 0.0, 1.0, bh), (0.0, 0.0, bw, bh)];
    let unit = |v: f64, r: (f64, f64), log: bool| {
        if log {
            (v.ln() - r.0.ln()) / (r.1.ln() - r.0.ln())
        } else {
            (v - r.0) / (r.1 - r.0)
        }
    };
    let mut counts = [0usize; 4];
    for s in &panel.series {
        let pts: Vec<(f64, f64)> = decimate(&s.x, &s.y, 400)
            .into_iter()
            .map(|(x, y)| (unit(x, xr, axes.log_x), unit(y, yr, axes.log_y)))
            .collect();
        let joined = !matches!(s.style, Style::Points | Style::Crosses);
        for (k, p) in pts.iter().enumerate() {
            if !(p.0.is_finite() && p.1.is_finite()) {
                continue;
            }
            let q = if joined { pts.get(k + 1).copied().filter(|q| q.0.is_finite() && q.1.is_finite()) } else { None };
            for (i, b) in boxes.iter().enumerate() {
                if segment_meets_box(*p, q.unwrap_or(*p), *b) {
                    counts[i] += 1;
                }
            }
        }
    }
    let order = [
        SeriesLabelPosition::UpperRight,
        SeriesLabelPosition::UpperLeft,
        SeriesLabelPosition::LowerRight,
        SeriesLabelPosition::LowerLeft,
    ];
    // The first of the least-crossed corners, in the order above.
    let best = (0..4).min_by_key(|&i| counts[i]).unwrap_or(0);
    let any_label = panel.series.iter().any(|s| !s.label.is_empty());
    (order[best].clone(), if any_label { counts[best] } else { 0 })
}

/// The legend box of a panel as fractions (width, height) of its plot area
/// of `plot_px` pixels: the legend's own size (13 px labels, an 18 px row
/// per entry, the glyph and the margins).
fn legend_box(panel: &Panel, plot_px: (f64, f64)) -> (f64, f64) {
    let labels: Vec<&str> = panel.series.iter().map(|s| s.label.as_str()).filter(|l| !l.is_empty()).collect();
    let chars = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0) as f64;
    let (w_px, h_px) = (plot_px.0.max(1.0), plot_px.1.max(1.0));
    let bw = ((LEGEND_FIXED_W_PX + LEGEND_CHAR_W_PX * chars) / w_px).clamp(0.05, 1.0);
    let bh = ((LEGEND_FIXED_H_PX + LEGEND_ROW_H_PX * labels.len() as f64) / h_px).clamp(0.05, 1.0);
    (bw, bh)
}

/// The legend box's width without its text: glyph, gaps, border, margin (px).
const LEGEND_FIXED_W_PX: f64 = 58.0;
/// The width of one label character at 13 px (px).
const LEGEND_CHAR_W_PX: f64 = 7.5;
/// The legend box's height without its rows: padding, border, margin (px).
const LEGEND_FIXED_H_PX: f64 = 22.0;
/// One legend row (px).
const LEGEND_ROW_H_PX: f64 = 18.0;

/// Whether the segment p–q meets the box (u0, v0, u1, v1) (Liang–Barsky:
/// the segment clipped to the box is not empty; a point when p = q).
fn segment_meets_box(p: (f64, f64), q: (f64, f64), b: (f64, f64, f64, f64)) -> bool {
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for (den, num) in [(-dx, p.0 - b.0), (dx, b.2 - p.0), (-dy, p.1 - b.1), (dy, b.3 - p.1)] {
        if den == 0.0 {
            if num < 0.0 {
                return false;
            }
        } else {
            let t = num / den;
            if den < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

/// A tick label on an axis over `range`: one notation for the whole axis
/// (scientific when its largest magnitude is below 1e-3 or from 1e5 on,
/// plain otherwise), with as many digits as the span needs; a value within
/// a millionth of the span of zero is the rounding of a zero tick and prints
/// as "0".
pub fn tick_on_axis(v: f64, range: (f64, f64)) -> String {
    let span = (range.1 - range.0).abs();
    if v.abs() <= 1e-6 * span {
        return "0".into();
    }
    let top = range.0.abs().max(range.1.abs());
    // Ticks are about span/10 apart: enough digits to tell neighbours apart.
    let step = (span / 10.0).max(f64::MIN_POSITIVE);
    if !(1e-3..1e5).contains(&top) {
        // Significant digits d with a resolution 10^(E − d + 1) ≤ step.
        let e = v.abs().log10().floor();
        let digits = ((e + 1.0 - step.log10()).ceil().clamp(1.0, 4.0)) as usize;
        let s = format!("{v:.*e}", digits.saturating_sub(1));
        // 4.50e-4 → 4.5e-4
        return match s.split_once('e') {
            Some((m, e)) if m.contains('.') => format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.')),
            _ => s,
        };
    }
    let decimals = (-(step.log10()).floor()).clamp(0.0, 6.0) as usize + 1;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// An axis tick label: plain with up to 4 decimals, scientific for very
/// small or large magnitudes.
pub fn tick(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    if v.abs() < 1e-3 || v.abs() >= 1e5 {
        return format!("{v:.2e}");
    }
    let s = format!("{v:.4}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// The magnified error of an error-magnified contour plot is at most this
/// fraction of the contour's extent (for 99 % of the samples).
pub const MAGNIFIED_ERROR_FRACTION: f64 = 0.1;

/// The magnification of an error-magnified contour plot (as machine-tool
/// papers draw contours whose error is µm on a path of mm): the largest
/// factor 1, 2 or 5 × 10^k, at least 1, that draws the 99th percentile of
/// the error |p − p_ref| at most [`MAGNIFIED_ERROR_FRACTION`] of the
/// reference's extent (x or y, the larger).
pub fn error_magnification(ref_x: &[f64], ref_y: &[f64], x: &[f64], y: &[f64]) -> f64 {
    let extent = |v: &[f64]| {
        let (lo, hi) = v
            .iter()
            .filter(|a| a.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), a| (l.min(*a), h.max(*a)));
        if hi > lo {
            hi - lo
        } else {
            0.0
        }
    };
    let size = extent(ref_x).max(extent(ref_y));
    let n = ref_x.len().min(ref_y.len()).min(x.len()).min(y.len());
    let mut err: Vec<f64> =
        (0..n).map(|k| (x[k] - ref_x[k]).hypot(y[k] - ref_y[k])).filter(|e| e.is_finite()).collect();
    if err.is_empty() || size <= 0.0 {
        return 1.0;
    }
    err.sort_by(f64::total_cmp);
    let p99 = err[((err.len() - 1) as f64 * 0.99).round() as usize];
    if p99 <= 0.0 {
        return 1.0;
    }
    let want = MAGNIFIED_ERROR_FRACTION * size / p99;
    if want <= 1.0 {
        return 1.0;
    }
    let decade = 10f64.powf(want.log10().floor());
    [5.0, 2.0, 1.0].into_iter().map(|f| f * decade).find(|m| *m <= want).unwrap_or(decade)
}

/// The points of an error-magnified contour: p_ref + m (p − p_ref).
pub fn magnify(ref_x: &[f64], ref_y: &[f64], x: &[f64], y: &[f64], m: f64) -> (Vec<f64>, Vec<f64>) {
    let n = ref_x.len().min(ref_y.len()).min(x.len()).min(y.len());
    (0..n).map(|k| (ref_x[k] + m * (x[k] - ref_x[k]), ref_y[k] + m * (y[k] - ref_y[k]))).unzip()
}

/// The figure as an SVG document.
pub fn render_svg(fig: &Figure) -> Result<String, String> {
    render_svg_with(fig, &[])
}

/// The figure as an SVG document, panel `i` with the axis options `axes[i]`
/// (missing entries: the defaults).
pub fn render_svg_with(fig: &Figure, axes: &[Axes]) -> Result<String, String> {
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, FIGURE_SIZE).into_drawing_area();
        draw(root, fig, axes)?;
    }
    Ok(s)
}

/// Renders the figure as a PNG at `path` (written to a temporary sibling
/// with a `.png` name, then renamed: atomic).
pub fn render_png(fig: &Figure, path: &Path) -> Result<(), String> {
    render_png_with(fig, &[], path)
}

/// [`render_png`] with per-panel axis options ([`render_svg_with`]).
pub fn render_png_with(fig: &Figure, axes: &[Axes], path: &Path) -> Result<(), String> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = dir.join(format!(".tmp-{}-{name}", std::process::id()));
    // Registered, so that an interrupt removes it (neuroctl_sim::io).
    let _registered = neuroctl_sim::io::Temporary::create(&tmp).map_err(|e| format!("{}: {e}", path.display()))?;
    let result = (|| {
        let root = BitMapBackend::new(&tmp, FIGURE_SIZE).into_drawing_area();
        draw(root, fig, axes)?;
        std::fs::rename(&tmp, path).map_err(|e| e.to_string())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(|e| format!("{}: {e}", path.display()))
}

/// Writes `fig` as `dir/NAME.svg` and `dir/NAME.png` (each atomically),
/// with the per-panel axis options `axes` ([`render_svg_with`]).
pub fn write_figure(dir: &Path, fig: &Figure, axes: &[Axes]) -> Result<(), String> {
    let svg = render_svg_with(fig, axes)?;
    let path = dir.join(format!("{}.svg", fig.name));
    neuroctl_sim::io::write_atomic(&path, |w| w.write_all(svg.as_bytes()))
        .map_err(|e| format!("{}: {e}", path.display()))?;
    render_png_with(fig, axes, &dir.join(format!("{}.png", fig.name)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_the_envelope_and_the_ends() {
        let x: Vec<f64> = (0..100_000).map(|k| k as f64).collect();
        let y: Vec<f64> = x.iter().map(|t| if (*t as usize) % 1000 == 500 { 10.0 } else { (t * 0.01).sin() }).collect();
        let d = decimate(&x, &y, 200);
        assert!(d.len() <= 3 * 200 + 2);
        assert_eq!(d.first().unwrap().0, 0.0);
        assert_eq!(d.last().unwrap().0, 99_999.0);
        // Every spike survives.
        assert_eq!(d.iter().filter(|p| p.1 == 10.0).count(), 100);
        // Short series pass through.
        assert_eq!(decimate(&x[..10], &y[..10], 200).len(), 10);
    }

    #[test]
    fn ticks_are_readable_at_every_magnitude() {
        assert_eq!(tick(0.0), "0");
        assert_eq!(tick(2.5), "2.5");
        assert_eq!(tick(80.0), "80");
        assert_eq!(tick(0.0005), "5.00e-4");
        assert_eq!(tick(9.5e-6), "9.50e-6");
        assert_eq!(tick(123456.0), "1.23e5");
    }

    #[test]
    fn a_rounding_residue_at_zero_prints_as_zero() {
        // plotters computes ticks as lo + k·step: 0 comes out as 3.47e-18.
        assert_eq!(tick_on_axis(3.47e-18, (-1e-4, 1e-4)), "0");
        assert_eq!(tick_on_axis(-1e-4, (-1e-4, 1e-4)), "-1e-4");
        assert_eq!(tick_on_axis(0.5, (0.0, 1.0)), "0.5");
        // One notation per axis: 1e-3 and 9e-4 on the same axis are both scientific.
        assert_eq!(tick_on_axis(9e-4, (4e-4, 9.9e-4)), "9e-4");
        assert_eq!(tick_on_axis(4.5e-4, (4e-4, 9.9e-4)), "4.5e-4");
        assert_eq!(tick_on_axis(80.0, (0.0, 100.0)), "80");
        assert_eq!(tick_on_axis(3.1234, (3.0, 3.2)), "3.123");
    }

    #[test]
    fn the_legend_goes_to_the_corner_without_data() {
        let line = |x: Vec<f64>, y: Vec<f64>| Series { label: "s".into(), x, y, color: 0, style: Style::Line };
        let panel = |s: Series| Panel {
            title: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            series: vec![s],
            equal_aspect: false,
        };
        // A rising line fills the lower left and upper right corners.
        let x: Vec<f64> = (0..100).map(|k| k as f64 / 99.0).collect();
        let rising = panel(line(x.clone(), x.clone()));
        let pos = emptiest_corner(&rising, (0.0, 1.0), (0.0, 1.0), Axes::default(), PLOT_PX).0;
        assert!(matches!(pos, SeriesLabelPosition::UpperLeft | SeriesLabelPosition::LowerRight), "{pos:?}");
        // A line along the top leaves the lower corners free.
        let top = panel(line(x.clone(), vec![0.95; 100]));
        let pos = emptiest_corner(&top, (0.0, 1.0), (0.0, 1.0), Axes::default(), PLOT_PX).0;
        assert!(matches!(pos, SeriesLabelPosition::LowerRight | SeriesLabelPosition::LowerLeft), "{pos:?}");
        // Two spikes (three points each) near the right edge reaching the
        // top: only the upper right box is crossed, by segments whose
        // vertices all lie outside it (below the box, or above it at the spike).
        let mut xs = Vec::new();
        let mut ys = Vec::new();
        for k in 0..100 {
            let u = k as f64 / 99.0;
            xs.push(u);
            ys.push(if k == 90 || k == 95 { 1.2 } else { 0.5 });
        }
        let spikes = panel(line(xs, ys));
        let pos = emptiest_corner(&spikes, (0.0, 1.0), (0.0, 1.0), Axes::default(), PLOT_PX).0;
        assert!(matches!(pos, SeriesLabelPosition::UpperLeft), "{pos:?}");
    }

    /// A plotting area of a typical panel (px).
    const PLOT_PX: (f64, f64) = (800.0, 300.0);

    fn scatter(x: Vec<f64>, y: Vec<f64>) -> Panel {
        Panel {
            title: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            series: vec![Series { label: "points".into(), x, y, color: 1, style: Style::Points }],
            equal_aspect: false,
        }
    }

    #[test]
    fn the_contour_error_is_magnified_to_a_tenth_of_the_contour_by_a_1_2_5_factor() {
        // A 40 mm circle tracked 1 µm outside: 0.1 × 40 / 0.001 = 4000 → 2000.
        let n = 1000;
        let th: Vec<f64> = (0..n).map(|k| k as f64 * std::f64::consts::TAU / n as f64).collect();
        let (rx, ry): (Vec<f64>, Vec<f64>) = th.iter().map(|t| (20.0 * t.cos(), 20.0 * t.sin())).unzip();
        let (x, y): (Vec<f64>, Vec<f64>) = th.iter().map(|t| (20.001 * t.cos(), 20.001 * t.sin())).unzip();
        let m = error_magnification(&rx, &ry, &x, &y);
        assert_eq!(m, 2000.0);
        let (mx, my) = magnify(&rx, &ry, &x, &y, m);
        let r = mx[0].hypot(my[0]);
        assert!((r - (20.0 + 2.0)).abs() < 1e-9, "{r}");
        // An error already visible is not magnified; none at all neither.
        let far: Vec<f64> = rx.iter().map(|v| v * 1.5).collect();
        assert_eq!(error_magnification(&rx, &ry, &far, &ry), 1.0);
        assert_eq!(error_magnification(&rx, &ry, &rx, &ry), 1.0);
    }

    #[test]
    fn a_legend_over_data_in_every_corner_gets_room_above_the_data() {
        // Points in all four corners: every legend box is crossed.
        let p = scatter(vec![0.0, 0.0, 1.0, 1.0, 0.5], vec![0.0, 1.0, 0.0, 1.0, 0.5]);
        let (xr, yr) = bounds(&p, PLOT_PX, Axes::default(), 0.0);
        assert!(emptiest_corner(&p, xr, yr, Axes::default(), PLOT_PX).1 > 0);
        let (_, bh) = legend_box(&p, PLOT_PX);
        let (xr, yr) = bounds(&p, PLOT_PX, Axes::default(), bh / (1.0 - bh) * 1.1);
        let (pos, crossed) = emptiest_corner(&p, xr, yr, Axes::default(), PLOT_PX);
        assert_eq!(crossed, 0, "{pos:?}");
        // The scatter's end points sit inside the frame, not on it.
        assert!(xr.0 < 0.0 && xr.1 > 1.0, "{xr:?}");
    }

    #[test]
    fn huge_values_do_not_set_the_range_and_a_log_axis_spans_the_decades() {
        let p = scatter(vec![0.0, 1.0, 2.0, 3.0], vec![1.0, 2.0, 1e308, -1e308]);
        let (_, yr) = bounds(&p, PLOT_PX, Axes::default(), 0.0);
        assert!(yr.0 > 0.0 && yr.1 < 3.0, "{yr:?}");
        let svg = render_svg(&Figure { name: "t".into(), title: "t".into(), panels: vec![p], contour_left: false });
        assert!(svg.is_ok());
        // 1e-4 and 0.1 on a log axis: both inside, the range a factor padded.
        let p = scatter(vec![1.0, 2.0], vec![1e-4, 0.1]);
        let log = Axes { log_x: false, log_y: true };
        let (_, yr) = bounds(&p, PLOT_PX, log, 0.0);
        assert!(yr.0 < 1e-4 && yr.0 > 1e-5 && yr.1 > 0.1 && yr.1 < 1.0, "{yr:?}");
        let fig = Figure { name: "t".into(), title: "t".into(), panels: vec![p], contour_left: false };
        assert!(render_svg_with(&fig, &[log]).is_ok());
    }

    #[test]
    fn a_segment_meets_a_box_it_crosses_and_not_one_it_passes() {
        let b = (0.8, 0.8, 1.0, 1.0);
        assert!(segment_meets_box((0.9, 0.0), (0.9, 1.5), b), "a vertical spike through the box");
        assert!(segment_meets_box((0.85, 0.85), (0.85, 0.85), b), "a point inside");
        assert!(!segment_meets_box((0.0, 0.0), (0.7, 1.0), b), "passes left of it");
        assert!(!segment_meets_box((0.5, 0.5), (0.5, 0.5), b), "a point outside");
        assert!(segment_meets_box((0.0, 0.9), (2.0, 0.9), b), "a horizontal line through it");
    }

    #[test]
    fn a_tornado_chart_labels_its_rows_on_the_axis_not_in_a_legend() {
        let bar = |label: &str, x: f64, color| Series {
            label: label.into(),
            x: vec![x],
            y: vec![0.0],
            color,
            style: Style::HBar,
        };
        let panel = Panel {
            title: "PRCC".into(),
            x_label: "PRCC".into(),
            y_label: String::new(),
            series: vec![bar("coupling-acceleration *", 0.8, 1), bar("sensor-noise", -0.3, 2)],
            equal_aspect: false,
        };
        assert!(is_tornado(&panel));
        assert!(tornado_label_px(&panel) > 72, "a long name widens the label area");
        let fig = Figure { name: "t".into(), title: "T".into(), panels: vec![panel], contour_left: false };
        let svg = render_svg(&fig).unwrap();
        assert!(svg.contains("coupling-acceleration *") && svg.contains("sensor-noise"), "names on the axis");
        // No legend box: a legend is a rect with the legend's grey border.
        assert!(!svg.contains("#A0A0A0"), "a tornado chart has no legend");
    }

    #[test]
    fn svg_has_the_title_axis_labels_and_legend() {
        let fig = Figure {
            name: "t".into(),
            title: "Paper B Fig. 10 — test".into(),
            panels: vec![Panel {
                title: "panel".into(),
                x_label: "time (s)".into(),
                y_label: "gap (mm)".into(),
                series: vec![Series {
                    label: "reference".into(),
                    x: vec![0.0, 1.0],
                    y: vec![1.0, 2.0],
                    color: 0,
                    style: Style::Dashed,
                }],
                equal_aspect: false,
            }],
            contour_left: false,
        };
        let svg = render_svg(&fig).unwrap();
        for needle in ["Paper B Fig. 10", "time (s)", "gap (mm)", "reference"] {
            assert!(svg.contains(needle), "{needle}");
        }
    }
}
