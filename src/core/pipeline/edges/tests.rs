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

/// Textbook Canny as the module documents it: per pixel, with explicit bounds and NaN checks,
/// the direction stored for every pixel, hysteresis by repeated sweeps until nothing changes.
fn naive_canny(img: &DeviationImage, pixel_size: f64, low: f64, high: f64) -> GrayImage {
    let (w, h) = (img.width() as i64, img.height() as i64);
    let scale = (1.0 / (8.0 * pixel_size)) as f32;
    let (low, high) = (low as f32, high as f32);
    let v = |x: i64, y: i64| img.get_pixel(x as u32, y as u32)[0];
    let inside = |x: i64, y: i64| x >= 1 && y >= 1 && x < w - 1 && y < h - 1;
    // (magnitude, (step x, step y) to the neighbours compared); zero magnitude and horizontal
    // where there is no gradient.
    let grad = |x: i64, y: i64| -> (f32, (i64, i64)) {
        if !inside(x, y) || (-1..=1).any(|dy| (-1..=1).any(|dx| !v(x + dx, y + dy).is_finite())) {
            return (0.0, (1, 0));
        }
        let gx = (v(x + 1, y - 1) + 2.0 * v(x + 1, y) + v(x + 1, y + 1))
            - (v(x - 1, y - 1) + 2.0 * v(x - 1, y) + v(x - 1, y + 1));
        let gy = (v(x - 1, y + 1) + 2.0 * v(x, y + 1) + v(x + 1, y + 1))
            - (v(x - 1, y - 1) + 2.0 * v(x, y - 1) + v(x + 1, y - 1));
        let (gx, gy) = (gx * scale, gy * scale);
        let (ax, ay) = (gx.abs(), gy.abs());
        let step = if ay <= 0.414_213_57 * ax {
            (1, 0)
        } else if ay >= 2.414_213_6 * ax {
            (0, 1)
        } else if (gx > 0.0) == (gy > 0.0) {
            (1, 1)
        } else {
            (-1, 1)
        };
        ((gx * gx + gy * gy).sqrt(), step)
    };
    let mut class = vec![0u8; (w * h) as usize];
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let (m, (sx, sy)) = grad(x, y);
            if m >= low && m > grad(x - sx, y - sy).0 && m >= grad(x + sx, y + sy).0 {
                class[(y * w + x) as usize] = if m >= high { 2 } else { 1 };
            }
        }
    }
    loop {
        let mut changed = false;
        for y in 0..h {
            for x in 0..w {
                let strong_near = (-1..=1).any(|dy: i64| {
                    (-1..=1).any(|dx: i64| {
                        let (nx, ny) = (x + dx, y + dy);
                        nx >= 0 && ny >= 0 && nx < w && ny < h && class[(ny * w + nx) as usize] == 2
                    })
                });
                if class[(y * w + x) as usize] == 1 && strong_near {
                    class[(y * w + x) as usize] = 2;
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    GrayImage::from_fn(w as u32, h as u32, |x, y| {
        image::Luma([if class[(y as i64 * w + x as i64) as usize] == 2 { 255 } else { 0 }])
    })
}

#[test]
fn matches_naive_canny() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let mut edge_pixels = 0;
    for (w, h, nan, low, high) in [
        (60, 50, 0.0, 0.3, 0.9),
        (41, 37, 0.05, 0.5, 1.5),
        (33, 3, 0.0, 0.2, 0.6),
        (3, 29, 0.1, 0.0, 0.5),
        (50, 40, 0.02, 0.0, 0.0),
    ] {
        // Filament-like steps every 6 rows, a slope across, noise, holes; sparse quantization
        // makes ties between neighbouring magnitudes (the plateau rule) happen too.
        let img = map(w, h, |x, y| {
            let v =
                if (y / 6) % 2 == 0 { 0.004 } else { -0.002 } + 1e-4 * x as f32 + rng.random_range(-0.001f32..0.001);
            if rng.random_bool(nan) {
                f32::NAN
            } else {
                (v * 2000.0).round() / 2000.0
            }
        });
        let (fast, slow) = (canny(&img, PX, low, high), naive_canny(&img, PX, low, high));
        assert_eq!(fast.as_raw(), slow.as_raw(), "{w}x{h} nan {nan} thresholds {low} {high}");
        edge_pixels += fast.pixels().filter(|p| p[0] != 0).count();
    }
    assert!(edge_pixels > 100, "the maps should have edges: {edge_pixels}");
}

/// Not a test of speed (no assertion): prints the times of Canny and the opening on a map of
/// filament-like steps with noise, for tuning. Runs several times (the machine is shared).
#[test]
#[ignore]
fn timing_canny_2000x1200() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let img = map(2000, 1200, |x, y| {
        let v = if (y / 60) % 2 == 0 { 0.004 } else { -0.002 } + 1e-6 * x as f32;
        v + rng.random_range(-0.0002f32..0.0002)
    });
    let ms: Vec<String> = (0..7)
        .map(|_| {
            let t = std::time::Instant::now();
            let e = open_horizontal(&canny(&img, PX, 0.05, 0.15), 3);
            std::hint::black_box(e);
            format!("{:.1}", t.elapsed().as_secs_f64() * 1e3)
        })
        .collect();
    eprintln!("canny + opening 2000x1200, ms: {}", ms.join(" "));
}
