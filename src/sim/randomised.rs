//! The randomised suite: walls drawn from wide ranges of every phenomenon, seeded per wall,
//! one named phenomenon stressed per row.
//!
//! Every wall first draws a base from ranges wider than the presets span: size, layer height,
//! groove shape (cusp or V to rounded, flat-bottomed), depth and width, spray texture, the
//! path's z reference (layer top, layer centre, or a tool-centre standoff above the top, one
//! wall in three each), the scanner's placement, sampling and noise. The phenomenon then
//! pushes one aspect to its own range (see [`ranges`]). Two phenomena have no visible layers
//! at all (`no_relief`, `undersampled`): their labels say nothing can be seen.
//!
//! The ranges are physical guesses, not measurements: they are meant to hold the world's walls
//! with room to spare, so a detector tuned on some seeds is scored on others it has not seen.

use super::spec::{
    BedPlate, BoundarySpec, FadedGroove, Occluder, PathReference, ScannerSpec, SceneSpec, SurfaceSpec, WallSpec,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The stressor a row of the suite is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Phenomenon {
    /// The base draw only.
    Baseline,
    /// Flat-bottomed grooves: a wide flat between two flanks.
    FlatGroove,
    /// Strong spray texture (1.5-2.5 mm RMS).
    Texture,
    /// Planned layer heights varying ±10-30 %, and printed thicknesses straying from them.
    LayerHeights,
    /// One to four grooves fading out over 50-400 mm.
    Fade,
    /// Sag of 0.2-0.7 layer at the top with end bulking and bending.
    Sag,
    /// 2-5 mm point spacing, 1-3 mm range noise, dropouts and NaNs.
    NoisySparse,
    /// Reported scanner pose off by a rotation moving the wall 3-20 mm, and up to 5 mm more.
    Misregistration,
    /// Two to four scans of the wall while it is printed.
    InProgress,
    /// 1.5-3 m long walls.
    LargeWall,
    /// A bed plate (10-60 mm slab, 20-150 mm wider than the footprint) under the wall. Only
    /// here, so that the other rows are not all about the plate.
    BedPlate,
    /// Lopsided grooves: one flank 1.2-3 times as wide as the other. Only here.
    SkewedGroove,
    /// A flat wall without grooves (texture and noise only), with a multi-layer plan.
    NoRelief,
    /// Point spacing 0.8-4 layer heights: far below the sampling limit.
    Undersampled,
    /// A laser spot 2-10 mm wide, averaging the surface under it. Only here (the other rows
    /// see ideal points).
    Footprint,
    /// One to three things between the scanner and the face: posts or the robot's arm
    /// standing 0.15 m to 60 % of the way to the scanner, hiding a strip of layers; and in some
    /// walls a hose or bar lying 15-45 mm in front of the face, inside the C2M crop. Only here.
    Occluded,
    /// Beads standing at their own offsets from the face (2-6 mm std), each up to its groove:
    /// a step at every interlayer, where the other rows blend offsets of 0-2 mm over the whole
    /// layer. Only here.
    SteppedLayers,
    /// Several of the rows above at once, as a real wall has them: each of the visible
    /// stressors (all but the two that hide the layers) joins with probability one in three,
    /// and at least two do. Tests how they interact, which no single row does.
    Combined,
    /// Grooves that barely stand out of the texture: contrast (depth + bulge) 1-2 texture RMS,
    /// texture 0.5-2.5 mm, where the other rows keep it at least 2 RMS. Only here (not among
    /// the combined stressors, whose walls stay as they were).
    LowContrast,
    /// Interlayers wandering at short wavelengths: 1-3 mm std at 30-300 mm (the other rows
    /// wander 0.5-3 mm at 100 mm and more), as a sprayed bead's thickness varies along the
    /// path. Only here.
    Wander,
}

impl Phenomenon {
    /// New rows last: a phenomenon's seeds depend on its place here, and the rows before it
    /// keep theirs.
    pub const ALL: [Phenomenon; 20] = [
        Phenomenon::Baseline,
        Phenomenon::FlatGroove,
        Phenomenon::Texture,
        Phenomenon::LayerHeights,
        Phenomenon::Fade,
        Phenomenon::Sag,
        Phenomenon::NoisySparse,
        Phenomenon::Misregistration,
        Phenomenon::InProgress,
        Phenomenon::LargeWall,
        Phenomenon::BedPlate,
        Phenomenon::SkewedGroove,
        Phenomenon::NoRelief,
        Phenomenon::Undersampled,
        Phenomenon::Footprint,
        Phenomenon::Occluded,
        Phenomenon::SteppedLayers,
        Phenomenon::Combined,
        Phenomenon::LowContrast,
        Phenomenon::Wander,
    ];

    /// The stressors a combined wall draws from: every visible row but the baseline (large_wall
    /// last, as its size is drawn with the base, before the others).
    const COMBINABLE: [Phenomenon; 14] = [
        Phenomenon::FlatGroove,
        Phenomenon::Texture,
        Phenomenon::LayerHeights,
        Phenomenon::Fade,
        Phenomenon::Sag,
        Phenomenon::NoisySparse,
        Phenomenon::Misregistration,
        Phenomenon::InProgress,
        Phenomenon::BedPlate,
        Phenomenon::SkewedGroove,
        Phenomenon::Footprint,
        Phenomenon::Occluded,
        Phenomenon::SteppedLayers,
        Phenomenon::LargeWall,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Phenomenon::Baseline => "baseline",
            Phenomenon::FlatGroove => "flat_groove",
            Phenomenon::Texture => "texture",
            Phenomenon::LayerHeights => "layer_heights",
            Phenomenon::Fade => "fade",
            Phenomenon::Sag => "sag",
            Phenomenon::NoisySparse => "noisy_sparse",
            Phenomenon::Misregistration => "misregistration",
            Phenomenon::InProgress => "in_progress",
            Phenomenon::LargeWall => "large_wall",
            Phenomenon::BedPlate => "bed_plate",
            Phenomenon::SkewedGroove => "skewed_groove",
            Phenomenon::NoRelief => "no_relief",
            Phenomenon::Undersampled => "undersampled",
            Phenomenon::Footprint => "footprint",
            Phenomenon::Occluded => "occluded",
            Phenomenon::SteppedLayers => "stepped_layers",
            Phenomenon::Combined => "combined",
            Phenomenon::LowContrast => "low_contrast",
            Phenomenon::Wander => "wander",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }

    /// No layer can be seen in these walls' scans: a detector must not be confident of any.
    pub fn hides_layers(self) -> bool {
        matches!(self, Phenomenon::NoRelief | Phenomenon::Undersampled)
    }

    fn tag(self) -> u64 {
        0x7261_6e64_0000 + Self::ALL.iter().position(|&p| p == self).unwrap_or(0) as u64
    }
}

/// The ranges every knob is drawn from (uniform unless said), metres unless said.
pub mod ranges {
    pub const LENGTH: [f64; 2] = [0.35, 1.0];
    pub const LARGE_LENGTH: [f64; 2] = [1.5, 3.0];
    pub const THICKNESS: [f64; 2] = [0.12, 0.3];
    pub const LAYER_HEIGHT: [f64; 2] = [0.035, 0.07];
    /// Layer counts; also capped so the wall stays below `MAX_WALL_HEIGHT`.
    pub const LAYERS: [usize; 2] = [8, 30];
    pub const LARGE_LAYERS: [usize; 2] = [12, 25];
    pub const MAX_WALL_HEIGHT: f64 = 1.8;
    /// Fraction of the nominal layer height (the plan).
    pub const PLANNED_VARIATION: [f64; 2] = [0.0, 0.05];
    pub const STRONG_PLANNED_VARIATION: [f64; 2] = [0.1, 0.3];
    /// Std of the printed thickness around the planned one.
    pub const THICKNESS_NOISE: [f64; 2] = [0.0005, 0.002];
    pub const STRONG_THICKNESS_NOISE: [f64; 2] = [0.002, 0.004];
    /// Top sag as a fraction of the layer height, and its exponent over the height.
    pub const SAG_LAYERS: [f64; 2] = [0.0, 0.15];
    pub const STRONG_SAG_LAYERS: [f64; 2] = [0.2, 0.7];
    pub const SAG_EXPONENT: [f64; 2] = [1.0, 2.0];
    pub const END_BULK: [f64; 2] = [0.0, 0.004];
    pub const STRONG_END_BULK: [f64; 2] = [0.004, 0.012];
    pub const END_BEND: [f64; 2] = [0.0, 0.002];
    pub const STRONG_END_BEND: [f64; 2] = [0.002, 0.006];
    pub const END_ZONE: [f64; 2] = [0.04, 0.12];
    pub const WAVINESS: [f64; 2] = [0.0005, 0.003];
    /// `wander`: the waviness's std, and its shortest wavelength (its longest is drawn from
    /// `SHORT_WAVELENGTH`, so every mode is shorter than the other rows' longest).
    pub const STRONG_WAVINESS: [f64; 2] = [0.001, 0.003];
    pub const WANDER_SHORT_WAVELENGTH: [f64; 2] = [0.03, 0.08];
    pub const SHORT_WAVELENGTH: [f64; 2] = [0.1, 0.3];
    pub const LONG_WAVELENGTH: [f64; 2] = [0.6, 2.0];
    pub const WAVINESS_INHERITANCE: [f64; 2] = [0.3, 0.8];
    pub const OFFSET: [f64; 2] = [-0.003, 0.008];
    pub const LAYER_OFFSET_NOISE: [f64; 2] = [0.0, 0.002];
    /// Std of the beads' own offsets in `stepped_layers` (a sprayed bead's width varies with
    /// the nozzle's distance and the mix), and over what share of each half layer from the
    /// interlayer they blend: 0.1-0.5 puts the step within a groove's width of it.
    pub const STEP_OFFSET_NOISE: [f64; 2] = [0.002, 0.006];
    pub const STEP_BLEND: [f64; 2] = [0.1, 0.5];
    pub const BULGE: [f64; 2] = [0.001, 0.005];
    pub const GROOVE_DEPTH: [f64; 2] = [0.002, 0.007];
    /// A groove must stand out of the texture: its contrast (depth + bulge) is at least this
    /// many texture RMS in every row but `low_contrast`, which is about the shallower ones.
    pub const MIN_CONTRAST_OVER_TEXTURE: f64 = 2.0;
    /// `low_contrast`: the contrast in texture RMS, and the share of it the beads' bulge
    /// makes (the rest is the groove's own depth).
    pub const LOW_CONTRAST_OVER_TEXTURE: [f64; 2] = [1.0, 2.0];
    pub const LOW_CONTRAST_BULGE_SHARE: [f64; 2] = [0.2, 0.6];
    pub const GROOVE_HALF_WIDTH: [f64; 2] = [0.004, 0.015];
    pub const GROOVE_ROUNDNESS: [f64; 2] = [0.0, 1.0];
    pub const GROOVE_FLAT: [f64; 2] = [0.0, 0.4];
    pub const WIDE_GROOVE_FLAT: [f64; 2] = [0.4, 0.85];
    pub const WIDE_GROOVE_HALF_WIDTH: [f64; 2] = [0.008, 0.015];
    pub const GROOVE_CUSP: [f64; 2] = [1.0, 2.5];
    /// How many times one flank is as wide as the other (log-uniform, either side the wider):
    /// a bead's rounded top against the next bead's pressed underside. Only in `skewed_groove`.
    pub const GROOVE_SKEW: [f64; 2] = [1.2, 3.0];
    pub const TOP_DROP: [f64; 2] = [0.005, 0.02];
    pub const TOP_ROUND: [f64; 2] = [0.01, 0.03];
    pub const LEAN: [f64; 2] = [-0.003, 0.003];
    /// Texture RMS; the no-relief wall draws from the union of both.
    pub const TEXTURE_RMS: [f64; 2] = [0.0005, 0.0015];
    pub const STRONG_TEXTURE_RMS: [f64; 2] = [0.0015, 0.0025];
    pub const TEXTURE_CORRELATION: [f64; 2] = [0.005, 0.03];
    /// Along-x over along-z correlation length, log-uniform.
    pub const TEXTURE_ASPECT: [f64; 2] = [0.5, 4.0];
    /// Tool-centre standoff above the layer top (one path reference in three).
    pub const PATH_STANDOFF: [f64; 2] = [0.0, 0.15];
    pub const BED_PLATE_THICKNESS: [f64; 2] = [0.01, 0.06];
    pub const BED_PLATE_MARGIN: [f64; 2] = [0.02, 0.15];
    pub const FADES: [usize; 2] = [1, 4];
    pub const FADE_LENGTH: [f64; 2] = [0.05, 0.4];
    pub const FADE_RAMP: [f64; 2] = [0.01, 0.04];
    pub const FADE_RESIDUAL: [f64; 2] = [0.0, 0.15];
    pub const SCANNER_DISTANCE: [f64; 2] = [1.5, 6.0];
    pub const SCANNER_LATERAL: [f64; 2] = [-0.3, 0.3];
    pub const SCANNER_HEIGHT: [f64; 2] = [0.3, 2.0];
    /// Pitch and roll of the scanner (radians).
    pub const SCANNER_TILT: [f64; 2] = [-0.02, 0.02];
    /// How far beyond the wall the scan reaches (floor and plate around it).
    pub const FOV_MARGIN: [f64; 2] = [0.08, 0.3];
    pub const SPACING: [f64; 2] = [0.0008, 0.002];
    pub const SPARSE_SPACING: [f64; 2] = [0.002, 0.005];
    pub const LARGE_SPACING: [f64; 2] = [0.0015, 0.0025];
    /// Spacing of the undersampled case, in layer heights (log-uniform): at least 28 mm, about
    /// a groove's full width or more, so no groove is sampled twice across; at the high end the
    /// scan has only a few dozen points on the face.
    pub const UNDERSAMPLED_SPACING_LAYERS: [f64; 2] = [0.8, 4.0];
    pub const RANGE_NOISE: [f64; 2] = [0.0002, 0.001];
    pub const STRONG_RANGE_NOISE: [f64; 2] = [0.001, 0.003];
    pub const ANGULAR_NOISE: [f64; 2] = [1e-5, 5e-5];
    pub const DROPOUT: [f64; 2] = [0.0, 0.01];
    pub const STRONG_DROPOUT: [f64; 2] = [0.02, 0.08];
    pub const DROPOUT_PATCHES: [usize; 2] = [0, 3];
    pub const STRONG_DROPOUT_PATCHES: [usize; 2] = [2, 8];
    pub const DROPOUT_PATCH_RADIUS: [f64; 2] = [0.005, 0.03];
    pub const NAN: [f64; 2] = [0.0, 0.01];
    pub const STRONG_NAN: [f64; 2] = [0.01, 0.05];
    pub const MIXED_PIXEL: [f64; 2] = [0.0, 0.6];
    /// Laser spot diameter at the face (1/e²): from a narrow-aperture scanner up close to a
    /// wide, long-range one at several metres. Only in `footprint`.
    pub const BEAM_DIAMETER: [f64; 2] = [0.002, 0.01];
    /// Misregistration: a rotation about a random axis through the scanner, drawn as the shift
    /// it causes at the wall (angle = shift / distance: 0.06-0.38 degrees at 3 m), and a
    /// translation. Larger errors would be noticed in the cell before any inspection.
    pub const MISREGISTRATION_SHIFT: [f64; 2] = [0.003, 0.02];
    pub const MISREGISTRATION_OFFSET: [f64; 2] = [0.0, 0.005];
    pub const SCANS: [usize; 2] = [2, 4];
    pub const CLUTTER_BOXES: [usize; 2] = [0, 4];
    /// Occluders per wall (`occluded` only).
    pub const OCCLUDERS: [usize; 2] = [1, 3];
    /// Posts, arms: 40-200 mm across, standing 0.15 m from the face up to 60 % of the way to
    /// the scanner, from the floor to 30-120 % of the wall's height.
    pub const POST_WIDTH: [f64; 2] = [0.04, 0.2];
    pub const POST_NEAREST: f64 = 0.15;
    pub const POST_FARTHEST_SHARE: f64 = 0.6;
    pub const POST_HEIGHT: [f64; 2] = [0.3, 1.2];
    /// One occluder in three is a hose or bar 15-50 mm thick lying 15-45 mm in front of the
    /// face (inside the 50 mm C2M crop), across 20-60 % of the wall.
    pub const NEAR_OCCLUDER_SHARE: f64 = 1.0 / 3.0;
    pub const NEAR_OCCLUDER_THICKNESS: [f64; 2] = [0.015, 0.05];
    pub const NEAR_OCCLUDER_GAP: [f64; 2] = [0.015, 0.045];
    pub const NEAR_OCCLUDER_SPAN: [f64; 2] = [0.2, 0.6];
    pub const BACKGROUND_DISTANCE: [f64; 2] = [1.5, 5.0];
}

use ranges as r;

fn uniform(rng: &mut ChaCha8Rng, range: [f64; 2]) -> f64 {
    if range[1] > range[0] {
        rng.random_range(range[0]..=range[1])
    } else {
        range[0]
    }
}

fn log_uniform(rng: &mut ChaCha8Rng, range: [f64; 2]) -> f64 {
    uniform(rng, [range[0].ln(), range[1].ln()]).exp()
}

fn count(rng: &mut ChaCha8Rng, range: [usize; 2]) -> usize {
    rng.random_range(range[0]..=range[1].max(range[0]))
}

impl WallSpec {
    /// A wall of the randomised suite: the same phenomenon and seed give the same spec.
    pub fn randomised(phenomenon: Phenomenon, seed: u64) -> WallSpec {
        let mut rng = ChaCha8Rng::seed_from_u64(super::sub_seed(seed, phenomenon.tag()));
        let stressors = match phenomenon {
            Phenomenon::Combined => combination(&mut rng),
            p => vec![p],
        };
        let mut s = base(&mut rng, stressors.contains(&Phenomenon::LargeWall));
        s.name = format!("{}#{seed}", phenomenon.name());
        for &p in &stressors {
            stress(&mut s, &mut rng, p);
        }
        // Only in their own rows (and the combined one), like the bed plate, and drawn last, so
        // that adding them left every other knob of every wall as it was.
        for p in stressors {
            late_stress(&mut s, &mut rng, p);
        }
        s
    }
}

/// The stressors of one combined wall: each of [`Phenomenon::COMBINABLE`] with probability
/// one in three, at least two of them, in that list's order (texture before stepped layers,
/// so a later one's groove depth redraw sees the final texture).
fn combination(rng: &mut ChaCha8Rng) -> Vec<Phenomenon> {
    loop {
        let chosen: Vec<Phenomenon> =
            Phenomenon::COMBINABLE.into_iter().filter(|_| rng.random_bool(1.0 / 3.0)).collect();
        if chosen.len() >= 2 {
            return chosen;
        }
    }
}

/// The stressors drawn after all others (see [`WallSpec::randomised`]).
fn late_stress(s: &mut WallSpec, rng: &mut ChaCha8Rng, phenomenon: Phenomenon) {
    match phenomenon {
        Phenomenon::SkewedGroove => {
            let skew = log_uniform(rng, r::GROOVE_SKEW);
            s.surface.groove_skew = if rng.random_bool(0.5) { skew } else { 1.0 / skew };
        }
        Phenomenon::Footprint => s.scanner.beam_diameter = uniform(rng, r::BEAM_DIAMETER),
        Phenomenon::Occluded => s.scene.occluders = occluders(s, rng),
        Phenomenon::SteppedLayers => {
            s.surface.layer_offset_noise = uniform(rng, r::STEP_OFFSET_NOISE);
            s.surface.layer_offset_blend = uniform(rng, r::STEP_BLEND);
        }
        Phenomenon::LowContrast => {
            let t = &mut s.surface;
            t.texture_amplitude = uniform(rng, [r::TEXTURE_RMS[0], r::STRONG_TEXTURE_RMS[1]]);
            let contrast = uniform(rng, r::LOW_CONTRAST_OVER_TEXTURE) * t.texture_amplitude;
            t.bulge = uniform(rng, r::LOW_CONTRAST_BULGE_SHARE) * contrast;
            t.groove_depth = contrast - t.bulge;
        }
        Phenomenon::Wander => {
            let b = &mut s.boundaries;
            b.waviness = uniform(rng, r::STRONG_WAVINESS);
            b.waviness_wavelength = [uniform(rng, r::WANDER_SHORT_WAVELENGTH), uniform(rng, r::SHORT_WAVELENGTH)];
        }
        _ => {}
    }
}

/// Posts (or an arm) standing between the scanner and the face, and sometimes a hose or bar
/// lying just in front of it, across part of the wall at one height.
fn occluders(s: &WallSpec, rng: &mut ChaCha8Rng) -> Vec<Occluder> {
    let height = s.layer_height * s.layers as f64;
    (0..count(rng, r::OCCLUDERS))
        .map(|_| {
            if rng.random_bool(r::NEAR_OCCLUDER_SHARE) {
                let thick = uniform(rng, r::NEAR_OCCLUDER_THICKNESS);
                let back = -uniform(rng, r::NEAR_OCCLUDER_GAP);
                let span = uniform(rng, r::NEAR_OCCLUDER_SPAN) * s.length;
                let x0 = uniform(rng, [-0.1 * s.length, s.length - 0.9 * span]);
                let z0 = uniform(rng, [0.1 * height, 0.9 * height]);
                Occluder { min: [x0, back - thick, z0], max: [x0 + span, back, z0 + thick] }
            } else {
                let (width, depth) = (uniform(rng, r::POST_WIDTH), uniform(rng, r::POST_WIDTH));
                let back = -uniform(rng, [r::POST_NEAREST, r::POST_FARTHEST_SHARE * s.scanner.distance]);
                let x = uniform(rng, [0.1 * s.length, 0.9 * s.length]);
                let top = height * uniform(rng, r::POST_HEIGHT);
                Occluder { min: [x - 0.5 * width, back - depth, -0.1], max: [x + 0.5 * width, back, top] }
            }
        })
        .collect()
}

/// The base draw. Every knob is drawn in a fixed order whatever the phenomenon, so rows differ
/// only where their phenomenon acts.
fn base(rng: &mut ChaCha8Rng, large: bool) -> WallSpec {
    let length = uniform(rng, if large { r::LARGE_LENGTH } else { r::LENGTH });
    let thickness = uniform(rng, r::THICKNESS);
    let layer_height = uniform(rng, r::LAYER_HEIGHT);
    let layer_range = if large { r::LARGE_LAYERS } else { r::LAYERS };
    let fit = ((r::MAX_WALL_HEIGHT / layer_height).floor() as usize).max(layer_range[0]);
    let layers = count(rng, [layer_range[0], layer_range[1].min(fit)]);

    let boundaries = BoundarySpec {
        thickness_noise: uniform(rng, r::THICKNESS_NOISE),
        sag_top: uniform(rng, r::SAG_LAYERS) * layer_height,
        sag_exponent: uniform(rng, r::SAG_EXPONENT),
        waviness: uniform(rng, r::WAVINESS),
        waviness_wavelength: [uniform(rng, r::SHORT_WAVELENGTH), uniform(rng, r::LONG_WAVELENGTH)],
        waviness_inheritance: uniform(rng, r::WAVINESS_INHERITANCE),
        end_bend: uniform(rng, r::END_BEND),
        end_zone: uniform(rng, r::END_ZONE),
    };
    let texture = uniform(rng, r::TEXTURE_RMS);
    let bulge = uniform(rng, r::BULGE);
    let surface = SurfaceSpec {
        offset: uniform(rng, r::OFFSET),
        layer_offset_noise: uniform(rng, r::LAYER_OFFSET_NOISE),
        bulge,
        groove_depth: groove_depth(rng, texture, bulge),
        groove_half_width: uniform(rng, r::GROOVE_HALF_WIDTH),
        groove_roundness: uniform(rng, r::GROOVE_ROUNDNESS),
        groove_flat: uniform(rng, r::GROOVE_FLAT),
        groove_cusp: uniform(rng, r::GROOVE_CUSP),
        groove_skew: 1.0,
        top_drop: uniform(rng, r::TOP_DROP),
        top_round: uniform(rng, r::TOP_ROUND),
        texture_amplitude: texture,
        texture_correlation: uniform(rng, r::TEXTURE_CORRELATION),
        texture_aspect: log_uniform(rng, r::TEXTURE_ASPECT),
        end_bulk: uniform(rng, r::END_BULK),
        lean: uniform(rng, r::LEAN),
        layer_offset_blend: 1.0,
    };
    let path_reference = match rng.random_range(0..3) {
        0 => PathReference::Top,
        1 => PathReference::Centre,
        _ => PathReference::Standoff(uniform(rng, r::PATH_STANDOFF)),
    };
    let background = uniform(rng, r::BACKGROUND_DISTANCE);
    let scene = SceneSpec {
        floor: true,
        background_distance: if rng.random_bool(0.5) { background } else { 0.0 },
        clutter_boxes: count(rng, r::CLUTTER_BOXES),
        occluders: Vec::new(),
    };
    let scanner = ScannerSpec {
        distance: uniform(rng, r::SCANNER_DISTANCE),
        lateral_offset: uniform(rng, r::SCANNER_LATERAL),
        height: uniform(rng, r::SCANNER_HEIGHT),
        yaw: uniform(rng, [0.0, std::f64::consts::TAU]),
        pitch: uniform(rng, r::SCANNER_TILT),
        roll: uniform(rng, r::SCANNER_TILT),
        spacing: uniform(rng, if large { r::LARGE_SPACING } else { r::SPACING }),
        fov_margin: uniform(rng, r::FOV_MARGIN),
        max_range: 30.0,
        range_noise: uniform(rng, r::RANGE_NOISE),
        angular_noise: uniform(rng, r::ANGULAR_NOISE),
        dropout_fraction: uniform(rng, r::DROPOUT),
        dropout_patches: count(rng, r::DROPOUT_PATCHES),
        dropout_patch_radius: uniform(rng, r::DROPOUT_PATCH_RADIUS),
        nan_fraction: uniform(rng, r::NAN),
        mixed_pixel_fraction: uniform(rng, r::MIXED_PIXEL),
        beam_diameter: 0.0,
        misregistration_angle: 0.0,
        misregistration_offset: 0.0,
    };
    WallSpec {
        name: String::new(),
        length,
        thickness,
        layers,
        layer_height,
        planned_variation: uniform(rng, r::PLANNED_VARIATION),
        boundaries,
        surface,
        faded_grooves: Vec::new(),
        scene,
        scanner,
        scans: Vec::new(),
        path_reference,
        bed_plate: None,
        hidden_layers: false,
    }
}

/// Groove depth, at least deep enough that depth + bulge stands out of the texture.
fn groove_depth(rng: &mut ChaCha8Rng, texture: f64, bulge: f64) -> f64 {
    let lo = r::GROOVE_DEPTH[0].max(r::MIN_CONTRAST_OVER_TEXTURE * texture - bulge);
    uniform(rng, [lo.min(r::GROOVE_DEPTH[1]), r::GROOVE_DEPTH[1]])
}

/// Pushes the phenomenon's aspect to its own range.
fn stress(s: &mut WallSpec, rng: &mut ChaCha8Rng, phenomenon: Phenomenon) {
    match phenomenon {
        Phenomenon::Baseline
        | Phenomenon::LargeWall
        | Phenomenon::SkewedGroove
        | Phenomenon::Footprint
        | Phenomenon::Occluded
        | Phenomenon::SteppedLayers
        | Phenomenon::LowContrast
        | Phenomenon::Wander
        | Phenomenon::Combined => {}
        Phenomenon::FlatGroove => {
            s.surface.groove_flat = uniform(rng, r::WIDE_GROOVE_FLAT);
            s.surface.groove_half_width = uniform(rng, r::WIDE_GROOVE_HALF_WIDTH);
        }
        Phenomenon::Texture => {
            s.surface.texture_amplitude = uniform(rng, r::STRONG_TEXTURE_RMS);
            s.surface.groove_depth = groove_depth(rng, s.surface.texture_amplitude, s.surface.bulge);
        }
        Phenomenon::LayerHeights => {
            s.planned_variation = uniform(rng, r::STRONG_PLANNED_VARIATION);
            s.boundaries.thickness_noise = uniform(rng, r::STRONG_THICKNESS_NOISE);
        }
        Phenomenon::Fade => s.faded_grooves = fades(s, rng),
        Phenomenon::Sag => {
            s.boundaries.sag_top = uniform(rng, r::STRONG_SAG_LAYERS) * s.layer_height;
            s.boundaries.sag_exponent = uniform(rng, r::SAG_EXPONENT);
            s.surface.end_bulk = uniform(rng, r::STRONG_END_BULK);
            s.boundaries.end_bend = uniform(rng, r::STRONG_END_BEND);
        }
        Phenomenon::NoisySparse => {
            let c = &mut s.scanner;
            c.spacing = uniform(rng, r::SPARSE_SPACING);
            c.range_noise = uniform(rng, r::STRONG_RANGE_NOISE);
            c.dropout_fraction = uniform(rng, r::STRONG_DROPOUT);
            c.dropout_patches = count(rng, r::STRONG_DROPOUT_PATCHES);
            c.nan_fraction = uniform(rng, r::STRONG_NAN);
        }
        Phenomenon::Misregistration => {
            s.scanner.misregistration_angle = uniform(rng, r::MISREGISTRATION_SHIFT) / s.scanner.distance;
            s.scanner.misregistration_offset = uniform(rng, r::MISREGISTRATION_OFFSET);
        }
        Phenomenon::InProgress => s.scans = in_progress_scans(s.layers, rng),
        Phenomenon::BedPlate => {
            s.bed_plate = Some(BedPlate {
                thickness: uniform(rng, r::BED_PLATE_THICKNESS),
                margin: uniform(rng, r::BED_PLATE_MARGIN),
            });
        }
        Phenomenon::NoRelief => {
            let t = &mut s.surface;
            t.groove_depth = 0.0;
            t.bulge = 0.0;
            t.layer_offset_noise = 0.0;
            t.texture_amplitude = uniform(rng, [r::TEXTURE_RMS[0], r::STRONG_TEXTURE_RMS[1]]);
            s.hidden_layers = true;
        }
        Phenomenon::Undersampled => {
            s.scanner.spacing = log_uniform(rng, r::UNDERSAMPLED_SPACING_LAYERS) * s.layer_height;
            s.hidden_layers = true;
        }
    }
}

/// One to four fades on distinct interlayers, each inside the wall.
fn fades(s: &WallSpec, rng: &mut ChaCha8Rng) -> Vec<FadedGroove> {
    let n = count(rng, r::FADES).min(s.layers.saturating_sub(1));
    let mut interlayers: Vec<usize> = (1..s.layers).collect();
    (0..n)
        .map(|_| {
            let interlayer = interlayers.swap_remove(rng.random_range(0..interlayers.len()));
            let ramp = uniform(rng, r::FADE_RAMP);
            let length = uniform(rng, r::FADE_LENGTH).min(s.length - 2.0 * ramp);
            let start = uniform(rng, [ramp, s.length - ramp - length]);
            let residual = uniform(rng, r::FADE_RESIDUAL);
            FadedGroove { interlayer, start, end: start + length, ramp, residual }
        })
        .collect()
}

/// Two to four scans at increasing printed layer counts; the last one is the finished wall
/// half of the time.
fn in_progress_scans(layers: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
    let n = count(rng, r::SCANS).min(layers.saturating_sub(1)).max(1);
    let finished = rng.random_bool(0.5);
    let mut counts: Vec<usize> = Vec::new();
    while counts.len() < n {
        let c = rng.random_range(2..=layers.max(2));
        if !counts.contains(&c) {
            counts.push(c);
        }
    }
    if finished && !counts.contains(&layers) {
        counts[0] = layers;
    }
    counts.sort_unstable();
    counts
}

#[cfg(test)]
mod tests;
