//! sensor_msgs: point clouds (the scans) and images (the deviation maps we publish).

use super::std_msgs::Header;
use crate::core::cloud::CloudField;
use serde::{Deserialize, Serialize};

/// `sensor_msgs/msg/PointField`: one channel of a point's binary layout.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PointField {
    pub name: String,
    pub offset: u32,
    pub datatype: u8,
    pub count: u32,
}

/// The datatype codes are the core's ([`CloudField`]); the message only carries them.
impl PointField {
    pub const INT8: u8 = CloudField::INT8;
    pub const UINT8: u8 = CloudField::UINT8;
    pub const INT16: u8 = CloudField::INT16;
    pub const UINT16: u8 = CloudField::UINT16;
    pub const INT32: u8 = CloudField::INT32;
    pub const UINT32: u8 = CloudField::UINT32;
    pub const FLOAT32: u8 = CloudField::FLOAT32;
    pub const FLOAT64: u8 = CloudField::FLOAT64;

    pub fn new(name: impl Into<String>, offset: u32, datatype: u8, count: u32) -> Self {
        Self { name: name.into(), offset, datatype, count }
    }

    /// Bytes of one element of a datatype; `None` for values outside 1..=8.
    pub fn datatype_size(datatype: u8) -> Option<u32> {
        CloudField::datatype_size(datatype)
    }
}

/// `sensor_msgs/msg/PointCloud2`. `data` goes through serde_bytes so CDR reads it as one block
/// instead of element by element.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PointCloud2 {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    pub fields: Vec<PointField>,
    pub is_bigendian: bool,
    pub point_step: u32,
    pub row_step: u32,
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
    pub is_dense: bool,
}

/// `sensor_msgs/msg/Image`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Image {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    pub encoding: String,
    pub is_bigendian: u8,
    pub step: u32,
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
}
