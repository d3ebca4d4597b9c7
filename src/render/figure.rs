//! The deviation map as a figure a person can read without us: millimetre axes along and up
//! the wall, a diverging colour bar in millimetres centred on 0 with its range stated, the
//! layer numbers at the side, and the detected (and, where given, labelled) boundaries drawn
//! over the map in two colours. Text and axes are plotters' (font: [`super::font`]); the map
//! itself is the colour-mapped raster of [`super::render_deviation`], one pixel per map cell.

use super::{font, render_deviation, RenderError, UNKNOWN};
use crate::core::pipeline::DeviationMap;
use image::RgbImage;
use plotters::coord::Shift;
use plotters::prelude::*;

/// Colour of detected boundaries: black reads on white, red and blue alike.
pub const DETECTED: [u8; 3] = [0, 0, 0];
/// Colour of labelled (ground-truth) boundaries: magenta is in no part of the colour map.
pub const LABELLED: [u8; 3] = [230, 0, 230];

/// A layer number at the side of the map.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerMark {
    /// Height on the face (v, metres) of the layer's middle.
    pub v: f64,
    pub text: String,
    pub rgb: [u8; 3],
}

/// What the figure shows.
#[derive(Clone, Debug)]
pub struct Figure<'a> {
    pub map: &'a DeviationMap,
    pub title: &'a str,
    /// Half-width of the colour scale in metres: -range is full blue, +range full red.
    pub range: f64,
    /// Detected boundaries (interlayer lines, top of material), face coordinates [u, v] metres.
    pub detected: &'a [&'a [[f64; 2]]],
    /// Labelled boundaries, same coordinates; empty without labels.
    pub labelled: &'a [&'a [[f64; 2]]],
    pub layers: &'a [LayerMark],
}

// Margins in pixels around the map: room for the axis labels (left, bottom), the title (top)
// and the layer numbers plus colour bar (right). Sized for 14 px text.
const LEFT: u32 = 84;
const RIGHT: u32 = 170;
const TOP: u32 = 34;
const BOTTOM: u32 = 80;
const TEXT_PX: u32 = 14;
/// Of LEFT and BOTTOM: the axis label areas (tick labels and axis title).
const Y_LABELS: u32 = 74;
const X_LABELS: u32 = 52;
/// Room under the colour bar for its five caption lines.
const BAR_CAPTION: u32 = 90;

/// A colour range from the data: the 98th percentile of |deviation| (so a few wild pixels do
/// not wash the map out), rounded up to 1, 2 or 5 times a power of ten, at least 1 mm.
pub fn data_range(map: &DeviationMap) -> f64 {
    let mut abs: Vec<f32> = map.image.iter().filter(|v| v.is_finite()).map(|v| v.abs()).collect();
    if abs.is_empty() {
        return 1e-3;
    }
    let k = ((abs.len() - 1) as f64 * 0.98).round() as usize;
    let (_, p98, _) = abs.select_nth_unstable_by(k, f32::total_cmp);
    nice_ceil(f64::from(*p98).max(1e-3))
}

/// The smallest of 1, 2, 5 x 10^k at or above `x` (> 0).
pub fn nice_ceil(x: f64) -> f64 {
    let exp = x.log10().floor();
    let base = 10f64.powf(exp);
    [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * base).find(|v| *v >= x * (1.0 - 1e-12)).unwrap_or(10.0 * base)
}

fn rgb(c: [u8; 3]) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// The figure as an image, map pixels at their native size inside the margins.
pub fn deviation_figure(fig: &Figure<'_>) -> Result<RgbImage, RenderError> {
    let text = font::ensure();
    let map_img = render_deviation(fig.map, fig.range);
    let (mw, mh) = map_img.dimensions();
    let bar = bar_height(mh);
    let (w, h) = (mw + LEFT + RIGHT, (mh + TOP + BOTTOM).max(TOP + bar + BAR_CAPTION));
    let mut buf = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        draw(&root, fig, map_img, bar, text).map_err(RenderError::plot)?;
        root.present().map_err(RenderError::plot)?;
    }
    RgbImage::from_raw(w, h, buf).ok_or_else(|| RenderError("figure buffer has the wrong size".into()))
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
type PlotResult = Result<(), DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>>;

/// The colour bar: as tall as the map leaves room for under it and its caption, 60..400 px.
fn bar_height(map_rows: u32) -> u32 {
    map_rows.saturating_sub(BAR_CAPTION).clamp(60, 400)
}

