//! One line chart as an SVG document: title, a legend strip above the plot (so it never
//! covers data), grid at round ticks, axis descriptions with units, notes for what is off
//! the scale, and lines clipped to the plot area. Every figure of the crate goes through
//! [`render_svg`].
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::axis::Ticks;
use super::{PlotError, font};

/// Drawing resolution relative to the nominal 960x540 figure. plotters places everything on
/// whole units; drawing at 4x (the SVG's viewBox) keeps steep, decimated lines from
/// wobbling by half a pixel, while the SVG still declares 960x540 for viewers.
const S: u32 = 4;

/// Nominal figure size, what the SVG's width and height say.
pub(crate) const NOMINAL: (u32, u32) = (960, 540);
/// [`S`] for pixel offsets.
const U: i32 = S as i32;

/// SVG canvas size in user units (the viewBox).
const SIZE: (u32, u32) = (NOMINAL.0 * S, NOMINAL.1 * S);

/// Colour-blind-safe palette (Okabe & Ito), in the order series get them.
pub(crate) const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),   // blue
    RGBColor(213, 94, 0),    // vermillion
    RGBColor(0, 158, 115),   // bluish green
    RGBColor(204, 121, 167), // reddish purple
    RGBColor(230, 159, 0),   // orange
    RGBColor(86, 180, 233),  // sky blue
    RGBColor(0, 0, 0),       // black
];

/// Deadline red.
pub(crate) const DEADLINE: RGBColor = RGBColor(200, 0, 0);

/// One series.
#[derive(Debug, Clone)]
pub(crate) struct Line {
    pub(crate) label: String,
    pub(crate) points: Vec<(f64, f64)>,
    pub(crate) color: RGBColor,
    pub(crate) width: u32,
    pub(crate) dashed: bool,
}

impl Line {
    pub(crate) fn new(label: impl Into<String>, points: Vec<(f64, f64)>, color: RGBColor) -> Self {
        Line {
            label: label.into(),
            points,
            color,
            width: 1,
            dashed: false,
        }
    }

    pub(crate) fn width(mut self, width: u32) -> Self {
        self.width = width;
        self
    }

    pub(crate) fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }
}

/// Everything a chart shows. Values are already in display units.
#[derive(Debug, Clone)]
pub(crate) struct Chart {
    pub(crate) title: String,
    pub(crate) x_desc: String,
    pub(crate) y_desc: String,
    pub(crate) x: (f64, f64),
    pub(crate) y: (f64, f64),
    pub(crate) x_ticks: Ticks,
    pub(crate) y_ticks: Ticks,
    pub(crate) lines: Vec<Line>,
    /// Short sentences shown under the legend (off-scale extremes, dropped samples).
    pub(crate) notes: Vec<String>,
    /// A shaded x interval with its label (e.g. where the zoom figure looks).
    pub(crate) band: Option<(f64, f64, String)>,
}

const TITLE_PX: u32 = 20 * S;
const LEGEND_PX: u32 = 15 * S;
const NOTE_PX: u32 = 13 * S;
const TICK_PX: u32 = 15 * S;
const DESC_PX: u32 = 17 * S;
const LEFT_AREA: u32 = 86 * S;
const RIGHT_MARGIN: u32 = 52 * S;

/// Draws `chart` and returns the SVG text.
pub(crate) fn render_svg(chart: &Chart) -> Result<String, PlotError> {
    font::register()?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(PlotError::render)?;
        let legend_rows = legend_layout(&root, chart)?;
        let rows = legend_rows.iter().map(|r| r.1).max().map_or(0, |r| r + 1);
        let header = 26 * S
            + TITLE_PX
            + rows as u32 * (LEGEND_PX + 8 * S)
            + chart.notes.len() as u32 * (NOTE_PX + 5 * S);
        let (top, body) = root.split_vertically(header);
        draw_header(&top, chart, &legend_rows)?;
        draw_body(&body, chart)?;
        root.present().map_err(PlotError::render)?;
    }
    let drawn = format!(
        r#"<svg width="{}" height="{}" viewBox="0 0 {0} {1}""#,
        SIZE.0, SIZE.1
    );
    let nominal = format!(
        r#"<svg width="{}" height="{}" viewBox="0 0 {} {}""#,
        NOMINAL.0, NOMINAL.1, SIZE.0, SIZE.1
    );
    if !svg.starts_with(&drawn) {
        return Err(PlotError::render(
            "plotters wrote an unexpected <svg> header",
        ));
    }
    Ok(svg.replacen(&drawn, &nominal, 1))
}

type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

