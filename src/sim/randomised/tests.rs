//! The randomised generator: deterministic per seed, valid, and spanning its ranges.

use super::*;

const SEEDS: std::ops::RangeInclusive<u64> = 1..=400;

fn specs(p: Phenomenon) -> Vec<WallSpec> {
    SEEDS.map(|seed| WallSpec::randomised(p, seed)).collect()
}

/// Every value within `range`, and the extremes drawn come within 10 % of the range's ends.
fn spans(values: &[f64], range: [f64; 2], name: &str) {
    let (lo, hi) = (range[0], range[1]);
    let eps = 1e-12 + 1e-9 * (hi - lo).abs();
    for v in values {
        assert!(*v >= lo - eps && *v <= hi + eps, "{name}: {v} outside [{lo}, {hi}]");
    }
    let min = values.iter().copied().fold(f64::INFINITY, f64::min);
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let slack = 0.1 * (hi - lo);
    assert!(min - lo <= slack && hi - max <= slack, "{name}: drawn {min}..{max} does not span [{lo}, {hi}]");
}

fn spans_counts(values: &[usize], range: [usize; 2], name: &str) {
    assert!(values.iter().all(|v| (range[0]..=range[1]).contains(v)), "{name}: outside {range:?}");
    let (min, max) = (values.iter().min(), values.iter().max());
    assert_eq!((min, max), (Some(&range[0]), Some(&range[1])), "{name}: does not span {range:?}");
}

fn field(specs: &[WallSpec], f: impl Fn(&WallSpec) -> f64) -> Vec<f64> {
    specs.iter().map(f).collect()
}

#[test]
fn same_seed_same_wall_other_seed_other_wall_every_phenomenon_valid() {
    let mut names = std::collections::HashSet::new();
    for p in Phenomenon::ALL {
        assert_eq!(Phenomenon::from_name(p.name()), Some(p));
        assert!(names.insert(p.name()));
        for seed in 1..=40 {
            let a = WallSpec::randomised(p, seed);
            assert_eq!(a, WallSpec::randomised(p, seed), "{} seed {seed}", p.name());
            assert_ne!(a, WallSpec::randomised(p, seed + 1), "{} seed {seed}", p.name());
            assert_eq!(a.validate(), Ok(()), "{}", a.name);
            assert_eq!(a.hidden_layers, p.hides_layers(), "{}", a.name);
            assert!(a.layers as f64 * a.layer_height <= r::MAX_WALL_HEIGHT + 1e-9, "{}", a.name);
        }
    }
    // One seed, two phenomena: different walls (the phenomenon is part of the seed).
    assert_ne!(WallSpec::randomised(Phenomenon::Baseline, 7).length, WallSpec::randomised(Phenomenon::Sag, 7).length);
}

