//! The knobs of a simulated wall, its scene and its scans (all lengths in metres, angles in radians).

use crate::sim::error::SimError;
use serde::{Deserialize, Serialize};

/// Everything that defines one simulated case; [`crate::sim::simulate`] turns it and a seed into
/// a design, a plan, a scanner pose and scans with ground truth.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WallSpec {
    pub name: String,
    /// Design box length along x (the scanned face is y = 0, x in [0, length]).
    pub length: f64,
    /// Design box thickness along y (material at y in [0, thickness]).
    pub thickness: f64,
    /// Planned layers N; the design box is as tall as the planned top of the last one.
    pub layers: usize,
    /// Nominal planned layer height.
    pub layer_height: f64,
    /// Planned layer heights are drawn uniformly in nominal * (1 +- this); 0 = constant.
    pub planned_variation: f64,
    pub boundaries: BoundarySpec,
    pub surface: SurfaceSpec,
    /// Interlayers whose groove fades out over a span of x (discontinuous filaments).
    pub faded_grooves: Vec<FadedGroove>,
    pub scene: SceneSpec,
    pub scanner: ScannerSpec,
    /// Printed layer count of each scan, in scan order (an in-progress series); empty = one
    /// scan of the finished wall.
    pub scans: Vec<usize>,
    /// Which height of each layer the printing path's poses carry.
    #[serde(default)]
    pub path_reference: PathReference,
    /// A slab under the wall (a pallet or steel plate); `None`: the wall stands on the floor.
    #[serde(default)]
    pub bed_plate: Option<BedPlate>,
    /// The layers leave nothing a detector could see (a wall without relief, or a scan far
    /// below the sampling limit): the labels mark every filament with confidence 0.
    #[serde(default)]
    pub hidden_layers: bool,
}

/// The height a layer's printing-path poses carry. Print cells differ: the nozzle tip at the
/// layer top, the layer's centre line, or a tool centre point held some distance above the
/// material. A detector cannot be told which.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PathReference {
    /// z = the planned top of the layer.
    #[default]
    Top,
    /// z = halfway between the planned top of the layer and the one below (the bed for layer 1).
    Centre,
    /// z = the planned top of the layer plus this standoff (metres).
    Standoff(f64),
}

/// A slab on the floor that the wall stands on: its top is the design's bed (z = 0), the
/// floor lies `thickness` lower, and it reaches `margin` beyond the wall's footprint on every side.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BedPlate {
    pub thickness: f64,
    pub margin: f64,
}

/// Where the interlayers (groove bottoms) actually are, relative to the plan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoundarySpec {
    /// Std of each layer's actual thickness around its planned one; boundaries random-walk.
    pub thickness_noise: f64,
    /// Downward shift of the topmost planned boundary through slumping; at planned height z
    /// the shift is `sag_top * (z / H)^sag_exponent`.
    pub sag_top: f64,
    pub sag_exponent: f64,
    /// Amplitude (std along x) of the gentle waviness of each boundary.
    pub waviness: f64,
    /// Wavelength range of the waviness modes.
    pub waviness_wavelength: [f64; 2],
    /// Correlation of a boundary's waviness with the one below (a layer inherits the bed it
    /// was sprayed on); in [0, 1).
    pub waviness_inheritance: f64,
    /// Std of how far each boundary bends up or down at each wall end (within `end_zone`).
    pub end_bend: f64,
    /// Width of the zone at each end where material bulks and boundaries bend.
    pub end_zone: f64,
}

