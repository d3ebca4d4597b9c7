//! Tests of point-cloud decoding against a deliberately naive reference decoder.

use super::*;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A cloud as a producer would hand it over: layout and bytes (the fields of TestCloud).
#[derive(Clone, Debug, Default)]
struct TestCloud {
    height: u32,
    width: u32,
    fields: Vec<CloudField>,
    is_bigendian: bool,
    point_step: u32,
    row_step: u32,
    data: Vec<u8>,
}

fn decode_xyz(c: &TestCloud) -> Result<DecodedCloud, CloudError> {
    let layout = CloudLayout {
        fields: c.fields.clone(),
        height: c.height,
        width: c.width,
        is_bigendian: c.is_bigendian,
        point_step: c.point_step,
        row_step: c.row_step,
    };
    super::decode_xyz(&c.data, &layout)
}

/// One field as a test wants it laid out.
#[derive(Clone, Copy, Debug)]
struct Spec {
    name: &'static str,
    offset: u32,
    datatype: u8,
}

/// Writes `value` as `datatype` (integers truncated toward zero, saturating).
fn put(buf: &mut [u8], datatype: u8, value: f64, big: bool) {
    macro_rules! w {
        ($v:expr) => {{
            let v = $v;
            let b = if big { v.to_be_bytes().to_vec() } else { v.to_le_bytes().to_vec() };
            buf[..b.len()].copy_from_slice(&b);
        }};
    }
    match datatype {
        1 => w!(value as i8),
        2 => w!(value as u8),
        3 => w!(value as i16),
        4 => w!(value as u16),
        5 => w!(value as i32),
        6 => w!(value as u32),
        7 => w!(value as f32),
        8 => w!(value),
        _ => unreachable!(),
    }
}

/// Builds a cloud; `points` in row-major order, padding bytes filled with 0xAB so that a
/// decoder reading padding would see garbage.
fn build(points: &[[f64; 3]], specs: &[Spec], point_step: u32, width: u32, row_pad: u32, big: bool) -> TestCloud {
    let height = (points.len() as u32).checked_div(width).unwrap_or(0);
    let row_step = width * point_step + row_pad;
    let mut data = vec![0xABu8; (row_step * height) as usize];
    for (i, p) in points.iter().enumerate() {
        let (r, c) = (i / width as usize, i % width as usize);
        let base = r * row_step as usize + c * point_step as usize;
        for s in specs {
            let value = match s.name {
                "x" => p[0],
                "y" => p[1],
                "z" => p[2],
                _ => 7.0,
            };
            put(&mut data[base + s.offset as usize..], s.datatype, value, big);
        }
    }
    TestCloud {
        height,
        width,
        fields: specs.iter().map(|s| CloudField::new(s.name, s.offset, s.datatype, 1)).collect(),
        is_bigendian: big,
        point_step,
        row_step,
        data,
    }
}

/// The reference: every point addressed from scratch, every number read through f64.
fn naive_decode(cloud: &TestCloud) -> DecodedCloud {
    let field = |n: &str| cloud.fields.iter().find(|f| f.name == n).cloned().expect("field");
    let fs = [field("x"), field("y"), field("z")];
    let mut out = DecodedCloud::default();
    for r in 0..cloud.height as usize {
        for c in 0..cloud.width as usize {
            let base = r * cloud.row_step as usize + c * cloud.point_step as usize;
            let mut p = [0f32; 3];
            for (k, f) in fs.iter().enumerate() {
                let at = base + f.offset as usize;
                let size = CloudField::datatype_size(f.datatype).expect("size") as usize;
                let mut raw = cloud.data[at..at + size].to_vec();
                if cloud.is_bigendian {
                    raw.reverse();
                }
                let v: f64 = match f.datatype {
                    1 => raw[0] as i8 as f64,
                    2 => raw[0] as f64,
                    3 => i16::from_le_bytes([raw[0], raw[1]]) as f64,
                    4 => u16::from_le_bytes([raw[0], raw[1]]) as f64,
                    5 => i32::from_le_bytes(raw[..4].try_into().expect("4")) as f64,
                    6 => u32::from_le_bytes(raw[..4].try_into().expect("4")) as f64,
                    7 => f32::from_le_bytes(raw[..4].try_into().expect("4")) as f64,
                    _ => f64::from_le_bytes(raw[..8].try_into().expect("8")),
                };
                p[k] = v as f32;
            }
            if p == [0.0; 3] {
                out.no_return += 1;
            } else if p.iter().all(|v| v.is_finite()) {
                out.points.push(p);
            } else {
                out.non_finite += 1;
            }
        }
    }
    out
}

