//! Line plots with shaded bands, drawn headless to PNG.

use std::path::Path;
use std::sync::Once;

use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters_backend::DrawingErrorKind;
use thiserror::Error;

/// DejaVu Sans, embedded so that plots render the same on any machine (no system fonts needed).
static FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
const FONT_NAME: &str = "tabletop-sans";

#[derive(Debug, Error)]
#[error("cannot draw {path}: {message}")]
pub struct PlotError {
    pub path: String,
    pub message: String,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stroke {
    Solid,
    Dashed,
    Dotted,
}

/// One line, optionally with a band around it (for example ± one standard deviation).
#[derive(Clone, Debug)]
pub struct Curve {
    pub label: String,
    /// Index into the palette (Matplotlib's ten: blue, orange, green, red, purple, brown,
    /// pink, grey, olive, cyan).
    pub color: usize,
    pub stroke: Stroke,
    /// Line width in pixels.
    pub width: u32,
    /// Opacity of the line, 0 to 1.
    pub opacity: f64,
    /// `y` for `x = 0, 1, 2…`
    pub values: Vec<f64>,
    pub band: Option<(Vec<f64>, Vec<f64>)>,
}

impl Curve {
    pub fn line(label: impl Into<String>, color: usize, stroke: Stroke, values: Vec<f64>) -> Curve {
        Curve {
            label: label.into(),
            color,
            stroke,
            width: 2,
            opacity: 1.0,
            values,
            band: None,
        }
    }
}

/// A chart of curves over a shared x axis.
#[derive(Clone, Debug)]
pub struct Figure {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub curves: Vec<Curve>,
    /// `(min, max)` of the y axis; from the data when `None`.
    pub y_range: Option<(f64, f64)>,
    /// The `x` of each point, shared by the curves; `0, 1, 2…` when `None`.
    pub x_values: Option<Vec<f64>>,
}

// Matplotlib's default cycle, so the paper's blue-solid / orange-dashed pairing reads the same.
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Width of the legend column right of the plot, in pixels: the legend never covers data.
const LEGEND_WIDTH: u32 = 300;

impl Figure {
    /// Draws the figure to a PNG at `path` (`width × height` pixels).
    pub fn save_png(&self, path: &Path, width: u32, height: u32) -> Result<(), PlotError> {
        static REGISTER: Once = Once::new();
        REGISTER.call_once(|| {
            plotters::style::register_font(FONT_NAME, FontStyle::Normal, FONT)
                .unwrap_or_else(|_| panic!("the embedded font is valid"));
        });
        self.draw(path, width, height).map_err(|e| PlotError {
            path: path.display().to_string(),
            message: message(&*e),
        })
    }

