//! The PointCloud2 decoder on a layout the fuzzer controls directly. The message-level path
//! (CDR bytes to a cloud) is [`super::cdr_messages`]; here the sizes, steps and fields are read
//! straight from the input, so that absurd claims (width x height = 2^40, offsets past the
//! point, row_step below width x point_step) are reached at once rather than through CDR.

use crate::core::cloud::{decode_xyz, CloudField, CloudLayout};

/// Little-endian numbers off the front of the input; zero once it runs out.
struct Take<'a>(&'a [u8]);

impl Take<'_> {
    fn byte(&mut self) -> u8 {
        let (first, rest) = self.0.split_first().map_or((0, &[][..]), |(b, r)| (*b, r));
        self.0 = rest;
        first
    }

    fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.byte(), self.byte(), self.byte(), self.byte()])
    }
}

/// Field names the fuzzer picks from: the three the decoder needs, a common extra, a stranger.
const NAMES: [&str; 5] = ["x", "y", "z", "intensity", "rgb"];

/// Input: height, width, point_step, row_step (u32 LE each), an endianness byte, a field count
/// byte (at most 8), per field a name byte, offset (u32), datatype byte and count byte; the
/// rest is the point data.
pub fn point_cloud_layout(input: &[u8]) {
    let mut t = Take(input);
    let (height, width, point_step, row_step) = (t.u32(), t.u32(), t.u32(), t.u32());
    let is_bigendian = t.byte() & 1 == 1;
    let n_fields = t.byte() % 9;
    let fields = (0..n_fields)
        .map(|_| {
            let name = NAMES[usize::from(t.byte()) % NAMES.len()];
            CloudField::new(name, t.u32(), t.byte(), u32::from(t.byte()))
        })
        .collect();
    let layout = CloudLayout { fields, height, width, is_bigendian, point_step, row_step };
    if let Ok(cloud) = decode_xyz(t.0, &layout) {
        // What the decoder promises: no more points than the cloud declares, none dropped twice.
        let declared = u64::from(width) * u64::from(height);
        let accounted = (cloud.points.len() + cloud.non_finite + cloud.no_return) as u64;
        assert_eq!(accounted, declared, "points kept + dropped must equal width x height");
        assert!(cloud.points.iter().all(|p| p.iter().all(|c| c.is_finite()) && *p != [0.0; 3]));
    }
}