/// The shape of the scanned face: protrusion above the design plane as a function of (x, z).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SurfaceSpec {
    /// Mean protrusion of the face beyond the design plane (positive = more material).
    pub offset: f64,
    /// Std of the per-layer protrusion (filaments of different widths), blended smoothly.
    pub layer_offset_noise: f64,
    /// Extra protrusion at mid-layer over the boundaries (the rounded filament cross-section).
    pub bulge: f64,
    /// Groove depth at every interlayer (and at the bed).
    pub groove_depth: f64,
    /// Groove half-width (distance from the groove bottom to where it ends); capped at 0.45 of
    /// the thinner adjacent layer.
    pub groove_half_width: f64,
    /// Groove cross-section from a sharp V (0) to a rounded cosine trough (1).
    pub groove_roundness: f64,
    /// Flat bottom: this fraction of the groove half-width, on each side of the interlayer,
    /// lies at full depth (a flat-bottomed groove between two flanks); 0 = no flat.
    #[serde(default)]
    pub groove_flat: f64,
    /// Flank exponent: the V/cosine profile raised to this power; 1 = as is, above 1 the
    /// flanks turn concave and the bottom into a cusp.
    #[serde(default = "unit")]
    pub groove_cusp: f64,
    /// Lopsided grooves: the half-width below the interlayer over the one above (the lower
    /// bead's rounded top against the upper bead's pressed underside); 1 = mirror images. Both
    /// flanks keep their shape, stretched apart, and the interlayer stays at the deepest point.
    #[serde(default = "unit")]
    pub groove_skew: f64,
    /// How far the face recedes at the material top, and over what height (rounded top edge).
    pub top_drop: f64,
    pub top_round: f64,
    /// RMS of the spray texture (value noise, two octaves).
    pub texture_amplitude: f64,
    /// Correlation length of the spray texture across z.
    pub texture_correlation: f64,
    /// Correlation length along x divided by the one along z (spray streaks are horizontal: > 1).
    pub texture_aspect: f64,
    /// Extra protrusion at the wall ends from material bulking (decays over `end_zone`).
    pub end_bulk: f64,
    /// Lean of the wall: change of protrusion per metre of height (a dimensionless slope).
    pub lean: f64,
    /// Over what share of each half layer a layer's offset (`layer_offset_noise`) blends into
    /// its neighbour's, from the interlayer: 1 = gently over the whole half layer; small = a
    /// step at the interlayer, each bead standing at its own offset up to the groove (a bead
    /// sprayed wider or narrower than the one below).
    #[serde(default = "unit")]
    pub layer_offset_blend: f64,
}

/// One faded interlayer: between layers `interlayer` and `interlayer + 1` (1-based), over
/// x in [start, end], groove depth and bulge contrast drop to `residual` of their value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FadedGroove {
    pub interlayer: usize,
    pub start: f64,
    pub end: f64,
    /// Length of the smooth transition at each side of the span.
    pub ramp: f64,
    pub residual: f64,
}

/// The surroundings the scanner also sees.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneSpec {
    pub floor: bool,
    /// Distance of the background wall behind the printed wall's back face; 0 = none.
    pub background_distance: f64,
    /// Clutter boxes around the wall (placed so they never hide the scanned face).
    pub clutter_boxes: usize,
    /// Things between the scanner and the face, which hide part of it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub occluders: Vec<Occluder>,
}

/// Something between the scanner and the face: a post, the robot's arm, a hose or a bar
/// close to the wall. An axis-aligned box in the wall frame (metres; the face plane at y = 0,
/// the scanner at y < 0).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Occluder {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

/// The terrestrial laser scanner: where it stands, how it samples, and its errors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScannerSpec {
    /// Distance of the scanner in front of the face plane (it stands at y = -distance).
    pub distance: f64,
    /// Offset along x from the wall centre, as a fraction of the length (kept within the wall).
    pub lateral_offset: f64,
    /// Height of the scanner centre above the bed.
    pub height: f64,
    /// Scanner orientation in the wall frame: yaw about z, then small pitch and roll.
    pub yaw: f64,
    pub pitch: f64,
    pub roll: f64,
    /// Point spacing on the face at its centre; sets the angular step of the grid.
    pub spacing: f64,
    /// Extra angular margin around the wall's angular extent, as a distance on the face.
    pub fov_margin: f64,
    /// Returns beyond this range are lost.
    pub max_range: f64,
    /// Range noise std (Gaussian along the ray).
    pub range_noise: f64,
    /// Angular encoder noise std.
    pub angular_noise: f64,
    /// Fraction of returns lost at random.
    pub dropout_fraction: f64,
    /// Patches without returns on the face (dark wet spots, occluding dust): count and radius.
    pub dropout_patches: usize,
    pub dropout_patch_radius: f64,
    /// Fraction of emitted points whose x, y, z are NaN.
    pub nan_fraction: f64,
    /// Probability that a return next to a range jump mixes foreground and background range.
    pub mixed_pixel_fraction: f64,
    /// Diameter (1/e² of the intensity) of the laser spot where it meets the surface; 0 is an
    /// ideal point. A real spot averages the surface under it: a TLS leaves its aperture 2-7 mm
    /// wide and widens by 0.2-0.5 mrad, so 2-10 mm at a few metres, as wide as a groove's flank.
    #[serde(default)]
    pub beam_diameter: f64,
    /// Error of the reported scanner pose: rotation angle and translation length.
    pub misregistration_angle: f64,
    pub misregistration_offset: f64,
}

