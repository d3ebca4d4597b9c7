//! The matched filter's sums for every candidate centre of one band, the hot loop of the
//! whole-groove refinement (about a third of a large wall's replay before this file).
//!
//! States a whole pixel apart see the same template samples one row further on, so the
//! whitened, tapered template is interpolated once per sub-pixel phase instead of once per
//! state and band. Where a state's window holds only measured, finite rows (most of a dense
//! scan), the template-only sums are the phase's constants and the two data sums are dot
//! products over a contiguous slice, four neighbouring states at a time; where some rows do not
//! count, each row's weight is masked, still four states at a time ([`super::lanes`]); at the
//! profile's ends each row is checked. Every path adds the same terms in the same order, so
//! they give the same bits.

use super::lanes::{self, Rows, LANES};
use super::{taper, StateGrid, Sums, Template};

/// The template at every row offset of every sub-pixel phase of a state grid.
pub(super) struct Phases {
    per_pixel: usize,
    table: Vec<Phase>,
}

/// One sub-pixel phase: row `k0 + i + m` of a state with `m` whole pixels meets sample `i`.
struct Phase {
    k0: i64,
    /// Taper weight and whitened template per sample; weight 0 where nothing counts.
    w: Vec<f64>,
    g: Vec<f64>,
    /// The sums of a window whose rows are all measured and finite (p and pg left 0).
    clean: Sums,
}

impl Phases {
    /// None when the grid's step is not a whole fraction of the pixel (then every state needs
    /// its own interpolation).
    pub(super) fn new(t: &Template, grid: &StateGrid, phi: [f64; 2]) -> Option<Self> {
        let px = t.pixel_size;
        let ratio = px / grid.step;
        let per_pixel = ratio.round() as usize;
        if per_pixel == 0 || (ratio - per_pixel as f64).abs() > 1e-6 * ratio {
            return None;
        }
        let (lo, hi) = t.extent();
        let table = (0..per_pixel)
            .map(|q| {
                // Row r of a state with m whole pixels and phase q sits at tau = k px + c.
                let c = 0.5 * px - grid.v0 - q as f64 * grid.step;
                let k0 = ((lo + 2.0 * px - c) / px).floor() as i64;
                let k1 = ((hi - c) / px).ceil() as i64;
                let values: Vec<(f64, f64)> = (k0..=k1)
                    .map(|k| {
                        let tau = k as f64 * px + c;
                        let gw = t.at(tau) - phi[0] * t.at(tau - px) - phi[1] * t.at(tau - 2.0 * px);
                        let w = taper(tau, px, lo, hi);
                        if gw.is_finite() && w > 0.0 {
                            (gw, w)
                        } else {
                            (0.0, 0.0)
                        }
                    })
                    .collect();
                let mut clean = Sums::default();
                for &(g, w) in values.iter().filter(|v| v.1 != 0.0) {
                    clean.coverage += w;
                    clean.n += w;
                    clean.g += w * g;
                    clean.gg += w * g * g;
                }
                let w = values.iter().map(|v| v.1).collect();
                let g = values.iter().map(|v| v.0).collect();
                Phase { k0, w, g, clean }
            })
            .collect();
        Some(Self { per_pixel, table })
    }

    /// The rows `lo..hi` that the windows of `states` states reach (lo may be negative, hi past
    /// the profile): a groove's grid spans a small part of the band, and only those rows need
    /// whitening.
    pub(super) fn reach(&self, states: usize) -> (i64, i64) {
        let mut reach = (i64::MAX, i64::MIN);
        for (q, phase) in self.table.iter().enumerate() {
            let count = states.saturating_sub(q).div_ceil(self.per_pixel) as i64;
            if count > 0 {
                reach.0 = reach.0.min(phase.k0);
                reach.1 = reach.1.max(phase.k0 + count - 1 + phase.w.len() as i64);
            }
        }
        if reach.0 > reach.1 {
            (0, 0)
        } else {
            reach
        }
    }

