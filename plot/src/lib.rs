//! One plotting vocabulary for the whole workspace: a [`Figure`] is a title over [`Panel`]s placed
//! in fractions of the page, a panel is axes with [`Series`] drawn as one [`Mark`] each, in the
//! colours of one [`palette`], on ranges from one helper, [`range`]. Commands and the recorder's
//! report build figures from data; this crate only draws them, as SVG and as PNG (text in PNGs
//! through the bundled font, see [`glyphs`]).

pub mod glyphs;

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
pub use plotters::style::{Color, HSLColor, RGBAColor, RGBColor};

/// The font family of every label.
pub const FONT: &str = "sans-serif";

/// The palette, in order: blue, orange, green, red, purple.
pub const PALETTE: [RGBColor; 5] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
];
pub const BLUE: RGBColor = PALETTE[0];
pub const ORANGE: RGBColor = PALETTE[1];
pub const GREEN: RGBColor = PALETTE[2];
pub const RED: RGBColor = PALETTE[3];
pub const PURPLE: RGBColor = PALETTE[4];
pub const GREY: RGBColor = RGBColor(127, 127, 127);
pub const BLACK: RGBColor = RGBColor(0, 0, 0);

/// Colour `k` of the palette, cycling.
pub fn palette(k: usize) -> RGBAColor {
    PALETTE[k % PALETTE.len()].to_rgba()
}

/// A colour along a ramp from blue (t = 0) to red (t = 1), e.g. iterations from seed to final.
pub fn ramp(t: f64) -> RGBAColor {
    HSLColor(0.66 * (1.0 - t.clamp(0.0, 1.0)), 0.85, 0.45).to_rgba()
}

/// The least and the greatest of the finite values; `None` when there are none.
pub fn span(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |s, v| match s {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// The axis range of finite values with an 8% margin (optionally including 0); (-1, 1) when
/// there are none.
pub fn range(values: impl IntoIterator<Item = f64>, include_zero: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.into_iter().filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if include_zero {
        lo = lo.min(0.0);
        hi = hi.max(0.0);
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    let pad = if span > 0.0 {
        0.08 * span
    } else {
        0.5 * lo.abs().max(1e-3)
    };
    (lo - pad, hi + pad)
}

/// The points of line segments [from, to], as the points of a [`Mark::Segments`] series (a
/// stick figure's links).
pub fn segment_points<'a>(
    segments: impl IntoIterator<Item = &'a [[f64; 2]; 2]>,
) -> Vec<(f64, f64)> {
    segments
        .into_iter()
        .flat_map(|[a, b]| [(a[0], a[1]), (b[0], b[1])])
        .collect()
}

/// `points` (in x order, e.g. a signal over time) thinned to at most about `max_points` for
/// drawing, without losing its peaks: the points are cut into `max_points / 2` buckets of
/// consecutive points, and each bucket gives its least and its greatest y (each at its own x,
/// in x order). A line through the result covers the same band as one through every point.
/// Non-finite y are skipped; fewer than `max_points` points come back as they are.
pub fn decimate_min_max(points: &[(f64, f64)], max_points: usize) -> Vec<(f64, f64)> {
    let buckets = (max_points / 2).max(1);
    if points.len() <= max_points.max(2) {
        return points.to_vec();
    }
    let per = points.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets);
    for chunk in points.chunks(per) {
        let finite = || chunk.iter().filter(|p| p.1.is_finite());
        let lo = finite().min_by(|a, b| a.1.total_cmp(&b.1));
        let hi = finite().max_by(|a, b| a.1.total_cmp(&b.1));
        if let (Some(&lo), Some(&hi)) = (lo, hi) {
            if lo == hi {
                out.push(lo);
            } else if lo.0 <= hi.0 {
                out.extend([lo, hi]);
            } else {
                out.extend([hi, lo]);
            }
        }
    }
    out
}

/// A panel's pixels outside its plotting area, about: across (the y label area and the
/// margins) and up (the x label area, the margins and the caption).
pub const PANEL_FRAME_PX: (f64, f64) = (65.0 + 24.0 + 6.0, 40.0 + 24.0 + 30.0);

/// The height, px, of a panel `width_px` wide whose axes show x over `x` and z over `z` to the
/// same scale (a metre up as long as a metre along): for drawing a walker as it stands.
pub fn to_scale_height(x: (f64, f64), z: (f64, f64), width_px: f64) -> f64 {
    let ppm = (width_px - PANEL_FRAME_PX.0).max(1.0) / (x.1 - x.0).max(1e-9);
    (z.1 - z.0).max(0.0) * ppm + PANEL_FRAME_PX.1
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mark {
    Line,
    /// A thin line (references, contours).
    Thin,
    Dashed,
    Dots,
    /// Dots joined by a line.
    LineDots,
    /// Hollow circles.
    Rings,
    Crosses,
    /// A bar from the bottom of the panel up to each point, 0.7 wide.
    Bars,
    /// Consecutive pairs of points as separate segments.
    Segments,
    /// Consecutive pairs of x (the points' x) as shaded bands over the panel's height.
    Bands,
}

/// One set of points drawn with one mark and colour. An empty name gives no legend entry.
#[derive(Debug, Clone)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    pub mark: Mark,
    pub colour: RGBAColor,
    /// Line width or dot radius, pixels.
    pub size: u32,
}

impl Series {
    /// A series of the finite points of `points`.
    pub fn new(name: &str, points: Vec<(f64, f64)>, mark: Mark, colour: impl Color) -> Series {
        let size = match mark {
            Mark::Thin => 1,
            Mark::Dots | Mark::LineDots | Mark::Rings => 4,
            Mark::Crosses => 6,
            _ => 2,
        };
        Series {
            name: name.into(),
            points: points
                .into_iter()
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .collect(),
            mark,
            colour: colour.to_rgba(),
            size,
        }
    }

    /// The same with line width or dot radius `size`.
    pub fn size(mut self, size: u32) -> Series {
        self.size = size;
        self
    }
}

/// One axis: its range (from the data when `None`), whether an automatic range includes 0, and
/// whether ticks are integers (steps, iterations).
#[derive(Debug, Clone, Default)]
pub struct Axis {
    pub label: String,
    pub range: Option<(f64, f64)>,
    pub include_zero: bool,
    pub integers: bool,
}

impl Axis {
    pub fn new(label: &str) -> Axis {
        Axis {
            label: label.into(),
            ..Default::default()
        }
    }
    pub fn range(mut self, lo: f64, hi: f64) -> Axis {
        self.range = Some((lo, hi));
        self
    }
    pub fn with_zero(mut self) -> Axis {
        self.include_zero = true;
        self
    }
    pub fn integers(mut self) -> Axis {
        self.integers = true;
        self
    }
}

/// Where a panel's legend goes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Legend {
    None,
    UpperLeft,
    UpperRight,
    LowerLeft,
    LowerRight,
}

