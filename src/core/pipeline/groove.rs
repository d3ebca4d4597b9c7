//! One interlayer groove as the data show it: a template of the vertical profile from the middle
//! of the layer below to the middle of the layer above (both flanks, both neighbouring layers),
//! estimated per groove from the bands themselves, and the evidence each band gives for the
//! groove's position (a whitened matched filter against that template).

use crate::core::geometry::smoothstep;
use crate::core::pipeline::bands::Bands;
use crate::core::pipeline::noise;

mod lanes;
mod phases;
use phases::Phases;

/// A groove's mean profile at offsets `tau_j = (j - below) * pixel` from its centre.
#[derive(Clone, Debug, PartialEq)]
pub struct Template {
    pub below: usize,
    pub values: Vec<f64>,
    pub pixel_size: f64,
    /// Per offset, the fraction of the template's bands that measured it.
    pub coverage: Vec<f64>,
}

/// A groove's deepest point relative to its flank midpoint ([`Template::deepest_offset`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DeepestPoint {
    /// Metres along v, from the centre (the flank midpoint at half depth).
    pub offset: f64,
    /// 1-sigma of the offset as measured: the larger of the halves' scatter, the vertex's
    /// under the values' noise and a flat run's spread (any of its rows could be the lowest).
    pub noise: f64,
}

/// The levels of the two beads' middles (the means of the window's outer eighths, at sample
/// positions `ja` and `jb`) where [`Template::relief`] takes the step between them off.
#[derive(Clone, Copy, Debug)]
struct Step {
    a: f64,
    ja: f64,
    b: f64,
    jb: f64,
}

impl Step {
    /// The line through both levels, at sample position `j`.
    fn line(&self, j: f64) -> f64 {
        self.a + (self.b - self.a) / (self.jb - self.ja) * (j - self.ja)
    }
}

/// Samples the whitening filter needs below each window (it looks two rows back).
pub const WHITEN_LAG: usize = 2;