    fn draw(&self, path: &Path, width: u32, height: u32) -> Result<(), Box<dyn std::error::Error>> {
        let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
        root.fill(&WHITE)?;
        let labelled = self.curves.iter().filter(|c| !c.label.is_empty()).count();
        let (plot_area, legend_area) = if labelled > 0 {
            root.split_horizontally(width.saturating_sub(LEGEND_WIDTH))
        } else {
            (root.clone(), root.margin(0, 0, width, 0))
        };
        let n = self
            .curves
            .iter()
            .map(|c| c.values.len())
            .max()
            .unwrap_or(1)
            .max(2);
        let x_at = |i: usize| match &self.x_values {
            Some(xs) => xs.get(i).copied().unwrap_or(i as f64),
            None => i as f64,
        };
        let (x_min, x_max) = match &self.x_values {
            Some(xs) if xs.len() >= 2 => (xs[0], xs[xs.len() - 1]),
            _ => (0.0, (n - 1) as f64),
        };
        let (y_min, y_max) = self.y_range.unwrap_or_else(|| self.data_range());
        let font = |size: u32| (FONT_NAME, size).into_font();
        let mut chart = ChartBuilder::on(&plot_area)
            .caption(&self.title, font(22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(56)
            .build_cartesian_2d(x_min..x_max, y_min..y_max)?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_desc(&self.y_label)
            .label_style(font(14))
            .axis_desc_style(font(16))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        for curve in &self.curves {
            let color = PALETTE[curve.color % PALETTE.len()];
            if let Some((lower, upper)) = &curve.band {
                let outline: Vec<(f64, f64)> = lower
                    .iter()
                    .enumerate()
                    .map(|(x, &y)| (x_at(x), y.max(y_min)))
                    .chain(
                        upper
                            .iter()
                            .enumerate()
                            .rev()
                            .map(|(x, &y)| (x_at(x), y.min(y_max))),
                    )
                    .collect();
                chart.draw_series(std::iter::once(Polygon::new(
                    outline,
                    color.mix(0.18).filled(),
                )))?;
            }
            let points: Vec<(f64, f64)> = curve
                .values
                .iter()
                .enumerate()
                .map(|(x, &y)| (x_at(x), y))
                .collect();
            let style = color.mix(curve.opacity).stroke_width(curve.width);
            match curve.stroke {
                Stroke::Solid => chart.draw_series(LineSeries::new(points, style))?,
                Stroke::Dashed => chart.draw_series(DashedLineSeries::new(points, 10, 6, style))?,
                Stroke::Dotted => chart.draw_series(DashedLineSeries::new(points, 3, 5, style))?,
            };
        }
        // The legend, in its own column: a sample of each line's colour and dash, then its label.
        let mut y = 60;
        for curve in self.curves.iter().filter(|c| !c.label.is_empty()) {
            let color = PALETTE[curve.color % PALETTE.len()];
            let style = color.mix(curve.opacity).stroke_width(curve.width.max(2));
            let sample = [(12, y), (48, y)];
            match curve.stroke {
                Stroke::Solid => legend_area.draw(&PathElement::new(sample, style))?,
                Stroke::Dashed => {
                    legend_area.draw(&DashedPathElement::new(sample, 10, 6, style))?
                }
                Stroke::Dotted => legend_area.draw(&DashedPathElement::new(sample, 3, 5, style))?,
            }
            for (i, line) in wrap(&curve.label, 30).iter().enumerate() {
                let at = (56, y - 8 + 16 * i as i32);
                legend_area.draw(&Text::new(line.clone(), at, font(14)))?;
            }
            y += 16 * wrap(&curve.label, 30).len() as i32 + 12;
        }
        root.present()?;
        Ok(())
    }

    fn data_range(&self) -> (f64, f64) {
        let values = self.curves.iter().flat_map(|c| {
            let band = c.band.iter().flat_map(|(l, u)| l.iter().chain(u.iter()));
            c.values.iter().chain(band).copied()
        });
        let (lo, hi) = values
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
        if lo > hi {
            (-1.0, 1.0)
        } else {
            let pad = ((hi - lo) * 0.05).max(0.05);
            (lo - pad, hi + pad)
        }
    }
}

/// A drawing error's message: a failed write (a full disk) as the system words it, where
/// plotters would show its image error in debug form.
fn message(e: &(dyn std::error::Error + 'static)) -> String {
    type BackendError = <BitMapBackend<'static> as DrawingBackend>::ErrorType;
    match e.downcast_ref::<DrawingAreaErrorKind<BackendError>>() {
        Some(DrawingAreaErrorKind::BackendError(DrawingErrorKind::DrawingError(backend))) => {
            match backend {
                BackendError::IOError(io) => io.to_string(),
                BackendError::ImageError(image) => image.to_string(),
                other => other.to_string(),
            }
        }
        _ => e.to_string(),
    }
}

/// `text` in lines of at most about `width` characters, broken at spaces.
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for word in text.split(' ') {
        let line = lines.last_mut().expect("at least one line");
        if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > width {
            lines.push(word.to_string());
        } else {
            if !line.is_empty() {
                line.push(' ');
            }
            line.push_str(word);
        }
    }
    lines
}
