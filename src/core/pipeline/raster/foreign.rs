//! Things in front of the face that are not the wall: a hose, a bar or a tool lying within the
//! C2M crop. Their points are as near the design as material may be, so the crop keeps them;
//! taken for material they bend every interlayer they cover and, through the grooves'
//! templates, the rest of those interlayers too.
//!
//! What sets them apart is a step in range at their edges. A printed surface is continuous:
//! between two neighbouring blocks of a few millimetres it changes by at most a groove's depth
//! and a bead's bulge, and a bulging or sagging layer (a defect to report, not to hide) rises
//! out of its neighbours without a step. So the map is cut into blocks, blocks are joined
//! where they differ by less than a step, the largest piece is the wall, and a piece that stands
//! proud of the wall around it by more than a step is masked as if it had not been measured;
//! the raster's hole filling then bridges it as it bridges a shadow.

use rayon::prelude::*;

/// What was masked out of the map.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Foreign {
    pub objects: Vec<ForeignObject>,
    /// Pixels masked that belong to no object: single pixels a step above the wall around them
    /// (an object's edge seen at a slant, a bar's top face being one row of pixels; a stray
    /// return), and the floor or bed plate in front of the wall's foot (within two blocks of
    /// the bottom).
    pub stray_pixels: usize,
    /// What was measured above the wall's top beyond a void, and taken out of the map.
    pub detached: Option<Detached>,
}

/// Returns above the wall's top with a void between (a print head, a hose or a bar above an
/// unfinished wall): material rests on material, so they are not the wall ([`super::rasterize`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Detached {
    /// Their extent on the face, metres: the lowest and highest v.
    pub v: [f64; 2],
    /// The void between the wall's top and them, metres.
    pub gap: f64,
    /// Where the void is shorter than a wall can lose below its top: how far they stand apart
    /// from the wall's rows below it (medians, metres), which set them apart instead.
    pub step: Option<f64>,
}

/// One object masked out of the map.
#[derive(Clone, Debug, PartialEq)]
pub struct ForeignObject {
    /// Its extent on the face, metres: `[min, max]` along u and along v.
    pub u: [f64; 2],
    pub v: [f64; 2],
    /// How far it stands proud of the wall around it (medians), metres.
    pub proud: f64,
    /// Pixels masked.
    pub pixels: usize,
}

/// The smallest step that sets an object apart: deeper than a groove and a bead's bulge
/// together (grooves 2-7 mm deep and bulges up to 5 mm in the widest ranges we know of), so
/// that no printed relief, however steep its flanks, is cut.
pub const MIN_STEP: f32 = 0.015;
/// Where the blocks themselves scatter more (sparse, noisy scans), a step must also stand this
/// many of their neighbour differences' robust sigmas out, so that noise never cuts the wall.
const NOISE_STEPS: f32 = 6.0;
/// Measured pixels a block wants on average: its median then ignores one mixed pixel or stray
/// return, which would otherwise join an object to the wall or cut a hole in it.
const BLOCK_SAMPLES: f64 = 6.0;
/// Blocks an object must cover: a single block is a stray return, the denoiser's business.
const MIN_OBJECT_BLOCKS: usize = 2;
/// Blocks around an object searched for the wall it stands before (its shadow may lie between),
/// and for its own edge's pixels above the wall (an edge seen at a slant spans up to two
/// blocks: the blocks inside a step, and one a step from the wall).
const BORDER_REACH: usize = 2;

