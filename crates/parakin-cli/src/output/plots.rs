//! Plots (plotters: SVG, and PNG drawn with an embedded DejaVu Sans font, so no system font
//! library is needed). Each chart has a title, axes with units and a legend. Files are written
//! atomically ([`write_png_atomic`], or the SVG text through `write_atomic`).

use std::path::Path;
use std::sync::Once;

use anyhow::{Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;

static FONT: Once = Once::new();

/// Registers the embedded font (once).
pub fn ensure_fonts() {
    FONT.call_once(|| {
        // The font is compiled in; registering it cannot fail for a valid TTF.
        let _ = plotters::style::register_font(
            "sans-serif",
            plotters::style::FontStyle::Normal,
            include_bytes!("../../assets/DejaVuSans.ttf"),
        );
    });
}

/// One line of a chart.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// Points (x, y).
    pub points: Vec<(f64, f64)>,
    /// Dashed (e.g. a limit) instead of solid.
    pub dashed: bool,
    /// The colour (an index into the palette) instead of the series' place; a series with a
    /// colour of its own and an empty name has no legend entry (a further stretch of an earlier
    /// series, e.g. the rapid moves of a path).
    pub color: Option<usize>,
}

impl Series {
    /// A solid line.
    #[must_use]
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self { name: name.into(), points, dashed: false, color: None }
    }
}

/// One panel: a y label and its lines, over a shared x label.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Panel title.
    pub title: String,
    /// y axis label with its unit.
    pub y_label: String,
    /// The lines.
    pub series: Vec<Series>,
}

const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-12 * (1.0 + hi.abs()));
    (lo - pad, hi + pad)
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    x_label: &str,
    equal: bool,
    k: u32,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let (x0, x1) = range(panel.series.iter().flat_map(|s| s.points.iter().map(|p| p.0)));
    let (mut y0, mut y1) = range(panel.series.iter().flat_map(|s| s.points.iter().map(|p| p.1)));
    let (mut x0, mut x1) = (x0, x1);
    if equal {
        // the same scale on both axes (paths in the plane)
        let (w, h) = area.dim_in_pixel();
        let (dx, dy) = (x1 - x0, y1 - y0);
        let aspect = f64::from(w.max(1)) / f64::from(h.max(1));
        if dx / dy > aspect {
            let c = 0.5 * (y0 + y1);
            y0 = c - 0.5 * dx / aspect;
            y1 = c + 0.5 * dx / aspect;
        } else {
            let c = 0.5 * (x0 + x1);
            x0 = c - 0.5 * dy * aspect;
            x1 = c + 0.5 * dy * aspect;
        }
    }
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 18 * k))
        .margin(8 * k)
        .x_label_area_size(36 * k)
        .y_label_area_size(64 * k)
        .build_cartesian_2d(x0..x1, y0..y1)
        .context("plot")?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(&panel.y_label)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .label_style(("sans-serif", 13 * k))
        // plotters' 1 px lines and 5 px ticks, at the drawing's scale
        .bold_line_style(BLACK.mix(0.2).stroke_width(k))
        .light_line_style(BLACK.mix(0.1).stroke_width(k))
        .axis_style(BLACK.stroke_width(k))
        .set_all_tick_mark_size(5 * k)
        .draw()
        .context("plot")?;
    // what is drawn of a long series: at most a few points a pixel column (extrema kept)
    let columns = (area.dim_in_pixel().0 / k).saturating_sub(80).max(100) as usize;
    let per_px_x = (x1 - x0) / columns as f64;
    let per_px_y = (y1 - y0) / f64::from((area.dim_in_pixel().1 / k).saturating_sub(70).max(50));
    for (i, s) in panel.series.iter().enumerate() {
        let drawn = decimate(&s.points, columns, per_px_x, per_px_y);
        let color = COLORS[s.color.unwrap_or(i) % COLORS.len()];
        let style = color.stroke_width(if s.dashed { k } else { 2 * k });
        let series = if s.dashed {
            chart.draw_series(DashedLineSeries::new(drawn.iter().copied(), 6 * k, 4 * k, style))
        } else {
            chart.draw_series(LineSeries::new(drawn.iter().copied(), style))
        }
        .context("plot")?;
        if !s.name.is_empty() {
            series.label(&s.name).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18 * k as i32, y)], color.stroke_width(2 * k))
            });
        }
    }
    let (w, h) = area.dim_in_pixel();
    chart
        .configure_series_labels()
        .position(legend_corner(panel, (w / k, h / k), (x0, x1), (y0, y1)))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.stroke_width(k))
        .margin(10 * k)
        .legend_area_size(30 * k)
        .label_font(("sans-serif", 13 * k))
        .draw()
        .context("plot")?;
    Ok(())
}

