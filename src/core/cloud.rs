//! Our point type and point-cloud decoding over bytes and a layout (what `sensor_msgs/
//! PointCloud2` describes: fields, offsets, datatypes, endianness, steps), never assumed. The
//! message shell hands over the layout and borrows the data, so nothing is copied before here.

use crate::core::error::CloudError;
use rayon::prelude::*;

/// One field of a point: where it sits and how it is stored (`sensor_msgs/PointField`'s values).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct CloudField {
    pub name: String,
    pub offset: u32,
    pub datatype: u8,
    pub count: u32,
}

impl CloudField {
    pub const INT8: u8 = 1;
    pub const UINT8: u8 = 2;
    pub const INT16: u8 = 3;
    pub const UINT16: u8 = 4;
    pub const INT32: u8 = 5;
    pub const UINT32: u8 = 6;
    pub const FLOAT32: u8 = 7;
    pub const FLOAT64: u8 = 8;

    pub fn new(name: impl Into<String>, offset: u32, datatype: u8, count: u32) -> Self {
        Self { name: name.into(), offset, datatype, count }
    }

    /// Bytes of one number of `datatype`; `None` for a code that is not a number type.
    pub fn datatype_size(datatype: u8) -> Option<u32> {
        match datatype {
            Self::INT8 | Self::UINT8 => Some(1),
            Self::INT16 | Self::UINT16 => Some(2),
            Self::INT32 | Self::UINT32 | Self::FLOAT32 => Some(4),
            Self::FLOAT64 => Some(8),
            _ => None,
        }
    }
}

/// How the points of a cloud are laid out in its bytes, as declared by its producer.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct CloudLayout {
    pub fields: Vec<CloudField>,
    pub height: u32,
    pub width: u32,
    pub is_bigendian: bool,
    pub point_step: u32,
    pub row_step: u32,
}

/// The points of one cloud, scanner frame, metres. Non-finite points and "no return" points
/// are dropped and counted.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DecodedCloud {
    pub points: Vec<[f32; 3]>,
    pub non_finite: usize,
    /// Points exactly at (0, 0, 0): lidar drivers write these for beams without a return (a
    /// scanner cannot measure a point at its own origin, inside its minimum range).
    pub no_return: usize,
}

/// Points per parallel block: large enough that rayon's overhead vanishes, small enough that
/// two cores share a 5M-point scan evenly.
const BLOCK_POINTS: usize = 1 << 16;

/// Where and how one coordinate sits inside a point.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Slot {
    offset: usize,
    datatype: u8,
}

/// The validated layout of a cloud's x, y, z.
#[derive(Clone, Copy, Debug)]
struct Layout {
    xyz: [Slot; 3],
    big_endian: bool,
    point_step: usize,
    row_step: usize,
    width: usize,
    height: usize,
}

/// Decodes x, y, z of every point in row-major order, dropping points with a non-finite
/// coordinate. Row padding (`row_step > width * point_step`) and extra fields are skipped.
pub fn decode_xyz(data: &[u8], cloud: &CloudLayout) -> Result<DecodedCloud, CloudError> {
    let layout = layout(cloud, data.len())?;
    let n = layout.width * layout.height;
    let mut points = vec![[0.0f32; 3]; n];
    let blocks = blocks(data, &layout);
    let all_f32_le = layout.xyz.iter().all(|s| s.datatype == CloudField::FLOAT32) && !layout.big_endian;
    let kept = if all_f32_le {
        let [ox, oy, oz] = layout.xyz.map(|s| s.offset);
        decode_blocks(blocks, &mut points, layout.point_step, |p| [f32_le(p, ox), f32_le(p, oy), f32_le(p, oz)])
    } else {
        let [sx, sy, sz] = layout.xyz;
        let be = layout.big_endian;
        decode_blocks(blocks, &mut points, layout.point_step, |p| {
            [read_as_f32(p, sx, be), read_as_f32(p, sy, be), read_as_f32(p, sz, be)]
        })
    };
    let no_return = kept.iter().map(|b| b.2).sum();
    let total_kept = compact(&mut points, &kept);
    Ok(DecodedCloud { points, non_finite: n - total_kept - no_return, no_return })
}