/// Masks (NaN value, not measured) every object standing proud of the wall behind a step, and
/// every pixel a step above the wall around it; `values` and `measured` are the binned map,
/// row-major, `width` pixels of `px` metres, row 0 at the top.
pub fn mask(values: &mut [f32], measured: &mut [u8], width: usize, px: f64) -> Foreign {
    let Some(grid) = Blocks::of(values, measured, width) else { return Foreign::default() };
    let step = grid.step();
    let (labels, sizes) = grid.components(step);
    let Some(wall) = (0..sizes.len()).max_by_key(|&c| sizes[c]) else { return Foreign::default() };
    let usable = labels.iter().filter(|&&l| l != u32::MAX).count();
    // Without one piece that holds a good part of the map (noise has shattered it, or most of
    // the face is hidden) there is no wall to stand proud of. Not half: an object across the
    // whole face cuts the wall in two, and the larger half may be just short of it.
    if sizes[wall] * 4 < usable {
        return Foreign::default();
    }
    let mut found = Foreign::default();
    // The pieces of the wall: the largest, and every other piece of a few blocks at its level,
    // within a step of the wall around it or, where none of the wall is near (an occluder's
    // shadow or an object cut it off), of the wall's median: deviations are from the design,
    // so the wall keeps one level across its face, give or take its relief. Pixels a step above
    // them are strays wherever they lie: a bar seen only as single blocks, between its shadow
    // and the wall below it, has only such a piece around it. Not a piece a step below the
    // wall: the wall itself stands a step above that.
    let wall_level = median(
        &mut (0..labels.len()).filter(|&i| labels[i] == wall as u32).map(|i| grid.median[i]).collect::<Vec<_>>(),
    );
    let mut level_pieces = vec![false; sizes.len()];
    level_pieces[wall] = true;
    // Each candidate piece's blocks, gathered in one pass.
    let mut pieces: Vec<Vec<usize>> = vec![Vec::new(); sizes.len()];
    for (i, &l) in labels.iter().enumerate() {
        if l != u32::MAX && l as usize != wall && sizes[l as usize] >= MIN_OBJECT_BLOCKS {
            pieces[l as usize].push(i);
        }
    }
    for blocks in pieces.into_iter().filter(|p| !p.is_empty()) {
        let piece = labels[blocks[0]] as usize;
        let own = median(&mut blocks.iter().map(|&i| grid.median[i]).collect::<Vec<_>>());
        let at_level = |level: f32| (own - level).abs() <= step;
        let Some(border) = grid.border(&blocks, &labels, wall as u32) else {
            level_pieces[piece] = at_level(wall_level);
            continue;
        };
        if own - border <= step {
            level_pieces[piece] = at_level(border) || at_level(wall_level);
            continue;
        }
        let (pixels, extent) = grid.clear(&blocks, border + 0.5 * step, values, measured);
        // All of it already masked with a neighbouring object's edge.
        if pixels == 0 {
            continue;
        }
        // Nearly all of it: fewer pixels left than its blocks must hold to be a piece at all
        // (half of BLOCK_SAMPLES each), so what is left is that object's edge, not another.
        if (pixels as f64) < MIN_OBJECT_BLOCKS as f64 * 0.5 * BLOCK_SAMPLES {
            found.stray_pixels += pixels;
            continue;
        }
        let height = values.len() / width;
        // The floor or a bed plate in front of the wall's foot: masked as well, but no object.
        // Judged by the piece's own blocks: its edge's pixels masked in the blocks around it
        // reach up to BORDER_REACH blocks higher (a plate's top seen over the toe's mixed
        // returns reported as objects every few decimetres along a wall, 15 mm high).
        let top_block_row = blocks.iter().map(|&i| i / grid.bw).min().unwrap_or(0);
        if (top_block_row + 2) * grid.size >= height {
            found.stray_pixels += pixels;
            continue;
        }
        let v = |y: usize| (height - y) as f64 * px;
        found.objects.push(ForeignObject {
            u: [extent[0] as f64 * px, (extent[1] + 1) as f64 * px],
            v: [v(extent[3] + 1), v(extent[2])],
            proud: f64::from(own - border),
            pixels,
        });
    }
    found.stray_pixels += grid.clear_strays(&labels, &level_pieces, step, values, measured);
    found
}

/// The map in square blocks of `size` pixels: each block's median over its measured pixels.
struct Blocks {
    size: usize,
    width: usize,
    bw: usize,
    bh: usize,
    median: Vec<f32>,
}

impl Blocks {
    fn of(values: &[f32], measured: &[u8], width: usize) -> Option<Self> {
        let height = values.len().checked_div(width)?;
        let count = measured.iter().filter(|&&m| m != 0).count();
        let rows = (0..height).filter(|&y| measured[y * width..(y + 1) * width].iter().any(|&m| m != 0)).count();
        if count == 0 || rows == 0 {
            return None;
        }
        let fraction = count as f64 / (rows * width) as f64;
        let size = ((BLOCK_SAMPLES / fraction).sqrt().ceil() as usize).clamp(3, 16);
        let (bw, bh) = (width.div_ceil(size), height.div_ceil(size));
        let median = (0..bh)
            .into_par_iter()
            .flat_map_iter(|by| {
                let mut samples = Vec::with_capacity(size * size);
                (0..bw)
                    .map(|bx| {
                        samples.clear();
                        for y in by * size..((by + 1) * size).min(height) {
                            for x in bx * size..((bx + 1) * size).min(width) {
                                if measured[y * width + x] != 0 && values[y * width + x].is_finite() {
                                    samples.push(values[y * width + x]);
                                }
                            }
                        }
                        // Half the samples a block wants: fewer, and one stray decides it.
                        if (samples.len() as f64) < 0.5 * BLOCK_SAMPLES {
                            f32::NAN
                        } else {
                            median(&mut samples)
                        }
                    })
                    .collect::<Vec<f32>>()
            })
            .collect();
        Some(Self { size, width, bw, bh, median })
    }

