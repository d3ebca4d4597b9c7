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

/// [`PointCloud2`] with its point data borrowed from the payload, to find where it lies.
#[derive(Deserialize)]
struct PointCloud2Shell<'a> {
    header: Header,
    height: u32,
    width: u32,
    fields: Vec<PointField>,
    is_bigendian: bool,
    point_step: u32,
    row_step: u32,
    #[serde(borrow)]
    data: &'a serde_bytes::Bytes,
    is_dense: bool,
}

impl PointCloud2 {
    /// This cloud (its `data` empty, as [`Self::decode_in_place`] gives it) with its point data
    /// `payload[points]`, moved to the front of the payload's buffer instead of copied into a
    /// new one (tens of MB, and as many fresh pages, per scan).
    pub fn with_points_of(self, payload: Vec<u8>, points: std::ops::Range<usize>) -> Self {
        let mut data = payload;
        data.truncate(points.end);
        data.drain(..points.start);
        Self { data, ..self }
    }

    /// Decodes a CDR message without its point data: the cloud with `data` empty, and where in
    /// `payload` the point data lies. The message can then be stored or sent on as it came
    /// while its points are read where they are.
    pub fn decode_in_place(payload: &[u8]) -> Result<(Self, std::ops::Range<usize>), crate::msgs::error::CdrError> {
        let shell: PointCloud2Shell = crate::msgs::cdr::decode_borrowed(payload)?;
        let (at, len) = (shell.data.as_ptr() as usize - payload.as_ptr() as usize, shell.data.len());
        let PointCloud2Shell { header, height, width, fields, is_bigendian, point_step, row_step, is_dense, .. } =
            shell;
        let cloud =
            Self { header, height, width, fields, is_bigendian, point_step, row_step, data: Vec::new(), is_dense };
        Ok((cloud, at..at + len))
    }

    /// The CDR message (encapsulation header included) of this cloud with `len` bytes of point
    /// data written by `fill` in place: a large cloud is laid out once, in the message itself,
    /// instead of in `data` and again when serialized. `self.data` is not used.
    pub fn encode_with_data(
        &self,
        len: usize,
        fill: impl FnOnce(&mut [u8]),
    ) -> Result<Vec<u8>, crate::msgs::error::CdrError> {
        use crate::msgs::error::CdrError;
        let shell = PointCloud2 { data: Vec::new(), ..self.clone() };
        let empty = crate::msgs::cdr::encode(&shell)?;
        // With no data the message ends in the data's u32 length (0; row_step before it keeps
        // it aligned) and the is_dense byte: the points go between the two.
        let Some((head, [0, 0, 0, 0, dense])) = empty.split_last_chunk::<5>() else {
            return Err(CdrError::Encode(format!(
                "unexpected PointCloud2 tail {:?}",
                &empty[empty.len().saturating_sub(5)..]
            )));
        };
        let count = u32::try_from(len)
            .map_err(|_| CdrError::Encode(format!("{len} bytes of point data, more than a CDR sequence holds")))?;
        let mut out = Vec::with_capacity(empty.len() + len);
        out.extend_from_slice(head);
        out.extend_from_slice(&count.to_le_bytes());
        let start = out.len();
        out.resize(start + len, 0);
        fill(&mut out[start..]);
        out.push(*dense);
        Ok(out)
    }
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
