use super::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;

fn face(width: f64, height: f64) -> Face {
    Face::planar([0.0; 3], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0], width, height)
}

fn config(px: f64, max_fill: f64) -> RasterConfig {
    RasterConfig { pixel_size: px, max_fill_distance: max_fill, min_row_coverage: 0.3, pixel_spacing_fraction: 0.0 }
}

fn push(p: &mut FacePoints, u: f32, v: f32, d: f32) {
    p.u.push(u);
    p.v.push(v);
    p.d.push(d);
}

fn naive_median(mut ds: Vec<f32>) -> f32 {
    ds.sort_by(f32::total_cmp);
    let n = ds.len();
    if n % 2 == 1 {
        ds[n / 2]
    } else {
        0.5 * (ds[n / 2 - 1] + ds[n / 2])
    }
}

#[test]
fn image_size_matches_face_and_refuses_huge_maps() {
    let map =
        rasterize(&FacePoints::default(), &face(0.43, 1.685), &config(0.001, 0.0), f64::INFINITY).expect("raster");
    assert_eq!(map.image.dimensions(), (430, 1685));
    assert_eq!(map.measured.dimensions(), (430, 1685));
    assert_eq!(map.material_top, None);
    let err =
        rasterize(&FacePoints::default(), &face(10.0, 10.0), &config(1e-4, 0.0), f64::INFINITY).expect_err("too large");
    assert!(matches!(err, PipelineError::RasterTooLarge { width: 100000, height: 100000, .. }), "{err}");
    for px in [0.0, -0.001, f64::NAN] {
        assert!(
            rasterize(&FacePoints::default(), &face(1.0, 1.0), &config(px, 0.0), f64::INFINITY).is_err(),
            "px {px}"
        );
    }
}

#[test]
fn pixel_values_are_medians_like_a_naive_binning() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (w, h, px) = (37usize, 23usize, 0.002);
    let mut pts = FacePoints::default();
    for _ in 0..5000 {
        // Some points outside the face and some non-finite ones, which must be ignored.
        let u = rng.random_range(-0.005..(w as f32 * 0.002 + 0.005));
        let v = rng.random_range(-0.005..(h as f32 * 0.002 + 0.005));
        let d = if rng.random_bool(0.01) { f32::NAN } else { rng.random_range(-0.01..0.01) };
        push(&mut pts, u, v, d);
    }
    push(&mut pts, f32::NAN, 0.01, 0.0);
    let map = rasterize(&pts, &face(w as f64 * px, h as f64 * px), &config(px, 0.0), f64::INFINITY).expect("raster");

    let mut bins: HashMap<(usize, usize), Vec<f32>> = HashMap::new();
    for i in 0..pts.len() {
        let (u, v, d) = (pts.u[i] as f64, pts.v[i] as f64, pts.d[i]);
        if !(d.is_finite() && u >= 0.0 && v >= 0.0) {
            continue;
        }
        let (x, yb) = ((u / px).floor() as usize, (v / px).floor() as usize);
        if x < w && yb < h {
            bins.entry((x, h - 1 - yb)).or_default().push(d);
        }
    }
    for y in 0..h {
        for x in 0..w {
            let got = map.image.get_pixel(x as u32, y as u32)[0];
            match bins.get(&(x, y)) {
                Some(ds) => {
                    assert_eq!(got, naive_median(ds.clone()), "pixel ({x},{y})");
                    assert_eq!(map.measured.get_pixel(x as u32, y as u32)[0], 255);
                }
                None => {
                    assert!(got.is_nan(), "pixel ({x},{y}) = {got}");
                    assert_eq!(map.measured.get_pixel(x as u32, y as u32)[0], 0);
                }
            }
        }
    }
}

#[test]
fn median_rejects_an_outlier_and_averages_even_counts() {
    let mut pts = FacePoints::default();
    for d in [0.001, 0.002, 0.5] {
        push(&mut pts, 0.0005, 0.0005, d);
    }
    for d in [0.001, 0.003] {
        push(&mut pts, 0.0015, 0.0005, d);
    }
    let map = rasterize(&pts, &face(0.002, 0.001), &config(0.001, 0.0), f64::INFINITY).expect("raster");
    assert_eq!(map.image.get_pixel(0, 0)[0], 0.002);
    assert_eq!(map.image.get_pixel(1, 0)[0], 0.002);
}

