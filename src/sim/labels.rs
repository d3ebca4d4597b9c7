//! Ground-truth filaments of a scan: the true interlayer lines as label polylines.

use super::boundaries::Boundaries;
use crate::report::{FaceFrame, FilamentRecord, ScanFilaments};

/// Spacing of label polyline vertices along u.
pub const LABEL_STEP: f64 = 0.002;

/// Label u samples: every 2 mm from 0, and the wall's far end exactly.
pub fn label_us(length: f64) -> Vec<f64> {
    let steps = (length / LABEL_STEP - 1e-9).ceil().max(1.0) as usize;
    (0..=steps).map(|i| (i as f64 * LABEL_STEP).min(length)).collect()
}

/// One record per printed layer (index 1..n, bottom first): lower = b_{k-1}, upper = b_k.
///
/// `hidden`: the layers leave nothing visible in the data (no relief, or a scan far below the
/// sampling limit). Every label then carries confidence 0 — none of its edges can be seen —
/// so a detector should not report any filament there with confidence.
pub fn scan_labels(boundaries: &Boundaries, printed: usize, stamp_ns: i64, hidden: bool) -> ScanFilaments {
    let length = boundaries.length();
    let us = label_us(length);
    let line = |k: usize| -> Vec<[f64; 2]> { us.iter().map(|&u| [u, boundaries.at(k, u)]).collect() };
    let filaments = (1..=printed)
        .map(|k| {
            let mut f = FilamentRecord::geometry(k as u32, line(k - 1), line(k));
            if hidden {
                f.confidence = Some(0.0);
            }
            f
        })
        .collect();
    ScanFilaments {
        stamp_ns,
        frame_id: "wall".to_string(),
        face: FaceFrame {
            origin: [0.0, 0.0, 0.0],
            u_axis: [1.0, 0.0, 0.0],
            v_axis: [0.0, 0.0, 1.0],
            size: Some([length, boundaries.design_height()]),
        },
        filaments,
        missing_layers: Vec::new(),
        path_z_offset: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_cover_the_wall_inclusive() {
        let us = label_us(0.43);
        assert_eq!(us.len(), 216);
        assert_eq!(us[0], 0.0);
        assert_eq!(*us.last().unwrap_or(&0.0), 0.43);
        let odd = label_us(0.4301);
        assert!((odd[odd.len() - 2] - 0.43).abs() < 1e-12 && odd[odd.len() - 1] == 0.4301);
    }
}
