//! CDR encapsulation of ROS 2 messages: the 4-byte header plus plain CDR, both byte orders.
//!
//! Payloads come from files and the network, so decoding is total: every input gives a value or
//! an error, and allocations are bounded by the payload length (a sequence or byte-array length
//! prefix larger than the remaining bytes fails at the first missing element).

use crate::msgs::error::CdrError;
use byteorder::{BigEndian, LittleEndian};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// Encapsulation header of the payloads we write: CDR little endian, no options.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Decodes one serialized message. Alignment is counted from the end of the encapsulation
/// header, as rmw does. Trailing bytes (rmw pads to 4) are ignored.
pub fn decode<T: DeserializeOwned>(payload: &[u8]) -> Result<T, CdrError> {
    decode_borrowed(payload)
}

/// Like [`decode`], for types that borrow from the payload (`&serde_bytes::Bytes` fields), so
/// that a large blob can be checked without being copied.
pub fn decode_borrowed<'a, T: Deserialize<'a>>(payload: &'a [u8]) -> Result<T, CdrError> {
    let Some((header, body)) = payload.split_first_chunk::<4>() else {
        return Err(CdrError::TooShort { len: payload.len() });
    };
    let result = match (header[0], header[1]) {
        (0x00, 0x00) => cdr_encoding::from_bytes::<T, BigEndian>(body),
        (0x00, 0x01) => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        (a, b) => return Err(CdrError::Encapsulation(a, b)),
    };
    result.map(|(value, _consumed)| value).map_err(|e| CdrError::Decode { len: payload.len(), reason: e.to_string() })
}

/// Serializes a message as CDR little endian with its encapsulation header.
pub fn encode<T: Serialize>(value: &T) -> Result<Vec<u8>, CdrError> {
    encode_with_capacity(value, 256)
}