#[test]
fn base_draw_spans_its_ranges() {
    let all = specs(Phenomenon::Baseline);
    spans(&field(&all, |s| s.length), r::LENGTH, "length");
    spans(&field(&all, |s| s.thickness), r::THICKNESS, "thickness");
    spans(&field(&all, |s| s.layer_height), r::LAYER_HEIGHT, "layer_height");
    spans_counts(&all.iter().map(|s| s.layers).collect::<Vec<_>>(), r::LAYERS, "layers");
    spans(&field(&all, |s| s.planned_variation), r::PLANNED_VARIATION, "planned_variation");
    spans(&field(&all, |s| s.boundaries.thickness_noise), r::THICKNESS_NOISE, "thickness_noise");
    spans(&field(&all, |s| s.boundaries.sag_top / s.layer_height), r::SAG_LAYERS, "sag");
    spans(&field(&all, |s| s.boundaries.waviness), r::WAVINESS, "waviness");
    spans(&field(&all, |s| s.surface.bulge), r::BULGE, "bulge");
    spans(&field(&all, |s| s.surface.groove_depth), r::GROOVE_DEPTH, "groove_depth");
    spans(&field(&all, |s| s.surface.groove_half_width), r::GROOVE_HALF_WIDTH, "groove_half_width");
    spans(&field(&all, |s| s.surface.groove_roundness), r::GROOVE_ROUNDNESS, "groove_roundness");
    spans(&field(&all, |s| s.surface.groove_flat), r::GROOVE_FLAT, "groove_flat");
    spans(&field(&all, |s| s.surface.groove_cusp), r::GROOVE_CUSP, "groove_cusp");
    spans(&field(&all, |s| s.surface.texture_amplitude), r::TEXTURE_RMS, "texture_rms");
    spans(&field(&all, |s| s.surface.texture_correlation), r::TEXTURE_CORRELATION, "texture_correlation");
    spans(&field(&all, |s| s.surface.texture_aspect.ln()), r::TEXTURE_ASPECT.map(f64::ln), "texture_aspect");
    spans(&field(&all, |s| s.scanner.spacing), r::SPACING, "spacing");
    spans(&field(&all, |s| s.scanner.range_noise), r::RANGE_NOISE, "range_noise");
    spans(&field(&all, |s| s.scanner.distance), r::SCANNER_DISTANCE, "scanner distance");
    for s in &all {
        let contrast = s.surface.groove_depth + s.surface.bulge;
        assert!(contrast >= r::MIN_CONTRAST_OVER_TEXTURE * s.surface.texture_amplitude - 1e-12, "{}", s.name);
        assert_eq!(s.scanner.misregistration_angle, 0.0);
        assert!(s.faded_grooves.is_empty() && s.scans.is_empty() && !s.hidden_layers);
    }

    // Path reference: each of the three in about a third of the walls, standoffs spanning 0-150 mm.
    let share = |f: &dyn Fn(&PathReference) -> bool| all.iter().filter(|s| f(&s.path_reference)).count() as f64 / 400.0;
    for (name, f) in [
        ("top", &(|p: &PathReference| *p == PathReference::Top) as &dyn Fn(&PathReference) -> bool),
        ("centre", &|p: &PathReference| *p == PathReference::Centre),
        ("standoff", &|p: &PathReference| matches!(p, PathReference::Standoff(_))),
    ] {
        let s = share(f);
        assert!((0.25..0.42).contains(&s), "path reference {name} in {s} of the walls");
    }
    let standoffs: Vec<f64> = all
        .iter()
        .filter_map(|s| match s.path_reference {
            PathReference::Standoff(d) => Some(d),
            _ => None,
        })
        .collect();
    spans(&standoffs, r::PATH_STANDOFF, "standoff");

    assert!(all.iter().all(|s| s.bed_plate.is_none()));
    assert!(all.iter().all(|s| s.surface.groove_skew == 1.0), "skew only in its own row");
    assert!(all.iter().all(|s| s.scanner.beam_diameter == 0.0), "a laser spot only in its own row");
    assert!(all.iter().all(|s| s.scene.occluders.is_empty()), "occluders only in their own row");
    assert!(all.iter().all(|s| s.surface.layer_offset_blend == 1.0), "steps only in their own row");
}