impl Template {
    pub fn len(&self) -> usize {
        self.values.len()
    }
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }
    pub fn tau(&self, j: usize) -> f64 {
        (j as f64 - self.below as f64) * self.pixel_size
    }

    /// Contrast of the groove: the lower of the two rims (highest point on each side) above the
    /// lowest point near the centre, in the relief ([`Self::relief`]).
    pub fn depth(&self) -> f64 {
        self.depth_of(&self.relief())
    }

    /// The profile the groove's shape is read from. Two beads standing at different offsets
    /// from the face put a step at their interlayer. Where the step (between the middles of
    /// the layers below and above) is more than the groove is deep, the groove's bottom lies
    /// above the lower bead's face: no level below the lower rim crosses both flanks, and the
    /// lowest point is the foot of the step, not the groove. There alone the line through the
    /// window's two ends is taken off, so that the groove is its lowest point again. Elsewhere
    /// the profile is read as it is: one level for both flanks, so that texture on the layers'
    /// middles does not tilt it. Each end's level is the mean of the window's outer eighth:
    /// the window reaches halfway to the neighbouring interlayers, so its outer eighth is the
    /// quarter of each half-layer nearest the layer's middle, where the bead's face is flattest
    /// and farthest from both grooves' flanks; nearer the centre the flanks would lower the
    /// levels, and a smaller share would leave them to a few rows of texture.
    pub fn relief(&self) -> Vec<f64> {
        match self.step() {
            Some(s) => self.values.iter().enumerate().map(|(j, x)| x - s.line(j as f64)).collect(),
            None => self.values.clone(),
        }
    }

    /// The two beads' levels [`Self::relief`] takes off, where it takes them off: `None` where
    /// the profile is read as it is.
    fn step(&self) -> Option<Step> {
        let step = self.levels()?;
        let v = &self.values;
        let raw = self.depth_of(v);
        if (step.b - step.a).abs() <= raw {
            return None;
        }
        let levelled: Vec<f64> = v.iter().enumerate().map(|(j, x)| x - step.line(j as f64)).collect();
        // A ramp without a groove stays a ramp (a micrometre: far below any scan's resolution).
        (self.depth_of(&levelled) > raw + 1e-6).then_some(step)
    }

    /// The levels of the beads' middles at the window's ends ([`Step`]).
    fn levels(&self) -> Option<Step> {
        let v = &self.values;
        let n = (v.len() / 8).max(1);
        let end = |range: std::ops::Range<usize>| {
            let (sum, count) =
                range.clone().filter(|&j| v[j].is_finite()).fold((0.0, 0usize), |(s, c), j| (s + v[j], c + 1));
            (count > 0).then(|| (sum / count as f64, 0.5 * (range.start + range.end - 1) as f64))
        };
        let ((a, ja), (b, jb)) = (end(0..n.min(v.len()))?, end(v.len().saturating_sub(n)..v.len())?);
        (jb > ja).then_some(Step { a, ja, b, jb })
    }

    /// Where the beads' middles stand apart by more than [`STEP_READING`] of the groove's depth,
    /// the centre read with the rise between them put at the groove: the beads' levels joined
    /// by a smoothstep across the groove's width between its half-depth crossings, centred on
    /// the flank midpoint. Beads meet at their groove, so the rise between their faces lies
    /// somewhere between spread over the window (a gentle step: the line [`Self::relief`] takes
    /// off, or nothing where the step is shallower than the groove) and within the groove (a
    /// sharp one); a profile alone cannot tell which, so the two readings' difference is
    /// uncertainty, not a correction ([`Self::definitions`]). In metres from the window's centre.
    pub fn step_centre(&self) -> Option<f64> {
        let step = self.levels()?;
        if (step.b - step.a).abs() <= STEP_READING * self.depth_of(&self.values) {
            return None;
        }
        let centre = self.centre()? / self.pixel_size + self.below as f64;
        let half = (self.half_width()? / self.pixel_size).max(1.0);
        let rise = |j: f64| step.a + (step.b - step.a) * smoothstep((j - centre + half) / (2.0 * half));
        let levelled: Vec<f64> = self.values.iter().enumerate().map(|(j, x)| x - rise(j as f64)).collect();
        self.centre_of(&levelled, 0.5)
    }

    /// The lower of the two rims above the lowest point near the centre, in `v`.
    fn depth_of(&self, v: &[f64]) -> f64 {
        let Some((m, low)) = self.lowest_near_centre(v) else { return 0.0 };
        let left = v[..=m].iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let right = v[m..].iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (left.min(right) - low).max(0.0)
    }

    /// Lowest sample of the relief `v` within the inner half of the window on each side.
    fn lowest_near_centre(&self, v: &[f64]) -> Option<(usize, f64)> {
        let above = self.len().checked_sub(self.below + 1)?;
        let lo = self.below - self.below / 2;
        let hi = self.below + above / 2;
        (lo..=hi).filter(|&j| v[j].is_finite()).map(|j| (j, v[j])).min_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// The groove's centre relative to the window's: the midpoint of its two flanks where they
    /// cross one level, half the depth below the lower rim. Both flanks place it, so a flat or
    /// wandering bottom does not; one level for both, so neighbouring layers standing out by
    /// different amounts do not tilt it; half depth is where V and rounded flanks are steepest,
    /// so residual texture moves the crossings least.
    pub fn centre(&self) -> Option<f64> {
        self.centre_at(0.5)
    }

    /// How far the groove's own shape leaves its interlayer undefined. Each of these is as
    /// much "the" interlayer as the flank midpoint at half depth (the reported centre): the
    /// flank midpoints at a quarter and at three quarters of the depth, which differ when the
    /// flanks are not mirror images (a flat bottom leaning, rims of different slopes), and the
    /// deepest point, where two convex beads touch, which leaves the flanks' midpoint when one
    /// flank is a stretched copy of the other (a bead's rounded top under the next one's
    /// pressed underside), and on a step between the beads, the centre read with the rise put
    /// at the groove rather than over the window ([`Self::step_centre`]). 1-sigma: the RMS
    /// distance from the centre to a point spread uniformly over the range they span; 0 for a
    /// symmetric groove between beads standing alike.
    ///
    /// Each offset is measured with noise (a flat bottom's lowest sample wanders with the
    /// texture), which is already in the track's sigma. So an offset counts only where it
    /// stands out of its own noise (`noise`, 1-sigma per definition, [`definition_noise`]), and
    /// then by how much it exceeds it, as `E[d²] = offset² + noise²`. Where the deepest point
    /// can be measured, [`crate::core::pipeline::lopsided`] moves the interlayer there instead.
    pub fn shape_sigma(&self, noise: [f64; DEFINITIONS]) -> f64 {
        let (mut lo, mut hi) = (0.0f64, 0.0f64);
        for (x, n) in self.definitions().into_iter().zip(noise) {
            let Some(x) = x.filter(|x| x.abs() > SIGNIFICANT * n) else { continue };
            let x = x.signum() * (x * x - n * n).sqrt();
            lo = lo.min(x);
            hi = hi.max(x);
        }
        // On a step between the beads, where no band saw the bottom the rise may lie anywhere
        // in the shadow, and the beads meet there (stepped_layers tuning wall #11: one
        // interlayer 7.5 mm from the flanks' midpoint, inside a shadow reaching 4-13 mm above
        // it). Between beads standing alike the flanks' midpoint stands (occluded tuning wall
        // #27: shadows 4-9 mm above it, every interlayer within 0.5 mm of it).
        if let Some((a, b)) = self.unseen_extent().filter(|_| self.step_centre().is_some()) {
            lo = lo.min(a);
            hi = hi.max(b);
        }
        ((lo * lo + lo * hi + hi * hi) / 3.0).sqrt()
    }

    /// Offsets from the centre of the first and the last sample no band measured (bridged by
    /// [`template`]), if any.
    fn unseen_extent(&self) -> Option<(f64, f64)> {
        let centre = self.centre()?;
        let first = self.coverage.iter().position(|&c| c == 0.0)?;
        let last = self.coverage.iter().rposition(|&c| c == 0.0)?;
        Some((self.tau(first) - centre, self.tau(last) - centre))
    }

    /// Where the interlayer moves from the flank midpoint and the 1-sigma its shape leaves,
    /// given the wall's verdict on this groove's deepest point (`lopsided`: the move and its
    /// sigma, [`crate::core::pipeline::lopsided::interlayer_shifts`]). Without a verdict the
    /// flank midpoint stays, as uncertain as the definitions' spread ([`Self::shape_sigma`]);
    /// with one, the interlayer moves to the deepest point, known to the verdict's sigma. On a
    /// step between the beads ([`Self::step_centre`]) the verdict settles only the groove's
    /// lopsidedness: the rise tilts the bottom, so the deepest point is read through a step
    /// whose place (spread over the window, or at the groove) the profile cannot tell, and that
    /// ambiguity stays in the sigma beside the verdict's. (On tuning seeds 1-20, where the
    /// moved grooves on steps had kept only the verdict's sigma: stepped_layers 86.3 → 90.4 %
    /// within 2σ, combined 84.7 → 87.4 %, every boundary where it was.)
    pub fn interlayer_move(&self, lopsided: Option<(f64, f64)>, noise: [f64; DEFINITIONS]) -> (f64, f64) {
        match lopsided {
            None => (0.0, self.shape_sigma(noise)),
            Some((shift, sigma)) if self.step_centre().is_some() => (shift, sigma.hypot(self.shape_sigma(noise))),
            Some(verdict) => verdict,
        }
    }

    /// The deepest point (where two beads touch) relative to the centre, with its noise
    /// ([`DeepestPoint`]), when the bottom was seen: every row between the two,
    /// and one beyond, was measured in at least nine bands in ten. A steep view shadows the
    /// bottom of one flank, and a template whose bottom comes only from the bands that could
    /// see it is shaped by the view, not the groove. Whether the offset means anything is the
    /// wall's question ([`crate::core::pipeline::lopsided`]): one groove's bottom is often too
    /// flat to say, and the grooves of one wall are printed alike. `noise` is the offset's
    /// scatter between the halves of the bands, `value_noise` the template values' noise.
    pub fn deepest_offset(&self, noise: f64, value_noise: f64) -> Option<DeepestPoint> {
        let offset = self.definitions()[2]?;
        let (vertex, run) = self.deepest_noise(value_noise)?;
        // Any row of a flat run could be the lowest.
        let noise = noise.max(vertex).max(run as f64 * self.pixel_size / 12f64.sqrt());
        if !noise.is_finite() {
            return None;
        }
        let centre = self.centre()?;
        let row = |tau: f64| tau / self.pixel_size + self.below as f64;
        let (a, b) = (row(centre.min(centre + offset)).floor() - 1.0, row(centre.max(centre + offset)).ceil() + 1.0);
        let (a, b) = (a.max(0.0) as usize, (b as usize).min(self.len() - 1));
        if self.coverage[a..=b].iter().any(|&c| c < FULL_COVERAGE) {
            return None;
        }
        Some(DeepestPoint { offset, noise })
    }

    /// The deepest point's scatter from the template's values' noise: the parabola vertex's,
    /// and the rows of the run within two noises of the lowest sample (1 where the bottom is
    /// sharp; any row of a flat run could be the lowest).
    fn deepest_noise(&self, value_noise: f64) -> Option<(f64, usize)> {
        let v = self.relief();
        let (m, curvature, offset) = self.bottom(&v)?;
        if curvature <= 0.0 {
            return Some((f64::INFINITY, 1));
        }
        let low = v[m];
        let vertex = self.pixel_size * value_noise / curvature * (0.5 + 6.0 * offset * offset).sqrt();
        let level = low + 2.0 * value_noise;
        let left = (0..m).rev().take_while(|&j| v[j] <= level).count();
        let right = (m + 1..v.len()).take_while(|&j| v[j] <= level).count();
        Some((vertex, left + right + 1))
    }

    /// The other definitions of the interlayer, relative to the centre: the flank midpoints at
    /// a quarter and at three quarters of the depth, the deepest point, and where a step is
    /// taken off, the centre with the step put at the groove ([`Self::step_centre`]).
    pub fn definitions(&self) -> [Option<f64>; DEFINITIONS] {
        let Some(centre) = self.centre() else { return [None; DEFINITIONS] };
        [self.centre_at(0.25), self.centre_at(0.75), self.deepest(), self.step_centre()].map(|x| x.map(|x| x - centre))
    }

    /// The deepest point: the vertex of the parabola through the lowest sample near the centre
    /// and its two neighbours (that sample itself where the three are not convex).
    fn deepest(&self) -> Option<f64> {
        let (m, curvature, offset) = self.bottom(&self.relief())?;
        let offset = if curvature > 0.0 { offset } else { 0.0 };
        Some(self.tau(m) + offset * self.pixel_size)
    }

    /// The lowest sample near the centre, the curvature of the parabola through it and its two
    /// neighbours (second difference, values' units), and the vertex's offset from it in samples
    /// (meaningful where the curvature is positive).
    fn bottom(&self, v: &[f64]) -> Option<(usize, f64, f64)> {
        let (m, low) = self.lowest_near_centre(v)?;
        let (before, after) = (*v.get(m.checked_sub(1)?)?, *v.get(m + 1)?);
        let curvature = before - 2.0 * low + after;
        Some((m, curvature, 0.5 * (before - after) / curvature))
    }

    /// The midpoint of the two flanks where they cross `fraction` of the depth above the bottom.
    fn centre_at(&self, fraction: f64) -> Option<f64> {
        self.centre_of(&self.relief(), fraction)
    }

    /// [`Self::centre_at`] in the profile `v`.
    fn centre_of(&self, v: &[f64], fraction: f64) -> Option<f64> {
        let (m, low) = self.lowest_near_centre(v)?;
        let left_rim = v[..=m].iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let right_rim = v[m..].iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let y = low + fraction * (left_rim.min(right_rim) - low);
        // Left flank: walking down from the bottom, the first sample at or above the level.
        let left = (1..=m).rev().find(|&j| v[j - 1] >= y && v[j] < y).map(|j| {
            let t = (y - v[j]) / (v[j - 1] - v[j]);
            j as f64 - t
        })?;
        let right = (m..v.len() - 1).find(|&j| v[j + 1] >= y && v[j] < y).map(|j| {
            let t = (y - v[j]) / (v[j + 1] - v[j]);
            j as f64 + t
        })?;
        Some((0.5 * (left + right) - self.below as f64) * self.pixel_size)
    }

    /// Half the distance between the half-depth crossings: the groove's own half-width.
    pub fn half_width(&self) -> Option<f64> {
        let v = &self.relief();
        let (m, low) = self.lowest_near_centre(v)?;
        let rim = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let y = 0.5 * (low + rim);
        let left = (0..m).rev().find(|&j| v[j] >= y).unwrap_or(0);
        let right = (m..v.len()).find(|&j| v[j] >= y).unwrap_or(v.len() - 1);
        Some(0.5 * (right - left) as f64 * self.pixel_size)
    }
}

