//! Synthetic shotcrete walls and TLS scans of them, with ground-truth filaments.
//!
//! Design frame "wall": the design is the box [0, L] x [0, T] x [0, H]; the scanned face is
//! y = 0 (outward normal -y), so face coordinates are u = x, v = z. Everything is a pure
//! function of a [`WallSpec`] and a seed.

mod boundaries;
pub mod error;
mod labels;
pub mod presets;
pub mod randomised;
pub mod recording;
mod scanner;
mod scene;
mod spec;
mod texture;
mod wall;

pub use labels::{label_us, LABEL_STEP};
pub use randomised::Phenomenon;
pub use spec::{
    BedPlate, BoundarySpec, FadedGroove, Occluder, PathReference, ScannerSpec, SceneSpec, SurfaceSpec, WallSpec,
};

use crate::core::geometry::Pose;
use crate::core::plan::PrintPlan;
use crate::document::ScanFilaments;
use crate::sim::error::SimError;
use boundaries::Boundaries;
use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scanner::{Grid, Patch};
use scene::{Aabb, Scene};
use wall::WallModel;

/// Stamp of the first scan; later scans follow at one layer per `LAYER_TIME_NS`.
const FIRST_STAMP_NS: i64 = 1_700_000_000_000_000_000;
const LAYER_TIME_NS: i64 = 240_000_000_000;
/// Printing-path poses per layer.
const PATH_POSES_PER_LAYER: usize = 5;

/// One simulated case: the design, the plan, where the scanner stood and what it saw.
#[derive(Clone, Debug)]
pub struct SimCase {
    pub name: String,
    /// The design box (design frame, metres); see [`SimCase::design_mesh`].
    pub design_min: [f64; 3],
    pub design_max: [f64; 3],
    /// Planned printing path positions in the wall frame: a few per layer along x at y = T/2,
    /// z = the layer's height in the spec's [`PathReference`], bottom layer first, alternating
    /// direction.
    pub path: Vec<[f64; 3]>,
    /// The true plan: planned layer tops above the bed (what the path encodes, whatever its
    /// reference). A detector must get its plan from `path`, as in a real cell; see
    /// [`SimCase::path_plan`].
    pub plan: PrintPlan,
    /// Path z minus planned layer top, per layer (the truth a path-reference estimate is scored on).
    pub path_z_offsets: Vec<f64>,
    /// From the spec: the layers cannot be seen in these scans (see [`WallSpec::hidden_layers`]).
    pub hidden_layers: bool,
    /// Where the scanner really stood (`p_wall = T * p_scanner`) ...
    pub true_scanner_pose: Pose,
    /// ... and what registration reports (off by the misregistration knobs).
    pub reported_scanner_pose: Pose,
    pub scans: Vec<SimScan>,
}

#[derive(Clone, Debug)]
pub struct SimScan {
    pub stamp_ns: i64,
    pub printed_layers: usize,
    /// x, y, z, intensity in the scanner frame; NaN x, y, z for invalid returns.
    pub points: Vec<[f32; 4]>,
    pub labels: ScanFilaments,
}

impl SimCase {
    /// The design box as a triangle mesh.
    pub fn design_mesh(&self) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        crate::core::design::box_mesh(self.design_min, self.design_max)
    }
}