/// Checks fields, steps and data length against each other, so decoding can index freely.
fn layout(cloud: &CloudLayout, data_len: usize) -> Result<Layout, CloudError> {
    let names = || cloud.fields.iter().map(|f| f.name.as_str()).collect::<Vec<_>>().join(", ");
    let point_step = cloud.point_step;
    let mut xyz = [Slot { offset: 0, datatype: 0 }; 3];
    for (slot, name) in xyz.iter_mut().zip(["x", "y", "z"]) {
        let field = cloud
            .fields
            .iter()
            .find(|f| f.name == name)
            .ok_or_else(|| CloudError::MissingField(name, format!("[{}]", names())))?;
        let size = CloudField::datatype_size(field.datatype)
            .ok_or_else(|| CloudError::BadDatatype { name: field.name.clone(), datatype: field.datatype })?;
        if u64::from(field.offset) + u64::from(size) > u64::from(point_step) && point_step != 0 {
            return Err(CloudError::FieldOutOfPoint {
                name: field.name.clone(),
                offset: field.offset,
                size,
                point_step,
            });
        }
        *slot = Slot { offset: field.offset as usize, datatype: field.datatype };
    }
    if point_step == 0 {
        return Err(CloudError::ZeroPointStep);
    }
    let (width, height, row_step) = (cloud.width, cloud.height, cloud.row_step);
    if u64::from(row_step) < u64::from(width) * u64::from(point_step) {
        return Err(CloudError::RowStepTooSmall { row_step, width, point_step });
    }
    let expected = u64::from(height) * u64::from(row_step);
    if data_len as u64 != expected {
        return Err(CloudError::DataLength {
            actual: data_len,
            expected: usize::try_from(expected).unwrap_or(usize::MAX),
            height,
            row_step,
        });
    }
    Ok(Layout {
        xyz,
        big_endian: cloud.is_bigendian,
        point_step: point_step as usize,
        row_step: row_step as usize,
        width: width as usize,
        height: height as usize,
    })
}

/// Slices of whole points, in point order, at most [`BLOCK_POINTS`] each, skipping row padding.
fn blocks<'a>(data: &'a [u8], l: &Layout) -> Vec<&'a [u8]> {
    let row_bytes = l.width * l.point_step;
    let block_bytes = BLOCK_POINTS * l.point_step;
    if row_bytes == 0 {
        return Vec::new();
    }
    if l.row_step == row_bytes {
        return data[..row_bytes * l.height].chunks(block_bytes).collect();
    }
    (0..l.height).flat_map(|r| data[r * l.row_step..r * l.row_step + row_bytes].chunks(block_bytes)).collect()
}

/// Decodes each block into its share of `out`, finite points packed at the front of the share;
/// returns (share length, points kept) per block.
fn decode_blocks<F>(blocks: Vec<&[u8]>, out: &mut [[f32; 3]], point_step: usize, read: F) -> Vec<(usize, usize, usize)>
where
    F: Fn(&[u8]) -> [f32; 3] + Sync,
{
    let mut jobs = Vec::with_capacity(blocks.len());
    let mut rest = out;
    for block in blocks {
        let (head, tail) = rest.split_at_mut(block.len() / point_step);
        jobs.push((block, head));
        rest = tail;
    }
    jobs.into_par_iter()
        .map(|(block, dst)| {
            let (mut kept, mut zeros) = (0, 0);
            // Branch-free: always write, advance only past finite, returned points (kept <= index).
            for point in block.chunks_exact(point_step) {
                let p = read(point);
                dst[kept] = p;
                let zero = p == [0.0; 3];
                kept += usize::from(p.iter().all(|c| c.is_finite()) && !zero);
                zeros += usize::from(zero);
            }
            (dst.len(), kept, zeros)
        })
        .collect()
}

/// Moves each block's kept points down to follow the previous block's and truncates.
fn compact(points: &mut Vec<[f32; 3]>, blocks: &[(usize, usize, usize)]) -> usize {
    let mut write = 0;
    let mut block_start = 0;
    for &(len, kept, _) in blocks {
        points.copy_within(block_start..block_start + kept, write);
        write += kept;
        block_start += len;
    }
    points.truncate(write);
    write
}

#[inline]
fn f32_le(p: &[u8], offset: usize) -> f32 {
    let mut b = [0u8; 4];
    b.copy_from_slice(&p[offset..offset + 4]);
    f32::from_le_bytes(b)
}

/// Reads one number of any PointField datatype as f32 (integers as their value, unscaled).
#[inline]
fn read_as_f32(p: &[u8], slot: Slot, big_endian: bool) -> f32 {
    let o = slot.offset;
    macro_rules! num {
        ($t:ty, $n:expr) => {{
            let mut b = [0u8; $n];
            b.copy_from_slice(&p[o..o + $n]);
            if big_endian {
                <$t>::from_be_bytes(b)
            } else {
                <$t>::from_le_bytes(b)
            }
        }};
    }
    match slot.datatype {
        CloudField::INT8 => f32::from(p[o] as i8),
        CloudField::UINT8 => f32::from(p[o]),
        CloudField::INT16 => f32::from(num!(i16, 2)),
        CloudField::UINT16 => f32::from(num!(u16, 2)),
        CloudField::INT32 => num!(i32, 4) as f32,
        CloudField::UINT32 => num!(u32, 4) as f32,
        CloudField::FLOAT32 => num!(f32, 4),
        CloudField::FLOAT64 => num!(f64, 8) as f32,
        _ => f32::NAN,
    }
}

#[cfg(test)]
mod tests;