/// The median over `use_band` bands of their profiles around `track` (one v per band), each with
/// its own mean over the window removed; `below`/`above` samples on either side.
pub fn template(bands: &Bands, track: &[f64], use_band: &[bool], below: usize, above: usize) -> Option<Template> {
    let px = bands.pixel_size;
    let len = below + above + 1;
    let mut columns: Vec<Vec<f64>> = vec![Vec::new(); len];
    let mut window = vec![f64::NAN; len];
    let mut used = 0usize;
    for b in 0..bands.count.min(track.len()) {
        if !use_band[b] {
            continue;
        }
        let mut sum = 0.0;
        let mut n = 0usize;
        for (j, w) in window.iter_mut().enumerate() {
            *w = bands.at(b, track[b] + (j as f64 - below as f64) * px) as f64;
            if w.is_finite() {
                sum += *w;
                n += 1;
            }
        }
        // A band seeing less than half of the window would bias the mean level it is
        // compared at.
        if 2 * n < len {
            continue;
        }
        used += 1;
        let mean = sum / n as f64;
        for (c, w) in columns.iter_mut().zip(&window) {
            if w.is_finite() {
                c.push(w - mean);
            }
        }
    }
    if used == 0 {
        return None;
    }
    let coverage = columns.iter().map(|c| c.len() as f64 / used as f64).collect();
    let values: Vec<f64> = columns.into_iter().map(|mut c| noise::upper_median(&mut c).unwrap_or(f64::NAN)).collect();
    Some(Template { below, values: bridge_unseen_bottom(values)?, pixel_size: px, coverage })
}

/// Offsets no band measured, inside the window, bridged linearly between the nearest measured
/// ones; None where such a run reaches the window's end. A steep view can shadow a deep
/// groove's bottom in every band (occluded tuning wall #27: four rows 6 mm deep, not one
/// return in 149 bands); its flanks still place it, and the matched filter takes no evidence
/// from the bridged rows, where the bands hold no data either. Their coverage stays 0, so the
/// bottom is not read as measured ([`Template::deepest_offset`]).
fn bridge_unseen_bottom(mut values: Vec<f64>) -> Option<Vec<f64>> {
    let n = values.len();
    let mut j = 0;
    while j < n {
        if values[j].is_finite() {
            j += 1;
            continue;
        }
        let end = (j..n).find(|&k| values[k].is_finite())?;
        let start = j.checked_sub(1)?;
        let (a, b) = (values[start], values[end]);
        for (k, v) in values.iter_mut().enumerate().take(end).skip(j) {
            let t = (k - start) as f64 / (end - start) as f64;
            *v = a + (b - a) * t;
        }
        j = end;
    }
    Some(values)
}

/// The scatter (1-sigma) of each of a template's [`Template::definitions`], pooled over a
/// wall's grooves: each groove's bands split into the two halves of the wall give two
/// templates, whose offsets differ by twice the full template's noise in quadrature
/// (`(a - b)² / 4` estimates its variance). The median over the grooves, over the median of a
/// chi-square with one degree of freedom (0.455), so that one groove whose halves truly differ
/// (a bulging end, a fade) does not set it. `splits` holds each groove's `a - b`, NaN where
/// a half had none (and last its values' variance, see [`split_definitions`]).
pub fn definition_noise(splits: &[Splits]) -> [f64; DEFINITIONS] {
    std::array::from_fn(|i| {
        let mut v: Vec<f64> = splits.iter().map(|d| d[i]).filter(|d| d.is_finite()).map(|d| d * d / 4.0).collect();
        noise::upper_median(&mut v).map_or(0.0, |m| (m / CHI2_1_MEDIAN).sqrt())
    })
}