/// Independent seeds for the parts of a case, so changing the scanner keeps the wall.
fn sub_seed(seed: u64, part: u64) -> u64 {
    let mut h = seed ^ part.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    h = (h ^ (h >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    h = (h ^ (h >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    h ^ (h >> 31)
}

/// Simulates every scan of `spec`; the same spec and seed give the same case bit for bit.
pub fn simulate(spec: &WallSpec, seed: u64) -> Result<SimCase, SimError> {
    simulate_with_model(spec, seed).map(|(case, _)| case)
}

fn simulate_with_model(spec: &WallSpec, seed: u64) -> Result<(SimCase, WallModel), SimError> {
    spec.validate()?;
    let mut wall_rng = ChaCha8Rng::seed_from_u64(sub_seed(seed, 1));
    let boundaries = Boundaries::generate(spec, &mut wall_rng);
    let model = WallModel::generate(spec, boundaries, &mut wall_rng, sub_seed(seed, 2));
    let height = model.boundaries.design_height();
    let true_pose = scanner_pose(spec);
    let reported = misregister(&true_pose, &spec.scanner, &mut ChaCha8Rng::seed_from_u64(sub_seed(seed, 3)));
    let plate = spec.bed_plate.map(|p| Aabb {
        min: [-p.margin, -p.margin, -p.thickness],
        max: [spec.length + p.margin, spec.thickness + p.margin, 0.0],
    });
    let floor_z = plate.map_or(0.0, |p| p.min[2]);
    let mut clutter = clutter_boxes(spec, &mut ChaCha8Rng::seed_from_u64(sub_seed(seed, 4)));
    if floor_z != 0.0 {
        // Clutter stands on the floor, below the plate's top.
        for b in &mut clutter {
            b.max[2] += floor_z;
            b.min[2] = floor_z;
        }
    }
    // Occluders stand where the spec puts them (a post on a plate stands on the plate).
    clutter.extend(spec.scene.occluders.iter().map(|o| Aabb { min: o.min, max: o.max }));
    let background_y =
        (spec.scene.background_distance > 0.0).then_some(spec.thickness + spec.scene.background_distance);

    let path_z = path_heights(spec.path_reference, &model.boundaries.planned_tops);
    let offsets: Vec<f64> = path_z.iter().zip(&model.boundaries.planned_tops).map(|(z, top)| z - top).collect();
    let scans = spec
        .scan_layers()
        .into_iter()
        .enumerate()
        .map(|(i, printed)| {
            let scene = Scene::new(&model, printed, spec.scene.floor, background_y, clutter.clone()).with_plate(plate);
            let grid = scan_grid(spec, &model, &true_pose, printed);
            let scan_seed = sub_seed(seed, 100 + i as u64);
            let patches = dropout_patches(spec, &model, &true_pose, &grid, printed, scan_seed);
            let points = scanner::scan(&scene, &true_pose, &grid, &spec.scanner, &patches, scan_seed);
            let stamp_ns = FIRST_STAMP_NS + printed as i64 * LAYER_TIME_NS;
            SimScan {
                stamp_ns,
                printed_layers: printed,
                points,
                labels: labels::scan_labels(&model.boundaries, printed, stamp_ns, spec.hidden_layers),
            }
        })
        .collect();

    let case = SimCase {
        name: spec.name.clone(),
        design_min: [0.0, 0.0, 0.0],
        design_max: [spec.length, spec.thickness, height],
        path: printing_path(spec, &path_z),
        plan: PrintPlan { layer_tops: model.boundaries.planned_tops.clone() },
        path_z_offsets: offsets,
        hidden_layers: spec.hidden_layers,
        true_scanner_pose: true_pose,
        reported_scanner_pose: reported,
        scans,
    };
    Ok((case, model))
}

fn scanner_pose(spec: &WallSpec) -> Pose {
    let c = &spec.scanner;
    let position = Vector3::new(spec.length * (0.5 + c.lateral_offset), -c.distance, c.height);
    Isometry3::from_parts(Translation3::from(position), UnitQuaternion::from_euler_angles(c.roll, c.pitch, c.yaw))
}

/// The pose registration would report: rotated about a random axis through the scanner and
/// shifted in a random direction.
fn misregister(pose: &Pose, c: &ScannerSpec, rng: &mut ChaCha8Rng) -> Pose {
    let mut random_unit = || {
        let v = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        Unit::try_new(v, 1e-3).unwrap_or(Vector3::x_axis())
    };
    let axis = random_unit();
    let shift = random_unit().into_inner() * c.misregistration_offset;
    let rotation = Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&axis, c.misregistration_angle),
    );
    Isometry3::from_parts(Translation3::from(shift), UnitQuaternion::identity()) * pose * rotation
}

/// The angular grid covering the printed wall plus the margin.
fn scan_grid(spec: &WallSpec, model: &WallModel, pose: &Pose, printed: usize) -> Grid {
    let m = spec.scanner.fov_margin;
    let top = model.boundaries.max_of(printed).max(model.boundaries.design_height());
    let mut corners = Vec::with_capacity(8);
    for x in [-m, spec.length + m] {
        for y in [-model.s_max, spec.thickness] {
            for z in [-m, top + m] {
                corners.push(Point3::new(x, y, z));
            }
        }
    }
    let centre = Point3::new(0.5 * spec.length, 0.0, 0.5 * top);
    Grid::covering(pose, &corners, &centre, spec.scanner.spacing)
}

/// Patches without returns, centred on random points of the printed face.
fn dropout_patches(
    spec: &WallSpec,
    model: &WallModel,
    pose: &Pose,
    grid: &Grid,
    printed: usize,
    seed: u64,
) -> Vec<Patch> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x0070_6174_6368_6573);
    let top = model.boundaries.min_of(printed);
    (0..spec.scanner.dropout_patches)
        .map(|_| {
            let p = Point3::new(rng.random_range(0.0..spec.length), 0.0, rng.random_range(0.0..top));
            let q = pose.inverse_transform_point(&p).coords;
            let (column, row) = grid.cell_of(&q);
            Patch { column, row, radius: spec.scanner.dropout_patch_radius / (q.norm() * grid.step) }
        })
        .collect()
}