/// The points of a series worth drawing on `columns` pixel columns (`per_px_x`, `per_px_y`: the
/// data per pixel): a series of at most 4 points a column is drawn whole. A longer one over a
/// rising x (a signal in time) keeps, per half-pixel column, its first, lowest, highest and last
/// point in their order: every extremum that a pixel can show stays, spikes included. A longer
/// one that turns back in x (a path in the plane) is simplified by Douglas–Peucker within a
/// quarter of a pixel.
pub fn decimate(points: &[(f64, f64)], columns: usize, per_px_x: f64, per_px_y: f64) -> Vec<(f64, f64)> {
    if points.len() <= 4 * columns || !(per_px_x > 0.0 && per_px_y > 0.0) {
        return points.to_vec();
    }
    if points.windows(2).all(|w| w[1].0 >= w[0].0) {
        let buckets = 2 * columns;
        let (x0, x1) = (points[0].0, points[points.len() - 1].0);
        let width = (x1 - x0).max(f64::MIN_POSITIVE);
        let bucket = |x: f64| (((x - x0) / width * buckets as f64) as usize).min(buckets - 1);
        let mut out = Vec::with_capacity(4 * buckets);
        let mut start = 0;
        while start < points.len() {
            let b = bucket(points[start].0);
            let mut end = start;
            while end + 1 < points.len() && bucket(points[end + 1].0) == b {
                end += 1;
            }
            let run = &points[start..=end];
            let lo = run.iter().enumerate().min_by(|a, c| a.1.1.total_cmp(&c.1.1)).map_or(0, |(i, _)| i);
            let hi = run.iter().enumerate().max_by(|a, c| a.1.1.total_cmp(&c.1.1)).map_or(0, |(i, _)| i);
            let mut keep = [0, lo, hi, run.len() - 1];
            keep.sort_unstable();
            let mut last = usize::MAX;
            for i in keep {
                if i != last {
                    out.push(run[i]);
                    last = i;
                }
            }
            start = end + 1;
        }
        return out;
    }
    // Douglas–Peucker in pixel units, iteratively
    let px = |p: (f64, f64)| (p.0 / per_px_x, p.1 / per_px_y);
    let mut keep = vec![false; points.len()];
    keep[0] = true;
    keep[points.len() - 1] = true;
    let mut stack = vec![(0usize, points.len() - 1)];
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let (pa, pb) = (px(points[a]), px(points[b]));
        let (dx, dy) = (pb.0 - pa.0, pb.1 - pa.1);
        let len = dx.hypot(dy);
        let (mut worst, mut at) = (0.0f64, a);
        for (i, p) in points.iter().enumerate().take(b).skip(a + 1) {
            let q = px(*p);
            let d = if len > 0.0 {
                ((q.0 - pa.0) * dy - (q.1 - pa.1) * dx).abs() / len
            } else {
                (q.0 - pa.0).hypot(q.1 - pa.1)
            };
            if d > worst {
                worst = d;
                at = i;
            }
        }
        if worst > 0.25 {
            keep[at] = true;
            stack.push((a, at));
            stack.push((at, b));
        }
    }
    points.iter().zip(keep).filter(|(_, k)| *k).map(|(p, _)| *p).collect()
}