fn xyz_f32(offsets: [u32; 3]) -> Vec<Spec> {
    ["x", "y", "z"].iter().zip(offsets).map(|(n, o)| Spec { name: n, offset: o, datatype: 7 }).collect()
}

fn sample_points(n: usize, seed: u64) -> Vec<[f64; 3]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| [rng.random_range(-50.0..50.0), rng.random_range(-50.0..50.0), rng.random_range(-5.0..5.0)])
        .collect()
}

fn as_f32(points: &[[f64; 3]]) -> Vec<[f32; 3]> {
    points.iter().map(|p| p.map(|v| v as f32)).collect()
}

#[test]
fn common_layout_decodes() {
    let pts = sample_points(10, 1);
    let cloud = build(&pts, &xyz_f32([0, 4, 8]), 12, 10, 0, false);
    let d = decode_xyz(&cloud).expect("decode");
    assert_eq!(d, DecodedCloud { points: as_f32(&pts), non_finite: 0, no_return: 0 });
}

#[test]
fn other_field_order_and_padding_within_points() {
    let pts = sample_points(7, 2);
    let mut specs = xyz_f32([20, 12, 4]);
    specs.push(Spec { name: "intensity", offset: 0, datatype: 7 });
    specs.push(Spec { name: "ring", offset: 24, datatype: 4 });
    let cloud = build(&pts, &specs, 32, 7, 0, false);
    assert_eq!(decode_xyz(&cloud).expect("decode").points, as_f32(&pts));
}

#[test]
fn big_endian_float32_and_float64() {
    let pts = sample_points(5, 3);
    for datatype in [CloudField::FLOAT32, CloudField::FLOAT64] {
        let specs: Vec<Spec> =
            ["x", "y", "z"].iter().zip([0, 8, 16]).map(|(n, o)| Spec { name: n, offset: o, datatype }).collect();
        for big in [false, true] {
            let cloud = build(&pts, &specs, 24, 5, 0, big);
            let d = decode_xyz(&cloud).expect("decode");
            assert_eq!(d.points, as_f32(&pts), "datatype {datatype} big {big}");
        }
    }
}

#[test]
fn every_integer_datatype() {
    let pts = vec![[1.0, 2.0, 3.0], [-4.0, 100.0, 120.0]];
    for datatype in 1..=6u8 {
        let specs: Vec<Spec> =
            ["x", "y", "z"].iter().zip([0, 4, 8]).map(|(n, o)| Spec { name: n, offset: o, datatype }).collect();
        for big in [false, true] {
            let cloud = build(&pts, &specs, 12, 2, 0, big);
            let d = decode_xyz(&cloud).expect("decode");
            assert_eq!(d, naive_decode(&cloud), "datatype {datatype}");
            let unsigned = datatype % 2 == 0;
            let x1 = if unsigned { (-4.0f64 as u8) as f32 } else { -4.0 };
            if datatype <= 2 {
                assert_eq!(d.points[1][0], x1);
            }
            assert_eq!(d.points[0], [1.0, 2.0, 3.0]);
        }
    }
}