/// Clutter on the floor beside and behind the wall, never between the scanner and the face:
/// the scanner stands within x in [0, L], so boxes left of x = 0, right of x = L or behind the
/// face plane cannot hide it.
fn clutter_boxes(spec: &WallSpec, rng: &mut ChaCha8Rng) -> Vec<Aabb> {
    let (l, t) = (spec.length, spec.thickness);
    let behind_max = if spec.scene.background_distance > 0.8 { spec.scene.background_distance - 0.6 } else { 1.5 };
    (0..spec.scene.clutter_boxes)
        .map(|_| {
            let size = [rng.random_range(0.1..0.5), rng.random_range(0.1..0.5), rng.random_range(0.1..0.8)];
            let (x0, y0) = match rng.random_range(0..3) {
                0 => (-0.05 - rng.random_range(0.0..0.3) - size[0], rng.random_range(-1.0..t + 0.5)),
                1 => (l + 0.05 + rng.random_range(0.0..0.3), rng.random_range(-1.0..t + 0.5)),
                _ => (rng.random_range(-0.3..l + 0.3) - 0.5 * size[0], t + 0.1 + rng.random_range(0.0..behind_max)),
            };
            Aabb { min: [x0, y0, 0.0], max: [x0 + size[0], y0 + size[1], size[2]] }
        })
        .collect()
}

/// The z each layer's path poses carry, in the given reference.
fn path_heights(reference: PathReference, planned_tops: &[f64]) -> Vec<f64> {
    match reference {
        PathReference::Top => planned_tops.to_vec(),
        PathReference::Centre => {
            let below = std::iter::once(0.0).chain(planned_tops.iter().copied());
            planned_tops.iter().zip(below).map(|(top, below)| 0.5 * (top + below)).collect()
        }
        PathReference::Standoff(d) => planned_tops.iter().map(|top| top + d).collect(),
    }
}

impl SimCase {
    /// The plan as a detector in a print cell gets it: from the recorded path's z, grouped
    /// into layers as replay and the node group them (`plan.layer_z_tolerance`).
    pub fn path_plan(&self, layer_z_tolerance: f64) -> Result<PrintPlan, crate::core::error::PipelineError> {
        let z: Vec<f64> = self.path.iter().map(|p| p[2]).collect();
        PrintPlan::from_path_heights(&z, layer_z_tolerance)
    }
}

fn printing_path(spec: &WallSpec, path_z: &[f64]) -> Vec<[f64; 3]> {
    let steps = PATH_POSES_PER_LAYER - 1;
    path_z
        .iter()
        .enumerate()
        .flat_map(|(k, &z)| {
            (0..=steps).map(move |i| {
                let f = i as f64 / steps as f64;
                let f = if k % 2 == 0 { f } else { 1.0 - f };
                [f * spec.length, 0.5 * spec.thickness, z]
            })
        })
        .collect()
}

#[cfg(test)]
mod tests;