/// For each legend entry: its x position and its row.
fn legend_layout(root: &Area<'_>, chart: &Chart) -> Result<Vec<(i32, usize)>, PlotError> {
    let style = TextStyle::from((font::FAMILY, LEGEND_PX as f64));
    let max_x = (SIZE.0 - RIGHT_MARGIN) as i32;
    let (mut x, mut row) = (LEFT_AREA as i32, 0);
    let mut out = Vec::new();
    for line in chart.lines.iter().filter(|l| !l.label.is_empty()) {
        let (w, _) = root
            .estimate_text_size(&line.label, &style)
            .map_err(PlotError::render)?;
        let entry = 36 * U + w as i32;
        if x + entry > max_x && x > LEFT_AREA as i32 {
            row += 1;
            x = LEFT_AREA as i32;
        }
        out.push((x, row));
        x += entry + 24 * U;
    }
    Ok(out)
}

fn draw_header(top: &Area<'_>, chart: &Chart, legend: &[(i32, usize)]) -> Result<(), PlotError> {
    let title = TextStyle::from((font::FAMILY, TITLE_PX as f64))
        .color(&BLACK)
        .pos(Pos::new(HPos::Center, VPos::Top));
    let plot_centre = (LEFT_AREA + (SIZE.0 - LEFT_AREA - RIGHT_MARGIN) / 2) as i32;
    top.draw(&Text::new(
        chart.title.clone(),
        (plot_centre, 12 * U),
        title,
    ))
    .map_err(PlotError::render)?;
    let text = TextStyle::from((font::FAMILY, LEGEND_PX as f64))
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    let legend_top = (22 * S + TITLE_PX) as i32;
    let labelled = chart.lines.iter().filter(|l| !l.label.is_empty());
    for (line, &(x, row)) in labelled.zip(legend) {
        let y = legend_top + row as i32 * (LEGEND_PX + 8 * S) as i32 + LEGEND_PX as i32 / 2;
        let style = ShapeStyle::from(&line.color).stroke_width(S * line.width.max(2));
        if line.dashed {
            for k in 0..3 {
                top.draw(&PathElement::new(
                    vec![(x + U * k * 11, y), (x + U * (k * 11 + 7), y)],
                    style,
                ))
                .map_err(PlotError::render)?;
            }
        } else {
            top.draw(&PathElement::new(vec![(x, y), (x + 30 * U, y)], style))
                .map_err(PlotError::render)?;
        }
        top.draw(&Text::new(
            line.label.clone(),
            (x + 36 * U, y),
            text.clone(),
        ))
        .map_err(PlotError::render)?;
    }
    let rows = legend.iter().map(|r| r.1).max().map_or(0, |r| r + 1) as i32;
    let note = TextStyle::from((font::FAMILY, NOTE_PX as f64))
        .color(&RGBColor(90, 90, 90))
        .pos(Pos::new(HPos::Left, VPos::Top));
    let notes_top = legend_top + rows * (LEGEND_PX + 8 * S) as i32;
    for (i, n) in chart.notes.iter().enumerate() {
        let y = notes_top + i as i32 * (NOTE_PX + 5 * S) as i32;
        top.draw(&Text::new(n.clone(), (LEFT_AREA as i32, y), note.clone()))
            .map_err(PlotError::render)?;
    }
    Ok(())
}