/// How far apart, as a fraction of the groove's depth, the beads' middles must stand for the
/// step reading ([`Template::step_centre`]) to count: half, the level below the lower rim
/// at which the centre is read, so that the rise is at least as tall as the part of the
/// flanks the centre comes from. Chosen on tuning seeds among 0, 1/4, 1/2
/// and 1 (1-16 of stepped_layers, combined, skewed_groove and texture; 1-10 of eight other
/// rows): the largest gain within 2σ on the stepped walls (stepped_layers 86.2 → 87.7 %,
/// combined 81.9 → 84.9 %) that left the other rows' sigmas as they were (at most +0.03 mm
/// median; at 0 they grew by up to 0.10 mm, baseline to 99.6 % within 2σ).
pub const STEP_READING: f64 = 0.5;

/// How many definitions of the interlayer [`Template::definitions`] gives.
pub const DEFINITIONS: usize = 4;

/// One groove's [`split_definitions`]: the halves' differences per definition, then the
/// variance of one template value.
pub type Splits = [f64; DEFINITIONS + 1];

/// How many of its own sigmas a definition must lie from the centre to say the groove is
/// not a mirror image: two, so that about one symmetric groove in twenty widens its sigma
/// for nothing.
pub const SIGNIFICANT: f64 = 2.0;

/// Coverage of a groove's bottom rows under which the view shaped its template: a tenth of
/// the bands missing a row is where a shadow, not the texture's gaps, starts to decide it.
const FULL_COVERAGE: f64 = 0.9;

/// Median of a chi-square variable with one degree of freedom.
const CHI2_1_MEDIAN: f64 = 0.455;

/// The templates from the two halves of the bands `use_band` selects: the differences of their
/// definitions' offsets (see [`definition_noise`]), and last the variance of one template
/// value their values' differences give (`(a - b)² / 4`, the median over the window's offsets
/// over the median of a chi-square with one degree of freedom; see [`value_noise`]).
pub fn split_definitions(bands: &Bands, track: &[f64], use_band: &[bool], below: usize, above: usize) -> Splits {
    let used: Vec<usize> = (0..bands.count.min(track.len())).filter(|&b| use_band[b]).collect();
    let Some(&cut) = used.get(used.len() / 2) else { return [f64::NAN; DEFINITIONS + 1] };
    let half = |first: bool| {
        let mask: Vec<bool> = (0..use_band.len()).map(|b| use_band[b] && ((b < cut) == first)).collect();
        template(bands, track, &mask, below, above)
    };
    let (Some(ta), Some(tb)) = (half(true), half(false)) else { return [f64::NAN; DEFINITIONS + 1] };
    let (a, b) = (ta.definitions(), tb.definitions());
    let mut sq: Vec<f64> = ta.values.iter().zip(&tb.values).map(|(x, y)| (x - y) * (x - y) / 4.0).collect();
    let value_var = noise::upper_median(&mut sq).map_or(f64::NAN, |m| m / CHI2_1_MEDIAN);
    let d = |i: usize| match (a[i], b[i]) {
        (Some(a), Some(b)) => a - b,
        _ => f64::NAN,
    };
    [d(0), d(1), d(2), d(3), value_var]
}

/// The template values' noise (1-sigma): the median over the grooves of the variances
/// [`split_definitions`] gives, as a sigma.
pub fn value_noise(splits: &[Splits]) -> f64 {
    let mut v: Vec<f64> = splits.iter().map(|s| s[DEFINITIONS]).filter(|x| x.is_finite()).collect();
    noise::upper_median(&mut v).map_or(0.0, f64::sqrt)
}

impl Template {
    /// The template at offset `tau` from its centre: cubic (Catmull-Rom) between samples, so a
    /// shifted template is as smooth as the groove; NaN outside.
    pub fn at(&self, tau: f64) -> f64 {
        let x = tau / self.pixel_size + self.below as f64;
        let n = self.values.len();
        if x.is_nan() || x < 0.0 || x > (n - 1) as f64 || n < 2 {
            return f64::NAN;
        }
        let i = (x.floor() as usize).min(n - 2);
        let t = x - i as f64;
        let v = |k: i64| self.values[k.clamp(0, n as i64 - 1) as usize];
        let (p0, p1, p2, p3) = (v(i as i64 - 1), v(i as i64), v(i as i64 + 1), v(i as i64 + 2));
        p1 + 0.5 * t * (p2 - p0 + t * (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3 + t * (3.0 * (p1 - p2) + p3 - p0)))
    }

    fn extent(&self) -> (f64, f64) {
        (-(self.below as f64) * self.pixel_size, (self.len() - 1 - self.below) as f64 * self.pixel_size)
    }
}

/// Candidate groove centres of one boundary: `v0 + s * step`, s in 0..states.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateGrid {
    pub v0: f64,
    pub step: f64,
    pub states: usize,
}

impl StateGrid {
    pub fn v(&self, s: usize) -> f64 {
        self.v0 + s as f64 * self.step
    }
}

/// The band's measured rows (not the bridged ones) inside the template's window around
/// centre `v`, beside the template shifted there (the data are never interpolated: resampling
/// a textured profile at sub-pixel shifts smooths it, and the match would lock onto whole
/// pixels). Both whitened by
/// the AR(2) filter `e_j = x_j - phi1 x_{j-1} - phi2 x_{j-2}`; each sample weighted by a taper
/// that lets rows enter and leave the window gradually, so the evidence is continuous in `v`.
struct Window {
    p: Vec<f64>,
    g: Vec<f64>,
    w: Vec<f64>,
    /// Template sample nearest to each row.
    j: Vec<usize>,
    /// Taper weight of every row with a value, bridged ones included: how much of the window
    /// the band covers (bridged rows add coverage but no evidence).
    coverage: f64,
    /// Scratch: the template at each row of the window and the two before it.
    at: Vec<f64>,
}

impl Window {
    fn new() -> Self {
        Self { p: Vec::new(), g: Vec::new(), w: Vec::new(), j: Vec::new(), coverage: 0.0, at: Vec::new() }
    }