#[test]
fn each_phenomenon_spans_its_own_range() {
    let flat = specs(Phenomenon::FlatGroove);
    spans(&field(&flat, |s| s.surface.groove_flat), r::WIDE_GROOVE_FLAT, "wide flat");
    spans(&field(&flat, |s| s.surface.groove_half_width), r::WIDE_GROOVE_HALF_WIDTH, "wide half width");

    let skewed = specs(Phenomenon::SkewedGroove);
    let wider: Vec<f64> = skewed.iter().map(|s| s.surface.groove_skew.max(1.0 / s.surface.groove_skew)).collect();
    spans(&wider, r::GROOVE_SKEW, "groove skew");
    let below_wider = skewed.iter().filter(|s| s.surface.groove_skew > 1.0).count();
    assert!((150..=250).contains(&below_wider), "either flank the wider: {below_wider} of 400 below");

    let spot = specs(Phenomenon::Footprint);
    spans(&field(&spot, |s| s.scanner.beam_diameter), r::BEAM_DIAMETER, "beam diameter");

    let occluded = specs(Phenomenon::Occluded);
    spans_counts(&occluded.iter().map(|s| s.scene.occluders.len()).collect::<Vec<_>>(), r::OCCLUDERS, "occluders");
    let (mut near, mut posts) = (Vec::new(), Vec::new());
    for s in &occluded {
        for o in &s.scene.occluders {
            // Between the scanner and the face, never touching either.
            assert!(o.max[1] < 0.0 && o.min[1] > -s.scanner.distance, "{}: {o:?}", s.name);
            if o.max[1] > -r::POST_NEAREST {
                near.push(-o.max[1]);
            } else {
                posts.push(-o.max[1] / s.scanner.distance);
            }
        }
    }
    spans(&near, r::NEAR_OCCLUDER_GAP, "gap of a near occluder");
    let share = near.len() as f64 / (near.len() + posts.len()) as f64;
    assert!((share - r::NEAR_OCCLUDER_SHARE).abs() < 0.06, "near occluders {share}");
    assert!(posts.iter().all(|&f| f <= r::POST_FARTHEST_SHARE + 1e-12), "a post beyond its share of the way");

    let stepped = specs(Phenomenon::SteppedLayers);
    spans(&field(&stepped, |s| s.surface.layer_offset_noise), r::STEP_OFFSET_NOISE, "step offset noise");
    spans(&field(&stepped, |s| s.surface.layer_offset_blend), r::STEP_BLEND, "step blend");

    let texture = specs(Phenomenon::Texture);
    spans(&field(&texture, |s| s.surface.texture_amplitude), r::STRONG_TEXTURE_RMS, "strong texture");
    assert!(texture.iter().all(|s| s.surface.groove_depth + s.surface.bulge
        >= r::MIN_CONTRAST_OVER_TEXTURE * s.surface.texture_amplitude - 1e-12));

    let low = specs(Phenomenon::LowContrast);
    spans(
        &field(&low, |s| s.surface.texture_amplitude),
        [r::TEXTURE_RMS[0], r::STRONG_TEXTURE_RMS[1]],
        "low-contrast texture",
    );
    spans(
        &field(&low, |s| (s.surface.groove_depth + s.surface.bulge) / s.surface.texture_amplitude),
        r::LOW_CONTRAST_OVER_TEXTURE,
        "low contrast",
    );
    spans(
        &field(&low, |s| s.surface.bulge / (s.surface.groove_depth + s.surface.bulge)),
        r::LOW_CONTRAST_BULGE_SHARE,
        "low-contrast bulge share",
    );

    let wander = specs(Phenomenon::Wander);
    spans(&field(&wander, |s| s.boundaries.waviness), r::STRONG_WAVINESS, "wander std");
    spans(&field(&wander, |s| s.boundaries.waviness_wavelength[0]), r::WANDER_SHORT_WAVELENGTH, "wander shortest");
    spans(&field(&wander, |s| s.boundaries.waviness_wavelength[1]), r::SHORT_WAVELENGTH, "wander longest");

    let heights = specs(Phenomenon::LayerHeights);
    spans(&field(&heights, |s| s.planned_variation), r::STRONG_PLANNED_VARIATION, "planned variation");
    spans(&field(&heights, |s| s.boundaries.thickness_noise), r::STRONG_THICKNESS_NOISE, "thickness noise");

    let fade = specs(Phenomenon::Fade);
    spans_counts(&fade.iter().map(|s| s.faded_grooves.len()).collect::<Vec<_>>(), r::FADES, "fades");
    let lengths: Vec<f64> = fade.iter().flat_map(|s| s.faded_grooves.iter().map(|f| f.end - f.start)).collect();
    spans(&lengths, r::FADE_LENGTH, "fade length");
    for s in &fade {
        let mut at: Vec<usize> = s.faded_grooves.iter().map(|f| f.interlayer).collect();
        at.sort_unstable();
        at.dedup();
        assert_eq!(at.len(), s.faded_grooves.len(), "{}: two fades on one interlayer", s.name);
        assert!(s.faded_grooves.iter().all(|f| f.start - f.ramp >= -1e-12 && f.end + f.ramp <= s.length + 1e-12));
    }

    let sag = specs(Phenomenon::Sag);
    spans(&field(&sag, |s| s.boundaries.sag_top / s.layer_height), r::STRONG_SAG_LAYERS, "strong sag");
    spans(&field(&sag, |s| s.surface.end_bulk), r::STRONG_END_BULK, "end bulk");

    let sparse = specs(Phenomenon::NoisySparse);
    spans(&field(&sparse, |s| s.scanner.spacing), r::SPARSE_SPACING, "sparse spacing");
    spans(&field(&sparse, |s| s.scanner.range_noise), r::STRONG_RANGE_NOISE, "strong range noise");

    let mis = specs(Phenomenon::Misregistration);
    spans(&field(&mis, |s| s.scanner.misregistration_angle * s.scanner.distance), r::MISREGISTRATION_SHIFT, "shift");
    spans(&field(&mis, |s| s.scanner.misregistration_offset), r::MISREGISTRATION_OFFSET, "offset");

    let progress = specs(Phenomenon::InProgress);
    spans_counts(&progress.iter().map(|s| s.scans.len()).collect::<Vec<_>>(), r::SCANS, "scans");
    for s in &progress {
        assert!(s.scans.windows(2).all(|w| w[0] < w[1]), "{}: {:?}", s.name, s.scans);
    }
    let finished = progress.iter().filter(|s| s.scans.last() == Some(&s.layers)).count();
    assert!((100..300).contains(&finished), "{finished} of 400 series end with the finished wall");

    let large = specs(Phenomenon::LargeWall);
    spans(&field(&large, |s| s.length), r::LARGE_LENGTH, "large length");

    let plates: Vec<BedPlate> = specs(Phenomenon::BedPlate).iter().filter_map(|s| s.bed_plate).collect();
    assert_eq!(plates.len(), 400);
    spans(&plates.iter().map(|p| p.thickness).collect::<Vec<_>>(), r::BED_PLATE_THICKNESS, "plate thickness");
    spans(&plates.iter().map(|p| p.margin).collect::<Vec<_>>(), r::BED_PLATE_MARGIN, "plate margin");

    let flat_wall = specs(Phenomenon::NoRelief);
    assert!(flat_wall.iter().all(|s| s.surface.groove_depth == 0.0 && s.surface.bulge == 0.0 && s.layers >= 8));
    let rms = [r::TEXTURE_RMS[0], r::STRONG_TEXTURE_RMS[1]];
    spans(&field(&flat_wall, |s| s.surface.texture_amplitude), rms, "no-relief texture");

    let under = specs(Phenomenon::Undersampled);
    let log = r::UNDERSAMPLED_SPACING_LAYERS.map(f64::ln);
    spans(&field(&under, |s| (s.scanner.spacing / s.layer_height).ln()), log, "undersampling");
}

