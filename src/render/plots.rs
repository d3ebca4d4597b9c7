//! The report's plots, drawn with plotters on a bitmap (font: [`super::font`]): each layer's
//! measured top against its planned height along the wall, planned against measured layer
//! thickness, and the paper's Figure 6 (precision, recall, F1 per filament). Plain values in,
//! an image out.

use super::{font, RenderError};
use image::RgbImage;
use plotters::coord::Shift;
use plotters::prelude::*;

/// One layer as the height plot shows it.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerTrace {
    /// Planned layer number (1-based).
    pub layer: u32,
    pub planned_top: f64,
    /// The measured top (upper boundary) along the wall: [u, v] metres.
    pub measured_top: Vec<[f64; 2]>,
    pub planned_thickness: f64,
    /// NaN when the layer was not measured.
    pub measured_thickness: f64,
    /// The layer's verdict colour (its measured thickness dot).
    pub rgb: [u8; 3],
}

/// One matched filament of Figure 6.
#[derive(Clone, Debug, PartialEq)]
pub struct Scores {
    pub label: u32,
    pub precision: f64,
    pub recall: f64,
    pub f1: f64,
}

/// Distinct line colours for the layers of the height plot (cycled); verdict colours stay for
/// the thickness dots, where one colour per point is enough.
const LINE_PALETTE: [[u8; 3]; 10] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
    [188, 189, 34],
    [23, 190, 207],
];

const W: u32 = 900;
const H: u32 = 340;
const TEXT_PX: u32 = 14;

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
type PlotResult = Result<(), DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>>;

fn canvas(w: u32, h: u32, draw: impl FnOnce(&Area<'_>) -> PlotResult) -> Result<RgbImage, RenderError> {
    if !font::ensure() {
        return Err(RenderError("the embedded font did not load: plots need text".into()));
    }
    let mut buf = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        draw(&root).map_err(RenderError::plot)?;
        root.present().map_err(RenderError::plot)?;
    }
    RgbImage::from_raw(w, h, buf).ok_or_else(|| RenderError("plot buffer has the wrong size".into()))
}

fn font(px: u32) -> FontDesc<'static> {
    (font::FAMILY, px).into_font()
}

fn rgb(c: [u8; 3]) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// Extent of `values` padded by 10 % (at least `min_span`), for an axis.
fn padded(values: impl Iterator<Item = f64>, min_span: f64) -> std::ops::Range<f64> {
    let (lo, hi) =
        values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return -min_span / 2.0..min_span / 2.0;
    }
    let pad = ((hi - lo) * 0.1).max(min_span / 2.0);
    lo - pad..hi + pad
}

/// Left: each layer's measured top minus its planned height along the wall (mm; 0 = on plan).
/// Right: planned and measured thickness per layer (mm).
pub fn layer_heights(layers: &[LayerTrace], wall_width: f64) -> Result<RgbImage, RenderError> {
    canvas(W, H, |root| {
        let (left, right) = root.split_horizontally(W * 3 / 5);
        let errors = layers.iter().flat_map(|l| l.measured_top.iter().map(move |p| (p[1] - l.planned_top) * 1e3));
        let y = padded(errors.chain([0.0]), 2.0);
        let mut chart = ChartBuilder::on(&left)
            .caption("measured top - planned height, along the wall", font(TEXT_PX))
            .margin(8)
            .x_label_area_size(40)
            .y_label_area_size(52)
            .build_cartesian_2d(0.0..wall_width * 1e3, y)?;
        chart
            .configure_mesh()
            .x_desc("u [mm]")
            .y_desc("top error [mm]")
            .label_style(font(TEXT_PX - 2))
            .axis_desc_style(font(TEXT_PX - 1))
            .light_line_style(RGBColor(235, 235, 235))
            .max_light_lines(2)
            .draw()?;
        chart.draw_series(LineSeries::new([(0.0, 0.0), (wall_width * 1e3, 0.0)], BLACK.stroke_width(1)))?;
        for l in layers {
            let points = l.measured_top.iter().map(|p| (p[0] * 1e3, (p[1] - l.planned_top) * 1e3));
            let colour = rgb(LINE_PALETTE[(l.layer as usize).saturating_sub(1) % LINE_PALETTE.len()]);
            chart
                .draw_series(LineSeries::new(points, colour.stroke_width(2)))?
                .label(format!("L{}", l.layer))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], colour.stroke_width(2)));
        }
        if layers.len() <= 12 {
            chart
                .configure_series_labels()
                .label_font(font(TEXT_PX - 3))
                .background_style(WHITE.mix(0.8))
                .border_style(RGBColor(200, 200, 200))
                .position(SeriesLabelPosition::UpperRight)
                .draw()?;
        }
        thickness_chart(&right, layers)
    })
}

fn thickness_chart(area: &Area<'_>, layers: &[LayerTrace]) -> PlotResult {
    let n = layers.iter().map(|l| l.layer).max().unwrap_or(1);
    let values = layers.iter().flat_map(|l| [l.planned_thickness * 1e3, l.measured_thickness * 1e3]);
    let y = padded(values, 2.0);
    let mut chart = ChartBuilder::on(area)
        .caption("layer thickness: planned o, measured \u{25cf}", font(TEXT_PX))
        .margin(8)
        .x_label_area_size(40)
        .y_label_area_size(52)
        .build_cartesian_2d(0.5..f64::from(n) + 0.5, y)?;
    chart
        .configure_mesh()
        .x_desc("planned layer")
        .y_desc("thickness [mm]")
        .x_labels((n as usize).min(20))
        .x_label_formatter(&|v| format!("{v:.0}"))
        .label_style(font(TEXT_PX - 2))
        .axis_desc_style(font(TEXT_PX - 1))
        .light_line_style(RGBColor(235, 235, 235))
        .max_light_lines(2)
        .draw()?;
    chart.draw_series(
        layers.iter().map(|l| Circle::new((f64::from(l.layer), l.planned_thickness * 1e3), 5, BLACK.stroke_width(1))),
    )?;
    chart.draw_series(
        layers
            .iter()
            .filter(|l| l.measured_thickness.is_finite())
            .map(|l| Circle::new((f64::from(l.layer), l.measured_thickness * 1e3), 4, rgb(l.rgb).filled())),
    )?;
    Ok(())
}