/// One set of axes.
#[derive(Debug, Clone)]
pub struct Panel {
    pub title: String,
    pub x: Axis,
    pub y: Axis,
    pub series: Vec<Series>,
    pub legend: Legend,
    /// Shown in the middle when there is nothing to plot.
    pub empty_note: String,
}

impl Panel {
    pub fn new(title: &str, x: Axis, y: Axis) -> Panel {
        Panel {
            title: title.into(),
            x,
            y,
            series: vec![],
            legend: Legend::UpperRight,
            empty_note: "nothing to plot".into(),
        }
    }
    pub fn legend(mut self, legend: Legend) -> Panel {
        self.legend = legend;
        self
    }
    pub fn push(&mut self, s: Series) {
        self.series.push(s);
    }
}

/// A page: a title over panels, each placed at [x0, y0, x1, y1] in fractions of the area below
/// the title (y down).
#[derive(Debug, Clone)]
pub struct Figure {
    pub title: String,
    pub size: (u32, u32),
    pub panels: Vec<([f64; 4], Panel)>,
}

/// A figure that could not be drawn or written.
#[derive(Debug, thiserror::Error)]
#[error("drawing the plot {}: {reason}", path.display())]
pub struct PlotError {
    pub path: PathBuf,
    pub reason: String,
}

impl Figure {
    pub fn new(title: &str, size: (u32, u32)) -> Figure {
        Figure {
            title: title.into(),
            size,
            panels: vec![],
        }
    }

    /// A figure of one panel filling the page, titled by the panel's title.
    pub fn single(size: (u32, u32), mut panel: Panel) -> Figure {
        let title = std::mem::take(&mut panel.title);
        Figure {
            title,
            size,
            panels: vec![([0.0, 0.0, 1.0, 1.0], panel)],
        }
    }

    /// Place `panel` at [x0, y0, x1, y1].
    pub fn add(mut self, cell: [f64; 4], panel: Panel) -> Figure {
        self.panels.push((cell, panel));
        self
    }