#[test]
fn material_top_sampling_and_no_filling_above_it() {
    // 100 x 100 px face, printed up to v = 60 mm, sampled on a 0.5 mm grid (4 points per pixel).
    let px = 0.001;
    let mut pts = FacePoints::default();
    for i in 0..200 {
        for j in 0..120 {
            push(&mut pts, (i as f32 + 0.5) * 0.0005, (j as f32 + 0.5) * 0.0005, 0.001);
        }
    }
    // A few stray points up in the air: too few for a material row, and no filling around them.
    push(&mut pts, 0.0505, 0.0905, 0.0);
    push(&mut pts, 0.0525, 0.0905, 0.0);
    let map = rasterize(&pts, &face(0.1, 0.1), &config(px, 0.01), f64::INFINITY).expect("raster");
    let top = map.material_top.expect("material");
    assert!((top - 0.06).abs() < 1e-12, "top {top}");
    let s = &map.sampling;
    assert!((s.mean_spacing - 0.0005).abs() < 1e-6, "{s:?}");
    assert!(s.sufficient && s.measured_fraction == 1.0 && s.filled_pixels == 0 && s.unfilled_pixels == 0, "{s:?}");
    let air = (0..40u32).flat_map(|y| (0..100u32).map(move |x| (x, y)));
    let finite_air = air.filter(|&(x, y)| map.image.get_pixel(x, y)[0].is_finite()).count();
    assert_eq!(finite_air, 2, "only the two stray pixels are known above the material");
}

#[test]
fn what_stands_above_a_void_is_not_material() {
    // An unfinished wall up to v = 60 mm on a 200 mm face, and a bar across a third of the
    // width from 150 to 170 mm (a print head, a hose above the wall), in the C2M crop.
    let px = 0.001;
    let wall_and_bar = |bar: f32| {
        let mut pts = FacePoints::default();
        for i in 0..200 {
            for j in 0..120 {
                push(&mut pts, (i as f32 + 0.5) * 0.0005, (j as f32 + 0.5) * 0.0005, 0.001);
            }
        }
        for i in 0..70 {
            for j in 300..340 {
                push(&mut pts, (i as f32 + 0.5) * 0.0005, (j as f32 + 0.5) * 0.0005, bar);
            }
        }
        pts
    };
    // Two 30 mm layers planned: a void over 60 mm ends the wall.
    let map = rasterize(&wall_and_bar(0.02), &face(0.1, 0.2), &config(px, 0.01), 0.06).expect("raster");
    let top = map.material_top.expect("material");
    assert!((top - 0.06).abs() < 1e-12, "top {top}");
    let d = map.foreign.detached.as_ref().expect("the bar reported");
    assert!((d.v[0] - 0.15).abs() < 1e-9 && (d.v[1] - 0.17).abs() < 1e-9 && (d.gap - 0.09).abs() < 1e-9, "{d:?}");
    // The void alone set it apart.
    assert!(d.step.is_none(), "{d:?}");
    let bar = (30..50u32).flat_map(|y| (0..35u32).map(move |x| (x, y)));
    assert!(bar.clone().all(|(x, y)| map.measured.get_pixel(x, y)[0] == 0), "the bar left the map");
    assert!(
        map.column_top[..35].iter().all(|t| t.is_some_and(|t| (t - 0.06).abs() < 1e-9)),
        "{:?}",
        &map.column_top[..3]
    );
    assert!(map.column_highest[..35].iter().all(|c| c.iter().all(|&v| v < 0.061)));
    // Where the plan allows layers as tall as the void, the bar, 19 mm proud of the wall's
    // top rows, still stands apart from them by more than a printed surface steps.
    let map = rasterize(&wall_and_bar(0.02), &face(0.1, 0.2), &config(px, 0.01), 0.1).expect("raster");
    assert!((map.material_top.expect("material") - 0.06).abs() < 1e-12, "{:?}", map.material_top);
    let d = map.foreign.detached.as_ref().expect("the bar reported");
    assert!((d.gap - 0.09).abs() < 1e-9, "{d:?}");
    assert!(d.step.is_some_and(|s| (s - 0.019).abs() < 1e-6), "{d:?}");
    // What goes on above such a void at the wall's own level (3 mm prouder: the wall above a
    // shadow) is the wall, up to its top.
    let map = rasterize(&wall_and_bar(0.004), &face(0.1, 0.2), &config(px, 0.01), 0.1).expect("raster");
    assert!((map.material_top.expect("material") - 0.17).abs() < 1e-12);
    assert!(map.foreign.detached.is_none());
    // Nor is the wall above a gap over the floor in front of its foot (the floor 40 mm off
    // the face up to 5 mm, nothing up to 20 mm, the wall up to 60 mm): what lies below a void
    // may be other than the wall too, but the wall is where most of the scan is.
    let mut floor_and_wall = FacePoints::default();
    for i in 0..200 {
        for j in (0..10).chain(40..120) {
            let d = if j < 10 { 0.04 } else { 0.001 };
            push(&mut floor_and_wall, (i as f32 + 0.5) * 0.0005, (j as f32 + 0.5) * 0.0005, d);
        }
    }
    let map = rasterize(&floor_and_wall, &face(0.1, 0.2), &config(px, 0.01), 0.1).expect("raster");
    assert!((map.material_top.expect("material") - 0.06).abs() < 1e-12, "{:?}", map.material_top);
    assert!(map.foreign.detached.is_none(), "{:?}", map.foreign.detached);
    // Nor is the gap between a sparse scan's lines a void: lines 40 mm apart up to 170 mm.
    let mut lines = FacePoints::default();
    for i in 0..200 {
        for j in 0..5 {
            push(&mut lines, (i as f32 + 0.5) * 0.0005, 0.0095 + 0.04 * j as f32, 0.001);
        }
    }
    let map = rasterize(&lines, &face(0.1, 0.2), &config(px, 0.01), 0.03).expect("raster");
    assert!((map.material_top.expect("material") - 0.17).abs() < 1e-12, "{:?}", map.material_top);
    assert!(map.foreign.detached.is_none());
}