#[test]
fn organized_cloud_with_row_padding() {
    let pts = sample_points(4 * 3, 4);
    let cloud = build(&pts, &xyz_f32([0, 4, 8]), 16, 4, 7, false);
    assert_eq!(cloud.height, 3);
    let d = decode_xyz(&cloud).expect("decode");
    assert_eq!(d.points, as_f32(&pts));
    let mut mixed = xyz_f32([0, 4, 8]);
    mixed[2].datatype = CloudField::FLOAT64;
    let cloud = build(&pts, &mixed, 20, 4, 3, true);
    assert_eq!(decode_xyz(&cloud).expect("decode").points, as_f32(&pts));
}

#[test]
fn non_finite_points_are_dropped_and_counted() {
    let mut pts = sample_points(6, 5);
    pts[1][0] = f64::NAN;
    pts[3][2] = f64::INFINITY;
    pts[5][1] = 1e300; // finite in f64, infinite as f32
    let mut specs = xyz_f32([0, 4, 8]);
    let cloud = build(&pts, &specs, 12, 3, 0, false);
    let d = decode_xyz(&cloud).expect("decode");
    assert_eq!(d.non_finite, 3);
    assert_eq!(d.points, as_f32(&[pts[0], pts[2], pts[4]]));
    specs[1].datatype = CloudField::FLOAT64;
    specs[2].offset = 12;
    let cloud = build(&pts, &specs, 16, 6, 0, false);
    let d = decode_xyz(&cloud).expect("decode");
    assert_eq!((d.points.len(), d.non_finite), (3, 3));
}

#[test]
fn many_blocks_match_reference() {
    let mut pts = sample_points(3 * BLOCK_POINTS + 123, 6);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..5000 {
        let i = rng.random_range(0..pts.len());
        pts[i][rng.random_range(0..3)] = f64::NAN;
    }
    let cloud = build(&pts, &xyz_f32([0, 4, 8]), 16, pts.len() as u32, 0, false);
    assert_eq!(decode_xyz(&cloud).expect("decode"), naive_decode(&cloud));
    // Organized, rows longer than a block, with row padding.
    let n = 2 * (BLOCK_POINTS + 10);
    let cloud = build(&pts[..n], &xyz_f32([8, 4, 0]), 12, (BLOCK_POINTS + 10) as u32, 4, false);
    assert_eq!(decode_xyz(&cloud).expect("decode"), naive_decode(&cloud));
}

#[test]
fn empty_cloud_decodes_to_nothing() {
    let cloud = build(&[], &xyz_f32([0, 4, 8]), 12, 0, 0, false);
    assert_eq!(decode_xyz(&cloud).expect("decode"), DecodedCloud::default());
}

#[test]
fn every_error_variant() {
    let pts = sample_points(4, 8);
    let good = build(&pts, &xyz_f32([0, 4, 8]), 12, 2, 0, false);
    assert!(decode_xyz(&good).is_ok());

    let mut c = good.clone();
    c.fields.retain(|f| f.name != "y");
    let err = decode_xyz(&c).expect_err("missing y");
    assert_eq!(err, CloudError::MissingField("y", "[x, z]".into()));

    let mut c = good.clone();
    c.fields[2].datatype = 9;
    assert_eq!(decode_xyz(&c), Err(CloudError::BadDatatype { name: "z".into(), datatype: 9 }));

    let mut c = good.clone();
    c.fields[2].offset = 9;
    assert_eq!(
        decode_xyz(&c),
        Err(CloudError::FieldOutOfPoint { name: "z".into(), offset: 9, size: 4, point_step: 12 })
    );

    let mut c = good.clone();
    c.fields[0].offset = u32::MAX;
    assert!(matches!(decode_xyz(&c), Err(CloudError::FieldOutOfPoint { .. })));

    let mut c = good.clone();
    c.row_step = 23;
    assert_eq!(decode_xyz(&c), Err(CloudError::RowStepTooSmall { row_step: 23, width: 2, point_step: 12 }));

    let mut c = good.clone();
    c.data.pop();
    assert_eq!(decode_xyz(&c), Err(CloudError::DataLength { actual: 47, expected: 48, height: 2, row_step: 24 }));

    let mut c = good.clone();
    c.height = u32::MAX;
    c.width = u32::MAX;
    c.row_step = u32::MAX;
    c.point_step = 1;
    c.fields.iter_mut().for_each(|f| {
        f.offset = 0;
        f.datatype = CloudField::UINT8;
    });
    assert!(matches!(decode_xyz(&c), Err(CloudError::DataLength { .. })));

    let mut c = good.clone();
    c.point_step = 0;
    assert_eq!(decode_xyz(&c), Err(CloudError::ZeroPointStep));
}