fn unit() -> f64 {
    1.0
}

/// Rays beyond which a spec is refused rather than simulated.
pub const MAX_RAYS: f64 = 40e6;

fn check(ok: bool, name: &'static str, value: impl ToString, reason: &'static str) -> Result<(), SimError> {
    if ok {
        Ok(())
    } else {
        Err(SimError::Invalid { name, value: value.to_string(), reason })
    }
}

fn fraction(v: f64, name: &'static str) -> Result<(), SimError> {
    check((0.0..=1.0).contains(&v), name, v, "must be in [0, 1]")
}

fn non_negative(v: f64, name: &'static str) -> Result<(), SimError> {
    check(v >= 0.0, name, v, "must be >= 0 (and not NaN)")
}

impl WallSpec {
    /// Printed layer counts of the scans (the finished wall when none are listed).
    pub fn scan_layers(&self) -> Vec<usize> {
        if self.scans.is_empty() {
            vec![self.layers]
        } else {
            self.scans.clone()
        }
    }

    /// Rejects specs that would be meaningless or would not fit in memory, naming the knob.
    pub fn validate(&self) -> Result<(), SimError> {
        check(self.length > 0.01 && self.length <= 20.0, "length", self.length, "must be in (0.01, 20] m")?;
        check(self.thickness > 0.01 && self.thickness <= 2.0, "thickness", self.thickness, "must be in (0.01, 2] m")?;
        check(self.layers >= 1 && self.layers <= 1000, "layers", self.layers, "must be in [1, 1000]")?;
        check(self.layer_height > 0.005, "layer_height", self.layer_height, "must be > 5 mm")?;
        check(
            (0.0..0.5).contains(&self.planned_variation),
            "planned_variation",
            self.planned_variation,
            "in [0, 0.5)",
        )?;
        for &n in &self.scans {
            check(n >= 1 && n <= self.layers, "scans", n, "printed layer counts must be in [1, layers]")?;
        }
        for o in &self.scene.occluders {
            let ordered = (0..3).all(|i| o.min[i] < o.max[i]);
            check(ordered, "scene.occluders", format!("{o:?}"), "need min < max on every axis")?;
            let between = o.max[1] < 0.0 && o.min[1] > -self.scanner.distance;
            check(
                between,
                "scene.occluders",
                format!("{o:?}"),
                "must lie between the scanner and the face (y in (-distance, 0))",
            )?;
        }
        let b = &self.boundaries;
        for (v, name) in [
            (b.thickness_noise, "boundaries.thickness_noise"),
            (b.sag_top, "boundaries.sag_top"),
            (b.waviness, "boundaries.waviness"),
            (b.end_bend, "boundaries.end_bend"),
            (b.end_zone, "boundaries.end_zone"),
        ] {
            non_negative(v, name)?;
        }
        check(b.sag_exponent > 0.0, "boundaries.sag_exponent", b.sag_exponent, "must be > 0")?;
        check(b.sag_top < 0.8 * self.layer_height * self.layers as f64, "boundaries.sag_top", b.sag_top, "too large")?;
        let [w0, w1] = b.waviness_wavelength;
        check(w0 > 0.0 && w1 >= w0, "boundaries.waviness_wavelength", format!("{w0}..{w1}"), "need 0 < min <= max")?;
        check(
            (0.0..1.0).contains(&b.waviness_inheritance),
            "boundaries.waviness_inheritance",
            b.waviness_inheritance,
            "in [0, 1)",
        )?;
        let s = &self.surface;
        check(s.offset.is_finite() && s.offset.abs() < 0.1, "surface.offset", s.offset, "must be within +-0.1 m")?;
        for (v, name) in [
            (s.layer_offset_noise, "surface.layer_offset_noise"),
            (s.bulge, "surface.bulge"),
            (s.groove_depth, "surface.groove_depth"),
            (s.top_drop, "surface.top_drop"),
            (s.texture_amplitude, "surface.texture_amplitude"),
            (s.end_bulk, "surface.end_bulk"),
        ] {
            check((0.0..0.05).contains(&v), name, v, "must be in [0, 50 mm)")?;
        }
        check(s.lean.abs() < 0.05, "surface.lean", s.lean, "must be within +-0.05")?;
        check(s.groove_half_width > 1e-4, "surface.groove_half_width", s.groove_half_width, "must be > 0.1 mm")?;
        fraction(s.groove_roundness, "surface.groove_roundness")?;
        check((0.0..0.95).contains(&s.groove_flat), "surface.groove_flat", s.groove_flat, "must be in [0, 0.95)")?;
        check((1.0..=4.0).contains(&s.groove_cusp), "surface.groove_cusp", s.groove_cusp, "must be in [1, 4]")?;
        check((0.2..=5.0).contains(&s.groove_skew), "surface.groove_skew", s.groove_skew, "must be in [0.2, 5]")?;
        check(s.top_round > 1e-4, "surface.top_round", s.top_round, "must be > 0.1 mm")?;
        check(s.texture_correlation > 5e-4, "surface.texture_correlation", s.texture_correlation, "must be > 0.5 mm")?;
        check(
            s.texture_aspect > 0.1 && s.texture_aspect < 20.0,
            "surface.texture_aspect",
            s.texture_aspect,
            "in (0.1, 20)",
        )?;
        for f in &self.faded_grooves {
            check(
                f.interlayer >= 1 && f.interlayer < self.layers,
                "faded_grooves.interlayer",
                f.interlayer,
                "in [1, layers)",
            )?;
            check(f.end > f.start, "faded_grooves.end", f.end, "must be > start")?;
            check(f.ramp >= 1e-3, "faded_grooves.ramp", f.ramp, "must be >= 1 mm (fades are smooth)")?;
            fraction(f.residual, "faded_grooves.residual")?;
        }
        non_negative(self.scene.background_distance, "scene.background_distance")?;
        if let PathReference::Standoff(d) = self.path_reference {
            check(d.is_finite() && d.abs() <= 1.0, "path_reference.standoff", d, "must be within +-1 m")?;
        }
        if let Some(p) = self.bed_plate {
            check(
                p.thickness > 0.0 && p.thickness <= 0.3,
                "bed_plate.thickness",
                p.thickness,
                "must be in (0, 0.3] m",
            )?;
            check(p.margin >= 0.0 && p.margin <= 1.0, "bed_plate.margin", p.margin, "must be in [0, 1] m")?;
        }
        self.validate_scanner()
    }