    /// The step that cuts: [`MIN_STEP`], or more where neighbouring blocks scatter widely.
    fn step(&self) -> f32 {
        let mut d = Vec::new();
        for i in 0..self.median.len() {
            for j in self.right_and_below(i) {
                let delta = (self.median[i] - self.median[j]).abs();
                if delta.is_finite() {
                    d.push(delta);
                }
            }
        }
        if d.is_empty() {
            return MIN_STEP;
        }
        let sigma = median(&mut d) / 0.6745;
        MIN_STEP.max(NOISE_STEPS * sigma)
    }

    fn right_and_below(&self, i: usize) -> impl Iterator<Item = usize> {
        let (x, y) = (i % self.bw, i / self.bw);
        let right = (x + 1 < self.bw).then_some(i + 1);
        let below = (y + 1 < self.bh).then_some(i + self.bw);
        right.into_iter().chain(below)
    }

    fn neighbours(&self, i: usize) -> impl Iterator<Item = usize> {
        let (x, y, bw) = (i % self.bw, i / self.bw, self.bw);
        [
            (x > 0).then(|| i - 1),
            (x + 1 < bw).then(|| i + 1),
            (y > 0).then(|| i - bw),
            (y + 1 < self.bh).then(|| i + bw),
        ]
        .into_iter()
        .flatten()
    }

    /// Whether the block lies inside a step: its two neighbours on one axis differ by more than
    /// `step` and it lies within a step of both. An object's edge seen at a slant (its top or
    /// side face, a mixed pixel) gives such blocks, which would otherwise bridge object and
    /// wall; no printed relief rises by a step over two blocks. A block a step from one of its
    /// neighbours is cut from it anyway, and stays in its piece: the wall's blocks beside an
    /// object, and an object only two blocks thick, must still form pieces.
    fn in_step(&self, i: usize, step: f32) -> bool {
        let (x, y, bw) = (i % self.bw, i / self.bw, self.bw);
        let m = self.median[i];
        let between = |a: usize, b: usize| {
            let (a, b) = (self.median[a], self.median[b]);
            (a - b).abs() > step && (m - a).abs() <= step && (m - b).abs() <= step
        };
        (x > 0 && x + 1 < bw && between(i - 1, i + 1)) || (y > 0 && y + 1 < self.bh && between(i - bw, i + bw))
    }

    /// Pieces of blocks joined where neighbours differ by at most `step`, blocks inside a step
    /// joining none: a label per block (`u32::MAX` for empty ones and those inside a step) and
    /// each piece's size.
    fn components(&self, step: f32) -> (Vec<u32>, Vec<usize>) {
        let mut labels = vec![u32::MAX; self.median.len()];
        let usable: Vec<bool> =
            (0..self.median.len()).map(|i| self.median[i].is_finite() && !self.in_step(i, step)).collect();
        let mut sizes = Vec::new();
        let mut stack = Vec::new();
        for start in 0..self.median.len() {
            if labels[start] != u32::MAX || !usable[start] {
                continue;
            }
            let id = sizes.len() as u32;
            labels[start] = id;
            stack.push(start);
            let mut size = 0;
            while let Some(i) = stack.pop() {
                size += 1;
                for j in self.neighbours(i) {
                    if labels[j] == u32::MAX && usable[j] && (self.median[i] - self.median[j]).abs() <= step {
                        labels[j] = id;
                        stack.push(j);
                    }
                }
            }
            sizes.push(size);
        }
        (labels, sizes)
    }