/// The corner where the legend covers the fewest data points (legends must not sit on the
/// data): the legend's box in pixels, its estimated size from the entries' names, mapped into
/// each corner of the plotting range.
fn legend_corner(
    panel: &Panel,
    (w, h): (u32, u32),
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> SeriesLabelPosition {
    let named: Vec<&Series> = panel.series.iter().filter(|s| !s.name.is_empty()).collect();
    let longest = named.iter().map(|s| s.name.chars().count()).max().unwrap_or(0);
    // about 7 px a character at 13 px, the 18 px sample line, 18 px a row, the margins
    let (box_w, box_h) = (f64::from(7 * longest as u32 + 40), f64::from(18 * named.len() as u32 + 12));
    // the plotting area is the panel less the label areas (64 px left, 36 px below, the caption)
    let (pw, ph) = (f64::from(w.saturating_sub(80).max(1)), f64::from(h.saturating_sub(70).max(1)));
    let (fx, fy) = ((box_w / pw).min(1.0), (box_h / ph).min(1.0));
    let (dx, dy) = ((x1 - x0) * fx, (y1 - y0) * fy);
    let corners = [
        (SeriesLabelPosition::UpperRight, (x1 - dx, x1), (y1 - dy, y1)),
        (SeriesLabelPosition::UpperLeft, (x0, x0 + dx), (y1 - dy, y1)),
        (SeriesLabelPosition::LowerRight, (x1 - dx, x1), (y0, y0 + dy)),
        (SeriesLabelPosition::LowerLeft, (x0, x0 + dx), (y0, y0 + dy)),
    ];
    let covered = |(xa, xb): (f64, f64), (ya, yb): (f64, f64)| {
        panel
            .series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|(x, y)| *x >= xa && *x <= xb && *y >= ya && *y <= yb)
            .count()
    };
    let mut best = (usize::MAX, SeriesLabelPosition::UpperRight);
    for (pos, xr, yr) in corners {
        let c = covered(xr, yr);
        if c < best.0 {
            best = (c, pos);
        }
    }
    best.1
}

/// Charts are drawn this many times larger than their size and shown at their size (the SVG's
/// viewBox), because plotters writes whole-unit coordinates: curves then have 1/8 px resolution
/// instead of steps of a pixel.
pub const SUPERSAMPLE: u32 = 8;

fn render<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    panels: &[Panel],
    equal: bool,
    k: u32,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).context("plot")?;
    let root = root.titled(title, ("sans-serif", 22 * k)).context("plot")?;
    let areas = root.split_evenly((panels.len(), 1));
    for (a, p) in areas.iter().zip(panels) {
        draw_panel(a, p, x_label, equal, k)?;
    }
    root.present().context("plot")?;
    Ok(())
}

/// A chart as SVG text.
pub fn svg_string(
    title: &str,
    x_label: &str,
    panels: &[Panel],
    size: (u32, u32),
    equal: bool,
) -> Result<String> {
    ensure_fonts();
    let k = SUPERSAMPLE;
    let mut s = String::new();
    render(
        SVGBackend::with_string(&mut s, (size.0 * k, size.1 * k)).into_drawing_area(),
        title,
        x_label,
        panels,
        equal,
        k,
    )?;
    // shown at its size: the drawing's coordinates are k times finer than a pixel
    let big = format!(
        r#"<svg width="{}" height="{}" viewBox="0 0 {} {}""#,
        size.0 * k,
        size.1 * k,
        size.0 * k,
        size.1 * k
    );
    let shown =
        format!(r#"<svg width="{}" height="{}" viewBox="0 0 {} {}""#, size.0, size.1, size.0 * k, size.1 * k);
    if !s.starts_with(&big) {
        anyhow::bail!("plot: unexpected SVG header from plotters");
    }
    Ok(s.replacen(&big, &shown, 1))
}

/// A tick label: the value as a person reads it (`0.15`, not `0.15000000000000002`), and a
/// value within rounding of zero as `0` (plotters' own labels wrote `-0.0` there).
fn tick(v: &f64) -> String {
    let v = if v.abs() < 1e-12 { 0.0 } else { *v };
    parakin::Readable(v).to_string()
}

/// The pixel size of a chart with `panels` panels: 960 wide, 300 a panel and 40 for the title;
/// 960 x 760 for a plane drawn at equal scale.
#[must_use]
pub fn chart_size(panels: usize, equal: bool) -> (u32, u32) {
    (960, if equal { 760 } else { 300 * panels.max(1) as u32 + 40 })
}

/// Writes a PNG of `size` that `draw` paints, atomically (a temporary file renamed on success).
pub fn write_png_atomic(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(DrawingArea<BitMapBackend<'_>, Shift>) -> Result<()>,
) -> Result<()> {
    // a file that cannot be written: exit 3, as for every other output
    let file_error =
        |text: String| anyhow::Error::new(crate::Worded { kind: parakin::ErrorKind::File, text });
    ensure_fonts();
    let target = parakin::files::atomic::Target::of(path, ".png")?;
    // the file first: a folder that is missing or read-only is the operating system's one-line
    // reason, not the image library's Debug chain
    if let Err(e) = std::fs::File::create(&target.tmp) {
        target.discard();
        return Err(file_error(format!("cannot write {}: {e}", path.display())));
    }
    let result = draw(BitMapBackend::new(&target.tmp, size).into_drawing_area())
        .map_err(|e| {
            // the image library's error names no file: say which, and why in one line (its
            // text is a Debug chain: the I/O error's own message where it has one)
            let text = e.root_cause().to_string();
            let why = text
                .split("message: \"")
                .nth(1)
                .and_then(|m| m.split('"').next())
                .map_or(text.clone(), str::to_string);
            file_error(format!("cannot write {}: {why}", path.display()))
        })
        .and_then(|()| Ok(target.commit(path)?));
    // (`commit` removes the temporary file itself, whatever happens)
    if result.is_err() {
        target.discard();
    }
    result
}

/// A quantity over a grid of the plane, as [`heat_map`] draws it.
#[derive(Debug, Clone, Copy)]
pub struct HeatMap<'a> {
    /// The map's title.
    pub title: &'a str,
    /// The grid's x \[m\], rising.
    pub xs: &'a [f64],
    /// The grid's y \[m\], rising.
    pub ys: &'a [f64],
    /// The value at (`xs[i]`, `ys[j]`) is `values[j][i]` (NaN: unreachable, drawn grey).
    pub values: &'a [Vec<f64>],
    /// The values at the bottom and the top of the colour scale.
    pub scale: (f64, f64),
    /// What the colour scale shows (beside the title and on the colour bar).
    pub legend: &'a str,
}

/// What is drawn over a heat map.
#[derive(Debug, Clone, Copy)]
pub struct Overlay<'a> {
    /// Named paths in the plane (the first red, the others white).
    pub paths: &'a [(String, Vec<(f64, f64)>)],
    /// The base joints A_i (the drives).
    pub bases: &'a [(f64, f64)],
}