#[test]
fn combined_walls_stack_several_stressors() {
    let walls = specs(Phenomenon::Combined);
    let stressed = |s: &WallSpec| {
        [
            s.surface.groove_flat > r::GROOVE_FLAT[1],
            s.surface.texture_amplitude > r::TEXTURE_RMS[1],
            s.planned_variation > r::PLANNED_VARIATION[1],
            !s.faded_grooves.is_empty(),
            s.boundaries.sag_top > r::SAG_LAYERS[1] * s.layer_height,
            s.scanner.spacing > r::SPACING[1] && s.scanner.spacing <= r::SPARSE_SPACING[1],
            s.scanner.misregistration_angle > 0.0,
            !s.scans.is_empty(),
            s.bed_plate.is_some(),
            s.surface.groove_skew != 1.0,
            s.scanner.beam_diameter > 0.0,
            !s.scene.occluders.is_empty(),
            s.surface.layer_offset_blend < 1.0,
            s.length > r::LENGTH[1],
        ]
    };
    let counts: Vec<usize> = walls.iter().map(|s| stressed(s).iter().filter(|&&b| b).count()).collect();
    // Most stressors leave a mark above (a few draws, e.g. a wide flat's low end, can land in
    // the base's range), so nearly every wall shows two or more, and some show many.
    assert!(counts.iter().filter(|&&c| c >= 2).count() * 10 >= walls.len() * 9, "{counts:?}");
    assert!(counts.iter().any(|&c| c >= 5), "{counts:?}");
    // Every stressor appears in some wall, and none in all of them.
    for i in 0..stressed(&walls[0]).len() {
        let with = walls.iter().filter(|s| stressed(s)[i]).count();
        assert!(with > 0 && with < walls.len(), "stressor {i} in {with} of {} walls", walls.len());
    }
}
