//! Two interlayers on one groove. Each interlayer is refined on its own, within its search
//! around its coarse place; where the coarse place was wrong (a texture trough one search
//! window above the interlayer below, the true groove too faint to win), the refinement can
//! follow the strongest groove within reach, which is the neighbour's. Two beads are never
//! printed within a groove's width of each other, so when two refined interlayers lie closer
//! than their grooves are wide, one of them is not measuring itself: the one that moved farther
//! from where the profile put it, towards the other. It is then placed as one the scan does not
//! show ([`crate::core::pipeline::plan_spacing`]).

use crate::core::pipeline::noise;
use crate::core::pipeline::refine::RefinedGroove;

/// An interlayer found on its neighbour's groove.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OnNeighbour {
    /// 0-based index of the interlayer that came onto the groove.
    pub interlayer: usize,
    /// 0-based index of the one whose groove it is.
    pub neighbour: usize,
    /// Median distance between the two along v (metres; negative where they crossed).
    pub apart: f64,
    /// Sum of the two grooves' half-widths at half depth (metres).
    pub width: f64,
}

/// The interlayers whose refined lines lie on their neighbour's groove. `coarse[k]` is where
/// the profile put interlayer `k`, `refined[k]` its refinement; interlayers without a groove
/// template (half-width 0: nothing was matched, the line stayed where the profile put it) are
/// left alone. Going up the wall, each pair of neighbours closer than the sum of their
/// half-widths gives one flag, to the one that moved farther; a flagged interlayer is not
/// compared again with the one above it.
pub fn on_neighbours(coarse: &[f64], refined: &[RefinedGroove]) -> Vec<OnNeighbour> {
    let median = |v: &[f64]| noise::upper_median(&mut v.to_vec()).unwrap_or(f64::NAN);
    let moved: Vec<f64> = refined.iter().zip(coarse).map(|(r, &c)| (median(&r.v) - c).abs()).collect();
    let mut found: Vec<OnNeighbour> = Vec::new();
    for k in 1..refined.len().min(coarse.len()) {
        let (below, above) = (&refined[k - 1], &refined[k]);
        if below.half_width <= 0.0 || above.half_width <= 0.0 || found.iter().any(|f| f.interlayer == k - 1) {
            continue;
        }
        let gaps: Vec<f64> = above.v.iter().zip(&below.v).map(|(a, b)| a - b).collect();
        let apart = median(&gaps);
        let width = below.half_width + above.half_width;
        if apart < width {
            let (interlayer, neighbour) = if moved[k] >= moved[k - 1] { (k, k - 1) } else { (k - 1, k) };
            found.push(OnNeighbour { interlayer, neighbour, apart, width });
        }
    }
    found
}

/// The warning for the interlayers [`on_neighbours`] found, numbered from 1 as the outputs
/// number them; `None` when there are none.
pub fn warning(found: &[OnNeighbour]) -> Option<String> {
    if found.is_empty() {
        return None;
    }
    let each: Vec<String> = found
        .iter()
        .map(|f| {
            format!(
                "{} onto {} ({:.1} mm apart, their grooves {:.1} mm wide)",
                f.interlayer + 1,
                f.neighbour + 1,
                f.apart * 1e3,
                f.width * 1e3
            )
        })
        .collect();
    Some(format!(
        "interlayer(s) moved onto the groove of the one next to them: {}; each placed between its neighbours as the plan spaces them",
        each.join(", ")
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn groove(v: f64, half_width: f64) -> RefinedGroove {
        RefinedGroove {
            v: vec![v; 5],
            sigma: vec![0.0005; 5],
            seen: vec![true; 5],
            depth: 0.003,
            half_width,
            matched: true,
        }
    }

    #[test]
    fn the_interlayer_that_moved_onto_its_neighbour_s_groove_is_the_one_flagged() {
        // Interlayer 2 (index 1) was put 20 mm above interlayer 1 and came down onto its groove.
        let coarse = [0.036, 0.072, 0.108, 0.144];
        let refined = [groove(0.0362, 0.006), groove(0.0365, 0.006), groove(0.108, 0.006), groove(0.144, 0.006)];
        let found = on_neighbours(&coarse, &refined);
        assert_eq!(found.len(), 1, "{found:?}");
        assert_eq!((found[0].interlayer, found[0].neighbour), (1, 0));
        assert!((found[0].apart - 0.0003).abs() < 1e-9 && (found[0].width - 0.012).abs() < 1e-12);
        let text = warning(&found).expect("a warning");
        assert!(text.contains("2 onto 1 (0.3 mm apart, their grooves 12.0 mm wide)"), "{text}");
        // The lower one moving up onto the upper one's groove is flagged as well.
        let refined = [groove(0.036, 0.006), groove(0.0718, 0.006), groove(0.0721, 0.006), groove(0.144, 0.006)];
        let coarse = [0.036, 0.050, 0.072, 0.144];
        let found = on_neighbours(&coarse, &refined);
        assert_eq!(found.iter().map(|f| (f.interlayer, f.neighbour)).collect::<Vec<_>>(), vec![(1, 2)]);
    }

    #[test]
    fn grooves_a_layer_apart_or_without_a_template_are_left_alone() {
        let coarse = [0.036, 0.072, 0.108];
        let refined = [groove(0.0362, 0.006), groove(0.0718, 0.006), groove(0.1081, 0.006)];
        assert!(on_neighbours(&coarse, &refined).is_empty());
        assert!(warning(&[]).is_none());
        // A thin layer is no sign of two interlayers on one groove while the grooves fit.
        let refined = [groove(0.0362, 0.004), groove(0.0460, 0.004), groove(0.1081, 0.004)];
        assert!(on_neighbours(&coarse, &refined).is_empty());
        // Nothing matched for the upper one: it stayed where the profile put it.
        let refined = [groove(0.0362, 0.006), groove(0.0365, 0.0), groove(0.1081, 0.006)];
        assert!(on_neighbours(&coarse, &refined).is_empty());
    }
}