/// Draws `map` into `area` with its colour bar beside it, and `overlay` over it.
pub fn heat_map<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    map: &HeatMap<'_>,
    overlay: &Overlay<'_>,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let HeatMap { title, xs, ys, values, scale, legend } = *map;
    let Overlay { paths, bases } = *overlay;
    // the map, and its colour bar beside it
    let (map_area, bar_area) = area.split_horizontally(area.dim_in_pixel().0.saturating_sub(90));
    colour_bar(&bar_area, scale, legend)?;
    let area = &map_area;
    let (x0, x1) = (xs[0], xs[xs.len() - 1]);
    let (y0, y1) = (ys[0], ys[ys.len() - 1]);
    let (dx, dy) = ((x1 - x0) / (xs.len() - 1).max(1) as f64, (y1 - y0) / (ys.len() - 1).max(1) as f64);
    let mut chart = ChartBuilder::on(area)
        .caption(format!("{title} ({legend})"), ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(x0 - dx / 2.0..x1 + dx / 2.0, y0 - dy / 2.0..y1 + dy / 2.0)
        .context("plot")?;
    chart
        .configure_mesh()
        .x_desc("x [m]")
        .y_desc("y [m]")
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .label_style(("sans-serif", 12))
        .draw()
        .context("plot")?;
    let (lo, hi) = scale;
    let cells =
        ys.iter().enumerate().flat_map(|(j, &y)| xs.iter().enumerate().map(move |(i, &x)| (i, j, x, y)));
    chart
        .draw_series(cells.map(|(i, j, x, y)| {
            let v = values[j][i];
            let color = if v.is_finite() {
                let f = ((v - lo) / (hi - lo)).clamp(0.0, 1.0);
                ViridisRGB::get_color(f)
            } else {
                RGBColor(210, 210, 210)
            };
            Rectangle::new([(x - dx / 2.0, y - dy / 2.0), (x + dx / 2.0, y + dy / 2.0)], color.filled())
        }))
        .context("plot")?;
    // the base joints A_i (the drives)
    chart
        .draw_series(bases.iter().map(|&p| Circle::new(p, 5, BLACK.filled())))
        .context("plot")?
        .label("base joints (drives)")
        .legend(|(x, y)| Circle::new((x + 9, y), 4, BLACK.filled()));
    for (k, (name, pts)) in paths.iter().enumerate() {
        let color = if k == 0 { RED } else { WHITE };
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
            .context("plot")?
            .label(name.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        // the top edge of a workspace map is out of reach (grey) for the usual robots
        .position(SeriesLabelPosition::UpperMiddle)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .context("plot")?;
    Ok(())
}

/// A vertical colour bar of the viridis scale from `lo` to `hi`, labelled with its values.
fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (lo, hi): (f64, f64),
    label: &str,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let mut chart = ChartBuilder::on(area)
        .margin_top(40)
        .margin_bottom(44)
        .margin_right(8)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .context("plot")?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .disable_y_mesh()
        .disable_x_axis()
        .y_desc(label)
        .y_label_formatter(&tick)
        .label_style(("sans-serif", 12))
        .draw()
        .context("plot")?;
    let steps = 64;
    chart
        .draw_series((0..steps).map(|i| {
            let (a, b) = (i as f64 / steps as f64, (i + 1) as f64 / steps as f64);
            let color = ViridisRGB::get_color(0.5 * (a + b));
            Rectangle::new([(0.0, lo + (hi - lo) * a), (1.0, lo + (hi - lo) * b)], color.filled())
        }))
        .context("plot")?;
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn tick_labels_have_no_negative_zero() {
        assert_eq!(super::tick(&-1.3877787807814457e-17), "0");
        assert_eq!(super::tick(&-0.0), "0");
        assert_eq!(super::tick(&0.15000000000000002), "0.15");
        assert_eq!(super::tick(&-0.5), "-0.5");
    }

    use super::*;

    /// Decimated signals keep every spike and the shape; planar paths stay within a quarter pixel.
    #[test]
    fn decimation_keeps_every_extremum() {
        // a million samples of a sine with 37 one-sample spikes up and down
        let n = 1_000_000;
        let spikes: Vec<usize> = (0..37).map(|i| 1234 + i * 26_951).collect();
        let pts: Vec<(f64, f64)> = (0..n)
            .map(|k| {
                let t = k as f64 * 1e-4;
                let mut y = (0.7 * t).sin();
                if let Some(j) = spikes.iter().position(|&s| s == k) {
                    y += if j % 2 == 0 { 5.0 } else { -5.0 };
                }
                (t, y)
            })
            .collect();
        let out = decimate(&pts, 880, 100.0 / 880.0, 12.0 / 230.0);
        assert!(out.len() <= 4 * 2 * 880, "{} points drawn", out.len());
        for &s in &spikes {
            assert!(out.contains(&pts[s]), "spike at sample {s} lost");
        }
        // every local extremum of the underlying sine (its peaks and troughs) is kept exactly
        for k in 1..n - 1 {
            let (a, b, c) = (pts[k - 1].1, pts[k].1, pts[k + 1].1);
            let extremum = (b > a && b > c) || (b < a && b < c);
            if extremum && !spikes.contains(&k) && !spikes.contains(&(k - 1)) && !spikes.contains(&(k + 1)) {
                assert!(out.contains(&pts[k]), "extremum at sample {k} lost");
            }
        }
        assert_eq!(out.first(), pts.first());
        assert_eq!(out.last(), pts.last());
        // a short series is drawn whole
        assert_eq!(decimate(&pts[..1000], 880, 1.0, 1.0).len(), 1000);
        // a spiral in the plane (x turns back): Douglas–Peucker, every point within 0.25 px
        let spiral: Vec<(f64, f64)> =
            (0..200_000).map(|k| k as f64 * 1e-4).map(|a| (a.cos() * a, a.sin() * a)).collect();
        let per_px = 40.0 / 700.0;
        let simple = decimate(&spiral, 700, per_px, per_px);
        assert!(simple.len() < spiral.len() / 10, "{} of {}", simple.len(), spiral.len());
        assert!(simple.len() > 100);
    }

    /// The legend goes where the data is not (a legend in a fixed corner sat on the curves).
    #[test]
    fn the_legend_avoids_the_data() {
        // a curve that rises to the upper right and stays there: the upper right is taken
        let pts: Vec<(f64, f64)> =
            (0..=100).map(|i| (f64::from(i), if i < 50 { 0.0 } else { 10.0 })).collect();
        let panel =
            Panel { title: String::new(), y_label: String::new(), series: vec![Series::new("data", pts)] };
        let pos = legend_corner(&panel, (960, 300), (0.0, 100.0), (0.0, 10.0));
        assert!(!matches!(pos, SeriesLabelPosition::UpperRight), "the legend on the data");
        // data only in the lower half: the legend goes up
        let low: Vec<(f64, f64)> = (0..=100).map(|i| (f64::from(i), 0.1 * f64::from(i % 3))).collect();
        let panel =
            Panel { title: String::new(), y_label: String::new(), series: vec![Series::new("data", low)] };
        let pos = legend_corner(&panel, (960, 300), (0.0, 100.0), (0.0, 10.0));
        assert!(matches!(pos, SeriesLabelPosition::UpperRight | SeriesLabelPosition::UpperLeft));
    }
}