/// The paper's Figure 6: precision, recall and F1 per matched filament, as grouped bars.
pub fn scores_chart(scores: &[Scores]) -> Result<RgbImage, RenderError> {
    const BARS: [(&str, [u8; 3]); 3] =
        [("precision", [66, 133, 244]), ("recall", [244, 160, 0]), ("F1", [15, 157, 88])];
    canvas(W, H, |root| {
        let n = scores.len().max(1) as f64;
        let mut chart = ChartBuilder::on(root)
            .caption("pixel precision, recall and F1 per labelled filament (Figure 6)", font(TEXT_PX))
            .margin(8)
            .x_label_area_size(40)
            .y_label_area_size(48)
            .build_cartesian_2d(0.0..n, 0.0..1.3)?;
        let labels: Vec<String> = scores.iter().map(|s| s.label.to_string()).collect();
        let label_of = |x: &f64| labels.get(x.floor() as usize).cloned().unwrap_or_default();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_desc("labelled filament")
            .y_desc("score")
            .y_max_light_lines(1)
            .y_label_formatter(&|y| if *y <= 1.0 + 1e-9 { format!("{y:.1}") } else { String::new() })
            .x_labels(scores.len().max(1) * 2 + 1)
            .x_label_formatter(&|x| if (x.fract() - 0.5).abs() < 0.01 { label_of(x) } else { String::new() })
            .label_style(font(TEXT_PX - 2))
            .axis_desc_style(font(TEXT_PX - 1))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        for (b, (name, colour)) in BARS.iter().enumerate() {
            let value = |s: &Scores| [s.precision, s.recall, s.f1][b];
            let x0 = |i: usize| i as f64 + 0.12 + 0.26 * b as f64;
            chart
                .draw_series(scores.iter().enumerate().map(|(i, s)| {
                    Rectangle::new([(x0(i), 0.0), (x0(i) + 0.24, value(s).clamp(0.0, 1.0))], rgb(*colour).filled())
                }))?
                .label(*name)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], rgb(*colour).filled()));
        }
        chart
            .configure_series_labels()
            .label_font(font(TEXT_PX - 2))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(200, 200, 200))
            .position(SeriesLabelPosition::UpperRight)
            .draw()?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn colours(img: &RgbImage) -> usize {
        let mut set: Vec<[u8; 3]> = img.pixels().map(|p| p.0).collect();
        set.sort_unstable();
        set.dedup();
        set.len()
    }

    #[test]
    fn height_plot_draws_each_layer_in_its_colour() {
        let layers: Vec<LayerTrace> = (1..=3)
            .map(|k| LayerTrace {
                layer: k,
                planned_top: 0.05 * f64::from(k),
                measured_top: vec![[0.0, 0.05 * f64::from(k) + 0.002], [0.4, 0.05 * f64::from(k) - 0.001]],
                planned_thickness: 0.05,
                measured_thickness: if k == 2 { f64::NAN } else { 0.049 },
                rgb: [[220, 20, 20], [20, 170, 60], [240, 160, 0]][k as usize - 1],
            })
            .collect();
        let img = layer_heights(&layers, 0.4).expect("plot");
        assert_eq!(img.dimensions(), (W, H));
        // Lines in the palette's first three colours; dots of layers 1 and 3 in their verdicts.
        for c in LINE_PALETTE[..3].iter().copied().chain([[220, 20, 20], [240, 160, 0]]) {
            assert!(img.pixels().filter(|p| p.0 == c).count() > 30, "colour {c:?} missing");
        }
        // Layer 2 was not measured: no dot in its verdict colour.
        assert_eq!(img.pixels().filter(|p| p.0 == [20, 170, 60]).count(), 0);
        assert!(colours(&img) > 20, "text is anti-aliased into many greys");
    }

    #[test]
    fn scores_chart_bars_have_their_heights() {
        let scores = vec![
            Scores { label: 1, precision: 1.0, recall: 0.5, f1: 0.667 },
            Scores { label: 2, precision: 0.2, recall: 0.9, f1: 0.327 },
        ];
        let img = scores_chart(&scores).expect("chart");
        let count = |c: [u8; 3]| img.pixels().filter(|p| p.0 == c).count();
        let (precision, recall) = (count([66, 133, 244]), count([244, 160, 0]));
        // Precision bars sum to 1.2, recall bars to 1.4 (same widths): recall paints more.
        assert!(recall > precision && precision > 500, "{precision} {recall}");
        // An empty evaluation still draws axes and says so by having no bars.
        let empty = scores_chart(&[]).expect("empty chart");
        let swatch = empty.pixels().filter(|p| p.0 == [66, 133, 244]).count();
        assert!(swatch > 0 && swatch <= 13 * 11, "legend swatch only, got {swatch} pixels");
    }
}
