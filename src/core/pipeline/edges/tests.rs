use super::*;
use image::Luma;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const PX: f64 = 0.001;

fn map(w: u32, h: u32, mut f: impl FnMut(u32, u32) -> f32) -> DeviationImage {
    DeviationImage::from_fn(w, h, |x, y| Luma([f(x, y)]))
}

fn edge_rows(e: &GrayImage) -> Vec<u32> {
    (0..e.height()).filter(|&y| (0..e.width()).any(|x| e.get_pixel(x, y)[0] != 0)).collect()
}

fn edge_cols(e: &GrayImage) -> Vec<u32> {
    (0..e.width()).filter(|&x| (0..e.height()).any(|y| e.get_pixel(x, y)[0] != 0)).collect()
}

#[test]
fn horizontal_step_gives_one_line_at_the_step() {
    let img = map(50, 40, |_, y| if y < 20 { 0.0 } else { 0.01 });
    let e = canny(&img, PX, 0.05, 0.15);
    assert_eq!(edge_rows(&e), vec![19]);
    // The whole row except the outermost pixels (which have no full 3x3 neighbourhood).
    assert!((1..49).all(|x| e.get_pixel(x, 19)[0] == 255));
    assert!(e.pixels().all(|p| p[0] == 0 || p[0] == 255));
}

#[test]
fn groove_gives_two_lines_at_its_flanks() {
    // A smooth interlayer groove 3 mm deep centred on row 30: the steepest slope, hence the
    // edges, sits at the inflection points y = 30 +- sigma.
    let sigma = 4.0f32;
    let img = map(60, 60, |_, y| -0.003 * (-((y as f32 - 30.0) / sigma).powi(2) / 2.0).exp());
    let e = canny(&img, PX, 0.05, 0.15);
    assert_eq!(edge_rows(&e), vec![26, 34]);
}

#[test]
fn vertical_step_is_removed_by_the_opening_horizontal_kept() {
    let img = map(60, 60, |x, y| if x < 30 { 0.0 } else { 0.01 } + if y < 40 { 0.0 } else { 0.01 });
    let e = canny(&img, PX, 0.05, 0.15);
    assert!(edge_cols(&e).len() > 40, "canny sees both steps");
    let opened = open_horizontal(&e, 3);
    assert_eq!(edge_rows(&opened), vec![39]);
    let kept = (0..60).filter(|&x| opened.get_pixel(x, 39)[0] == 255).count();
    assert!(kept >= 50, "horizontal edge kept: {kept} px");
}

#[test]
fn noise_below_low_threshold_gives_nothing() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    // Per-pixel noise of at most 0.04 mm: the Sobel slope stays below 0.04 < low = 0.05.
    let img = map(80, 80, |_, _| rng.random_range(-0.00004f32..0.00004));
    let e = canny(&img, PX, 0.05, 0.15);
    assert!(e.pixels().all(|p| p[0] == 0));
    // The same map read with a 10x smaller pixel is 10x steeper and does give edges.
    assert!(canny(&img, PX / 10.0, 0.05, 0.15).pixels().any(|p| p[0] != 0));
}

#[test]
fn no_edges_at_the_border_of_unknown_data() {
    // Known material in the lower half, NaN (air) above, with a level that would be a strong
    // step if NaN were taken as a number.
    let img = map(40, 40, |_, y| if y < 20 { f32::NAN } else { 0.01 });
    assert!(canny(&img, PX, 0.05, 0.15).pixels().all(|p| p[0] == 0));
    let mut img = map(40, 40, |_, y| if y < 20 { 0.0 } else { 0.01 });
    img.put_pixel(10, 19, Luma([f32::NAN]));
    let e = canny(&img, PX, 0.05, 0.15);
    assert!((9..=11).all(|x| e.get_pixel(x, 19)[0] == 0 && e.get_pixel(x, 20)[0] == 0));
    assert!(e.get_pixel(5, 19)[0] == 255);
}

#[test]
fn hysteresis_keeps_weak_edges_only_when_connected_to_strong() {
    // A step whose height varies along x: strong (slope 0.25) for x < 20, weak (0.1) for
    // 20 <= x < 40, none for 40 <= x < 50 and weak again from 50 on, cut off from the strong part.
    let height = |x: u32| match x {
        0..20 => 0.0005,
        20..40 => 0.0002,
        40..50 => 0.0,
        _ => 0.0002,
    };
    let img = map(70, 30, |x, y| if y < 15 { 0.0 } else { height(x) });
    let e = canny(&img, PX, 0.05, 0.15);
    // Where the step height changes the edge jogs by a row (the gradient turns diagonal there).
    let has_edge = |x: u32| (13..=15).any(|y| e.get_pixel(x, y)[0] == 255);
    assert!((2..38).all(has_edge), "strong and connected weak kept");
    assert!((22..38).all(|x| e.get_pixel(x, 14)[0] == 255), "weak part on the step row");
    assert!((45..70).all(|x| (0..30).all(|y| e.get_pixel(x, y)[0] == 0)), "isolated weak dropped");
}

#[test]
fn degenerate_inputs_do_not_panic() {
    for (w, h) in [(0, 0), (1, 5), (2, 2), (5, 1)] {
        let img = map(w, h, |_, _| 0.0);
        assert_eq!(canny(&img, PX, 0.05, 0.15).dimensions(), (w, h));
        assert_eq!(open_horizontal(&GrayImage::new(w, h), 3).dimensions(), (w, h));
    }
    let img = map(10, 10, |x, _| x as f32);
    assert!(canny(&img, 0.0, 0.05, 0.15).pixels().all(|p| p[0] == 0));
    assert!(canny(&img, f64::NAN, 0.05, 0.15).pixels().all(|p| p[0] == 0));
}

/// Erosion then dilation with a 1 x len kernel anchored at len / 2, outside the image = 0.
fn naive_opening(e: &GrayImage, len: u32) -> GrayImage {
    let (w, h) = e.dimensions();
    let (len, anchor) = (len.max(1) as i64, (len.max(1) / 2) as i64);
    let get = |img: &GrayImage, x: i64, y: u32| x >= 0 && x < w as i64 && img.get_pixel(x as u32, y)[0] != 0;
    let eroded = GrayImage::from_fn(w, h, |x, y| {
        Luma([if (0..len).all(|k| get(e, x as i64 + k - anchor, y)) { 255 } else { 0 }])
    });
    GrayImage::from_fn(w, h, |x, y| {
        Luma([if (0..len).any(|k| get(&eroded, x as i64 - k + anchor, y)) { 255 } else { 0 }])
    })
}

proptest! {
    #[test]
    fn opening_matches_naive_erosion_then_dilation(
        w in 1u32..40, h in 1u32..6, len in 0u32..7, density in 0.0f64..1.0, seed: u64
    ) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let e = GrayImage::from_fn(w, h, |_, _| Luma([if rng.random_bool(density) { rng.random_range(1..=255) } else { 0 }]));
        prop_assert_eq!(open_horizontal(&e, len), naive_opening(&e, len));
    }
}
