//! Named walls: the paper's wall, the shipped demo, and the cases of the accuracy suite.
//!
//! Groove shape and texture change from case to case, so the suite does not reward a
//! detector tuned to one look.

use super::spec::{BoundarySpec, FadedGroove, PathReference, ScannerSpec, SceneSpec, SurfaceSpec, WallSpec};

impl WallSpec {
    /// The wall of Mawas et al. 2023: 0.43 x 1.685 m, 29 layers of 58.1 mm, scanned at 1 mm.
    pub fn paper() -> Self {
        Self {
            name: "paper".into(),
            length: 0.43,
            thickness: 0.2,
            layers: 29,
            layer_height: 0.0581,
            planned_variation: 0.0,
            boundaries: BoundarySpec {
                thickness_noise: 0.0015,
                sag_top: 0.008,
                sag_exponent: 1.0,
                waviness: 0.002,
                waviness_wavelength: [0.15, 0.8],
                waviness_inheritance: 0.6,
                end_bend: 0.002,
                end_zone: 0.06,
            },
            surface: SurfaceSpec {
                offset: 0.004,
                layer_offset_noise: 0.0015,
                bulge: 0.003,
                groove_depth: 0.004,
                groove_half_width: 0.008,
                groove_roundness: 0.5,
                groove_flat: 0.0,
                groove_cusp: 1.0,
                groove_skew: 1.0,
                top_drop: 0.012,
                top_round: 0.02,
                texture_amplitude: 0.001,
                texture_correlation: 0.012,
                texture_aspect: 2.0,
                end_bulk: 0.004,
                lean: 0.002,
                layer_offset_blend: 1.0,
            },
            faded_grooves: Vec::new(),
            scene: SceneSpec { floor: true, background_distance: 3.0, clutter_boxes: 2, occluders: Vec::new() },
            scanner: ScannerSpec {
                distance: 3.0,
                lateral_offset: 0.15,
                height: 1.0,
                yaw: 2.2,
                pitch: 0.012,
                roll: -0.007,
                spacing: 0.001,
                fov_margin: 0.1,
                max_range: 30.0,
                range_noise: 0.0005,
                angular_noise: 2e-5,
                dropout_fraction: 0.002,
                dropout_patches: 2,
                dropout_patch_radius: 0.015,
                nan_fraction: 0.005,
                mixed_pixel_fraction: 0.3,
                beam_diameter: 0.0,
                misregistration_angle: 0.0,
                misregistration_offset: 0.0,
            },
            scans: Vec::new(),
            path_reference: PathReference::Top,
            bed_plate: None,
            hidden_layers: false,
        }
    }

    /// The shipped demo: 10 layers at 1.5 mm spacing (one scan of ~0.17 M points), with
    /// clutter and one faded groove.
    pub fn demo() -> Self {
        let mut s = Self::paper();
        s.name = "demo".into();
        s.layers = 10;
        s.boundaries.sag_top = 0.004;
        s.faded_grooves = vec![FadedGroove { interlayer: 6, start: 0.12, end: 0.26, ramp: 0.03, residual: 0.05 }];
        s.scene.clutter_boxes = 3;
        s.scanner.distance = 2.5;
        s.scanner.height = 0.8;
        s.scanner.spacing = 0.0015;
        s.scanner.fov_margin = 0.05;
        s
    }
}

/// Paper-like wall, nominal conditions.
pub fn nominal() -> WallSpec {
    let mut s = WallSpec::paper();
    s.name = "nominal".into();
    s
}

/// Planned layer heights varying by +-20 %, sharper grooves, finer texture.
pub fn planned_variation() -> WallSpec {
    let mut s = WallSpec::paper();
    s.name = "planned_variation".into();
    s.planned_variation = 0.2;
    s.surface.groove_roundness = 0.2;
    s.surface.groove_half_width = 0.006;
    s.surface.texture_correlation = 0.006;
    s
}

