//! The path's z reference, estimated from the scan: the constant offset between the path's
//! heights and the measured interlayers. The detectors never need it (they walk up from the bed
//! with the path's layer heights), but the planned tops the quality report compares with do.

use crate::core::plan::PrintPlan;

/// Interlayers used for the estimate, counted from the bed: sag and the accumulated error of
/// layer thicknesses grow with height while the path is rigid, so the offset shows best low down.
const LOWEST_INTERLAYERS: usize = 5;

/// An estimated offset (path z minus layer top, metres) and how many interlayers it rests on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OffsetEstimate {
    pub offset: f64,
    pub interlayers: usize,
}

/// `measured`: (planned interlayer k, 0-based, between layers k and k+1; its mean height on the
/// face) for the interlayers that were seen. The interlayer above layer k lies at layer k's top,
/// `z_k - offset`; the offset is the median of `z_k - v` over the lowest seen interlayers.
pub fn estimate(path: &PrintPlan, measured: &[(usize, f64)]) -> Option<OffsetEstimate> {
    let mut seen: Vec<(usize, f64)> =
        measured.iter().copied().filter(|(k, v)| *k < path.layer_count() && v.is_finite()).collect();
    seen.sort_by_key(|m| m.0);
    let mut offsets: Vec<f64> = seen.iter().take(LOWEST_INTERLAYERS).map(|&(k, v)| path.layer_tops[k] - v).collect();
    if offsets.is_empty() {
        return None;
    }
    offsets.sort_by(f64::total_cmp);
    let n = offsets.len();
    let offset = if n % 2 == 1 { offsets[n / 2] } else { 0.5 * (offsets[n / 2 - 1] + offsets[n / 2]) };
    Some(OffsetEstimate { offset, interlayers: n })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offset_is_the_median_of_the_lowest_interlayers() {
        // Path at the layer centres (30 mm below the tops of 60 mm layers); the top interlayers
        // have sagged by 10 mm, one low one is off by texture.
        let path = PrintPlan { layer_tops: (0..10).map(|k| 0.03 + 0.06 * k as f64).collect() };
        let mut measured: Vec<(usize, f64)> = (0..9).map(|k| (k, 0.06 * (k + 1) as f64)).collect();
        measured[1].1 += 0.004;
        for m in measured.iter_mut().skip(6) {
            m.1 -= 0.01;
        }
        let e = estimate(&path, &measured).expect("estimate");
        assert!((e.offset + 0.03).abs() < 1e-9, "{e:?}");
        assert_eq!(e.interlayers, 5);
        assert!(estimate(&path, &[]).is_none());
    }
}