    fn validate_scanner(&self) -> Result<(), SimError> {
        let c = &self.scanner;
        check(c.distance >= 0.3 && c.distance <= 50.0, "scanner.distance", c.distance, "must be in [0.3, 50] m")?;
        check(c.lateral_offset.abs() <= 0.5, "scanner.lateral_offset", c.lateral_offset, "must be within +-0.5")?;
        check(c.height.is_finite() && c.height > 0.05, "scanner.height", c.height, "must be > 5 cm")?;
        for (v, name) in [(c.yaw, "scanner.yaw"), (c.pitch, "scanner.pitch"), (c.roll, "scanner.roll")] {
            check(v.is_finite(), name, v, "must be finite")?;
        }
        check(
            c.pitch.abs() < 0.5 && c.roll.abs() < 0.5,
            "scanner.pitch/roll",
            c.pitch.max(c.roll),
            "must be < 0.5 rad",
        )?;
        check(c.spacing >= 1e-4, "scanner.spacing", c.spacing, "must be >= 0.1 mm")?;
        for (v, name) in [
            (c.fov_margin, "scanner.fov_margin"),
            (c.range_noise, "scanner.range_noise"),
            (c.angular_noise, "scanner.angular_noise"),
            (c.dropout_patch_radius, "scanner.dropout_patch_radius"),
            (c.misregistration_angle, "scanner.misregistration_angle"),
            (c.misregistration_offset, "scanner.misregistration_offset"),
            (c.beam_diameter, "scanner.beam_diameter"),
        ] {
            non_negative(v, name)?;
        }
        check(c.max_range > c.distance, "scanner.max_range", c.max_range, "must exceed scanner.distance")?;
        fraction(c.dropout_fraction, "scanner.dropout_fraction")?;
        fraction(c.nan_fraction, "scanner.nan_fraction")?;
        fraction(c.mixed_pixel_fraction, "scanner.mixed_pixel_fraction")?;
        let extent = (self.length + 2.0 * c.fov_margin + self.thickness) * (self.planned_height() + 2.0 * c.fov_margin);
        let rays = extent / (c.spacing * c.spacing);
        check(rays <= MAX_RAYS, "scanner.spacing", c.spacing, "too many rays for this wall (more than 40 M)")
    }

    /// Rough planned wall height (for sizing checks before the plan is drawn).
    fn planned_height(&self) -> f64 {
        self.layer_height * (1.0 + self.planned_variation) * self.layers as f64
    }
}