fn draw(root: &Area<'_>, fig: &Figure<'_>, map_img: RgbImage, bar: u32, text: bool) -> PlotResult {
    let (mw, mh) = map_img.dimensions();
    let mm = fig.map.pixel_size * 1e3;
    let (width_mm, height_mm) = (f64::from(mw) * mm, f64::from(mh) * mm);
    let style = |px: u32| (font::FAMILY, px).into_font();
    if text {
        root.draw(&Text::new(fig.title.to_string(), (LEFT as i32, 8), style(TEXT_PX + 2).style(FontStyle::Bold)))?;
    }
    // Label areas plus margins add up to LEFT and BOTTOM, so the plotting area is the map's
    // pixels exactly; the margins keep the axis titles off the image edge and the legend below.
    let mut chart = ChartBuilder::on(root)
        .margin_top(TOP)
        .margin_right(RIGHT)
        .margin_left(LEFT - Y_LABELS)
        .margin_bottom(BOTTOM - X_LABELS)
        .x_label_area_size(X_LABELS)
        .y_label_area_size(Y_LABELS)
        .build_cartesian_2d(0.0..width_mm, 0.0..height_mm)?;
    if text {
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("along the wall, u [mm]")
            .y_desc("height above bed, v [mm]")
            .label_style(style(TEXT_PX - 2))
            .axis_desc_style(style(TEXT_PX))
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .draw()?;
    }
    let element = BitMapElement::with_owned_buffer((0.0, height_mm), (mw, mh), map_img.into_raw());
    if let Some(element) = element {
        chart.draw_series(std::iter::once(element))?;
    }
    let to_mm = |p: &[[f64; 2]]| p.iter().map(|q| (q[0] * 1e3, q[1] * 1e3)).collect::<Vec<_>>();
    for (lines, colour) in [(fig.labelled, LABELLED), (fig.detected, DETECTED)] {
        for line in lines {
            chart.draw_series(LineSeries::new(to_mm(line), rgb(colour).stroke_width(2)))?;
        }
    }
    let plot_right = (LEFT + mw) as i32;
    let to_y = |v: f64| TOP as i32 + ((height_mm - v * 1e3) / mm).round() as i32;
    if text {
        for mark in fig.layers {
            let pos = (plot_right + 6, to_y(mark.v) - (TEXT_PX as i32) / 2);
            root.draw(&Text::new(mark.text.clone(), pos, style(TEXT_PX).style(FontStyle::Bold).color(&rgb(mark.rgb))))?;
        }
        legend(root, fig, (LEFT as i32, (TOP + mh + X_LABELS) as i32 + 8))?;
    }
    colour_bar(root, fig.range, (plot_right + 62, TOP as i32), bar, text)
}

/// The boundary colours' meaning, under the x axis title.
fn legend(root: &Area<'_>, fig: &Figure<'_>, at: (i32, i32)) -> PlotResult {
    let style = (font::FAMILY, TEXT_PX - 2).into_font();
    let mut x = at.0;
    let mut entries = vec![(DETECTED, "detected boundaries")];
    if !fig.labelled.is_empty() {
        entries.push((LABELLED, "labelled boundaries"));
    }
    entries.push((UNKNOWN, "no data"));
    for (colour, label) in entries {
        root.draw(&Rectangle::new([(x, at.1 + 3), (x + 18, at.1 + 9)], rgb(colour).filled()))?;
        root.draw(&Text::new(label, (x + 24, at.1), style.clone()))?;
        x += 24 + 8 * label.len() as i32 + 16;
    }
    Ok(())
}