    /// `bridged[r]`: row r was interpolated, not measured (see [`Bands::bridged`]).
    fn fill(&mut self, profile: &[f32], bridged: &[bool], t: &Template, v: f64, phi: [f64; 2]) {
        self.p.clear();
        self.g.clear();
        self.w.clear();
        self.j.clear();
        self.coverage = 0.0;
        let px = t.pixel_size;
        let (lo, hi) = t.extent();
        // The whitening filter looks two rows back, so the first two rows only feed it.
        let first = (((v + lo) / px - 0.5).ceil().max(0.0) as usize) + WHITEN_LAG;
        let last = ((v + hi) / px - 0.5).floor();
        if last < 0.0 {
            return;
        }
        let last = (last as usize).min(profile.len().saturating_sub(1));
        if last < first {
            return;
        }
        // The template at every row from two before the first: each row's two predecessors are
        // the rows before it (one interpolation per row, not three).
        self.at.clear();
        self.at.extend((first - WHITEN_LAG..=last).map(|r| t.at((r as f64 + 0.5) * px - v)));
        for r in first..=last {
            let tau = (r as f64 + 0.5) * px - v;
            let i = r + WHITEN_LAG - first;
            let (g0, g1, g2) = (self.at[i], self.at[i - 1], self.at[i - 2]);
            let (p0, p1, p2) = (profile[r] as f64, profile[r - 1] as f64, profile[r - 2] as f64);
            let pw = p0 - phi[0] * p1 - phi[1] * p2;
            let gw = g0 - phi[0] * g1 - phi[1] * g2;
            if !(pw.is_finite() && gw.is_finite()) {
                continue;
            }
            let w = taper(tau, px, lo, hi);
            self.coverage += w;
            if w > 0.0 && !bridged.get(r).copied().unwrap_or(false) {
                self.p.push(pw);
                self.g.push(gw);
                self.w.push(w);
                self.j.push((tau / px + t.below as f64).round().max(0.0) as usize);
            }
        }
    }

    /// Weighted sums over the window.
    fn sums(&self) -> Sums {
        let mut s = Sums { coverage: self.coverage, ..Sums::default() };
        for ((&a, &b), &w) in self.p.iter().zip(&self.g).zip(&self.w) {
            s.n += w;
            s.p += w * a;
            s.g += w * b;
            s.pg += w * a * b;
            s.gg += w * b * b;
        }
        s
    }
}

/// Fraction of the window, at each end, over which rows fade in and out.
const TAPER_FRACTION: f64 = 0.1;

/// Weight of a row at offset `tau` in a window `lo..hi` whose first two rows only feed the
/// whitening filter: a smoothstep over `TAPER_FRACTION` of the window at each end, 0 outside.
fn taper(tau: f64, px: f64, lo: f64, hi: f64) -> f64 {
    let taper_len = TAPER_FRACTION * (hi - lo);
    let edge = (tau - 2.0 * px - lo).min(hi - tau);
    if taper_len > 0.0 {
        smoothstep(edge / taper_len)
    } else {
        1.0
    }
}

/// Weighted sums of a matched filter.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Sums {
    /// Window weight of the rows with a value, measured or bridged (the others: measured only).
    coverage: f64,
    n: f64,
    p: f64,
    g: f64,
    pg: f64,
    gg: f64,
}

impl Sums {
    /// Covariance of data and template, and the template's energy, each about its own mean
    /// (every band at its own level).
    fn centred(&self) -> (f64, f64) {
        (self.pg - self.p * self.g / self.n, self.gg - self.g * self.g / self.n)
    }
}

/// Full window weight of a template (for the "half the window measured" rule).
fn full_weight(t: &Template) -> f64 {
    let (lo, hi) = t.extent();
    (hi - lo) / t.pixel_size * (1.0 - TAPER_FRACTION)
}

/// Log-likelihood ratio, per band and state, of "this groove is centred here" against "no
/// groove here", for whitened residuals of variance `sigma2` (each band with its own level):
/// `[2 <p - p_mean, g - g_mean> - |g - g_mean|^2] / (2 sigma2)`. Bands that see less than half
/// of the window at a state get 0 there (no evidence either way). `llr[b * states + s]`.
pub fn log_likelihood_ratios(bands: &Bands, t: &Template, grid: &StateGrid, phi: [f64; 2], sigma2: f64) -> Vec<f32> {
    use rayon::prelude::*;
    let needed = 0.5 * full_weight(t);
    let llr = |m: &Sums| {
        if m.coverage < needed || m.n <= 0.0 {
            return 0.0;
        }
        let (cross, energy) = m.centred();
        ((2.0 * cross - energy) / (2.0 * sigma2)) as f32
    };
    // One row of states per band, written in place: collected band by band, the rows were
    // gathered in pieces and copied together again.
    let states = grid.states;
    let mut out = vec![0f32; bands.count * states];
    if states == 0 {
        return out;
    }
    let rows = out.par_chunks_mut(states).enumerate();
    let Some(phases) = Phases::new(t, grid, phi) else {
        // States off a whole fraction of the pixel: the window of every state, one by one.
        rows.for_each(|(b, row)| {
            let mut win = Window::new();
            let (profile, bridged) = (bands.band(b), bands.bridged_of(b));
            for (s, o) in row.iter_mut().enumerate() {
                win.fill(profile, bridged, t, grid.v(s), phi);
                *o = llr(&win.sums());
            }
        });
        return out;
    };
    rows.for_each(|(b, row)| {
        let (profile, bridged) = (bands.band(b), bands.bridged_of(b));
        let (lo, hi) = phases.reach(states);
        let hi = (hi.max(0) as usize).min(profile.len());
        let lo = (lo.max(0) as usize).min(hi);
        let whitened = whiten(profile, phi, lo..hi);
        for (o, m) in row.iter_mut().zip(phases.band_sums(&whitened, &bridged[lo..hi], lo, states)) {
            *o = llr(&m);
        }
    });
    out
}

/// Rows `rows` of a profile through the whitening filter; NaN where a row or one of its two
/// predecessors is.
fn whiten(profile: &[f32], phi: [f64; 2], rows: std::ops::Range<usize>) -> Vec<f64> {
    rows.map(|r| {
        if r < WHITEN_LAG {
            return f64::NAN;
        }
        profile[r] as f64 - phi[0] * profile[r - 1] as f64 - phi[1] * profile[r - 2] as f64
    })
    .collect()
}

/// Whitened residuals of band `b` against the template centred at `v`, each band at its own
/// best level, indexed like the template's samples (NaN where no row was measured, and at
/// bridged rows: their interpolated values fit any template better than a measurement would,
/// and would understate the noise).
pub fn residuals(bands: &Bands, b: usize, t: &Template, v: f64, phi: [f64; 2]) -> Vec<f64> {
    with_window(|win| {
        win.fill(bands.band(b), bands.bridged_of(b), t, v, phi);
        let mut out = vec![f64::NAN; t.len()];
        let m = win.sums();
        if m.n < 1.0 {
            return out;
        }
        let level = (m.p - m.g) / m.n;
        for ((p, g), &j) in win.p.iter().zip(&win.g).zip(&win.j) {
            if let Some(o) = out.get_mut(j) {
                *o = p - g - level;
            }
        }
        out
    })
}