    /// The median of the wall's blocks within [`BORDER_REACH`] of the piece or, where none of
    /// the wall is that near, of the other pieces' blocks there (an object across the whole
    /// face has the wall's far half beyond it, a piece of its own); None where nothing is.
    fn border(&self, blocks: &[usize], labels: &[u32], wall: u32) -> Option<f32> {
        let own = labels[blocks[0]];
        let near = self.around(blocks, BORDER_REACH);
        let level = |keep: &dyn Fn(u32) -> bool| {
            let mut v: Vec<f32> = near.iter().filter(|&&j| keep(labels[j])).map(|&j| self.median[j]).collect();
            (!v.is_empty()).then(|| median(&mut v))
        };
        level(&|l| l == wall).or_else(|| level(&|l| l != own && l != u32::MAX))
    }

    /// The blocks within `reach` (in both directions, diagonals included) of any of `blocks`,
    /// themselves included.
    fn around(&self, blocks: &[usize], reach: usize) -> std::collections::HashSet<usize> {
        let mut near = std::collections::HashSet::new();
        for &i in blocks {
            let (x, y) = (i % self.bw, i / self.bw);
            for ny in y.saturating_sub(reach)..(y + reach + 1).min(self.bh) {
                for nx in x.saturating_sub(reach)..(x + reach + 1).min(self.bw) {
                    near.insert(ny * self.bw + nx);
                }
            }
        }
        near
    }

    /// Masks the piece's pixels, and in the blocks around it those above `level` (its edges'
    /// mixed pixels); returns how many pixels were masked and their extent (first and last
    /// column, first and last row).
    fn clear(&self, blocks: &[usize], level: f32, values: &mut [f32], measured: &mut [u8]) -> (usize, [usize; 4]) {
        let inside: std::collections::HashSet<usize> = blocks.iter().copied().collect();
        let height = values.len() / self.width;
        let (mut masked, mut extent) = (0, [usize::MAX, 0, usize::MAX, 0]);
        for b in self.around(blocks, BORDER_REACH) {
            let (bx, by) = (b % self.bw, b / self.bw);
            let all = inside.contains(&b);
            for y in by * self.size..((by + 1) * self.size).min(height) {
                for x in bx * self.size..((bx + 1) * self.size).min(self.width) {
                    let k = y * self.width + x;
                    if values[k].is_finite() && (all || values[k] > level) {
                        values[k] = f32::NAN;
                        measured[k] = 0;
                        masked += 1;
                        extent = [extent[0].min(x), extent[1].max(x), extent[2].min(y), extent[3].max(y)];
                    }
                }
            }
        }
        (masked, extent)
    }

    /// Masks the pixels that stand a step above the wall's level around them (the median of
    /// the blocks of the wall's pieces, `wall[label]`, among the nine around theirs), the step
    /// widened where pixels scatter about their blocks more than blocks do about each other;
    /// returns how many.
    fn clear_strays(&self, labels: &[u32], wall: &[bool], step: f32, values: &mut [f32], measured: &mut [u8]) -> usize {
        let height = values.len() / self.width;
        let level: Vec<f32> = (0..self.median.len())
            .into_par_iter()
            .map(|i| {
                let (x, y) = (i % self.bw, i / self.bw);
                let (mut around, mut n) = ([0f32; 9], 0);
                for ny in y.saturating_sub(1)..(y + 2).min(self.bh) {
                    for nx in x.saturating_sub(1)..(x + 2).min(self.bw) {
                        let j = ny * self.bw + nx;
                        if labels[j] != u32::MAX && wall[labels[j] as usize] {
                            around[n] = self.median[j];
                            n += 1;
                        }
                    }
                }
                median(&mut around[..n])
            })
            .collect();
        let block = |k: usize| (k / self.width / self.size) * self.bw + (k % self.width) / self.size;
        // The pixels' scatter about their blocks, from every seventh pixel: a median of a few
        // hundred thousand is as good as one of millions.
        let mut spread: Vec<f32> = (0..values.len())
            .step_by(7)
            .filter(|&k| measured[k] != 0)
            .map(|k| (values[k] - self.median[block(k)]).abs())
            .filter(|d| d.is_finite())
            .collect();
        let pixel_step = if spread.is_empty() { step } else { step.max(NOISE_STEPS * median(&mut spread) / 0.6745) };
        let width = self.width;
        values[..width * height]
            .par_chunks_mut(width)
            .zip(measured[..width * height].par_chunks_mut(width))
            .enumerate()
            .map(|(y, (row, seen))| {
                let mut masked = 0;
                // A block's width of pixels at a time, so its level is looked up once.
                let levels = &level[(y / self.size) * self.bw..][..self.bw];
                for ((row, seen), &l) in row.chunks_mut(self.size).zip(seen.chunks_mut(self.size)).zip(levels) {
                    if !l.is_finite() {
                        continue;
                    }
                    for (value, seen) in row.iter_mut().zip(seen.iter_mut()) {
                        if value.is_finite() && *value - l > pixel_step {
                            *value = f32::NAN;
                            *seen = 0;
                            masked += 1;
                        }
                    }
                }
                masked
            })
            .sum()
    }
}

