//! Our point type and `sensor_msgs/PointCloud2` decoding: fields, offsets, datatypes and
//! endianness are read from the message, never assumed.

use crate::error::CloudError;
use crate::msgs::sensor_msgs::PointCloud2;

/// The points of one cloud, scanner frame, metres. Non-finite points are dropped and counted.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DecodedCloud {
    pub points: Vec<[f32; 3]>,
    pub non_finite: usize,
}

pub fn decode_xyz(cloud: &PointCloud2) -> Result<DecodedCloud, CloudError> {
    let _ = cloud;
    unimplemented!("cloud")
}