    /// Write the figure as SVG to `path`.
    pub fn svg(&self, path: &Path) -> Result<(), PlotError> {
        let err = |reason: String| PlotError {
            path: path.to_owned(),
            reason,
        };
        let root = SVGBackend::new(path, self.size).into_drawing_area();
        self.draw(&root).map_err(err)?;
        root.present().map_err(|e| err(e.to_string()))
    }

    /// Write the figure as PNG to `path`.
    pub fn png(&self, path: &Path) -> Result<(), PlotError> {
        let err = |reason: String| PlotError {
            path: path.to_owned(),
            reason,
        };
        let back = glyphs::Glyphs {
            inner: BitMapBackend::new(path, self.size),
        };
        let root = back.into_drawing_area();
        self.draw(&root).map_err(err)?;
        root.present().map_err(|e| err(e.to_string()))
    }

    /// Write `frames` to `path` as an animated GIF that loops, `delay_ms` apart (GIF keeps
    /// hundredths of a second). Every frame is drawn at the first one's size.
    pub fn gif(path: &Path, frames: &[Figure], delay_ms: u32) -> Result<(), PlotError> {
        let err = |reason: String| PlotError {
            path: path.to_owned(),
            reason,
        };
        let Some(size) = frames.first().map(|f| f.size) else {
            return Err(err("no frames to animate".into()));
        };
        let inner = BitMapBackend::gif(path, size, delay_ms).map_err(|e| err(e.to_string()))?;
        let root = glyphs::Glyphs { inner }.into_drawing_area();
        for f in frames {
            f.draw(&root).map_err(err)?;
            root.present().map_err(|e| err(e.to_string()))?;
        }
        Ok(())
    }

    /// Write the figure to `path`: PNG when it ends in `.png`, else SVG.
    pub fn write(&self, path: &Path) -> Result<(), PlotError> {
        if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("png"))
        {
            self.png(path)
        } else {
            self.svg(path)
        }
    }

    /// Write `<stem>.svg` and `<stem>.png`; returns both paths.
    pub fn save(&self, stem: &Path) -> Result<Vec<PathBuf>, PlotError> {
        let (svg, png) = (stem.with_extension("svg"), stem.with_extension("png"));
        self.svg(&svg)?;
        self.png(&png)?;
        Ok(vec![svg, png])
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let area = root.titled(&self.title, (FONT, 22)).map_err(e)?;
        let (w, h) = area.dim_in_pixel();
        for (cell, panel) in &self.panels {
            let px = |f: f64, n: u32| (f.clamp(0.0, 1.0) * n as f64).round() as u32;
            let (x0, y0) = (px(cell[0], w), px(cell[1], h));
            let (x1, y1) = (px(cell[2], w), px(cell[3], h));
            let sub = area
                .clone()
                .shrink((x0, y0), (x1.saturating_sub(x0), y1.saturating_sub(y0)));
            draw_panel(panel, &sub)?;
        }
        Ok(())
    }
}

fn integer_label(v: &f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("{:.0}", v.round() + 0.0) // no "-0"
    } else {
        String::new()
    }
}

fn axis_range(a: &Axis, values: impl Iterator<Item = f64>) -> (f64, f64) {
    a.range.unwrap_or_else(|| range(values, a.include_zero))
}