fn draw_body(body: &Area<'_>, chart: &Chart) -> Result<(), PlotError> {
    let (x0, x1) = chart.x;
    let (y0, y1) = chart.y;
    let mut ctx = ChartBuilder::on(body)
        .margin_right(RIGHT_MARGIN)
        .margin_top(6 * S)
        .margin_bottom(6 * S)
        .x_label_area_size(52 * S)
        .y_label_area_size(LEFT_AREA)
        .build_cartesian_2d(
            TickedAxis::new(chart.x, &chart.x_ticks),
            TickedAxis::new(chart.y, &chart.y_ticks),
        )
        .map_err(PlotError::render)?;
    let x_label = |v: &f64| chart.x_ticks.label_for(*v);
    let y_label = |v: &f64| chart.y_ticks.label_for(*v);
    ctx.configure_mesh()
        .x_desc(chart.x_desc.clone())
        .y_desc(chart.y_desc.clone())
        .x_label_formatter(&x_label)
        .y_label_formatter(&y_label)
        .x_labels(chart.x_ticks.values.len() + 1)
        .y_labels(chart.y_ticks.values.len() + 1)
        .label_style((font::FAMILY, TICK_PX as f64))
        .axis_desc_style((font::FAMILY, DESC_PX as f64))
        .bold_line_style(ShapeStyle::from(&RGBColor(225, 225, 225)).stroke_width(S))
        .light_line_style(WHITE)
        .axis_style(ShapeStyle::from(&RGBColor(60, 60, 60)).stroke_width(S))
        .set_all_tick_mark_size(5 * S)
        .draw()
        .map_err(PlotError::render)?;

    if let Some((b0, b1, label)) = &chart.band {
        let (b0, b1) = (b0.max(x0), b1.min(x1));
        ctx.draw_series(std::iter::once(Rectangle::new(
            [(b0, y0), (b1, y1)],
            RGBColor(120, 120, 120).mix(0.18).filled(),
        )))
        .map_err(PlotError::render)?;
        let style = TextStyle::from((font::FAMILY, NOTE_PX as f64))
            .color(&RGBColor(80, 80, 80))
            .pos(Pos::new(HPos::Center, VPos::Bottom));
        ctx.draw_series(std::iter::once(Text::new(
            label.clone(),
            ((b0 + b1) / 2.0, y1 - 0.01 * (y1 - y0)),
            style,
        )))
        .map_err(PlotError::render)?;
    }

    let rect = (x0, x1, y0, y1);
    for line in &chart.lines {
        let style = ShapeStyle::from(&line.color).stroke_width(S * line.width);
        for piece in clip_polyline(&line.points, rect) {
            if line.dashed {
                ctx.draw_series(DashedLineSeries::new(piece, 8 * S, 5 * S, style))
                    .map_err(PlotError::render)?;
            } else {
                ctx.draw_series(LineSeries::new(piece, style))
                    .map_err(PlotError::render)?;
            }
        }
    }
    Ok(())
}

/// A linear axis whose grid lines and labels sit exactly at our ticks (plotters would
/// choose its own, and its f64 axis cannot take our label formatter with custom ticks).
struct TickedAxis {
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
}

impl TickedAxis {
    fn new((lo, hi): (f64, f64), ticks: &Ticks) -> Self {
        TickedAxis {
            lo,
            hi,
            ticks: ticks.values.clone(),
        }
    }
}

impl Ranged for TickedAxis {
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let span = if self.hi > self.lo {
            self.hi - self.lo
        } else {
            1.0
        };
        let r = (value - self.lo) / span;
        limit.0 + (r * f64::from(limit.1 - limit.0)).round() as i32
    }

    fn key_points<H: plotters::coord::ranged1d::KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

/// Cuts a polyline to the rectangle `(x0, x1, y0, y1)` (Liang-Barsky per segment); each
/// stretch inside becomes its own polyline. plotters itself does not clip.
pub(crate) fn clip_polyline(
    points: &[(f64, f64)],
    rect: (f64, f64, f64, f64),
) -> Vec<Vec<(f64, f64)>> {
    let mut pieces: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    if points.len() == 1 {
        let (x, y) = points[0];
        if x >= rect.0 && x <= rect.1 && y >= rect.2 && y <= rect.3 {
            pieces.push(vec![points[0]]);
        }
        return pieces;
    }
    for seg in points.windows(2) {
        match clip_segment(seg[0], seg[1], rect) {
            Some((a, b)) => {
                if current.last() != Some(&a) {
                    if current.len() > 1 {
                        pieces.push(std::mem::take(&mut current));
                    }
                    current.clear();
                    current.push(a);
                }
                current.push(b);
            }
            None => {
                if current.len() > 1 {
                    pieces.push(std::mem::take(&mut current));
                }
                current.clear();
            }
        }
    }
    if current.len() > 1 {
        pieces.push(current);
    }
    pieces
}

fn clip_segment(
    a: (f64, f64),
    b: (f64, f64),
    (x0, x1, y0, y1): (f64, f64, f64, f64),
) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 - x0),
        (dx, x1 - a.0),
        (-dy, a.1 - y0),
        (dy, y1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    let at = |t: f64| {
        if t == 0.0 {
            a
        } else if t == 1.0 {
            b
        } else {
            (a.0 + t * dx, a.1 + t * dy)
        }
    };
    Some((at(t0), at(t1)))
}

#[cfg(test)]
mod tests {
    use super::clip_polyline;

    #[test]
    fn a_spike_is_cut_at_the_top_and_the_line_goes_on() {
        let p = [(0.0, 0.0), (1.0, 10.0), (2.0, 0.0), (3.0, 0.5)];
        let pieces = clip_polyline(&p, (0.0, 3.0, -1.0, 1.0));
        assert_eq!(pieces.len(), 2);
        assert_eq!(pieces[0], vec![(0.0, 0.0), (0.1, 1.0)]);
        assert_eq!(*pieces[1].last().unwrap(), (3.0, 0.5));
    }
}