/// Up to this many values, [`median`] sorts them.
const SMALL: usize = 32;

/// The middle value (the upper of the two middle ones for an even count; NaN when empty).
pub(super) fn median(v: &mut [f32]) -> f32 {
    if v.is_empty() {
        return f32::NAN;
    }
    let mid = v.len() / 2;
    // Most calls are a block's few samples or its nine neighbours: an insertion sort is
    // cheaper there than the general selection, and gives the same element.
    if v.len() <= SMALL {
        for i in 1..v.len() {
            let mut j = i;
            while j > 0 && v[j - 1].total_cmp(&v[j]).is_gt() {
                v.swap(j - 1, j);
                j -= 1;
            }
        }
        return v[mid];
    }
    *v.select_nth_unstable_by(mid, f32::total_cmp).1
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 300 x 200 pixel wall of 1 mm pixels with grooves 6 mm deep every 40 mm, every pixel
    /// measured.
    fn wall() -> (Vec<f32>, Vec<u8>, usize) {
        let (w, h) = (300, 200);
        let values = (0..w * h)
            .map(|k| {
                let y = (k / w) as f32;
                let phase = (y % 40.0 - 20.0).abs() / 20.0;
                -0.006 * (1.0 - phase).max(0.0).powi(2) + 0.0003 * ((k * 7919 % 13) as f32 / 13.0 - 0.5)
            })
            .collect();
        (values, vec![255; w * h], w)
    }

    #[test]
    fn a_bar_in_front_of_the_face_is_masked_and_the_wall_is_not() {
        let (mut values, mut measured, w) = wall();
        let original = values.clone();
        // A bar 30 mm proud, 20 mm high, across columns 80-199, rows 100-119.
        for y in 100..120 {
            for x in 80..200 {
                values[y * w + x] = 0.030;
            }
        }
        let objects = mask(&mut values, &mut measured, w, 0.001).objects;
        assert_eq!(objects.len(), 1, "{objects:?}");
        let o = &objects[0];
        // Proud of the wall's median around it, grooves (6 mm deep) included.
        assert!((o.proud - 0.030).abs() < 0.006, "{o:?}");
        let near = |a: f64, b: f64| (a - b).abs() < 0.0035;
        assert!(near(o.u[0], 0.080) && near(o.u[1], 0.200) && near(o.v[0], 0.080) && near(o.v[1], 0.100), "{o:?}");
        for k in 0..values.len() {
            let (x, y) = (k % w, k / w);
            let on_bar = (80..200).contains(&x) && (100..120).contains(&y);
            if on_bar {
                assert!(values[k].is_nan() && measured[k] == 0, "bar pixel {x}, {y} kept");
            } else if values[k].is_finite() {
                assert_eq!(values[k], original[k]);
            }
        }
        // The wall keeps all but a block's margin around the bar.
        let lost = values.iter().filter(|v| v.is_nan()).count() - 120 * 20;
        assert!(lost < 2 * (120 + 20) * 3, "{lost} wall pixels masked");
    }

    #[test]
    fn a_plate_before_the_foot_is_no_object_though_its_edge_reaches_higher() {
        // The plate's top in the bottom 4 rows, 25 mm proud, over 40 columns in five places
        // along the wall, with mixed returns 20 mm proud scattered over the 10 rows above it
        // (the toe's): all masked, none of it an object.
        let (mut values, mut measured, w) = wall();
        let h = values.len() / w;
        for x0 in [20, 80, 140, 200, 250] {
            for x in x0..x0 + 40 {
                for y in h - 4..h {
                    values[y * w + x] = 0.025;
                }
                for y in h - 14..h - 4 {
                    if (x * 31 + y * 17) % 7 == 0 {
                        values[y * w + x] = 0.020;
                    }
                }
            }
        }
        let found = mask(&mut values, &mut measured, w, 0.001);
        assert!(found.objects.is_empty() && found.stray_pixels >= 5 * 40 * 4, "{found:?}");
        for x0 in [20, 80, 140, 200, 250] {
            assert!((h - 4..h).all(|y| values[y * w + x0 + 20].is_nan()), "plate at {x0} kept");
        }
    }

    #[test]
    fn a_row_of_pixels_a_step_above_the_wall_is_masked_and_nothing_else() {
        // A bar's top face seen from above: one row of pixels 40 mm proud, with the wall on
        // one side and the bar's shadow (no data) on the other. Its blocks hold it alone, so
        // it is an object; where they did not, its pixels would be strays.
        let (mut values, mut measured, w) = wall();
        for x in 50..250 {
            values[120 * w + x] = 0.040;
            for y in 121..150 {
                values[y * w + x] = f32::NAN;
                measured[y * w + x] = 0;
            }
        }
        let kept = values.iter().filter(|v| v.is_finite()).count() - 200;
        let found = mask(&mut values, &mut measured, w, 0.001);
        let masked = found.stray_pixels + found.objects.iter().map(|o| o.pixels).sum::<usize>();
        assert!((190..=210).contains(&masked), "{found:?}");
        assert!((120 * w + 50..120 * w + 250).filter(|&k| values[k].is_finite()).count() <= 10);
        assert!(values.iter().filter(|v| v.is_finite()).count() >= kept - 10);
        // The same row with the wall on both sides: its blocks are the wall's, the row strays.
        let (mut values, mut measured, w) = wall();
        for x in 50..250 {
            values[61 * w + x] = 0.040;
        }
        let found = mask(&mut values, &mut measured, w, 0.001);
        assert!(found.objects.is_empty() && (195..=200).contains(&found.stray_pixels), "{found:?}");
        assert_eq!(values.iter().filter(|v| v.is_nan()).count(), found.stray_pixels);
    }

    /// Puts a bar 30 mm proud over `rows` x `cols` of `wall()`, masks, and returns the bar's
    /// pixels kept and the wall's pixels masked.
    fn bar(rows: std::ops::Range<usize>, cols: std::ops::Range<usize>) -> (usize, usize, Foreign) {
        let (mut values, mut measured, w) = wall();
        let on = |k: usize| rows.contains(&(k / w)) && cols.contains(&(k % w));
        for (k, v) in values.iter_mut().enumerate() {
            if on(k) {
                *v = 0.030;
            }
        }
        let found = mask(&mut values, &mut measured, w, 0.001);
        let kept = (0..values.len()).filter(|&k| on(k) && values[k].is_finite()).count();
        let lost = (0..values.len()).filter(|&k| !on(k) && values[k].is_nan()).count();
        (kept, lost, found)
    }

    #[test]
    fn a_bar_across_the_whole_face_is_masked() {
        // It cuts the wall in two pieces, the larger just short of half the map.
        let (kept, lost, found) = bar(100..120, 0..300);
        assert_eq!(kept, 0, "{found:?}");
        assert!(lost <= 2 * 300 * 3, "{lost} wall pixels masked");
        assert_eq!(found.objects.len(), 1, "{found:?}");
        // A map one pixel wide, the bar across it.
        let mut values: Vec<f32> = (0..500).map(|y| if (300..400).contains(&y) { 0.030 } else { 0.0 }).collect();
        let mut measured = vec![255; 500];
        let found = mask(&mut values, &mut measured, 1, 0.001);
        assert!(values[300..400].iter().all(|v| v.is_nan()), "{found:?}");
        assert!(values[..297].iter().chain(&values[403..]).all(|v| v.is_finite()), "{found:?}");
    }

    #[test]
    fn a_bar_seen_as_single_blocks_beside_a_cut_off_piece_of_wall_is_masked() {
        // An occluder's shadow (no data) down columns 100-159 cuts the wall in two; the larger
        // part is on the right. On the left, a bar 30 mm proud is seen only as separate blocks
        // (rows 100-102, every other block of columns 0-95), with its own shadow above it.
        let (mut values, mut measured, w) = wall();
        let mut blank = |k: usize, values: &mut [f32]| {
            values[k] = f32::NAN;
            measured[k] = 0;
        };
        for k in 0..values.len() {
            let (x, y) = (k % w, k / w);
            if (100..160).contains(&x) || (x < 100 && (85..100).contains(&y)) {
                blank(k, &mut values);
            }
        }
        let on_bar = |k: usize| (100..103).contains(&(k / w)) && k % w < 96 && (k % w / 3).is_multiple_of(2);
        for (k, v) in values.iter_mut().enumerate() {
            if (100..103).contains(&(k / w)) && k % w < 100 {
                *v = if on_bar(k) { 0.030 } else { f32::NAN };
            }
        }
        let wall_before: Vec<bool> = (0..values.len()).map(|k| !on_bar(k) && values[k].is_finite()).collect();
        let found = mask(&mut values, &mut measured, w, 0.001);
        let kept = (0..values.len()).filter(|&k| on_bar(k) && values[k].is_finite()).count();
        assert_eq!(kept, 0, "{found:?}");
        let lost = (0..values.len()).filter(|&k| wall_before[k] && values[k].is_nan()).count();
        assert_eq!(lost, 0, "{found:?}");
    }

    #[test]
    fn a_bar_two_blocks_thick_is_masked_wherever_it_lies() {
        // Blocks of 3 pixels here: these bars fill two or three rows of blocks, each lying
        // a step from a neighbour and none between two levels.
        for rows in [100..104, 99..106, 101..109, 100..106] {
            let (kept, lost, found) = bar(rows.clone(), 80..200);
            assert!(kept == 0 && lost <= 2 * (120 + 8) * 3, "rows {rows:?}: {kept} kept, {lost} lost, {found:?}");
        }
    }

    #[test]
    fn an_edge_seen_at_a_slant_is_counted_with_its_object() {
        // A bar 30 mm proud over rows 100..120 whose top face, seen from below, rises over the
        // six rows above it (two blocks, both inside the step).
        let (mut values, mut measured, w) = wall();
        for y in 94..120 {
            for x in 80..200 {
                values[y * w + x] = if y < 100 { 0.030 * (y - 93) as f32 / 7.0 } else { 0.030 };
            }
        }
        let found = mask(&mut values, &mut measured, w, 0.001);
        assert_eq!(found.objects.len(), 1, "{found:?}");
        let o = &found.objects[0];
        // Every pixel of the slant a quarter of the way up or more (rows 95..) is the object's;
        // none is left, none counted as a stray.
        assert!((95..100).all(|y| (80..200).all(|x| values[y * w + x].is_nan())), "{found:?}");
        assert!(o.v[1] >= 0.105 - 1e-9 && o.pixels >= 120 * 25 && found.stray_pixels == 0, "{found:?}");
    }

    #[test]
    fn degenerate_maps_mask_nothing_and_do_not_panic() {
        for (w, h) in [(0, 0), (1, 1), (2, 7), (7, 2), (5, 5)] {
            for fill in [f32::NAN, 0.0, 0.04] {
                let mut values = vec![fill; w * h];
                let mut measured = vec![if fill.is_nan() { 0 } else { 255 }; w * h];
                assert_eq!(mask(&mut values, &mut measured, w, 0.001), Foreign::default(), "{w} x {h}, {fill}");
            }
        }
        // Width 0 with data the caller cannot have: still nothing.
        assert_eq!(mask(&mut [0.0; 4], &mut [255; 4], 0, 0.001), Foreign::default());
    }

    #[test]
    fn relief_without_a_step_is_the_wall_however_far_it_bulges() {
        let (mut values, mut measured, w) = wall();
        // A bulging end rising smoothly by 25 mm over the last 60 columns, and a sagging layer.
        for (k, value) in values.iter_mut().enumerate() {
            let (x, y) = ((k % w) as f32, (k / w) as f32);
            *value += 0.025 * ((x - 240.0).max(0.0) / 60.0).powi(2);
            *value += 0.008 * (-(y - 60.0).powi(2) / 200.0).exp();
        }
        let before = values.clone();
        assert_eq!(mask(&mut values, &mut measured, w, 0.001), Foreign::default());
        assert_eq!(
            values.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            before.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }

    #[test]
    fn a_sparse_noisy_scan_is_not_cut_by_its_noise() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let (mut values, mut measured, w) = wall();
        // One pixel in five measured, each a single point with 3 mm range noise.
        for k in 0..values.len() {
            if rng.random_bool(0.8) {
                values[k] = f32::NAN;
                measured[k] = 0;
            } else {
                values[k] += rng.random_range(-0.005..0.005);
            }
        }
        assert_eq!(mask(&mut values, &mut measured, w, 0.001), Foreign::default());
    }
}