fn draw_panel<DB: DrawingBackend>(p: &Panel, area: &DrawingArea<DB, Shift>) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let drawn = |s: &&Series| s.mark != Mark::Bands;
    let (x0, x1) = axis_range(
        &p.x,
        p.series.iter().flat_map(|s| s.points.iter().map(|q| q.0)),
    );
    let (y0, y1) = axis_range(
        &p.y,
        p.series
            .iter()
            .filter(drawn)
            .flat_map(|s| s.points.iter().map(|q| q.1)),
    );
    let mut c = ChartBuilder::on(area)
        .caption(&p.title, (FONT, 17))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(65)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    let (xi, yi) = (p.x.integers, p.y.integers);
    let plain = |v: &f64| {
        plotters::data::float::FloatPrettyPrinter {
            allow_scientific: true,
            min_decimal: 0,
            max_decimal: 3,
        }
        .print(if v.abs() < 1e-12 { 0.0 } else { *v })
    };
    let xf = move |v: &f64| if xi { integer_label(v) } else { plain(v) };
    let yf = move |v: &f64| if yi { integer_label(v) } else { plain(v) };
    c.configure_mesh()
        .x_desc(&p.x.label)
        .y_desc(&p.y.label)
        .x_label_formatter(&xf)
        .y_label_formatter(&yf)
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 15))
        .light_line_style(RGBColor(240, 240, 240))
        .draw()
        .map_err(e)?;
    let mut labelled = false;
    for s in &p.series {
        if s.points.is_empty() {
            continue;
        }
        let (col, size) = (s.colour, s.size);
        let pts = s.points.clone();
        let anno =
            match s.mark {
                Mark::Line | Mark::Thin => c
                    .draw_series(LineSeries::new(pts, col.stroke_width(size)))
                    .map_err(e)?,
                Mark::Dashed => c
                    .draw_series(DashedLineSeries::new(pts, 6, 4, col.stroke_width(size)))
                    .map_err(e)?,
                Mark::Dots => c
                    .draw_series(pts.into_iter().map(|q| Circle::new(q, size, col.filled())))
                    .map_err(e)?,
                Mark::LineDots => {
                    c.draw_series(LineSeries::new(pts.clone(), col.stroke_width(2)))
                        .map_err(e)?;
                    c.draw_series(pts.into_iter().map(|q| Circle::new(q, size, col.filled())))
                        .map_err(e)?
                }
                Mark::Rings => c
                    .draw_series(
                        pts.into_iter()
                            .map(|q| Circle::new(q, size, col.stroke_width(2))),
                    )
                    .map_err(e)?,
                Mark::Crosses => c
                    .draw_series(
                        pts.into_iter()
                            .map(|q| Cross::new(q, size, col.stroke_width(2))),
                    )
                    .map_err(e)?,
                Mark::Bars => c
                    .draw_series(pts.into_iter().map(|(x, y)| {
                        Rectangle::new([(x - 0.35, y0), (x + 0.35, y)], col.filled())
                    }))
                    .map_err(e)?,
                Mark::Segments => c
                    .draw_series(
                        pts.chunks(2)
                            .filter(|w| w.len() == 2)
                            .map(|w| PathElement::new(vec![w[0], w[1]], col.stroke_width(size))),
                    )
                    .map_err(e)?,
                Mark::Bands => c
                    .draw_series(
                        pts.chunks(2)
                            .filter(|w| w.len() == 2)
                            .map(|w| Rectangle::new([(w[0].0, y0), (w[1].0, y1)], col.filled())),
                    )
                    .map_err(e)?,
            };
        if !s.name.is_empty() {
            labelled = true;
            let mark = s.mark;
            anno.label(s.name.clone())
                .legend(move |(x, y)| -> DynElement<'static, _, _> {
                    match mark {
                        Mark::Dots | Mark::Rings => {
                            Circle::new((x + 10, y), 5, col.filled()).into_dyn()
                        }
                        Mark::Crosses => Cross::new((x + 10, y), 5, col.stroke_width(2)).into_dyn(),
                        Mark::Bars | Mark::Bands => {
                            Rectangle::new([(x, y - 5), (x + 14, y + 5)], col.filled()).into_dyn()
                        }
                        _ => PathElement::new(
                            vec![(x, y), (x + 20, y)],
                            col.stroke_width(size.max(2)),
                        )
                        .into_dyn(),
                    }
                });
        }
    }
    let position = match p.legend {
        Legend::None => None,
        Legend::UpperLeft => Some(SeriesLabelPosition::UpperLeft),
        Legend::UpperRight => Some(SeriesLabelPosition::UpperRight),
        Legend::LowerLeft => Some(SeriesLabelPosition::LowerLeft),
        Legend::LowerRight => Some(SeriesLabelPosition::LowerRight),
    };
    if let (true, Some(position)) = (labelled, position) {
        c.configure_series_labels()
            .position(position)
            .background_style(WHITE.mix(0.85))
            .border_style(GREY)
            .label_font((FONT, 13))
            .draw()
            .map_err(e)?;
    }
    if p.series.iter().all(|s| s.points.is_empty()) {
        let (w, h) = area.dim_in_pixel();
        area.draw(&Text::new(
            p.empty_note.clone(),
            (w as i32 / 2 - 200, h as i32 / 2),
            (FONT, 18).into_font().color(&GREY),
        ))
        .map_err(e)?;
    }
    Ok(())
}

/// The width and height, px, that a PNG file's header gives; `None` when the bytes are not a
/// PNG (no signature, or no IHDR chunk first). For tests of the figures written.
pub fn png_size(bytes: &[u8]) -> Option<(u32, u32)> {
    let be = |i: usize| -> Option<u32> {
        Some(u32::from_be_bytes(bytes.get(i..i + 4)?.try_into().ok()?))
    };
    if bytes.get(..8)? != b"\x89PNG\r\n\x1a\n" || bytes.get(12..16)? != b"IHDR" {
        return None;
    }
    Some((be(16)?, be(20)?))
}