/// Like [`encode`], reserving `capacity` bytes up front so that large messages (clouds,
/// images) are written without the buffer growing and copying itself several times.
pub fn encode_with_capacity<T: Serialize>(value: &T, capacity: usize) -> Result<Vec<u8>, CdrError> {
    let mut out = Vec::with_capacity(capacity.saturating_add(CDR_LE_HEADER.len()));
    out.extend_from_slice(&CDR_LE_HEADER);
    cdr_encoding::to_writer::<T, LittleEndian, _>(&mut out, value).map_err(|e| CdrError::Encode(e.to_string()))?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::builtin_interfaces::Time;
    use crate::msgs::geometry_msgs::{Point, Pose, PoseStamped, Quaternion};
    use crate::msgs::nav_msgs::Path;
    use crate::msgs::sensor_msgs::{PointCloud2, PointField};
    use crate::msgs::std_msgs::Header;
    use proptest::prelude::*;

    fn header() -> Header {
        Header::new(Time { sec: 1, nanosec: 2 }, "ab")
    }

    #[test]
    fn header_bytes_match_hand_written_cdr() {
        let bytes = encode(&header()).expect("encode");
        #[rustfmt::skip]
        let expected = [
            0x00, 0x01, 0x00, 0x00, // encapsulation: CDR LE
            0x01, 0x00, 0x00, 0x00, // sec
            0x02, 0x00, 0x00, 0x00, // nanosec
            0x03, 0x00, 0x00, 0x00, b'a', b'b', 0x00, // "ab" with NUL, length 3
        ];
        assert_eq!(bytes, expected);
        assert_eq!(decode::<Header>(&bytes).expect("decode"), header());
    }

    #[test]
    fn alignment_counts_from_after_the_encapsulation_header() {
        // A Pose after a 7-byte header string needs padding to 8 relative to the body start.
        let msg = PoseStamped {
            header: Header::new(Time::default(), "w"),
            pose: Pose { position: Point { x: 1.5, y: 0.0, z: 0.0 }, orientation: Quaternion::default() },
        };
        let bytes = encode(&msg).expect("encode");
        // body: 4 sec + 4 nanosec + 4 len + "w\0" = 14 -> pad to 16, then x.
        assert_eq!(&bytes[4 + 16..4 + 24], &1.5f64.to_le_bytes());
        assert_eq!(decode::<PoseStamped>(&bytes).expect("decode"), msg);
    }

    #[test]
    fn big_endian_payload_decodes() {
        #[rustfmt::skip]
        let be = [
            0x00, 0x00, 0x00, 0x00,
            0x00, 0x00, 0x00, 0x01,
            0x00, 0x00, 0x00, 0x02,
            0x00, 0x00, 0x00, 0x03, b'a', b'b', 0x00,
        ];
        assert_eq!(decode::<Header>(&be).expect("decode"), header());
    }

    #[test]
    fn bad_headers_are_errors_naming_the_bytes() {
        assert_eq!(decode::<Header>(&[0, 1]), Err(CdrError::TooShort { len: 2 }));
        let err = decode::<Header>(&[0x00, 0x03, 0, 0, 1, 0, 0, 0]).expect_err("PL_CDR_LE");
        assert_eq!(err, CdrError::Encapsulation(0x00, 0x03));
        assert!(err.to_string().contains("0x00 0x03"), "{err}");
    }

    #[test]
    fn truncated_payloads_are_errors() {
        let cloud = PointCloud2 {
            header: header(),
            height: 1,
            width: 2,
            fields: vec![PointField::new("x", 0, PointField::FLOAT32, 1)],
            point_step: 4,
            row_step: 8,
            data: vec![1, 2, 3, 4, 5, 6, 7, 8],
            ..Default::default()
        };
        let bytes = encode(&cloud).expect("encode");
        assert_eq!(decode::<PointCloud2>(&bytes).expect("full"), cloud);
        for cut in 0..bytes.len() - 1 {
            assert!(decode::<PointCloud2>(&bytes[..cut]).is_err(), "cut at {cut} decoded");
        }
    }

    #[test]
    fn an_owned_cloud_keeps_its_buffer_and_decodes_as_a_borrowed_one() {
        let cloud = PointCloud2 {
            header: header(),
            height: 1,
            width: 3,
            fields: vec![PointField::new("x", 0, PointField::FLOAT32, 1)],
            point_step: 4,
            row_step: 12,
            data: (1..=12).collect(),
            is_dense: true,
            ..Default::default()
        };
        let le = encode(&cloud).expect("encode");
        let mut be = vec![0x00, 0x00, 0x00, 0x00];
        cdr_encoding::to_writer::<_, BigEndian, _>(&mut be, &cloud).expect("encode BE");
        for bytes in [le, be] {
            let buffer = bytes.as_ptr();
            let owned = |bytes: Vec<u8>| {
                let (shell, points) = PointCloud2::decode_in_place(&bytes).expect("in place");
                shell.with_points_of(bytes, points)
            };
            assert_eq!(owned(bytes.clone()), cloud);
            assert_eq!(owned(bytes.clone()), decode::<PointCloud2>(&bytes).expect("borrowed"));
            // The point data was moved within the payload's allocation, not copied out of it.
            let moved = owned(bytes);
            assert!(std::ptr::eq(moved.data.as_ptr(), buffer));
        }
        let bytes = encode(&cloud).expect("encode");
        for cut in 0..bytes.len() - 1 {
            assert!(PointCloud2::decode_in_place(&bytes[..cut]).is_err(), "cut at {cut} decoded");
        }
    }

    #[test]
    fn huge_sequence_length_fails_fast() {
        // Path with 0xFFFF_FFF0 poses announced and none present: must fail, not allocate.
        let mut bytes = encode(&Path { header: header(), poses: vec![] }).expect("encode");
        let n = bytes.len();
        bytes[n - 4..].copy_from_slice(&0xFFFF_FFF0u32.to_le_bytes());
        assert!(matches!(decode::<Path>(&bytes), Err(CdrError::Decode { .. })));
        // Same for the byte blob of a cloud: the fields before `data`, then a 4 GiB length.
        let mut bytes = encode(&(header(), 0u32, 0u32, Vec::<PointField>::new(), false, 0u32, 0u32)).expect("encode");
        bytes.extend_from_slice(&u32::MAX.to_le_bytes());
        bytes.extend_from_slice(&[1, 2, 3]);
        assert!(matches!(decode::<PointCloud2>(&bytes), Err(CdrError::Decode { .. })));
    }

    proptest! {
        #[test]
        fn garbage_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..256)) {
            let _ = decode::<PointCloud2>(&bytes);
            let _ = decode::<Path>(&bytes);
            let _ = decode::<crate::msgs::tf2_msgs::TFMessage>(&bytes);
            let _ = decode::<crate::msgs::sensor_msgs::Image>(&bytes);
        }

        #[test]
        fn header_round_trips(sec in any::<i32>(), nanosec in any::<u32>(), frame in "[a-z_/]{0,20}") {
            let h = Header::new(Time { sec, nanosec }, frame);
            prop_assert_eq!(decode::<Header>(&encode(&h).expect("encode")).expect("decode"), h);
        }
    }
}