/// Least-squares amplitude of the template in band `b` at centre `v` (1: as deep as the
/// template, 0: no groove), on the unwhitened profile; None when too little is measured.
pub fn amplitude(bands: &Bands, b: usize, t: &Template, v: f64) -> Option<f64> {
    let m = with_window(|win| {
        win.fill(bands.band(b), bands.bridged_of(b), t, v, [0.0, 0.0]);
        win.sums()
    });
    if m.coverage < 0.5 * full_weight(t) || m.n <= 0.0 {
        return None;
    }
    let (cross, energy) = m.centred();
    (energy > 0.0).then(|| cross / energy)
}

thread_local! {
    /// One [`Window`] per thread for [`residuals`] and [`amplitude`]: the refinement calls them
    /// for every band of every groove, several times a pass, and a fresh window grew its five
    /// vectors from empty each time (a tenth of the refinement's time went to the allocator).
    /// `fill` clears it first, so nothing of one call reaches the next.
    static WINDOW: std::cell::RefCell<Window> = std::cell::RefCell::new(Window::new());
}

/// `f` with this thread's window (never re-entered: `f` only fills and reads it).
fn with_window<R>(f: impl FnOnce(&mut Window) -> R) -> R {
    WINDOW.with(|w| f(&mut w.borrow_mut()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn template_of(f: impl Fn(f64) -> f64, below: usize, above: usize) -> Template {
        let px = 0.001;
        Template {
            below,
            values: (0..=below + above).map(|j| f((j as f64 - below as f64) * px)).collect(),
            pixel_size: px,
            coverage: vec![1.0; below + above + 1],
        }
    }

    #[test]
    fn centre_of_a_flat_bottomed_groove_is_between_its_flanks() {
        // Flat bottom 10 mm wide centred at +3.3 mm; both flanks rise 0.8 mm per mm, to rims
        // 4 mm (below) and 6 mm (above) high: neighbouring layers standing out by different
        // amounts.
        let c = 0.0033;
        let t = template_of(
            |tau: f64| {
                let d = (tau - c).abs();
                let rim = if tau < c { 0.004 } else { 0.006 };
                (0.8 * (d - 0.005).max(0.0)).min(rim)
            },
            25,
            25,
        );
        let got = t.centre().expect("centre");
        assert!((got - c).abs() < 2e-4, "{got}");
        assert!((t.depth() - 0.004).abs() < 1e-9);
        // Half depth of the higher rim (3 mm) is crossed 8.75 mm either side of the centre.
        let hw = t.half_width().expect("half width");
        assert!((hw - 0.00875).abs() <= 0.001, "{hw}");
    }

    #[test]
    fn a_groove_on_a_step_deeper_than_itself_is_found_in_the_step() {
        // The bead above stands 10 mm prouder than the one below, rising smoothly over 20 mm
        // either side of their interlayer at +2 mm, where a V groove 4 mm deep and 7 mm wide
        // lies: its bottom is 1 mm above the lower bead's face. (A step much sharper than the
        // window leaves the line's chord below the step's foot, and a bias: not handled yet.)
        let c = 0.002;
        let t = template_of(
            |tau: f64| {
                let step = 0.010 * smoothstep((tau - c + 0.020) / 0.040);
                let groove = 0.004 * (1.0 - (tau - c).abs() / 0.007).max(0.0);
                step - groove
            },
            28,
            28,
        );
        let got = t.centre().expect("centre");
        assert!((got - c).abs() < 1.5e-3, "{got}");
        // Both flanks of the groove itself, not the foot of the step, bound it.
        assert!(t.depth() > 0.003, "{}", t.depth());
    }

    #[test]
    fn a_sharp_step_widens_the_sigma_to_cover_the_line_s_bias() {
        // The bead above stands 8 mm prouder than the one below, rising over 3 mm either side
        // of their interlayer at +2 mm, where a V groove 4 mm deep and 7 mm wide lies. The line
        // through the window's ends leaves the rise's halves on the groove's flanks, which moves
        // the flank midpoint; the reading with the rise at the groove says by about how much.
        let c = 0.002;
        let wall = |rise: f64| {
            template_of(
                move |tau: f64| {
                    let step = 0.008 * smoothstep((tau - c + rise) / (2.0 * rise));
                    let groove = 0.004 * (1.0 - (tau - c).abs() / 0.007).max(0.0);
                    step - groove
                },
                28,
                28,
            )
        };
        let sharp = wall(0.003);
        let error = c - sharp.centre().expect("centre");
        assert!(error.abs() > 2e-3, "the line's bias this test is about: {error}");
        // The step reading points to the interlayer and covers a good part of the way there.
        let step = sharp.definitions()[3].expect("a step reading");
        assert!(step * error > 0.0 && step.abs() > 0.3 * error.abs(), "step {step}, error {error}");
        // Counted alone (the other definitions' noises too high to count them), it widens the
        // sigma by the RMS of a point spread uniformly between the two readings.
        let alone = sharp.shape_sigma([1.0, 1.0, 1.0, 0.0]);
        assert!((alone - step.abs() / 3f64.sqrt()).abs() < 1e-9, "{alone}");
        // With every definition counted, the whole bias is within two sigmas.
        let sigma = sharp.shape_sigma([0.0; DEFINITIONS]);
        assert!(error.abs() <= 2.0 * sigma, "error {error}, sigma {sigma}");
        // Between beads standing alike there is no step to read.
        let level = template_of(|tau: f64| -0.004 * (1.0 - (tau - c).abs() / 0.007).max(0.0), 28, 28);
        assert!(level.definitions()[3].is_none());
        // Nor between beads standing apart by less than half the groove's depth.
        let slight = template_of(
            move |tau: f64| {
                0.0015 * smoothstep((tau - c + 0.003) / 0.006) - 0.004 * (1.0 - (tau - c).abs() / 0.007).max(0.0)
            },
            28,
            28,
        );
        assert!(slight.definitions()[3].is_none());
        assert!(level.shape_sigma([0.0; DEFINITIONS]) < 1e-9);
    }

    #[test]
    fn a_groove_moved_to_its_deepest_point_keeps_a_step_s_ambiguity() {
        // The sharp step of the test above, and the same groove between beads standing alike.
        let c = 0.002;
        let groove = move |tau: f64| 0.004 * (1.0 - (tau - c).abs() / 0.007).max(0.0);
        let stepped = template_of(move |tau: f64| 0.008 * smoothstep((tau - c + 0.003) / 0.006) - groove(tau), 28, 28);
        let level = template_of(move |tau: f64| -groove(tau), 28, 28);
        let noise = [0.0; DEFINITIONS];
        let verdict = Some((0.0015, 0.0003));
        // Between level beads the wall's verdict is the whole story.
        assert_eq!(level.interlayer_move(verdict, noise), (0.0015, 0.0003));
        // On the step it moves the interlayer as far, but the step's ambiguity stays.
        let (shift, sigma) = stepped.interlayer_move(verdict, noise);
        let ambiguity = stepped.shape_sigma(noise);
        assert!(ambiguity > 1e-3, "{ambiguity}");
        assert_eq!(shift, 0.0015);
        assert!((sigma - 0.0003f64.hypot(ambiguity)).abs() < 1e-12, "{sigma}");
        // Without a verdict the flank midpoint stays, as uncertain as its definitions.
        assert_eq!(stepped.interlayer_move(None, noise), (0.0, ambiguity));
    }

    #[test]
    fn only_a_lopsided_groove_has_a_shape_sigma() {
        // Mirror images: a V and a rounded groove, centred on a sample.
        let v = |tau: f64| (tau.abs() * 1.0).min(0.004);
        assert!(template_of(v, 20, 20).shape_sigma([0.0; DEFINITIONS]) < 1e-9);
        let rounded = |tau: f64| 0.002 * (1.0 - (std::f64::consts::PI * (tau / 0.008).clamp(-1.0, 1.0)).cos());
        assert!(template_of(rounded, 20, 20).shape_sigma([0.0; DEFINITIONS]) < 1e-9);
        // One flank a stretched copy of the other: 4 mm deep, reaching 4 mm below the cusp and
        // 8 mm above it, the cusp (the interlayer) 0.3 mm off a sample. The flank midpoints
        // lie at 0.3 + 2f mm at a fraction f of the depth: 1.3 mm at half depth, 0.8 and
        // 1.8 mm at a quarter and three quarters. So the range is 1.0 mm below the centre to
        // 0.5 mm above it, whose RMS about the centre is 0.5 mm, and twice it reaches the cusp.
        // Sampled at 1 mm, less: the crossings put the centre at 1.375 mm, and a parabola
        // through three samples places a lopsided V's cusp 0.15 mm towards its shallow flank.
        let cusp = 0.0003;
        let stretched = |tau: f64| {
            let d = tau - cusp;
            (if d < 0.0 { -d } else { 0.5 * d }).min(0.004)
        };
        let t = template_of(stretched, 20, 20);
        let centre = t.centre().expect("centre");
        assert!((centre - 0.0013).abs() < 1e-4, "{centre}");
        let s = t.shape_sigma([0.0; DEFINITIONS]);
        assert!(s > 0.0004 && s < 0.00055, "{s}");
        assert!(2.0 * s >= 0.8 * (centre - cusp).abs(), "{s} {centre}");
        // A deepest point no farther from the centre than twice its own noise says nothing:
        // only the flank midpoints' range counts (0.5 mm below to 0.5 mm above: 1 mm over the
        // root of 12); beyond it, the excess over the noise.
        let offset = t.definitions()[2].expect("deepest").abs();
        let flanks_only = t.shape_sigma([0.0, 0.0, 0.5 * offset, 0.0]);
        assert!((flanks_only - 0.001 / 12f64.sqrt()).abs() < 0.5e-4, "{flanks_only}");
        let some = t.shape_sigma([0.0, 0.0, 0.3 * offset, 0.0]);
        assert!(some > flanks_only && some < s, "{some}");
        // Flank midpoints inside their noise leave only the range from the centre to the
        // deepest point: its RMS about the centre is the offset over the root of 3.
        let deepest_only = t.shape_sigma([1.0, 1.0, 0.0, 0.0]);
        assert!((deepest_only - offset / 3f64.sqrt()).abs() < 1e-9, "{deepest_only}");
    }

    #[test]
    fn a_measurable_deepest_point_moves_the_interlayer_and_a_shadowed_or_flat_one_does_not() {
        // The stretched groove above: cusp at 0.3 mm, flank midpoint at half depth 1.375 mm.
        let cusp = 0.0003;
        let stretched = |tau: f64| {
            let d = tau - cusp;
            (if d < 0.0 { -d } else { 0.5 * d }).min(0.004)
        };
        let mut t = template_of(stretched, 20, 20);
        let centre = t.centre().expect("centre");
        let alone = |o: Option<DeepestPoint>| crate::core::pipeline::lopsided::interlayer_shifts(&[o])[0];
        let deepest = t.deepest_offset(0.0, 0.02e-3).expect("a seen cusp");
        let sigma = deepest.noise;
        let (shift, _) = alone(Some(deepest)).expect("significant on its own");
        assert!((centre + shift - cusp).abs() < 0.2e-3, "{}", centre + shift);
        // Its sigma is one pixel's uniform spread: the lowest sample alone is below two noises.
        assert!((sigma - 1e-3 / 12f64.sqrt()).abs() < 1e-9, "{sigma}");
        // Halves that disagree by more than the offset: not significant.
        assert!(alone(t.deepest_offset(0.6e-3, 0.02e-3)).is_none());
        // Half the bands missed the bottom rows (a view shadowing one flank).
        for c in &mut t.coverage[19..=21] {
            *c = 0.5;
        }
        assert!(t.deepest_offset(0.0, 0.02e-3).is_none());
        // A flat bottom 8 mm wide with a wobble smaller than the noise: its lowest sample
        // could be any of its rows.
        let flat = |tau: f64| (tau.abs() - 0.004).clamp(0.0, 0.004) + 0.01e-3 * (tau * 1e3 + 3.0).abs();
        assert!(alone(template_of(flat, 20, 20).deepest_offset(0.0, 0.05e-3)).is_none());
    }

    #[test]
    fn noises_are_the_scatter_behind_the_halves_differences() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        // Each half's offset scatters by sqrt(2) x 0.4 mm, so the whole template's by 0.4 mm.
        let half = Normal::new(0.0, 0.4e-3 * 2f64.sqrt()).expect("normal");
        let splits: Vec<Splits> = (0..400)
            .map(|_| [0.0, f64::NAN, half.sample(&mut rng) - half.sample(&mut rng), f64::NAN, (0.1e-3f64).powi(2)])
            .collect();
        let got = definition_noise(&splits);
        assert_eq!(got[..2], [0.0, 0.0]);
        assert!((got[2] - 0.4e-3).abs() < 0.05e-3, "{got:?}");
        // A few grooves whose halves truly differ do not set it.
        let mut with_ends = splits.clone();
        with_ends.extend([0.02, -0.03, 0.05].map(|d| [0.0, 0.0, d, f64::NAN, 1.0]));
        assert!((definition_noise(&with_ends)[2] - got[2]).abs() < 0.03e-3);
        // The values' noise: the median of the grooves' variances, as a sigma.
        assert!((value_noise(&with_ends) - 0.1e-3).abs() < 1e-12);
    }

    #[test]
    fn phase_tables_give_the_window_sums() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let rows = 120;
        let mut values: Vec<f32> = (0..3 * rows)
            .map(|i| {
                let v = (i % rows) as f64 * 0.001;
                (0.003 * (1.0 - ((v - 0.06).abs() / 0.008).min(1.0)) + rng.random_range(-0.0005..0.0005)) as f32
            })
            .collect();
        values[rows + 58] = f32::NAN;
        let bridged = vec![false; values.len()];
        let bands = Bands { count: 3, rows, band_width_px: 5, pixel_size: 0.001, values, bridged };
        let t = template_of(|tau: f64| 0.003 * (1.0 - (tau.abs() / 0.008).min(1.0)), 20, 25);
        let grid = StateGrid { v0: 0.0412, step: 0.00025, states: 160 };
        let fast = log_likelihood_ratios(&bands, &t, &grid, [0.6, -0.2], 1e-7);
        let mut win = Window::new();
        for b in 0..3 {
            for s in 0..grid.states {
                win.fill(bands.band(b), bands.bridged_of(b), &t, grid.v(s), [0.6, -0.2]);
                let m = win.sums();
                let slow = if m.coverage < 0.5 * full_weight(&t) || m.n <= 0.0 {
                    0.0
                } else {
                    let (cross, energy) = m.centred();
                    ((2.0 * cross - energy) / 2e-7) as f32
                };
                let got = fast[b * grid.states + s];
                assert!((got - slow).abs() <= 1e-4 * slow.abs().max(1.0), "band {b} state {s}: {got} vs {slow}");
            }
        }
    }

    #[test]
    fn bridged_rows_cover_the_window_but_give_no_evidence() {
        // One groove profile; every third row bridged. Whatever a bridged row holds, the
        // evidence is the measured rows'; counted as measured, the same rows would change it.
        let rows = 120;
        let groove = |r: usize| {
            let v = (r as f64 + 0.5) * 0.001;
            (0.003 * (1.0 - ((v - 0.06).abs() / 0.008).min(1.0))) as f32
        };
        let mut values: Vec<f32> = (0..rows).map(groove).collect();
        let mut wild = values.clone();
        let bridged: Vec<bool> = (0..rows).map(|r| r % 3 == 1).collect();
        for (r, w) in wild.iter_mut().enumerate() {
            if bridged[r] {
                *w = if r % 2 == 0 { 0.02 } else { -0.02 };
            }
        }
        values.extend(wild);
        let bridged: Vec<bool> = bridged.iter().chain(&bridged).copied().collect();
        let bands = Bands { count: 2, rows, band_width_px: 5, pixel_size: 0.001, values, bridged };
        let t = template_of(|tau: f64| 0.003 * (1.0 - (tau.abs() / 0.008).min(1.0)), 20, 25);
        let grid = StateGrid { v0: 0.0412, step: 0.00025, states: 160 };
        let llr = log_likelihood_ratios(&bands, &t, &grid, [0.0, 0.0], 1e-7);
        let (a, b) = llr.split_at(grid.states);
        assert!(a.iter().any(|&l| l > 1.0), "the groove gives evidence");
        assert_eq!(a, b);
        let counted = Bands { bridged: vec![false; 2 * rows], ..bands.clone() };
        let llr = log_likelihood_ratios(&counted, &t, &grid, [0.0, 0.0], 1e-7);
        assert_ne!(&llr[grid.states..], b, "wild rows counted as measurements would change it");
        // Residuals are measured rows only: NaN at the bridged ones.
        let r = residuals(&bands, 1, &t, 0.06, [0.0, 0.0]);
        assert!(r.iter().filter(|x| x.is_finite()).all(|x| x.abs() < 1e-4), "{r:?}");
        assert!(r.iter().filter(|x| x.is_nan()).count() >= t.len() / 3 - 1, "{r:?}");
    }

    #[test]
    fn a_groove_whose_bottom_no_band_saw_is_placed_by_its_flanks() {
        // A V groove 6 mm deep, 8 mm half-width, centred 1.2 mm above the window's centre, in
        // 10 bands; its bottom 4 rows shadowed in every band (occluded tuning wall #27). The
        // template bridges them and says so (coverage 0); the flanks give the centre.
        let rows = 120;
        let centre = 0.0612;
        let v_groove =
            |r: usize| (-0.006 * (1.0 - (((r as f64 + 0.5) * 0.001 - centre).abs() / 0.008).min(1.0))) as f32;
        let groove = |r: usize| if (59..63).contains(&r) { f32::NAN } else { v_groove(r) };
        let values: Vec<f32> = (0..10).flat_map(|_| (0..rows).map(groove)).collect();
        let bands =
            Bands { count: 10, rows, band_width_px: 5, pixel_size: 0.001, values, bridged: vec![false; 10 * rows] };
        let t = template(&bands, &[0.06; 10], &[true; 10], 25, 25).expect("a template across the shadow");
        assert!(t.values.iter().all(|v| v.is_finite()), "{:?}", t.values);
        let shadowed = t.coverage.iter().filter(|&&c| c == 0.0).count();
        assert!((3..=5).contains(&shadowed), "{:?}", t.coverage);
        let c = t.centre().expect("the flanks place the groove");
        assert!((c - 0.0012).abs() < 0.0005, "centre {c}");
        assert!(t.deepest_offset(0.0001, 0.0001).is_none(), "an unseen bottom is not read as measured");
        // Between beads standing alike the flanks' midpoint stands; on a step the beads may
        // meet anywhere in the shadow (rows 59-62, 1.8 mm below to 1.8 mm above the flanks'
        // midpoint), so its extent is in the sigma.
        let seen_whole =
            |t: &Template| Template { coverage: vec![1.0; t.len()], ..t.clone() }.shape_sigma([0.0; DEFINITIONS]);
        assert_eq!(t.shape_sigma([0.0; DEFINITIONS]), seen_whole(&t));
        let on_step = |r: usize, v: f32| if r > 61 { v + 0.004 } else { v };
        let stepped = Bands {
            values: bands.values.iter().enumerate().map(|(k, &v)| on_step(k % rows, v)).collect(),
            ..bands.clone()
        };
        let t = template(&stepped, &[0.06; 10], &[true; 10], 25, 25).expect("a template across the shadow");
        assert!(t.step_centre().is_some(), "a step");
        let sigma = t.shape_sigma([0.0; DEFINITIONS]);
        let without = seen_whole(&t);
        assert!(sigma > without + 0.0005, "sigma {sigma}, without the shadow {without}");
        let whole: Vec<f32> = (0..10).flat_map(|_| (0..rows).map(v_groove)).collect();
        let seen = Bands { values: whole, ..bands.clone() };
        let seen = template(&seen, &[0.06; 10], &[true; 10], 25, 25).expect("a template");
        assert!(seen.shape_sigma([0.0; DEFINITIONS]) < 1e-4, "{}", seen.shape_sigma([0.0; DEFINITIONS]));
        // A shadow reaching the window's end leaves no template.
        assert!(template(&bands, &[0.06; 10], &[true; 10], 25, 2).is_none());
    }

    #[test]
    fn no_groove_has_no_centre_or_depth() {
        let t = template_of(|tau| 0.1 * tau, 10, 10);
        assert!(t.centre().is_none());
        assert!(t.depth() < 1e-3);
    }
}