#[test]
fn edge_points_raise_the_material_top_but_not_the_map() {
    // Face points up to v = 60 mm; above, to 72 mm, only edge points (a top receding from the
    // face plane until the design's top face is nearer): the material reaches 72 mm.
    let px = 0.001;
    let mut pts = FacePoints::default();
    for i in 0..200 {
        for j in 0..120 {
            push(&mut pts, (i as f32 + 0.5) * 0.0005, (j as f32 + 0.5) * 0.0005, 0.001);
        }
        for j in 120..144 {
            pts.edge.push([(i as f32 + 0.5) * 0.0005, (j as f32 + 0.5) * 0.0005]);
        }
    }
    let map = rasterize(&pts, &face(0.1, 0.1), &config(px, 0.0), f64::INFINITY).expect("raster");
    let top = map.material_top.expect("material");
    assert!((top - 0.072).abs() < 1e-12, "top {top}");
    assert_eq!(map.column_top.len(), 100);
    assert!(map.column_top.iter().all(|t| t.is_some_and(|t| (t - 0.072).abs() < 1e-12)), "{:?}", map.column_top);
    // The highest sample of each column is the edge point itself, not its pixel's top edge.
    assert!(
        map.column_highest.iter().all(|h| h.first().is_some_and(|h| (h - 0.07175).abs() < 1e-6)),
        "{:?}",
        map.column_highest
    );
    // The map itself holds only deviations of the face: nothing known where only edge points fell.
    let edge_rows = (28..40u32).flat_map(|y| (0..100u32).map(move |x| (x, y)));
    assert!(edge_rows.clone().all(|(x, y)| map.image.get_pixel(x, y)[0].is_nan()));
    assert!(edge_rows.clone().all(|(x, y)| map.measured.get_pixel(x, y)[0] == 0));
    // Edge points above the face (printed higher than designed) take the top above it too,
    // while the map keeps the face's size.
    let mut higher = pts.clone();
    for i in 0..200 {
        for j in 144..216 {
            higher.edge.push([(i as f32 + 0.5) * 0.0005, (j as f32 + 0.5) * 0.0005]);
        }
    }
    let map = rasterize(&higher, &face(0.1, 0.1), &config(px, 0.0), f64::INFINITY).expect("raster");
    assert_eq!(map.image.dimensions(), (100, 100));
    let top = map.material_top.expect("material");
    assert!((top - 0.108).abs() < 1e-12, "top {top}");
    assert!(map.column_top.iter().all(|t| t.is_some_and(|t| (t - 0.108).abs() < 1e-12)));
    // Without them, the top is where the face points end.
    pts.edge.clear();
    let map = rasterize(&pts, &face(0.1, 0.1), &config(px, 0.0), f64::INFINITY).expect("raster");
    assert!((map.material_top.expect("material") - 0.06).abs() < 1e-12);
    assert!(map.column_top.iter().all(|t| t.is_some_and(|t| (t - 0.06).abs() < 1e-12)));
}