/// Half a layer of sag at the top, strong bulking and bending at both ends.
pub fn sag_and_bulking() -> WallSpec {
    let mut s = WallSpec::paper();
    s.name = "sag_and_bulking".into();
    s.boundaries.sag_top = 0.5 * s.layer_height;
    s.boundaries.sag_exponent = 1.3;
    s.boundaries.end_bend = 0.004;
    s.boundaries.end_zone = 0.09;
    s.surface.end_bulk = 0.008;
    s.surface.groove_roundness = 0.8;
    s.surface.texture_amplitude = 0.0015;
    s
}

/// Discontinuous filaments: grooves fade out on three interlayers.
pub fn faded() -> WallSpec {
    let mut s = WallSpec::paper();
    s.name = "faded".into();
    s.faded_grooves = vec![
        FadedGroove { interlayer: 7, start: 0.05, end: 0.2, ramp: 0.03, residual: 0.05 },
        FadedGroove { interlayer: 15, start: 0.22, end: 0.43, ramp: 0.04, residual: 0.0 },
        FadedGroove { interlayer: 22, start: 0.1, end: 0.3, ramp: 0.02, residual: 0.1 },
    ];
    s.surface.groove_roundness = 0.9;
    s.surface.texture_amplitude = 0.0012;
    s.surface.texture_correlation = 0.02;
    s
}

/// Sparse and noisy: 2 mm spacing, 2 mm range noise, more dropouts and NaNs, coarse texture.
pub fn noisy_sparse() -> WallSpec {
    let mut s = WallSpec::paper();
    s.name = "noisy_sparse".into();
    s.scanner.spacing = 0.002;
    s.scanner.range_noise = 0.002;
    s.scanner.angular_noise = 5e-5;
    s.scanner.dropout_fraction = 0.05;
    s.scanner.dropout_patches = 6;
    s.scanner.dropout_patch_radius = 0.03;
    s.scanner.nan_fraction = 0.03;
    s.scanner.mixed_pixel_fraction = 0.6;
    s.surface.groove_roundness = 0.3;
    s.surface.texture_amplitude = 0.002;
    s.surface.texture_correlation = 0.025;
    s
}

/// The reported scanner pose is off by 0.3 degrees and 2 mm.
pub fn misregistration() -> WallSpec {
    let mut s = WallSpec::paper();
    s.name = "misregistration".into();
    s.scanner.misregistration_angle = 0.3_f64.to_radians();
    s.scanner.misregistration_offset = 0.002;
    s.surface.groove_roundness = 0.6;
    s
}

/// In-progress series: the same wall scanned after 10, 20 and 29 layers.
pub fn in_progress() -> WallSpec {
    let mut s = WallSpec::paper();
    s.name = "in_progress".into();
    s.scans = vec![10, 20, 29];
    s.surface.texture_aspect = 3.0;
    s
}

/// A large wall, 2 x 1.2 m (20 layers of 60 mm), scanned from 4 m.
pub fn large_wall() -> WallSpec {
    let mut s = WallSpec::paper();
    s.name = "large_wall".into();
    s.length = 2.0;
    s.layers = 20;
    s.layer_height = 0.06;
    s.boundaries.waviness = 0.003;
    s.boundaries.waviness_wavelength = [0.3, 2.5];
    s.scanner.distance = 4.0;
    s.scanner.lateral_offset = -0.2;
    s.scanner.height = 1.2;
    s.surface.groove_roundness = 0.4;
    s.surface.texture_correlation = 0.015;
    s
}

/// Every case of the accuracy suite, in a fixed order.
pub fn accuracy_suite() -> Vec<WallSpec> {
    vec![
        nominal(),
        planned_variation(),
        sag_and_bulking(),
        faded(),
        noisy_sparse(),
        misregistration(),
        in_progress(),
        large_wall(),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid_and_distinct() {
        let mut all = accuracy_suite();
        all.push(WallSpec::paper());
        all.push(WallSpec::demo());
        for s in &all {
            assert_eq!(s.validate(), Ok(()), "{}", s.name);
        }
        let mut names: Vec<&str> = all.iter().map(|s| s.name.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), all.len());
        assert!((WallSpec::paper().layer_height * 29.0 - 1.685).abs() < 1e-3);
    }
}