fn layout_strategy() -> impl Strategy<Value = (Vec<Spec>, u32, bool)> {
    // Three distinct 8-byte slots out of five, each FLOAT32 or FLOAT64, plus byte order.
    (
        Just([0u32, 8, 16, 24, 32]).prop_shuffle(),
        proptest::collection::vec(prop_oneof![Just(7u8), Just(8u8)], 3),
        any::<bool>(),
    )
        .prop_map(|(slots, types, big)| {
            let specs = ["x", "y", "z"]
                .iter()
                .zip(slots)
                .zip(types)
                .map(|((n, o), t)| Spec { name: n, offset: o, datatype: t })
                .collect();
            (specs, 40, big)
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn fast_and_general_paths_match_reference_implementation(
        (specs, step, big) in layout_strategy(),
        width in 1u32..40,
        height in 1u32..5,
        row_pad in 0u32..9,
        nan_every in 2usize..20,
        seed in any::<u64>(),
    ) {
        let mut pts = sample_points((width * height) as usize, seed);
        for p in pts.iter_mut().step_by(nan_every) {
            p[(seed % 3) as usize] = f64::NAN;
        }
        let cloud = build(&pts, &specs, step, width, row_pad, big);
        prop_assert_eq!(decode_xyz(&cloud).expect("decode"), naive_decode(&cloud));
        // The common FLOAT32 little-endian layout through the fast path.
        let fast = build(&pts, &xyz_f32([specs[0].offset, specs[1].offset, specs[2].offset]), step, width, row_pad, false);
        prop_assert_eq!(decode_xyz(&fast).expect("decode"), naive_decode(&fast));
    }
}

proptest! {
    #[test]
    fn arbitrary_headers_never_panic(
        width in 0u32..6,
        height in 0u32..4,
        point_step in 0u32..20,
        row_step in 0u32..80,
        offsets in proptest::collection::vec(0u32..24, 3),
        types in proptest::collection::vec(0u8..10, 3),
        big in any::<bool>(),
        data in proptest::collection::vec(any::<u8>(), 0..300),
    ) {
        let fields = ["x", "y", "z"]
            .iter()
            .zip(offsets.iter().zip(&types))
            .map(|(n, (o, t))| CloudField::new(*n, *o, *t, 1))
            .collect();
        let cloud = TestCloud { height, width, fields, is_bigendian: big, point_step, row_step, data };
        if let Ok(d) = decode_xyz(&cloud) {
            prop_assert_eq!(d.points.len() + d.non_finite + d.no_return, (width * height) as usize);
            prop_assert_eq!(d, naive_decode(&cloud));
        }
    }
}

#[test]
fn no_return_points_at_the_origin_are_dropped_and_counted() {
    // As real lidar drivers write them: three of four beams without a return.
    let pts = [[0.0, 0.0, 0.0], [1.0, 2.0, 3.0], [0.0, 0.0, 0.0], [-0.0, 0.0, 0.0], [0.0, 0.0, 0.5]];
    let cloud = build(&pts, &xyz_f32([0, 4, 8]), 12, 5, 0, false);
    let d = decode_xyz(&cloud).expect("decode");
    assert_eq!(d, DecodedCloud { points: vec![[1.0, 2.0, 3.0], [0.0, 0.0, 0.5]], non_finite: 0, no_return: 3 });
    assert_eq!(d, naive_decode(&cloud));
}