/// A vertical bar from -range (bottom, blue) to +range (top, red), ticks in millimetres.
fn colour_bar(root: &Area<'_>, range: f64, at: (i32, i32), height: u32, text: bool) -> PlotResult {
    let (bar_w, h) = (16i32, height as i32);
    let steps = h.max(2);
    let lut = crate::core::pipeline::DeviationImage::from_fn(1, steps as u32, |_, y| {
        image::Luma([(range * (1.0 - 2.0 * f64::from(y) / f64::from(steps - 1))) as f32])
    });
    let pixel = DeviationMap {
        image: lut,
        measured: image::GrayImage::new(1, steps as u32),
        pixel_size: 1.0,
        sampling: crate::core::pipeline::Sampling {
            mean_spacing: 0.0,
            pixel_size: 1.0,
            measured_fraction: 0.0,
            filled_pixels: 0,
            unfilled_pixels: 0,
            sufficient: true,
        },
        material_top: None,
        column_top: Vec::new(),
        column_highest: Vec::new(),
        foreign: Default::default(),
    };
    let colours = render_deviation(&pixel, range);
    for y in 0..steps {
        let c = colours.get_pixel(0, y as u32).0;
        root.draw(&Rectangle::new([(at.0, at.1 + y), (at.0 + bar_w, at.1 + y + 1)], rgb(c).filled()))?;
    }
    root.draw(&Rectangle::new([(at.0, at.1), (at.0 + bar_w, at.1 + h)], BLACK.stroke_width(1)))?;
    if !text {
        return Ok(());
    }
    let style = (font::FAMILY, TEXT_PX - 2).into_font();
    let r_mm = range * 1e3;
    for k in -2i32..=2 {
        let value = r_mm * f64::from(k) / 2.0;
        let y = at.1 + ((1.0 - (f64::from(k) + 2.0) / 4.0) * f64::from(h - 1)).round() as i32;
        root.draw(&PathElement::new(vec![(at.0 + bar_w, y), (at.0 + bar_w + 4, y)], BLACK))?;
        let label = if k == 0 { "0".to_string() } else { format!("{value:+.1}") };
        root.draw(&Text::new(label, (at.0 + bar_w + 7, y - 6), style.clone()))?;
    }
    let caption = (font::FAMILY, TEXT_PX - 2).into_font();
    let lines = [
        "deviation [mm]".to_string(),
        format!("range \u{b1}{r_mm:.1} mm"),
        "beyond: saturated".to_string(),
        "+ proud of design".to_string(),
        "- behind design".to_string(),
    ];
    for (i, line) in lines.iter().enumerate() {
        root.draw(&Text::new(line.clone(), (at.0 - 14, at.1 + h + 8 + 15 * i as i32), caption.clone()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::pipeline::{DeviationImage, Sampling};
    use image::{GrayImage, Luma};

    fn map(w: u32, h: u32, f: impl Fn(u32, u32) -> f32) -> DeviationMap {
        let sampling = Sampling {
            mean_spacing: 0.001,
            pixel_size: 0.001,
            measured_fraction: 1.0,
            filled_pixels: 0,
            unfilled_pixels: 0,
            sufficient: true,
        };
        DeviationMap {
            image: DeviationImage::from_fn(w, h, |x, y| Luma([f(x, y)])),
            measured: GrayImage::new(w, h),
            pixel_size: 0.001,
            sampling,
            material_top: Some(h as f64 * 0.001),
            column_top: vec![Some(h as f64 * 0.001); w as usize],
            column_highest: vec![vec![h as f64 * 0.001]; w as usize],
            foreign: Default::default(),
        }
    }

    #[test]
    fn nice_ceilings() {
        assert_eq!(nice_ceil(0.0031), 0.005);
        assert_eq!(nice_ceil(0.005), 0.005);
        assert_eq!(nice_ceil(0.011), 0.02);
        assert!((nice_ceil(0.0009) - 0.001).abs() < 1e-15);
        let m = map(100, 10, |x, _| if x == 0 { 1.0 } else { 0.004 });
        // One wild pixel in a hundred does not set the range.
        assert_eq!(data_range(&m), 0.005);
    }

    #[test]
    fn figure_keeps_the_map_pixels_and_draws_text_and_lines() {
        let m = map(200, 120, |x, _| (x as f32 - 100.0) * 1e-4);
        let detected: Vec<[f64; 2]> = vec![[0.0, 0.06], [0.2, 0.06]];
        let labelled: Vec<[f64; 2]> = vec![[0.0, 0.03], [0.2, 0.03]];
        let layers = [LayerMark { v: 0.03, text: "L1".into(), rgb: [20, 170, 60] }];
        let fig = Figure {
            map: &m,
            title: "test",
            range: 0.01,
            detected: &[&detected],
            labelled: &[&labelled],
            layers: &layers,
        };
        let img = deviation_figure(&fig).expect("figure");
        assert_eq!(img.dimensions(), (200 + LEFT + RIGHT, 120 + TOP + BOTTOM));
        // A map pixel away from the lines keeps its colour-map value (x = 150: +5 mm of 10).
        let expected = render_deviation(&m, 0.01).get_pixel(150, 10).0;
        assert_eq!(img.get_pixel(LEFT + 150, TOP + 10).0, expected);
        // The detected line (v = 60 mm -> row 60) is black, the labelled one (row 90) magenta.
        let column = LEFT + 50;
        let rows = |c: [u8; 3]| (TOP..TOP + 120).filter(|&y| img.get_pixel(column, y).0 == c).count();
        assert!(rows(DETECTED) >= 1, "no detected line");
        assert!(rows(LABELLED) >= 1, "no labelled line");
        // Text was rendered: the left margin (axis labels) has dark anti-aliased pixels.
        let dark = (0..LEFT).flat_map(|x| (TOP..TOP + 120).map(move |y| (x, y)));
        assert!(dark.filter(|&(x, y)| img.get_pixel(x, y).0[0] < 128).count() > 20);
        // The colour bar spans blue to red.
        let bar_x = LEFT + 200 + 62 + 8;
        assert_eq!(img.get_pixel(bar_x, TOP + 1).0[0], 255);
        let bottom = img.get_pixel(bar_x, TOP + bar_height(120) - 2).0;
        assert!(bottom[2] == 255 && bottom[0] < 20, "{bottom:?}");
    }
}