    /// The sums of every state of the grid over one band's whitened profile (NaN where a row
    /// or its predecessors were not measured); `bridged` rows cover but give no evidence. Both
    /// hold the profile's rows from `first_row` on, at least those of [`Self::reach`] that
    /// the profile has.
    pub(super) fn band_sums(&self, whitened: &[f64], bridged: &[bool], first_row: usize, states: usize) -> Vec<Sums> {
        let rows = Rows::new(whitened, bridged);
        let first = first_row as i64;
        // Rows that stop the clean path, counted up to each row.
        let mut unclean = Vec::with_capacity(whitened.len() + 1);
        unclean.push(0u32);
        for (r, e) in rows.evidence.iter().enumerate() {
            unclean.push(unclean[r] + (*e == 0.0) as u32);
        }
        let mut out = vec![Sums::default(); states];
        for (q, phase) in self.table.iter().enumerate() {
            let count = states.saturating_sub(q).div_ceil(self.per_pixel);
            let mut m = 0;
            while m < count {
                // The rows of all four windows lie between the first's start and the last's end.
                let r0 = phase.k0 + m as i64 - first;
                let r1 = r0 + (LANES - 1 + phase.w.len()) as i64;
                if m + LANES <= count && r0 >= 0 && r1 as usize <= whitened.len() {
                    let (r0, r1) = (r0 as usize, r1 as usize);
                    let sums = if unclean[r1] == unclean[r0] {
                        let (p, pg) = lanes::clean(&phase.w, &phase.g, &rows.x[r0..r1]);
                        std::array::from_fn(|l| Sums { p: p[l], pg: pg[l], ..phase.clean })
                    } else {
                        lanes::masked(&phase.w, &phase.g, &rows, r0)
                    };
                    for (l, s) in sums.into_iter().enumerate() {
                        out[q + (m + l) * self.per_pixel] = s;
                    }
                    m += LANES;
                } else {
                    out[q + m * self.per_pixel] = checked_sums(phase, m as i64 - first, whitened, bridged);
                    m += 1;
                }
            }
        }
        out
    }

    /// The sums of state `s` alone, every row checked (the reference the clean path equals).
    #[cfg(test)]
    pub(super) fn sums(&self, whitened: &[f64], bridged: &[bool], s: usize) -> Sums {
        checked_sums(&self.table[s % self.per_pixel], (s / self.per_pixel) as i64, whitened, bridged)
    }
}

/// The sums of the state with `m` whole pixels in `phase`, skipping rows without a value.
fn checked_sums(phase: &Phase, m: i64, whitened: &[f64], bridged: &[bool]) -> Sums {
    let mut out = Sums::default();
    for (i, (&g, &w)) in phase.g.iter().zip(&phase.w).enumerate() {
        let r = phase.k0 + i as i64 + m;
        if w == 0.0 || r < 0 {
            continue;
        }
        let Some(&p) = whitened.get(r as usize) else { break };
        if p.is_finite() {
            out.coverage += w;
            if bridged.get(r as usize).copied().unwrap_or(false) {
                continue;
            }
            out.n += w;
            out.p += w * p;
            out.g += w * g;
            out.pg += w * p * g;
            out.gg += w * g * g;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_clean_path_gives_the_checked_sums_bit_for_bit() {
        // A groove under a deterministic ripple; one NaN and a bridged stretch, so states take
        // both paths, and a grid reaching past both ends of the profile.
        let rows = 150;
        let whitened: Vec<f64> = (0..rows)
            .map(|r| if r == 70 { f64::NAN } else { 0.002 * ((r as f64) * 0.37).sin() + 1e-4 * (r % 7) as f64 })
            .collect();
        let bridged: Vec<bool> = (0..rows).map(|r| (100..106).contains(&r)).collect();
        let values: Vec<f64> = (0..45).map(|j| -0.003 * (1.0 - ((j as f64 - 20.0).abs() / 8.0).min(1.0))).collect();
        let t = Template { below: 20, coverage: vec![1.0; values.len()], values, pixel_size: 0.001 };
        let grid = StateGrid { v0: 0.0051, step: 0.00025, states: 560 };
        let phases = Phases::new(&t, &grid, [0.5, -0.1]).expect("a whole number of states per pixel");
        let all = phases.band_sums(&whitened, &bridged, 0, grid.states);
        // Any part of the profile that holds the reach gives the same sums.
        let (lo, hi) = phases.reach(grid.states);
        let (lo, hi) = (lo.max(0) as usize, (hi.max(0) as usize).min(rows));
        assert_eq!(phases.band_sums(&whitened[lo..hi], &bridged[lo..hi], lo, grid.states), all);
        let (mut clean, mut checked) = (0, 0);
        for (s, got) in all.iter().enumerate() {
            let want = phases.sums(&whitened, &bridged, s);
            assert_eq!(got, &want, "state {s}");
            if want.n > 0.0 && want.coverage == phases.table[s % phases.per_pixel].clean.coverage {
                clean += 1;
            } else {
                checked += 1;
            }
        }
        assert!(clean > 200 && checked > 100, "both paths taken: {clean} clean, {checked} checked");
    }
}
