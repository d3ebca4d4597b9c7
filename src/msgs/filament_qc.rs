//! filament_qc_msgs: serde mirrors of our own interface package (`msg/msg/*.msg`), field by field.

use super::geometry_msgs::{Point, Vector3};
use super::std_msgs::Header;
use crate::core::pipeline::model::LayerFlags;
use serde::{Deserialize, Serialize};

/// ROS package name of the messages below.
pub const PACKAGE: &str = "filament_qc_msgs";

/// `filament_qc_msgs/msg/Filament`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Filament {
    pub index: u32,
    pub mean_height: f64,
    pub mean_thickness: f64,
    pub min_thickness: f64,
    pub max_thickness: f64,
    pub deviation_mean: f64,
    pub deviation_min: f64,
    pub deviation_max: f64,
    pub coverage: f64,
    pub confidence: f64,
    pub planned_layer: u32,
    pub flags: u16,
    pub lower: Vec<Point>,
    pub upper: Vec<Point>,
    pub lower_sigma: Vec<f64>,
    pub upper_sigma: Vec<f64>,
    /// Bridged spans of `lower`, flat `[u0, u1, u0, u1, ...]` (metres along the face).
    pub lower_bridged: Vec<f64>,
    pub upper_bridged: Vec<f64>,
}

/// `filament_qc_msgs/msg/FilamentArray`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FilamentArray {
    pub header: Header,
    pub face_origin: Point,
    pub face_u_axis: Vector3,
    pub face_v_axis: Vector3,
    pub face_width: f64,
    pub face_height: f64,
    pub path_z_offset: f64,
    pub filaments: Vec<Filament>,
}

/// `filament_qc_msgs/msg/LayerQuality`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LayerQuality {
    pub layer: u32,
    pub planned_top: f64,
    pub measured_top: f64,
    pub top_error: f64,
    pub planned_thickness: f64,
    pub measured_thickness: f64,
    pub thickness_error: f64,
    pub min_thickness: f64,
    pub max_thickness: f64,
    pub deviation_mean: f64,
    pub deviation_min: f64,
    pub deviation_max: f64,
    pub coverage: f64,
    pub flags: u16,
}

/// The .msg's `FLAG_*` constants are the core's layer flags (tests/ros_msg_layout.rs checks the
/// .msg text against [`LayerFlags::ALL`]).
impl LayerQuality {
    pub const FLAG_NOT_FOUND: u16 = LayerFlags::NOT_FOUND.bits();
    pub const FLAG_THICKNESS: u16 = LayerFlags::THICKNESS.bits();
    pub const FLAG_HEIGHT: u16 = LayerFlags::HEIGHT.bits();
    pub const FLAG_DEVIATION: u16 = LayerFlags::DEVIATION.bits();
    pub const FLAG_LOW_COVERAGE: u16 = LayerFlags::LOW_COVERAGE.bits();
    pub const FLAG_DISCONTINUOUS: u16 = LayerFlags::DISCONTINUOUS.bits();
    pub const FLAG_BULGING: u16 = LayerFlags::BULGING.bits();
}

/// `filament_qc_msgs/msg/QualityReport`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct QualityReport {
    pub header: Header,
    pub planned_layers: u32,
    pub measured_layers: u32,
    pub material_top: f64,
    pub path_z_offset: f64,
    pub thickness_tolerance: f64,
    pub height_tolerance: f64,
    pub deviation_tolerance: f64,
    pub min_coverage: f64,
    pub flags: u16,
    pub layers: Vec<LayerQuality>,
    pub missing_layers: Vec<u32>,
    pub warnings: Vec<String>,
}
