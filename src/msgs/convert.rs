//! Message <-> core conversions: the one place where ROS message types meet the core's own
//! (point-cloud layouts, stamped transforms, print plans). The core never sees a message; the
//! shells call these.

use crate::core::cloud::{self, CloudField, CloudLayout, DecodedCloud};
use crate::core::error::{CloudError, PipelineError};
use crate::core::plan::PrintPlan;
use crate::core::tf::{StampedTransform, TfBuffer};
use crate::msgs::nav_msgs::Path;
use crate::msgs::sensor_msgs::{PointCloud2, PointField};
use crate::msgs::std_msgs::Header;
use crate::msgs::tf2_msgs::TFMessage;

impl PointCloud2 {
    /// The cloud's layout as the core decodes it (the data stays where it is).
    pub fn layout(&self) -> CloudLayout {
        CloudLayout {
            fields: self
                .fields
                .iter()
                .map(|f| CloudField { name: f.name.clone(), offset: f.offset, datatype: f.datatype, count: f.count })
                .collect(),
            height: self.height,
            width: self.width,
            is_bigendian: self.is_bigendian,
            point_step: self.point_step,
            row_step: self.row_step,
        }
    }
}

/// x, y, z of every finite point of a `sensor_msgs/PointCloud2` (see [`cloud::decode_xyz`]).
pub fn decode_cloud(cloud: &PointCloud2) -> Result<DecodedCloud, CloudError> {
    cloud::decode_xyz(&cloud.data, &cloud.layout())
}

/// A cloud of x, y, z, intensity (FLOAT32 little endian, 16 bytes per point), as scanners
/// publish them: one row, `is_dense` false when any point has a NaN.
pub fn encode_xyzi(points: &[[f32; 4]], header: Header) -> PointCloud2 {
    let mut data = Vec::with_capacity(points.len() * 16);
    for p in points {
        for c in p {
            data.extend_from_slice(&c.to_le_bytes());
        }
    }
    let width = u32::try_from(points.len()).unwrap_or(u32::MAX);
    PointCloud2 {
        header,
        height: 1,
        width,
        fields: ["x", "y", "z", "intensity"]
            .iter()
            .zip([0u32, 4, 8, 12])
            .map(|(name, offset)| PointField::new(*name, offset, PointField::FLOAT32, 1))
            .collect(),
        is_bigendian: false,
        point_step: 16,
        row_step: width.saturating_mul(16),
        data,
        is_dense: !points.iter().any(|p| p.iter().any(|c| c.is_nan())),
    }
}

/// The transforms of a `tf2_msgs/TFMessage` as the core's stamped transforms.
pub fn stamped_transforms(msg: &TFMessage) -> impl Iterator<Item = StampedTransform> + '_ {
    msg.transforms.iter().map(|t| StampedTransform {
        parent: t.header.frame_id.clone(),
        child: t.child_frame_id.clone(),
        stamp_ns: t.header.stamp.to_ns(),
        pose: t.transform.to_pose(),
    })
}

/// Stores every transform of `msg` (`is_static` for /tf_static).
pub fn insert_tf(buffer: &mut TfBuffer, msg: &TFMessage, is_static: bool) {
    for t in stamped_transforms(msg) {
        buffer.insert(t, is_static);
    }
}

/// The print plan of a printing path: its poses' heights grouped into layers (see
/// [`PrintPlan::from_path_heights`]).
pub fn print_plan(path: &Path, layer_z_tolerance: f64) -> Result<PrintPlan, PipelineError> {
    let heights: Vec<f64> = path.poses.iter().map(|p| p.pose.position.z).collect();
    PrintPlan::from_path_heights(&heights, layer_z_tolerance)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::builtin_interfaces::Time;

    #[test]
    fn encode_xyzi_round_trips_through_the_core_decoder() {
        let pts = [[1.0, 2.0, 3.0, 0.5], [f32::NAN, 0.0, 0.0, 1.0], [4.0, 5.0, 6.0, 2.0]];
        let header = Header::new(Time { sec: 9, nanosec: 1 }, "scanner");
        let cloud = encode_xyzi(&pts, header.clone());
        assert_eq!((cloud.height, cloud.width, cloud.point_step, cloud.row_step), (1, 3, 16, 48));
        assert!(!cloud.is_dense);
        assert_eq!(cloud.header, header);
        assert_eq!(cloud.fields[3], PointField::new("intensity", 12, PointField::FLOAT32, 1));
        let d = decode_cloud(&cloud).expect("decode");
        assert_eq!(d, DecodedCloud { points: vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]], non_finite: 1, no_return: 0 });
        assert!(encode_xyzi(&pts[..1], header).is_dense);
    }
}