/// Why a figure cannot be written where asked, found before it is drawn. The messages name the
/// `--plot` option the commands take the path from.
#[derive(Debug, thiserror::Error)]
pub enum TargetError {
    #[error("--plot needs a file name")]
    NoName,
    #[error("--plot {}: the folder {} does not exist", .path.display(), .dir.display())]
    NoFolder { path: PathBuf, dir: PathBuf },
    #[error("--plot {} is a folder, not a file", .0.display())]
    Folder(PathBuf),
}

/// Check, before computing what to draw, that a figure can be written at `path`: a file name
/// whose folder exists.
pub fn check_target(path: &Path) -> Result<(), TargetError> {
    if path.as_os_str().is_empty() {
        return Err(TargetError::NoName);
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        if !dir.is_dir() {
            let (path, dir) = (path.to_owned(), dir.to_owned());
            return Err(TargetError::NoFolder { path, dir });
        }
    }
    if path.is_dir() {
        return Err(TargetError::Folder(path.to_owned()));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_have_margins_and_survive_empty_data() {
        assert_eq!(span([2.0, f64::NAN, -1.0, 3.0]), Some((-1.0, 3.0)));
        assert_eq!(span([f64::INFINITY]), None);
        assert_eq!(range([], false), (-1.0, 1.0));
        let (lo, hi) = range([1.0, 2.0, f64::NAN], false);
        assert!(lo < 1.0 && hi > 2.0);
        let (lo, _) = range([1.0, 2.0], true);
        assert!(lo < 0.0);
        let (lo, hi) = range([3.0], false);
        assert!(lo < 3.0 && hi > 3.0);
    }

    #[test]
    fn figures_write_svg_and_png() {
        let dir = std::env::temp_dir().join(format!("footfall-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut p = Panel::new("(a) a line", Axis::new("x"), Axis::new("y").integers());
        p.push(Series::new(
            "line",
            vec![(0.0, 1.0), (1.0, 2.0)],
            Mark::LineDots,
            BLUE,
        ));
        p.push(Series::new(
            "",
            vec![(0.2, 0.0), (0.4, 0.0)],
            Mark::Bands,
            RED.mix(0.2),
        ));
        let empty = Panel::new("(b) nothing", Axis::new("x"), Axis::new("y"));
        let fig = Figure::new("two panels", (800, 400))
            .add([0.0, 0.0, 0.5, 1.0], p)
            .add([0.5, 0.0, 1.0, 1.0], empty);
        let files = fig.save(&dir.join("fig")).unwrap();
        let svg = std::fs::read_to_string(&files[0]).unwrap();
        assert!(svg.contains("<svg") && svg.contains("(a) a line") && svg.contains("(b)"));
        let png = std::fs::read(&files[1]).unwrap();
        assert_eq!(png_size(&png), Some((800, 400)));
        assert_eq!(png_size(b"GIF89a"), None);
        let gif = dir.join("walk.gif");
        Figure::gif(&gif, &[fig.clone(), fig], 100).unwrap();
        let bytes = std::fs::read(&gif).unwrap();
        assert_eq!(&bytes[..6], b"GIF89a");
        assert_eq!(u16::from_le_bytes([bytes[6], bytes[7]]), 800);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_panel_to_scale_is_as_tall_as_its_metres_up() {
        // 2 m along over 1000 px less the frame: 1 m up is half that, plus the frame
        let h = to_scale_height((0.0, 2.0), (0.0, 1.0), 1000.0);
        let expect = 0.5 * (1000.0 - PANEL_FRAME_PX.0) + PANEL_FRAME_PX.1;
        assert!((h - expect).abs() < 1e-9, "{h} vs {expect}");
        let pts = segment_points(&[[[0.0, 1.0], [2.0, 3.0]]]);
        assert_eq!(pts, vec![(0.0, 1.0), (2.0, 3.0)]);
    }

    #[test]
    fn targets_are_checked_before_drawing() {
        let dir = std::env::temp_dir();
        assert!(check_target(&dir.join("plot.svg")).is_ok());
        assert!(check_target(Path::new("plot.svg")).is_ok());
        assert!(matches!(
            check_target(Path::new("")),
            Err(TargetError::NoName)
        ));
        let e = check_target(&dir.join("no-such-folder-of-footfall").join("p.svg")).unwrap_err();
        assert!(matches!(e, TargetError::NoFolder { .. }), "{e}");
        assert!(e.to_string().contains("does not exist"), "{e}");
        assert!(matches!(check_target(&dir), Err(TargetError::Folder(_))));
    }
}