#[test]
fn sparse_scan_is_reported_insufficient() {
    let mut pts = FacePoints::default();
    for i in 0..50 {
        for j in 0..50 {
            push(&mut pts, (i as f32 + 0.5) * 0.002, (j as f32 + 0.5) * 0.002, 0.0);
        }
    }
    let map = rasterize(&pts, &face(0.1, 0.1), &config(0.001, 0.01), f64::INFINITY).expect("raster");
    let s = &map.sampling;
    assert!(!s.sufficient && (s.mean_spacing - 0.002).abs() < 1e-6, "{s:?}");
    assert!((s.measured_fraction - 0.25).abs() < 1e-9, "{s:?}");
    assert_eq!(s.filled_pixels, 7500);
    assert!(map.image.pixels().all(|p| p[0] == 0.0));
}

/// Every filled pixel takes a value of a measured pixel at the minimum distance (brute force);
/// holes farther than the limit stay NaN.
#[test]
fn hole_filling_matches_brute_force_nearest() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for case in 0..6 {
        let (w, h, px) = (rng.random_range(1..40usize), rng.random_range(1..40usize), 0.001);
        let density = [0.02, 0.1, 0.5, 0.9, 0.005, 1.0][case];
        let max_fill = rng.random_range(0.0..0.02);
        let mut pts = FacePoints::default();
        let mut known = Vec::new();
        for y in 0..h {
            for x in 0..w {
                if rng.random_bool(density) {
                    let d = (y * w + x) as f32 * 1e-4;
                    push(&mut pts, (x as f32 + 0.5) * 0.001, ((h - 1 - y) as f32 + 0.5) * 0.001, d);
                    known.push((x, y, d));
                }
            }
        }
        let mut cfg = config(px, max_fill);
        cfg.min_row_coverage = 0.0;
        let map = rasterize(&pts, &face(w as f64 * px, h as f64 * px), &cfg, f64::INFINITY).expect("raster");
        let Some(top) = map.material_top else {
            assert!(known.is_empty());
            continue;
        };
        let y0 = h - (top / px).round() as usize;
        let (mut filled, mut unfilled) = (0, 0);
        for y in y0..h {
            for x in 0..w {
                if map.measured.get_pixel(x as u32, y as u32)[0] != 0 {
                    continue;
                }
                let dist2 = |&(kx, ky, _): &(usize, usize, f32)| {
                    (kx as f64 - x as f64).powi(2) + (ky as f64 - y as f64).powi(2)
                };
                let best = known.iter().map(dist2).fold(f64::INFINITY, f64::min);
                let got = map.image.get_pixel(x as u32, y as u32)[0];
                if best <= (max_fill / px).powi(2) {
                    filled += 1;
                    assert!(known.iter().any(|k| dist2(k) == best && k.2 == got), "case {case} ({x},{y}) got {got}");
                } else {
                    unfilled += 1;
                    assert!(got.is_nan(), "case {case} ({x},{y}) got {got}, nearest {} px", best.sqrt());
                }
            }
        }
        assert_eq!((map.sampling.filled_pixels, map.sampling.unfilled_pixels), (filled, unfilled), "case {case}");
    }
}

/// Not a test of speed (no assertion): prints the time of a realistic map, for tuning.
#[test]
#[ignore]
fn timing_2000x1700_5m_points() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let n = 5_000_000;
    let mut pts =
        FacePoints { u: Vec::with_capacity(n), v: Vec::with_capacity(n), d: Vec::with_capacity(n), edge: Vec::new() };
    // Scan-line order, like a TLS: columns of points bottom to top.
    for i in 0..n {
        let u = (i / 2500) as f32 * 0.001 + rng.random_range(0.0..0.001);
        let v = (i % 2500) as f32 * 0.00068 + rng.random_range(0.0..0.0005);
        push(&mut pts, u, v, rng.random_range(-0.01..0.01));
    }
    let t = std::time::Instant::now();
    let map = rasterize(&pts, &face(2.0, 1.7), &config(0.001, 0.02), f64::INFINITY).expect("raster");
    eprintln!("rasterize: {:?} ({:?})", t.elapsed(), map.sampling);
}
