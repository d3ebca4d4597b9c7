//! Our point type and `sensor_msgs/PointCloud2` decoding: fields, offsets, datatypes and
//! endianness are read from the message, never assumed.

use crate::error::CloudError;
use crate::msgs::sensor_msgs::{PointCloud2, PointField};
use crate::msgs::std_msgs::Header;
use rayon::prelude::*;

/// The points of one cloud, scanner frame, metres. Non-finite points are dropped and counted.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DecodedCloud {
    pub points: Vec<[f32; 3]>,
    pub non_finite: usize,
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
pub fn decode_xyz(cloud: &PointCloud2) -> Result<DecodedCloud, CloudError> {
    let layout = layout(cloud)?;
    let n = layout.width * layout.height;
    let mut points = vec![[0.0f32; 3]; n];
    let blocks = blocks(&cloud.data, &layout);
    let all_f32_le = layout.xyz.iter().all(|s| s.datatype == PointField::FLOAT32) && !layout.big_endian;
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
    let total_kept = compact(&mut points, &kept);
    Ok(DecodedCloud { points, non_finite: n - total_kept })
}

/// Checks fields, steps and data length against each other, so decoding can index freely.
fn layout(cloud: &PointCloud2) -> Result<Layout, CloudError> {
    let names = || cloud.fields.iter().map(|f| f.name.as_str()).collect::<Vec<_>>().join(", ");
    let point_step = cloud.point_step;
    let mut xyz = [Slot { offset: 0, datatype: 0 }; 3];
    for (slot, name) in xyz.iter_mut().zip(["x", "y", "z"]) {
        let field = cloud
            .fields
            .iter()
            .find(|f| f.name == name)
            .ok_or_else(|| CloudError::MissingField(name, format!("[{}]", names())))?;
        let size = PointField::datatype_size(field.datatype)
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
    if (cloud.data.len() as u64) < expected {
        return Err(CloudError::DataLength {
            actual: cloud.data.len(),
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
fn decode_blocks<F>(blocks: Vec<&[u8]>, out: &mut [[f32; 3]], point_step: usize, read: F) -> Vec<(usize, usize)>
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
            let mut kept = 0;
            // Branch-free: always write, advance only past finite points (kept <= index).
            for point in block.chunks_exact(point_step) {
                let p = read(point);
                dst[kept] = p;
                kept += usize::from(p.iter().all(|c| c.is_finite()));
            }
            (dst.len(), kept)
        })
        .collect()
}

/// Moves each block's kept points down to follow the previous block's and truncates.
fn compact(points: &mut Vec<[f32; 3]>, blocks: &[(usize, usize)]) -> usize {
    let mut write = 0;
    let mut block_start = 0;
    for &(len, kept) in blocks {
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
        PointField::INT8 => f32::from(p[o] as i8),
        PointField::UINT8 => f32::from(p[o]),
        PointField::INT16 => f32::from(num!(i16, 2)),
        PointField::UINT16 => f32::from(num!(u16, 2)),
        PointField::INT32 => num!(i32, 4) as f32,
        PointField::UINT32 => num!(u32, 4) as f32,
        PointField::FLOAT32 => num!(f32, 4),
        PointField::FLOAT64 => num!(f64, 8) as f32,
        _ => f32::NAN,
    }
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

#[cfg(test)]
mod tests;
