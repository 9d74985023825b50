//! PNG figures with plotters: a figure is a stack of panels sharing one x axis, each panel a few
//! named series: lines, or markers with optional error bars and point labels (trade-off curves). Text is drawn with the DejaVu Sans font embedded in the binary (no system
//! font lookup, so plots render the same on every machine).

use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

/// One named series.
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    /// Dashed lines are drawn as sparse markers (for "truth" references).
    pub dashed: bool,
    /// Join the points with a line (off for a scatter).
    pub joined: bool,
    /// A marker at every point.
    pub markers: bool,
    /// Half-widths `(x, y)` of the error bars at each point; empty for none.
    pub error_bars: Vec<(f64, f64)>,
    /// A text beside each point (e.g. its parameter value); empty for none.
    pub point_labels: Vec<String>,
    /// Palette index; `None`: the series' position in its panel.
    pub color: Option<usize>,
}

impl Series {
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            name: name.into(),
            points,
            dashed: false,
            joined: true,
            markers: false,
            error_bars: Vec::new(),
            point_labels: Vec::new(),
            color: None,
        }
    }
    pub fn reference(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            dashed: true,
            ..Self::line(name, points)
        }
    }
    /// Markers only, no line.
    pub fn scatter(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            joined: false,
            markers: true,
            ..Self::line(name, points)
        }
    }
    /// A line with a marker at every point.
    pub fn with_markers(mut self) -> Self {
        self.markers = true;
        self
    }
    /// Error bars, half-widths `(x, y)` per point (NaN: no bar on that axis).
    pub fn with_error_bars(mut self, half_widths: Vec<(f64, f64)>) -> Self {
        self.error_bars = half_widths;
        self
    }
    pub fn with_point_labels(mut self, labels: Vec<String>) -> Self {
        self.point_labels = labels;
        self
    }
    pub fn with_color(mut self, palette_index: usize) -> Self {
        self.color = Some(palette_index);
        self
    }

    /// The points and, where there are error bars, their ends (for the axis ranges).
    fn extent(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.points
            .iter()
            .enumerate()
            .flat_map(move |(k, &(x, y))| {
                let (ex, ey) = self.error_bars.get(k).copied().unwrap_or((0.0, 0.0));
                let (ex, ey) = (finite_or_zero(ex), finite_or_zero(ey));
                [(x, y), (x - ex, y - ey), (x + ex, y + ey)]
            })
    }
}

fn finite_or_zero(v: f64) -> f64 {
    if v.is_finite() { v } else { 0.0 }
}

pub struct Panel {
    pub title: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Fixed y range, or `None` to fit the data.
    pub y_range: Option<(f64, f64)>,
    /// Where the legend goes (upper right unless told).
    pub legend: LegendCorner,
}

/// A corner of the plotting area for the legend.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LegendCorner {
    #[default]
    UpperRight,
    UpperLeft,
    LowerRight,
    LowerLeft,
}

impl Panel {
    pub fn new(title: impl Into<String>, y_label: impl Into<String>, series: Vec<Series>) -> Self {
        Self {
            title: title.into(),
            y_label: y_label.into(),
            series,
            y_range: None,
            legend: LegendCorner::UpperRight,
        }
    }
    pub fn with_legend(mut self, corner: LegendCorner) -> Self {
        self.legend = corner;
        self
    }
    pub fn with_y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
];

fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let font: &'static [u8] = include_bytes!("../../assets/DejaVuSans.ttf");
        // Registration only fails on an unparsable font, which the embedded file is not.
        let _ = register_font("sans-serif", FontStyle::Normal, font);
    });
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-12 * hi.abs().max(1.0) {
        let pad = 0.5 * hi.abs().max(1e-6);
        return (lo - pad, hi + pad);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// Draw `panels` stacked vertically into a PNG at `path`.
pub fn figure(path: &Path, title: &str, x_label: &str, panels: &[Panel]) -> Result<(), String> {
    register_fonts();
    let err = |e: &dyn std::fmt::Display| format!("plot {}: {e}", path.display());
    let height = 60 + 300 * panels.len() as u32;
    let root = BitMapBackend::new(path, (1200, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let root = root
        .titled(title, ("sans-serif", 26))
        .map_err(|e| err(&e))?;
    let areas = root.split_evenly((panels.len(), 1));
    let x_all = range(
        panels
            .iter()
            .flat_map(|p| p.series.iter().flat_map(|s| s.extent().map(|q| q.0))),
    );
    // Time series fill the x axis exactly; markers keep the padding so none is cut in half.
    let has_markers = panels.iter().any(|p| {
        p.series
            .iter()
            .any(|s| s.markers || !s.error_bars.is_empty())
    });
    let x_span = if has_markers {
        x_all
    } else {
        (
            x_all.0 + (x_all.1 - x_all.0) / 1.1 * 0.05,
            x_all.1 - (x_all.1 - x_all.0) / 1.1 * 0.05,
        )
    };
    for (panel, area) in panels.iter().zip(areas.iter()) {
        let y = panel
            .y_range
            .unwrap_or_else(|| range(panel.series.iter().flat_map(|s| s.extent().map(|q| q.1))));
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(x_span.0..x_span.1, y.0..y.1)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(&panel.y_label)
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 16))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(|e| err(&e))?;
        for (k, s) in panel.series.iter().enumerate() {
            let color = COLORS[s.color.unwrap_or(k) % COLORS.len()];
            let style = ShapeStyle {
                color: color.to_rgba(),
                filled: true,
                stroke_width: if s.dashed { 1 } else { 2 },
            };
            let drawn = if s.dashed {
                let step = (s.points.len() / 120).max(1);
                chart.draw_series(
                    s.points
                        .iter()
                        .step_by(step)
                        .map(|&(x, y)| Circle::new((x, y), 2, style)),
                )
            } else if s.joined {
                chart.draw_series(LineSeries::new(s.points.iter().copied(), style))
            } else {
                chart.draw_series(
                    s.points
                        .iter()
                        .map(|&(x, y)| Circle::new((x, y), 5, style.filled())),
                )
            };
            drawn
                .map_err(|e| err(&e))?
                .label(s.name.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
            draw_point_decorations(&mut chart, s, style).map_err(|e| err(&e))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .position(match panel.legend {
                LegendCorner::UpperRight => SeriesLabelPosition::UpperRight,
                LegendCorner::UpperLeft => SeriesLabelPosition::UpperLeft,
                LegendCorner::LowerRight => SeriesLabelPosition::LowerRight,
                LegendCorner::LowerLeft => SeriesLabelPosition::LowerLeft,
            })
            .draw()
            .map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

type Chart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// Markers of a joined series, error bars (with caps) and point labels.
fn draw_point_decorations(
    chart: &mut Chart<'_, '_>,
    s: &Series,
    style: ShapeStyle,
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<_>| e.to_string();
    if s.markers && s.joined {
        chart
            .draw_series(
                s.points
                    .iter()
                    .map(|&(x, y)| Circle::new((x, y), 4, style.filled())),
            )
            .map_err(err)?;
    }
    let thin = ShapeStyle {
        stroke_width: 1,
        ..style
    };
    for (&(x, y), &(ex, ey)) in s.points.iter().zip(&s.error_bars) {
        // Bars as data-space segments, caps as short pixel-space ticks at the ends.
        if ex.is_finite() && ex > 0.0 {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(x - ex, y), (x + ex, y)],
                    thin,
                )))
                .map_err(err)?;
            for end in [x - ex, x + ex] {
                chart
                    .draw_series(std::iter::once(
                        EmptyElement::at((end, y)) + PathElement::new(vec![(0, -4), (0, 4)], thin),
                    ))
                    .map_err(err)?;
            }
        }
        if ey.is_finite() && ey > 0.0 {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(x, y - ey), (x, y + ey)],
                    thin,
                )))
                .map_err(err)?;
            for end in [y - ey, y + ey] {
                chart
                    .draw_series(std::iter::once(
                        EmptyElement::at((x, end)) + PathElement::new(vec![(-4, 0), (4, 0)], thin),
                    ))
                    .map_err(err)?;
            }
        }
    }
    let font = ("sans-serif", 13).into_font().color(&style.color);
    for (&(x, y), label) in s.points.iter().zip(&s.point_labels) {
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((x, y)) + Text::new(label.clone(), (6, -16), font.clone()),
            ))
            .map_err(err)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_figure_renders_to_a_png_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.png");
        let sine: Vec<_> = (0..200)
            .map(|k| (k as f64, (k as f64 * 0.1).sin()))
            .collect();
        let panels = [Panel::new(
            "sine",
            "y",
            vec![
                Series::line("sin", sine.clone()),
                Series::reference("truth", sine),
            ],
        )];
        figure(&path, "test", "t (s)", &panels).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        assert!(bytes.len() > 5000, "a real picture, {} bytes", bytes.len());
    }

    #[test]
    fn markers_error_bars_and_labels_render() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("e.png");
        let pts = vec![(1.0, 3.0), (2.0, 2.0), (3.0, 1.5)];
        let panels = [Panel::new(
            "trade-off",
            "y",
            vec![
                Series::line("curve", pts.clone())
                    .with_markers()
                    .with_error_bars(vec![(0.1, 0.2), (f64::NAN, 0.1), (0.0, 0.0)])
                    .with_point_labels(vec!["1 A".into(), "2 A".into(), "3 A".into()]),
                Series::scatter("point", vec![(0.5, 4.0)]).with_color(0),
            ],
        )];
        figure(&path, "test", "x", &panels).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
    }
}
