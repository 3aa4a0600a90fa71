//! Smoothing, classification, run-length encoding and connected components
//! (CMVision's design): one pass over the frame produces, per colour, the
//! runs of pixels whose class mask has that colour; union-find over a
//! colour's runs gives blobs with area, centroid and bounding box.

use crate::calibration::ColourName;
use crate::colour::{ColourLut, SHIFT, bins_index, coarse_index, colour_bit};

/// Smoothing applied before classification. A [1, 2, 1] binomial kernel:
/// vertical alone evens out the interlaced chroma of analogue cameras
/// (alternate rows of a dot in different colours); 3 x 3 also damps pixel
/// noise. Centroids of symmetric blobs do not move.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Smoothing {
    None,
    Vertical,
    #[default]
    Binomial3x3,
}

/// One connected region of one colour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Blob {
    pub colour: ColourName,
    /// Pixels.
    pub area: u32,
    /// Centroid, pixel centres at integers.
    pub cx: f64,
    pub cy: f64,
    /// Bounding box, inclusive.
    pub x_min: u16,
    pub y_min: u16,
    pub x_max: u16,
    pub y_max: u16,
    /// The blob reaches the edge of the region that was classified at full
    /// resolution (coarse-to-fine segmentation), so it may be part of a
    /// larger one: never a dot or a ball.
    pub clipped: bool,
}

impl Blob {
    pub fn width(&self) -> u32 {
        (self.x_max - self.x_min) as u32 + 1
    }
    pub fn height(&self) -> u32 {
        (self.y_max - self.y_min) as u32 + 1
    }
    /// Area / bounding-box area: 0.785 for a disc, 1 for a square, small
    /// for lines and rings.
    pub fn fill(&self) -> f64 {
        self.area as f64 / (self.width() * self.height()) as f64
    }
}

/// Scratch state reused from frame to frame (no allocation once warm).
#[derive(Debug, Default, Clone)]
pub struct Segmenter {
    vert: Vec<u16>,
    row_rgb: Vec<u8>,
    /// The coarse pass: each byte of a row pair's mean with the one a
    /// pixel to its right.
    row_pair: Vec<u8>,
    row_cls: Vec<u8>,
    /// Table indices of a row pair's pixels (see [`bins_index`]).
    idx: Vec<u32>,
    /// Coarse table indices of a row of cells.
    coarse_idx: Vec<u16>,
    /// Runs of the full-resolution pass, by colour bit (see [`Lists`]).
    runs: Lists,
    /// Runs of one [`Segmenter::extend`] call, before they are merged.
    new_runs: Lists,
    /// Scratch for merging run lists.
    merged: Vec<(u16, u16, u16)>,
    parent: Vec<u32>,
    edges: Vec<(u32, u32)>,
    acc: Vec<Acc>,
    /// Runs of the coarse pass.
    coarse_runs: Lists,
    /// Region classified at full resolution, one byte per 2 x 2 cell.
    roi: Vec<u8>,
    /// Cells a row of `roi` holds.
    roi_w: usize,
    /// Per cell row touched since the last [`Segmenter::fine`], the cell
    /// range `(row, lo, hi)` marked in `roi`: the next frame clears only
    /// those (the region is a small part of the frame).
    marked: Vec<(usize, usize, usize)>,
    /// Per row, the x intervals classified at full resolution.
    spans: Vec<(u16, u16, u16)>,
    /// Per cell row, the x range of cells newly added to the region.
    new_cells: Vec<(usize, usize)>,
    /// Cell intervals `[x0, x1)` of one row newly added to the region.
    intervals: Vec<(u16, u16)>,
    /// Blobs of the last [`Segmenter::segment`] / [`Segmenter::fine`]
    /// call, by colour.
    pub blobs: [Vec<Blob>; 5],
    /// Blobs of the last [`Segmenter::coarse`] call, by colour, in
    /// full-resolution pixel coordinates (area in full-resolution pixels),
    /// in the order of their first cell (not sorted by size).
    pub coarse_blobs: [Vec<Blob>; 5],
    /// Run the hot loops as 256-bit vector code (AVX2): set by
    /// [`Segmenter::new`] when the CPU has it; the results are the same.
    wide: bool,
}

#[derive(Debug, Clone, Copy)]
struct Acc {
    area: u32,
    /// Leftmost pixel, pixel past the rightmost, bottom row (the top row
    /// is the root run's).
    x_min: u32,
    x_end: u32,
    y_max: u32,
    /// Sums of x (twice) and y over the pixels.
    sx: u64,
    sy: u64,
}

/// Does this CPU run the 256-bit vector (AVX2) versions of the hot loops?
fn wide_vectors_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

impl Segmenter {
    /// A segmenter using the CPU's widest vector code it has a version for.
    pub fn new() -> Self {
        Segmenter {
            wide: wide_vectors_available(),
            ..Self::default()
        }
    }

    /// Use the 256-bit vector (AVX2) versions of the hot loops, if the CPU
    /// has them (`true`), or the baseline ones (`false`): the same results,
    /// at different speeds. Returns whether they are used.
    pub fn set_wide_vectors(&mut self, on: bool) -> bool {
        self.wide = on && wide_vectors_available();
        self.wide
    }

    /// Pixels classified at full resolution by the last [`Segmenter::fine`].
    pub fn fine_pixels(&self) -> usize {
        self.spans.iter().map(|&(_, a, b)| (b - a) as usize).sum()
    }

    /// Runs `(y, x0, x1)` (pixels `x0..x1` of row `y`) of colour `c`'s
    /// pixels from the last full-resolution call, in row order, then x
    /// order; none touches another of its row.
    pub fn colour_runs(&self, c: ColourName) -> &[(u16, u16, u16)] {
        self.runs.get(bit_index(c))
    }

    /// Classify `rgb` (width x height, 3 bytes a pixel, row-major) inside
    /// `rows[y] = (x_start, x_end)` and find the blobs of each colour with
    /// at least `min_area` pixels. `rows.len()` must equal `height` and
    /// every `x_end <= width` (ranges are clamped to the frame, extra rows
    /// ignored; a buffer of the wrong size gives no runs and no blobs).
    #[allow(clippy::too_many_arguments)]
    pub fn segment(
        &mut self,
        rgb: &[u8],
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        lut: &ColourLut,
        smoothing: Smoothing,
        min_area: u32,
    ) {
        if !self.start_pass(rgb, width, height) {
            return;
        }
        for (y, &(xs, xe)) in rows.iter().enumerate().take(height) {
            let (xs, xe) = (xs as usize, (xe as usize).min(width));
            if xs < xe {
                self.classify_span(rgb, width, height, y, xs, xe, lut, smoothing);
            }
        }
        self.all_components(min_area);
    }

    /// Start a full-resolution pass: clear the runs and size the row
    /// buffers; `false` (and no blobs) for a buffer of the wrong size.
    fn start_pass(&mut self, rgb: &[u8], width: usize, height: usize) -> bool {
        self.runs.clear();
        if width == 0 || height == 0 || rgb.len() != width * height * 3 {
            for b in self.blobs.iter_mut() {
                b.clear();
            }
            return false;
        }
        // two rows' worth: the binomial pass does a row pair at a time
        self.vert.resize(2 * width * 3, 0);
        self.row_rgb.resize(2 * width * 3, 0);
        self.row_cls.resize(2 * (width + RUN_SLACK), 0);
        true
    }

    /// Coarse pass of coarse-to-fine segmentation: for every cell of
    /// `CELL_W x CELL_H` (2 x 4) pixels inside `rows`, the average of the
    /// 2 x 2 pixels at its top (two rows, so the two fields of an
    /// interlaced frame are mixed; two columns, which halves the noise of
    /// a single pixel) is classified with `lut`'s
    /// coarse table (each bin has the classes of most of its finer bins),
    /// and the blobs of that image of cells go to
    /// [`Segmenter::coarse_blobs`], in full-resolution coordinates (a cell's
    /// sample is at `(2X + 0.5, 4Y + 0.5)`, its area 8 pixels). An eighth of the
    /// table lookups of a full pass, half the frame's rows read; the point
    /// is to find where the full-resolution pass is needed. Blobs smaller
    /// than `min_area` (full-resolution pixels) are left out.
    pub fn coarse(
        &mut self,
        rgb: &[u8],
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        lut: &ColourLut,
        min_area: u32,
    ) {
        #[cfg(target_arch = "x86_64")]
        if self.wide {
            // SAFETY: `wide` is set only where the CPU has AVX2, checked
            // at run time (`wide_vectors_available`)
            #[allow(unsafe_code)]
            unsafe {
                self.coarse_avx2(rgb, width, height, rows, lut, min_area)
            };
            return;
        }
        self.coarse_body(rgb, width, height, rows, lut, min_area);
    }

    /// [`Segmenter::coarse`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn coarse_avx2(
        &mut self,
        rgb: &[u8],
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        lut: &ColourLut,
        min_area: u32,
    ) {
        self.coarse_body(rgb, width, height, rows, lut, min_area);
    }

    #[inline(always)]
    fn coarse_body(
        &mut self,
        rgb: &[u8],
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        lut: &ColourLut,
        min_area: u32,
    ) {
        self.coarse_runs.clear();
        for b in self.coarse_blobs.iter_mut() {
            b.clear();
        }
        if width < 2 || height < 2 || rgb.len() != width * height * 3 {
            return;
        }
        let (cw, ch) = (width / CELL_W, height / CELL_H);
        let stride = width * 3;
        self.row_cls.resize(cw + RUN_SLACK, 0);
        self.row_rgb.resize(stride, 0);
        self.row_pair.resize(stride, 0);
        self.coarse_idx.resize(cw, 0);
        for cy in 0..ch.min(rows.len() / CELL_H) {
            // the crop of the cell's rows
            let (xs, xe) = rows[CELL_H * cy..CELL_H * (cy + 1)]
                .iter()
                .filter(|r| r.0 < r.1)
                .fold((u16::MAX, 0), |(a, b), r| (a.min(r.0), b.max(r.1)));
            if xs >= xe {
                continue;
            }
            let (cxs, cxe) = (xs as usize / CELL_W, (xe as usize).div_ceil(CELL_W).min(cw));
            if cxs >= cxe {
                continue;
            }
            let (a, b) = (cxs * 3 * CELL_W, cxe * 3 * CELL_W);
            let up = &rgb[CELL_H * cy * stride..][a..b];
            let down = &rgb[(CELL_H * cy + 1) * stride..][a..b];
            // per byte, the mean of the two rows, then of that and the
            // pixel to its right (both vectorised): a cell's left pixel
            // then holds the mean of its top-left 2 x 2 pixels
            let avg = &mut self.row_rgb[a..b];
            for ((o, &u), &d) in avg.iter_mut().zip(up).zip(down) {
                *o = ((u as u16 + d as u16 + 1) >> 1) as u8;
            }
            let (avg, pair) = (&self.row_rgb[a..b], &mut self.row_pair[a..b - 3]);
            for ((o, &l), &r) in pair.iter_mut().zip(avg).zip(&avg[3..]) {
                *o = ((l as u16 + r as u16 + 1) >> 1) as u8;
            }
            let (cls, q) = (&mut self.row_cls[cxs..cxe], &self.row_pair[a..b]);
            let n = cxe - cxs;
            classify_cell_row(q, &mut self.coarse_idx[..n], cls, lut, self.wide);
            encode_row::<COLOURS>(
                &self.row_cls[cxs..],
                n,
                cxs,
                cy as u16,
                &mut self.coarse_runs,
            );
        }
        let cell = (CELL_W * CELL_H) as u32;
        for (i, c) in ColourName::ALL.into_iter().enumerate() {
            let mut out = std::mem::take(&mut self.coarse_blobs[i]);
            components(
                self.coarse_runs.get(bit_index(c)),
                c,
                min_area.div_ceil(cell),
                &mut self.parent,
                &mut self.edges,
                &mut self.acc,
                &mut out,
            );
            let (fw, fh) = (CELL_W as f64, CELL_H as f64);
            let (w16, h16) = (CELL_W as u16, CELL_H as u16);
            for b in out.iter_mut() {
                b.area *= cell;
                // the sample of a cell is at (CELL_W X + 0.5, CELL_H Y + 0.5)
                b.cx = fw * b.cx + 0.5;
                b.cy = fh * b.cy + 0.5;
                b.x_min *= w16;
                b.y_min *= h16;
                b.x_max = (w16 * b.x_max + w16 - 1).min(width as u16 - 1);
                b.y_max = (h16 * b.y_max + h16 - 1).min(height as u16 - 1);
            }
            self.coarse_blobs[i] = out;
        }
    }

    /// Fine pass of coarse-to-fine segmentation: classify at full
    /// resolution (with `smoothing`, neighbours read from the whole frame,
    /// so pixels inside the region are classified exactly as a full pass
    /// would) only inside the union of `rects` (inclusive `(x0, y0, x1, y1)`,
    /// rounded out to 2 x 2 cells) and `rows`. [`Segmenter::extend`] adds
    /// to the region; [`Segmenter::region_blobs`] finds the blobs in it.
    #[allow(clippy::too_many_arguments)]
    pub fn fine(
        &mut self,
        rgb: &[u8],
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        rects: &[(usize, usize, usize, usize)],
        lut: &ColourLut,
        smoothing: Smoothing,
    ) {
        self.spans.clear();
        let (cw, ch) = (width.div_ceil(2), height.div_ceil(2));
        if self.roi_w == cw && self.roi.len() == cw * ch {
            // the last frame's region only
            for &(cy, lo, hi) in &self.marked {
                self.roi[cy * cw + lo..=cy * cw + hi].fill(0);
            }
        } else {
            self.roi.clear();
            self.roi.resize(cw * ch, 0);
            self.roi_w = cw;
        }
        self.marked.clear();
        if !self.start_pass(rgb, width, height) {
            return;
        }
        self.classify_rects(rgb, width, height, rows, rects, lut, smoothing);
    }

    /// Add `rects` to the region of the last [`Segmenter::fine`] call (same
    /// frame and arguments): the pixels not yet classified are. Returns
    /// the class bits ([`crate::colour::colour_bit`]) of the colours that
    /// got new runs (the others' runs, and so their blobs, are as before).
    #[allow(clippy::too_many_arguments)]
    pub fn extend(
        &mut self,
        rgb: &[u8],
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        rects: &[(usize, usize, usize, usize)],
        lut: &ColourLut,
        smoothing: Smoothing,
    ) -> u8 {
        let (cw, ch) = (width.div_ceil(2), height.div_ceil(2));
        if rects.is_empty() || rgb.len() != width * height * 3 || self.roi.len() != cw * ch {
            return 0;
        }
        let spans_before = self.spans.len();
        // the new runs to a list of their own, then merged into the old
        std::mem::swap(&mut self.runs, &mut self.new_runs);
        self.runs.clear();
        self.classify_rects(rgb, width, height, rows, rects, lut, smoothing);
        std::mem::swap(&mut self.runs, &mut self.new_runs);
        if self.spans.len() == spans_before {
            // nothing new
            return 0;
        }
        let mut added = 0u8;
        for k in 0..COLOURS {
            added |= (!self.new_runs.data[k].is_empty() as u8) << k;
            merge_runs(
                &mut self.runs.data[k],
                &self.new_runs.data[k],
                &mut self.merged,
            );
        }
        added
    }

    /// The blobs of the region (of [`Segmenter::fine`] and
    /// [`Segmenter::extend`]) to [`Segmenter::blobs`]. A blob whose
    /// bounding box, one pixel larger, leaves the region (within `rows`)
    /// may be part of a larger one cut by the region: it is marked
    /// [`Blob::clipped`] (checked for blobs at most `check_side` pixels a
    /// side; larger ones are never a dot or a ball anyway).
    pub fn region_blobs(
        &mut self,
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        min_area: u32,
        check_side: u32,
    ) {
        self.region_blobs_except(width, height, rows, min_area, check_side, 0);
    }

    /// [`Segmenter::region_blobs`] but for the colours whose class bits are
    /// in `skip`, whose [`Segmenter::blobs`] are left as they are (see
    /// [`Segmenter::reuse_blobs`]).
    pub fn region_blobs_except(
        &mut self,
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        min_area: u32,
        check_side: u32,
        skip: u8,
    ) {
        for (i, c) in ColourName::ALL.into_iter().enumerate() {
            if skip & colour_bit(c) != 0 {
                continue;
            }
            let mut out = std::mem::take(&mut self.blobs[i]);
            self.region_colour_blobs(c, width, height, rows, min_area, check_side, &mut out);
            self.blobs[i] = out;
        }
    }

    /// As [`Segmenter::region_blobs`], the blobs of one colour (from its
    /// runs, clipped marks set), to `out`.
    #[allow(clippy::too_many_arguments)]
    pub fn region_colour_blobs(
        &mut self,
        c: ColourName,
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        min_area: u32,
        check_side: u32,
        out: &mut Vec<Blob>,
    ) {
        components(
            self.runs.get(bit_index(c)),
            c,
            min_area,
            &mut self.parent,
            &mut self.edges,
            &mut self.acc,
            out,
        );
        largest_first(out);
        self.mark_clipped(width, height, rows, check_side, out);
    }

    /// `blobs` of colour `c`, found by [`Segmenter::region_colour_blobs`]
    /// (same arguments) from the runs the region has now (no new runs of
    /// `c` since), become that colour's [`Segmenter::blobs`], their clipped
    /// marks set for the region as it is now; `blobs` gets the old list
    /// (scratch). The same blobs as finding them again, without the
    /// union-find.
    pub fn reuse_blobs(
        &mut self,
        c: ColourName,
        blobs: &mut Vec<Blob>,
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        check_side: u32,
    ) {
        self.mark_clipped_again(width, height, rows, check_side, blobs);
        self.set_blobs(c, blobs);
    }

    /// After [`Segmenter::extend`] returned `added`, the blobs of the
    /// colours whose class bits are in `colours`, for the grown region:
    /// those with bits in `added` found again (as
    /// [`Segmenter::region_blobs`]), the others kept with their clipped
    /// marks set again (the same blobs as finding them again: they got no
    /// new runs). The other colours' blobs are left as they are.
    #[allow(clippy::too_many_arguments)]
    pub fn update_blobs(
        &mut self,
        colours: u8,
        added: u8,
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        min_area: u32,
        check_side: u32,
    ) {
        self.region_blobs_except(
            width,
            height,
            rows,
            min_area,
            check_side,
            !(added & colours),
        );
        for c in ColourName::ALL {
            if colours & !added & colour_bit(c) != 0 {
                let mut blobs = std::mem::take(&mut self.blobs[c as usize]);
                self.mark_clipped_again(width, height, rows, check_side, &mut blobs);
                self.blobs[c as usize] = blobs;
            }
        }
    }

    /// `blobs` (found by [`Segmenter::region_colour_blobs`] for colour
    /// `c` from the region as it is now) become that colour's
    /// [`Segmenter::blobs`]; `blobs` gets the old list (scratch).
    pub fn set_blobs(&mut self, c: ColourName, blobs: &mut Vec<Blob>) {
        std::mem::swap(&mut self.blobs[c as usize], blobs);
    }

    /// [`Segmenter::mark_clipped`] for blobs marked before: their marks
    /// cleared first, then set for the region as it is now.
    fn mark_clipped_again(
        &self,
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        check_side: u32,
        blobs: &mut [Blob],
    ) {
        for b in blobs.iter_mut() {
            b.clipped = false;
        }
        self.mark_clipped(width, height, rows, check_side, blobs);
    }

    /// Mark the blobs of `out` at most `check_side` pixels a side whose
    /// box, one pixel larger, reaches a crop pixel outside the region as
    /// [`Blob::clipped`].
    fn mark_clipped(
        &self,
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        check_side: u32,
        out: &mut [Blob],
    ) {
        let cw = width.div_ceil(2);
        if self.roi.len() != cw * height.div_ceil(2) {
            return;
        }
        // a blob whose box (one pixel larger) reaches a crop pixel outside
        // the region may be cut
        let crop = |y: usize| rows.get(y).map_or((0, 0), |r| (r.0 as usize, r.1 as usize));
        let roi = &self.roi;
        // pixels x0..=x1 of row y: the cells of those in the crop
        let row_out = |y: usize, x0: usize, x1: usize| {
            let (xs, xe) = crop(y);
            let (lo, hi) = (x0.max(xs), x1.min(xe.saturating_sub(1)));
            lo <= hi && xs < xe && roi[(y / 2) * cw + lo / 2..=(y / 2) * cw + hi / 2].contains(&0)
        };
        // (the region first: most blobs are inside it, where the crop
        // need not be looked at)
        let px_out = |x: usize, y: usize| {
            roi[(y / 2) * cw + x / 2] == 0 && {
                let (xs, xe) = crop(y);
                x >= xs && x < xe
            }
        };
        for b in out.iter_mut() {
            // only blobs small enough to be a dot or a ball matter
            if b.width() > check_side || b.height() > check_side {
                continue;
            }
            let x0 = (b.x_min as usize).saturating_sub(1);
            let x1 = (b.x_max as usize + 1).min(width - 1);
            let y0 = (b.y_min as usize).saturating_sub(1);
            let y1 = (b.y_max as usize + 1).min(height - 1);
            b.clipped = row_out(y0, x0, x1)
                || row_out(y1, x0, x1)
                || (y0..=y1).any(|y| px_out(x0, y) || px_out(x1, y));
        }
    }

    /// Classify the cells of `rects` not yet in the region (marking them
    /// in it), row by row: runs to [`Segmenter::runs`] (in row order, then
    /// x order), the spans classified to [`Segmenter::spans`].
    #[allow(clippy::too_many_arguments)]
    fn classify_rects(
        &mut self,
        rgb: &[u8],
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        rects: &[(usize, usize, usize, usize)],
        lut: &ColourLut,
        smoothing: Smoothing,
    ) {
        #[cfg(target_arch = "x86_64")]
        if self.wide {
            // SAFETY: `wide` is set only where the CPU has AVX2, checked
            // at run time (`wide_vectors_available`)
            #[allow(unsafe_code)]
            unsafe {
                self.classify_rects_avx2(rgb, width, height, rows, rects, lut, smoothing)
            };
            return;
        }
        self.classify_rects_body(rgb, width, height, rows, rects, lut, smoothing);
    }

    /// [`Segmenter::classify_rects`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[allow(clippy::too_many_arguments)]
    fn classify_rects_avx2(
        &mut self,
        rgb: &[u8],
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        rects: &[(usize, usize, usize, usize)],
        lut: &ColourLut,
        smoothing: Smoothing,
    ) {
        self.classify_rects_body(rgb, width, height, rows, rects, lut, smoothing);
    }

    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn classify_rects_body(
        &mut self,
        rgb: &[u8],
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        rects: &[(usize, usize, usize, usize)],
        lut: &ColourLut,
        smoothing: Smoothing,
    ) {
        const NEW: u8 = 2;
        const ONES: u64 = 0x0101_0101_0101_0101;
        let (cw, ch) = (width.div_ceil(2), height.div_ceil(2));
        let first_new = self.spans.len();
        // mark the new cells, and per cell row the x range they are in
        self.new_cells.clear();
        self.new_cells.resize(ch, (usize::MAX, 0));
        let (mut cy_lo, mut cy_hi) = (usize::MAX, 0);
        for &(x0, y0, x1, y1) in rects {
            if x0 > x1 || y0 > y1 || x0 >= width || y0 >= height {
                continue;
            }
            let (cx0, cx1) = (x0 / 2, x1.min(width - 1) / 2);
            let (ry0, ry1) = (y0 / 2, (y1.min(height - 1) / 2).min(ch - 1));
            for cy in ry0..=ry1 {
                let row = &mut self.roi[cy * cw..(cy + 1) * cw];
                // branch-free, eight cells a word: cells not yet in (0)
                // become NEW (cells hold 0, 1 or NEW = 2)
                let mut fresh = 0u64;
                let cells = &mut row[cx0..=cx1];
                let n = cells.len();
                let mut mark = |w8: &mut [u8]| {
                    let w = u64::from_ne_bytes((&*w8).try_into().expect("8 cells"));
                    let zero = !(w | (w >> 1)) & ONES;
                    fresh |= zero;
                    w8.copy_from_slice(&(w | (zero << 1)).to_ne_bytes());
                };
                if n >= 8 {
                    // whole words, the last one overlapping the one before
                    // (marking a cell twice leaves it as once)
                    let mut i = 0;
                    while i + 8 < n {
                        mark(&mut cells[i..i + 8]);
                        i += 8;
                    }
                    mark(&mut cells[n - 8..]);
                } else {
                    for c in cells.iter_mut() {
                        let z = (*c == 0) as u8;
                        fresh |= z as u64;
                        *c |= z * NEW;
                    }
                }
                if fresh != 0 {
                    let r = &mut self.new_cells[cy];
                    *r = (r.0.min(cx0), r.1.max(cx1));
                    cy_lo = cy_lo.min(cy);
                    cy_hi = cy_hi.max(cy);
                }
            }
        }
        // the new cells' pixels, row by row, clipped to the crop
        let mut intervals = std::mem::take(&mut self.intervals);
        for cy in cy_lo..=cy_hi.min(ch.saturating_sub(1)) {
            let (lo, hi) = self.new_cells[cy];
            if lo > hi {
                continue;
            }
            self.marked.push((cy, lo, hi));
            intervals.clear();
            let row = &mut self.roi[cy * cw..(cy + 1) * cw];
            let mut cx = lo;
            while cx <= hi {
                // no new cell among the next eight: skip them
                if cx + 8 <= hi + 1
                    && u64::from_ne_bytes(row[cx..cx + 8].try_into().expect("8 cells"))
                        & (u64::from_ne_bytes([NEW; 8]))
                        == 0
                {
                    cx += 8;
                    continue;
                }
                if row[cx] != NEW {
                    cx += 1;
                    continue;
                }
                let start = cx;
                while cx + 8 <= hi + 1
                    && u64::from_ne_bytes(row[cx..cx + 8].try_into().expect("8 cells"))
                        == u64::from_ne_bytes([NEW; 8])
                {
                    row[cx..cx + 8].fill(1);
                    cx += 8;
                }
                while cx <= hi && row[cx] == NEW {
                    row[cx] = 1;
                    cx += 1;
                }
                intervals.push((start as u16, cx as u16));
            }
            for y in 2 * cy..(2 * cy + 2).min(height) {
                let Some(&(xs, xe)) = rows.get(y) else {
                    continue;
                };
                for &(a, b) in &intervals {
                    let (pa, pb) = ((2 * a).max(xs), (2 * b).min(xe).min(width as u16));
                    if pa < pb {
                        self.spans.push((y as u16, pa, pb));
                    }
                }
            }
        }
        self.intervals = intervals;
        let spans = std::mem::take(&mut self.spans);
        let new = &spans[first_new..];
        let mut k = 0;
        while k < new.len() {
            // row y's spans new[k..k2], the next row's new[k2..k3]
            let y = new[k].0;
            let k2 = k + new[k..].iter().take_while(|s| s.0 == y).count();
            let k3 = k2 + new[k2..].iter().take_while(|s| s.0 == y + 1).count();
            let paired = smoothing == Smoothing::Binomial3x3
                && k3 - k2 == k2 - k
                && new[k..k2]
                    .iter()
                    .zip(&new[k2..k3])
                    .all(|(a, b)| (a.1, a.2) == (b.1, b.2));
            if paired {
                // a cell row's two rows, the same spans: smoothed and
                // classified together (half the loops), then encoded in
                // row order
                let y = y as usize;
                for &(_, a, b) in &new[k..k2] {
                    self.binomial_rows::<2>(rgb, width, height, y, a as usize, b as usize, lut);
                }
                let row2 = width + RUN_SLACK;
                for (r, y) in [(0, y), (row2, y + 1)] {
                    for &(_, a, b) in &new[k..k2] {
                        let (a, b) = (a as usize, b as usize);
                        let cls = &self.row_cls[r + a..];
                        encode_row::<COLOURS>(cls, b - a, a, y as u16, &mut self.runs);
                    }
                }
                k = k3;
            } else {
                for &(y, a, b) in &new[k..k2] {
                    self.classify_span(
                        rgb, width, height, y as usize, a as usize, b as usize, lut, smoothing,
                    );
                }
                k = k2;
            }
        }
        self.spans = spans;
    }

    /// Binomial smoothing and classification of pixels `xs..xe` of rows
    /// `y..y + N` (`N` is 1 or 2; both rows in the frame): classes to
    /// `row_cls` (the second row's from `width + RUN_SLACK` on).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn binomial_rows<const N: usize>(
        &mut self,
        rgb: &[u8],
        width: usize,
        height: usize,
        y: usize,
        xs: usize,
        xe: usize,
        lut: &ColourLut,
    ) {
        let stride = width * 3;
        let (a, b) = (xs * 3, xe * 3);
        // source rows y - 1 ..= y + 2, the frame's edge rows repeated
        let src = |k: usize| {
            let r = (y + k).saturating_sub(1).min(height - 1);
            &rgb[r * stride..(r + 1) * stride]
        };
        let rows = [src(0), src(1), src(2), src(3)];
        // the interior bins (both neighbours in the frame), over whole
        // vectors where the row allows (extra bins and sums are of real
        // pixels, and unused): no scalar tails
        let (ia, ib) = (a.max(3), b.min(stride.saturating_sub(3)));
        let (oa, ob) = widen(ia, ib, 3, stride.saturating_sub(3), 16);
        // vertical sums one pixel beyond them; the frame's edge pixels
        // repeat
        let (va, vb) = widen(
            a.min(oa).saturating_sub(3),
            (b.max(ob) + 3).min(stride),
            0,
            stride,
            16,
        );
        let [s0, s1, s2, s3] = rows.map(|r| &r[va..vb]);
        let (v0, v1) = self.vert.split_at_mut(stride);
        let (v0, v1) = (&mut v0[va..vb], &mut v1[va..vb]);
        if N == 2 {
            for (((o0, o1), (&x0, &x1)), (&x2, &x3)) in v0
                .iter_mut()
                .zip(v1.iter_mut())
                .zip(s0.iter().zip(s1))
                .zip(s2.iter().zip(s3))
            {
                *o0 = x0 as u16 + 2 * x1 as u16 + x2 as u16;
                *o1 = x1 as u16 + 2 * x2 as u16 + x3 as u16;
            }
        } else {
            for (((o, &x0), &x1), &x2) in v0.iter_mut().zip(s0).zip(s1).zip(s2) {
                *o = x0 as u16 + 2 * x1 as u16 + x2 as u16;
            }
        }
        let (v0, v1) = self.vert.split_at(stride);
        // the smoothed value's table bin: >> 4 rounds the sum of weights
        // 16, >> 2 more its bin
        let smooth = |l: u16, m: u16, r: u16| ((l + 2 * m + r + 8) >> (4 + SHIFT)) as u8;
        #[cfg(target_arch = "x86_64")]
        if self.wide {
            // the horizontal pass, the bins' indices and the lookups in
            // one AVX2 loop over the pixels with both neighbours; the
            // frame's edge pixels (the missing neighbour is the pixel
            // itself) one by one
            let (c0, c1) = self.row_cls.split_at_mut(width + RUN_SLACK);
            for (v, c) in [(v0, c0), (v1, c1)].into_iter().take(N) {
                let c = &mut c[xs..xe];
                let (ia, ib) = (xs.max(1).min(xe), xe.min(width - 1).max(xs));
                for x in (xs..ia).chain(ib.max(ia)..xe) {
                    let bin = |k: usize| {
                        let m = v[3 * x + k];
                        let l = if x >= 1 { v[3 * x + k - 3] } else { m };
                        let r = if x + 1 < width { v[3 * x + k + 3] } else { m };
                        smooth(l, m, r) << SHIFT
                    };
                    c[x - xs] = lut.classify(bin(0), bin(1), bin(2));
                }
                if ia < ib {
                    // SAFETY: `wide` is set only where the CPU has AVX2
                    #[allow(unsafe_code)]
                    unsafe {
                        crate::colour::classify_smoothed_avx2(
                            &v[..stride],
                            ia,
                            lut,
                            &mut c[ia - xs..ib - xs],
                        )
                    };
                }
            }
            return;
        }
        let (o0, o1) = self.row_rgb.split_at_mut(stride);
        if oa < ob {
            let (l0, m0, r0) = (&v0[oa - 3..ob - 3], &v0[oa..ob], &v0[oa + 3..ob + 3]);
            let (l1, m1, r1) = (&v1[oa - 3..ob - 3], &v1[oa..ob], &v1[oa + 3..ob + 3]);
            let (p0, p1) = (&mut o0[oa..ob], &mut o1[oa..ob]);
            for (((o, &l), &m), &r) in p0.iter_mut().zip(l0).zip(m0).zip(r0) {
                *o = smooth(l, m, r);
            }
            if N == 2 {
                for (((o, &l), &m), &r) in p1.iter_mut().zip(l1).zip(m1).zip(r1) {
                    *o = smooth(l, m, r);
                }
            }
        }
        // frame edges: the missing neighbour is the pixel itself
        for (v, o) in [(v0, &mut *o0), (v1, &mut *o1)].into_iter().take(N) {
            for i in (a..ia.min(b)).chain(ib.max(a)..b) {
                let m = v[i];
                let l = if i >= 3 { v[i - 3] } else { m };
                let r = if i + 3 < stride { v[i + 3] } else { m };
                o[i] = smooth(l, m, r);
            }
        }
        // the rows hold table bins: classify them
        let (c0, c1) = self.row_cls.split_at_mut(width + RUN_SLACK);
        let (c0, c1) = (&mut c0[xs..xe], &mut c1[xs..xe]);
        let (q0, q1) = (&o0[a..b], &o1[a..b]);
        // table indices (vector code), then one lookup a pixel
        let n = xe - xs;
        self.idx.resize(2 * width, 0);
        let (i0, i1) = self.idx.split_at_mut(width);
        for (i, q, c) in [(i0, q0, c0), (i1, q1, c1)].into_iter().take(N) {
            let i = &mut i[..n];
            bins_index(q, i);
            lookup(i, c, |i| lut.classify_index(i));
        }
    }

    /// Smooth, classify and run-length encode row `y`, pixels `xs..xe`
    /// (buffers sized by [`Segmenter::start_pass`]).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn classify_span(
        &mut self,
        rgb: &[u8],
        width: usize,
        height: usize,
        y: usize,
        xs: usize,
        xe: usize,
        lut: &ColourLut,
        smoothing: Smoothing,
    ) {
        let stride = width * 3;
        let (a, b) = (xs * 3, xe * 3);
        let cur = &rgb[y * stride..(y + 1) * stride];
        let row: &[u8] = match smoothing {
            Smoothing::None => cur,
            Smoothing::Vertical => {
                let up = &rgb[y.saturating_sub(1) * stride..][..stride];
                let down = &rgb[(y + 1).min(height - 1) * stride..][..stride];
                let (u, c, d) = (&up[a..b], &cur[a..b], &down[a..b]);
                let out = &mut self.row_rgb[a..b];
                for (((o, &u), &c), &d) in out.iter_mut().zip(u).zip(c).zip(d) {
                    *o = ((u as u16 + 2 * c as u16 + d as u16 + 2) >> 2) as u8;
                }
                &self.row_rgb
            }
            Smoothing::Binomial3x3 => {
                // smoothed to table bins and classified in one go
                self.binomial_rows::<1>(rgb, width, height, y, xs, xe, lut);
                encode_row::<COLOURS>(&self.row_cls[xs..], xe - xs, xs, y as u16, &mut self.runs);
                return;
            }
        };
        let cls = &mut self.row_cls[xs..xe];
        for (c, px) in cls.iter_mut().zip(row[a..b].chunks_exact(3)) {
            *c = lut.classify(px[0], px[1], px[2]);
        }
        encode_row::<COLOURS>(&self.row_cls[xs..], xe - xs, xs, y as u16, &mut self.runs);
    }

    fn all_components(&mut self, min_area: u32) {
        for (i, c) in ColourName::ALL.into_iter().enumerate() {
            let mut out = std::mem::take(&mut self.blobs[i]);
            components(
                self.runs.get(bit_index(c)),
                c,
                min_area,
                &mut self.parent,
                &mut self.edges,
                &mut self.acc,
                &mut out,
            );
            largest_first(&mut out);
            self.blobs[i] = out;
        }
    }
}

/// The colours' class bits (bits `0..COLOURS` of a class mask).
const COLOURS: usize = ColourName::ALL.len();

/// Runs by class bit: list `k` holds the runs `(y, x0, x1)` of the pixels
/// whose class mask has bit `k`, in row order, then x order, none touching
/// another of its row (as [`components`] needs).
#[derive(Debug, Default, Clone)]
struct Lists {
    data: [Vec<(u16, u16, u16)>; 8],
}

impl Lists {
    /// The runs with bit `k`.
    fn get(&self, k: usize) -> &[(u16, u16, u16)] {
        &self.data[k & 7]
    }

    fn clear(&mut self) {
        for d in self.data.iter_mut() {
            d.clear();
        }
    }
}

/// Append to `lists` the runs of each of the first `B` class bits in one
/// classified row, `cls[..n]` (`cls[i]` is pixel `x0 + i` of row `y`;
/// bytes of `cls` beyond `n` may be read, never used). 64 pixels at a time:
/// per bit present in the block (or in a run still open from the block
/// before), a word of the pixels that have it, whose changes are where
/// its runs start and end.
#[inline(always)]
fn encode_row<const B: usize>(cls: &[u8], n: usize, x0: usize, y: u16, lists: &mut Lists) {
    let n = n.min(cls.len());
    // bit k: a run of bit k is open at the block's start, from start[k]
    let mut open = 0u32;
    let mut start = [0u16; B];
    let all = ((1u32 << B) - 1) as u8;
    let mut c = 0;
    while c < n {
        let len = (n - c).min(64);
        // a copy only for a block the row's bytes do not cover
        let tmp: [u8; 64];
        let block: &[u8; 64] = match cls.get(c..c + 64) {
            Some(b) => b.try_into().expect("64 classes"),
            None => {
                let mut t = [0u8; 64];
                t[..len].copy_from_slice(&cls[c..c + len]);
                tmp = t;
                &tmp
            }
        };
        let valid = u64::MAX >> (64 - len);
        let words: [u64; 8] = std::array::from_fn(|i| {
            u64::from_le_bytes(block[8 * i..8 * i + 8].try_into().expect("8 classes"))
        });
        // the bits any class of the block has (or a byte past `n`: that
        // only costs a look)
        let any = words.iter().fold(0, |a, w| a | w);
        let any = (any | any >> 32) as u32;
        let any = any | any >> 16;
        let mut look = ((any | any >> 8) as u8 & all) as u32 | open;
        while look != 0 {
            let k = look.trailing_zeros() as usize;
            look &= look - 1;
            let m = bit_word(&words, k) & valid;
            let was = (open >> k) & 1;
            let prev = (m << 1) | was as u64;
            // starts: has it, the pixel before has not; ends (exclusive):
            // has not, the pixel before has (bit `len` when the block
            // ends the row in a run)
            let mut s = m & !prev;
            let mut e = !m & prev;
            let at = |b: u64| (x0 + c + b.trailing_zeros() as usize) as u16;
            let list = &mut lists.data[k];
            if was == 1 && e != 0 {
                list.push((y, start[k], at(e)));
                e &= e - 1;
                open &= !(1 << k);
            }
            // the other runs start and end in the block
            while e != 0 {
                list.push((y, at(s), at(e)));
                s &= s - 1;
                e &= e - 1;
            }
            if s != 0 {
                // a run that goes on into the next block
                start[k] = at(s);
                open |= 1 << k;
            }
        }
        c += 64;
    }
    // runs to the row's end
    while open != 0 {
        let k = open.trailing_zeros() as usize;
        open &= open - 1;
        lists.data[k].push((y, start[k], (x0 + n) as u16));
    }
}

/// Bit `i` set where `words`' byte `i` (little-endian) has bit `k`.
#[inline(always)]
fn bit_word(words: &[u64; 8], k: usize) -> u64 {
    #[cfg(target_arch = "x86_64")]
    {
        // the bit shifted to each byte's top, sixteen bytes a move mask
        use std::arch::x86_64::{
            _mm_cvtsi32_si128, _mm_movemask_epi8, _mm_set_epi64x, _mm_sll_epi16,
        };
        // SAFETY: SSE2 is part of every x86-64 CPU (the target's
        // baseline); these intrinsics only compute on values
        #[allow(unsafe_code)]
        unsafe {
            let shift = _mm_cvtsi32_si128(7 - k as i32);
            (0..4).fold(0u64, |m, j| {
                let v = _mm_set_epi64x(words[2 * j + 1] as i64, words[2 * j] as i64);
                m | (_mm_movemask_epi8(_mm_sll_epi16(v, shift)) as u32 as u64) << (16 * j)
            })
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        bit_word_scalar(words, k)
    }
}

/// [`bit_word`] eight bytes a multiply: bit `k` of each byte, moved to
/// the byte's bit 0, gathered into the top byte.
#[cfg_attr(target_arch = "x86_64", allow(dead_code))]
fn bit_word_scalar(words: &[u64; 8], k: usize) -> u64 {
    const ONES: u64 = 0x0101_0101_0101_0101;
    // gathers bit 8t of a word into bit 56 + t
    const GATHER: u64 = 0x0102_0408_1020_4080;
    words.iter().enumerate().fold(0, |m, (i, &w)| {
        m | (((w >> k) & ONES).wrapping_mul(GATHER) >> 56) << (8 * i)
    })
}

/// Merge `new` into `runs` (both in row order, then x order, neither with
/// runs touching in a row), joining runs of the two that touch.
fn merge_runs(
    runs: &mut Vec<(u16, u16, u16)>,
    new: &[(u16, u16, u16)],
    merged: &mut Vec<(u16, u16, u16)>,
) {
    if new.is_empty() {
        return;
    }
    // runs of rows before the first new one stay as they are
    let keep = runs.partition_point(|r| r.0 < new[0].0);
    merged.clear();
    merged.extend_from_slice(&runs[..keep]);
    let push = |merged: &mut Vec<(u16, u16, u16)>, r: (u16, u16, u16)| match merged.last_mut() {
        Some(l) if l.0 == r.0 && l.2 == r.1 => l.2 = r.2,
        _ => merged.push(r),
    };
    let (mut i, mut j) = (keep, 0);
    while i < runs.len() && j < new.len() {
        if (runs[i].0, runs[i].1) <= (new[j].0, new[j].1) {
            push(merged, runs[i]);
            i += 1;
        } else {
            push(merged, new[j]);
            j += 1;
        }
    }
    for &r in runs[i..].iter().chain(&new[j..]) {
        push(merged, r);
    }
    std::mem::swap(runs, merged);
}

/// Index of a colour's bit in a class mask (its list in [`Lists`]).
fn bit_index(c: ColourName) -> usize {
    colour_bit(c).trailing_zeros() as usize
}

/// Union-find over the runs `crun` (`(y, x0, x1)`, row order, then x
/// order, none touching another of its row; 8-connected); blobs of at
/// least `min_area` pixels, labelled colour `c`, to `out` in the order of
/// their first pixel, row by row (see [`largest_first`]).
fn components(
    crun: &[(u16, u16, u16)],
    c: ColourName,
    min_area: u32,
    parent: &mut Vec<u32>,
    edges: &mut Vec<(u32, u32)>,
    acc: &mut Vec<Acc>,
    out: &mut Vec<Blob>,
) {
    out.clear();
    let n = crun.len();
    // touching pairs: a walk over two rows takes fewer steps than the
    // rows have runs, so 2n entries hold them all
    if edges.len() < 2 * n + 1 {
        edges.resize(2 * n + 1, (0, 0));
    }
    let edges = &mut edges[..2 * n + 1];
    let mut e = 0;
    parent.clear();
    parent.extend(0..n as u32);
    // two pointers: previous row's runs [p0, p1), current row's [c0, c1)
    let (mut p0, mut p1) = (0usize, 0usize);
    let mut c0 = 0usize;
    while c0 < n {
        let y = crun[c0].0;
        let mut c1 = c0 + 1;
        while c1 < n && crun[c1].0 == y {
            c1 += 1;
        }
        if p1 > p0 && crun[p0].0 + 1 == y {
            // one merge-like walk over both rows: each step looks at one
            // pair and moves past the run that ends first (no inner loops,
            // whose exits are hard to predict on noisy rows). 8-connected:
            // [x0, x1) touches [px0, px1) when x0 <= px1 and px0 <= x1.
            // The touching pairs are collected without a branch (each
            // step writes one, which counts only if the runs touch), and
            // joined after the walk.
            let (cur, prev) = (&crun[..c1], &crun[..p1]);
            let (mut i, mut j) = (c0, p0);
            while i < cur.len() && j < prev.len() {
                let (_, x0, x1) = cur[i];
                let (_, px0, px1) = prev[j];
                if let Some(slot) = edges.get_mut(e) {
                    *slot = (i as u32, j as u32);
                }
                e += ((x0 <= px1) & (px0 <= x1)) as usize;
                // runs of a row neither overlap nor touch: the current one
                // can still touch the next previous run only if it ends
                // beyond this one
                let next_i = x1 < px1;
                i += next_i as usize;
                j += (!next_i) as usize;
            }
        }
        p0 = c0;
        p1 = c1;
        c0 = c1;
    }
    for &(a, b) in &edges[..e.min(edges.len())] {
        union(parent, a, b);
    }
    // every run's parent is a run before it (roots are the first of their
    // set): in index order, a parent's parent is already its root. A
    // root's run is its blob's first (its top row); the runs are taken in
    // row order, so each blob's last run is on its bottom row
    const EMPTY: Acc = Acc {
        area: 0,
        x_min: u32::MAX,
        x_end: 0,
        y_max: 0,
        sx: 0,
        sy: 0,
    };
    acc.clear();
    acc.resize(n, EMPTY);
    let parent = &mut parent[..n];
    for (i, &(y, x0, x1)) in crun.iter().enumerate() {
        let root = parent[parent[i] as usize];
        parent[i] = root;
        let (y, x0, x1) = (y as u32, x0 as u32, x1 as u32);
        let len = x1 - x0;
        let Some(a) = acc.get_mut(root as usize) else {
            continue;
        };
        a.area += len;
        // twice the sum of x over x0..x1, (x0 + x1 - 1) * len (halved
        // at the end)
        a.sx += (x0 + x1 - 1) as u64 * len as u64;
        a.sy += y as u64 * len as u64;
        a.x_min = a.x_min.min(x0);
        a.x_end = a.x_end.max(x1);
        a.y_max = y;
    }
    // the roots large enough, gathered without a branch, then their blobs
    let mut k = 0;
    for (i, a) in acc.iter().enumerate() {
        parent[k] = i as u32;
        k += (a.area >= min_area.max(1)) as usize;
    }
    for &i in &parent[..k] {
        let a = &acc[i as usize];
        out.push(Blob {
            colour: c,
            area: a.area,
            cx: (a.sx / 2) as f64 / a.area as f64,
            cy: a.sy as f64 / a.area as f64,
            x_min: a.x_min as u16,
            y_min: crun[i as usize].0,
            x_max: (a.x_end - 1) as u16,
            y_max: a.y_max as u16,
            clipped: false,
        });
    }
}

/// Largest first; equal areas stay in the order of their first pixel.
fn largest_first(blobs: &mut [Blob]) {
    blobs.sort_by_key(|b| std::cmp::Reverse(b.area));
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[i as usize];
        parent[i as usize] = parent[p as usize];
        i = p;
    }
    i
}

fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        // keep the smaller index as root: roots stay first in their set
        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
        parent[hi as usize] = lo;
    }
}

/// Connected components of a small rectangle of per-pixel bit masks (one
/// bit per threshold level, say), for re-segmenting a window several ways
/// at the cost of one run-length encoding.
#[derive(Debug, Default)]
pub(crate) struct MaskRegions {
    runs: Lists,
    parent: Vec<u32>,
    edges: Vec<(u32, u32)>,
    acc: Vec<Acc>,
}

impl MaskRegions {
    /// Run-length encode `masks` (`rw` pixels a row, row-major), whose
    /// first pixel is frame pixel `(x0, y0)`.
    pub fn encode(&mut self, masks: &[u8], rw: usize, x0: usize, y0: usize) {
        self.runs.clear();
        if rw == 0 {
            return;
        }
        for (i, row) in masks.chunks_exact(rw).enumerate() {
            encode_row::<8>(row, rw, x0, (y0 + i) as u16, &mut self.runs);
        }
    }

    /// The 8-connected blobs of the pixels whose mask has `bit`, labelled
    /// colour `c`, largest first (as [`Segmenter`]'s blobs).
    pub fn blobs(&mut self, bit: u8, c: ColourName, out: &mut Vec<Blob>) {
        components(
            self.runs.get(bit.trailing_zeros() as usize),
            c,
            1,
            &mut self.parent,
            &mut self.edges,
            &mut self.acc,
            out,
        );
        largest_first(out);
    }
}

/// Classes of the table indices `idx` to `cls` by `class` (as many as
/// both hold): eight at a time, the last eight overlapping the ones before
/// (no loop exit per pixel).
#[inline(always)]
fn lookup<I: Copy>(idx: &[I], cls: &mut [u8], class: impl Fn(I) -> u8) {
    let n = idx.len().min(cls.len());
    if n < 8 {
        for (c, &i) in cls.iter_mut().zip(idx) {
            *c = class(i);
        }
        return;
    }
    let mut x = 0;
    loop {
        let at = x.min(n - 8);
        let i: &[I; 8] = idx[at..at + 8].try_into().expect("8 indices");
        let c: &mut [u8; 8] = (&mut cls[at..at + 8]).try_into().expect("8 classes");
        for k in 0..8 {
            c[k] = class(i[k]);
        }
        if at == n - 8 {
            break;
        }
        x += 8;
    }
}

/// The coarse classes of a row of cells `q` (each cell's colour at the
/// start of its `3 * CELL_W` bytes) to `cls`: table indices and lookups in
/// one AVX2 loop if `wide` (a [`Segmenter`]'s flag, set only where the CPU
/// has AVX2), else the indices as vector code to `idx`, then one lookup a
/// cell.
#[inline(always)]
fn classify_cell_row(q: &[u8], idx: &mut [u16], cls: &mut [u8], lut: &ColourLut, wide: bool) {
    #[cfg(target_arch = "x86_64")]
    if wide {
        const _: () = assert!(CELL_W == 2, "classify_cells_avx2 reads 6-byte cells");
        // SAFETY: `wide` is set only where the CPU has AVX2
        #[allow(unsafe_code)]
        unsafe {
            crate::colour::classify_cells_avx2(q, lut, cls)
        };
        return;
    }
    let _ = wide;
    coarse_index::<{ 3 * CELL_W }>(q, idx);
    lookup(idx, cls, |i| lut.classify_coarse_index(i));
}

/// Coarse cells of coarse-to-fine segmentation, pixels: each is sampled as
/// the mean of its top 2 x 2 pixels.
const CELL_W: usize = 2;
const CELL_H: usize = 4;

/// Bytes a row of classes has past its last pixel, so that [`encode_row`]
/// reads a row's last block of 64 classes in place (without them it reads
/// a copy).
const RUN_SLACK: usize = 72;

/// `[lo, hi)` grown to a multiple of `n` long within `[min, max)` (or to
/// all of it), moved left where it would pass `max`.
fn widen(lo: usize, hi: usize, min: usize, max: usize, n: usize) -> (usize, usize) {
    if lo >= hi {
        return (lo, hi);
    }
    let len = (hi - lo).next_multiple_of(n);
    if len >= max.saturating_sub(min) {
        (min.min(lo), max.max(hi))
    } else {
        let s = lo.min(max - len);
        (s, s + len)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::Calibration;

    fn image(w: usize, h: usize, f: impl Fn(usize, usize) -> [u8; 3]) -> Vec<u8> {
        let mut v = Vec::with_capacity(w * h * 3);
        for y in 0..h {
            for x in 0..w {
                v.extend_from_slice(&f(x, y));
            }
        }
        v
    }

    fn seg(rgb: &[u8], w: usize, h: usize, s: Smoothing) -> Segmenter {
        let lut = ColourLut::new(&Calibration::default());
        let rows = vec![(0u16, w as u16); h];
        let mut sg = Segmenter::new();
        sg.segment(rgb, w, h, &rows, &lut, s, 1);
        sg
    }

    const GREY: [u8; 3] = [100, 100, 100];
    const YELLOW: [u8; 3] = [230, 220, 30];
    const RED: [u8; 3] = [240, 10, 10];

    #[test]
    fn disc_blob_has_its_centroid_area_and_box() {
        let (w, h) = (64, 48);
        let rgb = image(w, h, |x, y| {
            let (dx, dy) = (x as f64 - 20.0, y as f64 - 30.0);
            if dx * dx + dy * dy <= 25.0 {
                YELLOW
            } else {
                GREY
            }
        });
        let sg = seg(&rgb, w, h, Smoothing::None);
        let b = &sg.blobs[1];
        assert_eq!(b.len(), 1, "{b:?}");
        assert_eq!(b[0].colour, ColourName::Yellow);
        assert_eq!(b[0].area, 81);
        assert!((b[0].cx - 20.0).abs() < 1e-9 && (b[0].cy - 30.0).abs() < 1e-9);
        assert_eq!(
            (b[0].x_min, b[0].x_max, b[0].y_min, b[0].y_max),
            (15, 25, 25, 35)
        );
        assert!(sg.blobs[0].is_empty());
        // smoothing keeps the centroid of a symmetric blob
        let sg = seg(&rgb, w, h, Smoothing::Binomial3x3);
        let b = &sg.blobs[1];
        assert_eq!(b.len(), 1);
        assert!((b[0].cx - 20.0).abs() < 1e-9 && (b[0].cy - 30.0).abs() < 1e-9);
    }

    #[test]
    fn u_shape_joins_and_diagonals_are_8_connected() {
        let (w, h) = (20, 10);
        // a U: two columns joined at the bottom, plus a diagonal chain
        let rgb = image(w, h, |x, y| {
            let u =
                ((2..=6).contains(&y) && (x == 2 || x == 6)) || (y == 6 && (2..=6).contains(&x));
            let d = (10..=14).contains(&x) && y == x - 10 + 2;
            if u || d { RED } else { GREY }
        });
        let sg = seg(&rgb, w, h, Smoothing::None);
        let b = &sg.blobs[0];
        assert_eq!(b.len(), 2, "{b:?}");
        assert_eq!(b[0].area, 13);
        assert_eq!(b[1].area, 5);
    }

    #[test]
    fn rows_limit_the_classified_area() {
        let (w, h) = (32, 8);
        let rgb = image(w, h, |_, _| YELLOW);
        let lut = ColourLut::new(&Calibration::default());
        let rows: Vec<(u16, u16)> = (0..h)
            .map(|y| if y < 4 { (4, 10) } else { (0, 0) })
            .collect();
        let mut sg = Segmenter::new();
        sg.segment(&rgb, w, h, &rows, &lut, Smoothing::Binomial3x3, 1);
        assert_eq!(sg.blobs[1].len(), 1);
        assert_eq!(sg.blobs[1][0].area, 24);
        assert_eq!((sg.blobs[1][0].x_min, sg.blobs[1][0].x_max), (4, 9));
    }

    #[test]
    fn interlaced_chroma_is_joined_by_vertical_smoothing() {
        // a yellow square whose odd rows are grey-ish yellow: unsmoothed it
        // splits into rows, smoothed it is one blob
        let (w, h) = (30, 30);
        let rgb = image(w, h, |x, y| {
            if (10..20).contains(&x) && (10..20).contains(&y) {
                if y % 2 == 0 { YELLOW } else { [200, 190, 150] }
            } else {
                GREY
            }
        });
        assert!(seg(&rgb, w, h, Smoothing::None).blobs[1].len() >= 4);
        let sg = seg(&rgb, w, h, Smoothing::Vertical);
        assert_eq!(sg.blobs[1].len(), 1, "{:?}", sg.blobs[1]);
    }

    /// Blobs of one bit by flood fill over the pixels (8-connected): area,
    /// box and pixel sums, sorted as `components` sorts.
    fn flood_blobs(masks: &[u8], w: usize, bit: u8) -> Vec<(u32, u64, u64, [u16; 4])> {
        let h = masks.len() / w;
        let mut seen = vec![false; masks.len()];
        let mut out = Vec::new();
        for start in 0..masks.len() {
            if seen[start] || masks[start] & bit == 0 {
                continue;
            }
            seen[start] = true;
            let mut stack = vec![start];
            let (mut area, mut sx, mut sy) = (0u32, 0u64, 0u64);
            let mut bx = [u16::MAX, u16::MAX, 0, 0];
            while let Some(i) = stack.pop() {
                let (x, y) = (i % w, i / w);
                area += 1;
                sx += x as u64;
                sy += y as u64;
                bx = [
                    bx[0].min(x as u16),
                    bx[1].min(y as u16),
                    bx[2].max(x as u16),
                    bx[3].max(y as u16),
                ];
                for dy in -1i64..=1 {
                    for dx in -1i64..=1 {
                        let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                        if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                            continue;
                        }
                        let j = ny as usize * w + nx as usize;
                        if !seen[j] && masks[j] & bit != 0 {
                            seen[j] = true;
                            stack.push(j);
                        }
                    }
                }
            }
            out.push((area, sx, sy, bx));
        }
        out.sort_by_key(|b| std::cmp::Reverse(b.0));
        out
    }

    proptest::proptest! {
        #[test]
        fn runs_and_union_find_equal_a_flood_fill(
            w in 1usize..40,
            h in 1usize..30,
            density in 0.05f64..0.95,
            seed in 0u64..u64::MAX,
        ) {
            let mut x = seed | 1;
            let mut next = || {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                x
            };
            // masks of two bits, each set with the given density
            let masks: Vec<u8> = (0..w * h)
                .map(|_| {
                    let a = ((next() % 1000) as f64) < density * 1000.0;
                    let b = ((next() % 1000) as f64) < density * 1000.0;
                    a as u8 | ((b as u8) << 1)
                })
                .collect();
            let mut regions = MaskRegions::default();
            regions.encode(&masks, w, 0, 0);
            for bit in [1u8, 2] {
                let mut got = Vec::new();
                regions.blobs(bit, ColourName::Red, &mut got);
                let want = flood_blobs(&masks, w, bit);
                proptest::prop_assert_eq!(got.len(), want.len());
                for (g, (area, sx, sy, bx)) in got.iter().zip(&want) {
                    proptest::prop_assert_eq!(g.area, *area);
                    proptest::prop_assert!((g.cx - *sx as f64 / *area as f64).abs() < 1e-9);
                    proptest::prop_assert!((g.cy - *sy as f64 / *area as f64).abs() < 1e-9);
                    proptest::prop_assert_eq!([g.x_min, g.y_min, g.x_max, g.y_max], *bx);
                }
            }
        }
    }

    /// `n` rectangles (inclusive), each corner in the `w x h` frame, up to
    /// `dx x dy` more to the right and down (they may pass the frame).
    fn random_rects(
        next: &mut impl FnMut() -> u64,
        n: usize,
        (w, h): (usize, usize),
        (dx, dy): (u64, u64),
    ) -> Vec<(usize, usize, usize, usize)> {
        (0..n)
            .map(|_| {
                let (x0, y0) = ((next() % w as u64) as usize, (next() % h as u64) as usize);
                (
                    x0,
                    y0,
                    x0 + (next() % dx) as usize,
                    y0 + (next() % dy) as usize,
                )
            })
            .collect()
    }

    /// A xorshift sequence from `seed` (not 0).
    fn xorshift(mut x: u64) -> impl FnMut() -> u64 {
        move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        }
    }

    /// Yellow, grey, pink, green and blue that the default thresholds
    /// classify.
    const PALETTE: [[u8; 3]; 5] = [YELLOW, GREY, [230, 60, 160], [40, 180, 60], [30, 60, 200]];

    #[test]
    fn coarse_blobs_are_those_of_the_cells_classified_one_by_one() {
        // each 2 x 4 cell is the rounded mean of its top 2 x 2 pixels,
        // looked up in the coarse table; the blobs are the 8-connected
        // regions of those cells, in full-resolution pixels
        let lut = ColourLut::new(&Calibration::default());
        let colours = PALETTE;
        let mut next = xorshift(777);
        for (w, h) in [(64, 48), (97, 61), (34, 9), (17, 4)] {
            // blocks of one colour 2 to 5 px a side, so cells mix colours
            let bw = 2 + (next() % 4) as usize;
            let pick: Vec<usize> = (0..w * h).map(|_| (next() % 5) as usize).collect();
            let rgb = image(w, h, |x, y| colours[pick[(y / bw) * w + x / bw]]);
            let rows: Vec<(u16, u16)> = vec![(0, w as u16); h];
            let mut sg = Segmenter::new();
            sg.coarse(&rgb, w, h, &rows, &lut, 1);
            let (cw, ch) = (w / 2, h / 4);
            let px = |x: usize, y: usize, c: usize| rgb[(y * w + x) * 3 + c] as u16;
            let cells: Vec<u8> = (0..cw * ch)
                .map(|i| {
                    let (x, y) = (2 * (i % cw), 4 * (i / cw));
                    let m = |c: usize| {
                        let l = (px(x, y, c) + px(x, y + 1, c) + 1) >> 1;
                        let r = (px(x + 1, y, c) + px(x + 1, y + 1, c) + 1) >> 1;
                        ((l + r + 1) >> 1) as u8
                    };
                    lut.classify_coarse(m(0), m(1), m(2))
                })
                .collect();
            for (k, c) in ColourName::ALL.into_iter().enumerate() {
                let mut want = flood_blobs(&cells, cw, colour_bit(c));
                let mut got: Vec<_> = sg.coarse_blobs[k]
                    .iter()
                    .map(|b| (b.area, b.x_min, b.y_min, b.x_max, b.y_max))
                    .collect();
                let mut want: Vec<_> = want
                    .drain(..)
                    .map(|(a, _, _, [x0, y0, x1, y1])| {
                        let x1 = (2 * x1 + 1).min(w as u16 - 1);
                        let y1 = (4 * y1 + 3).min(h as u16 - 1);
                        (8 * a, 2 * x0, 4 * y0, x1, y1)
                    })
                    .collect();
                got.sort();
                want.sort();
                assert_eq!(got, want, "{w} x {h}, {c:?}");
            }
        }
    }

    #[test]
    fn row_runs_are_the_maximal_runs_of_each_bit() {
        // rows of random classes (changing with the given odds, some in
        // one bit only) of every length up to 200, at any offset, with
        // other classes past the row's end: per bit, the runs are the
        // maximal runs of the pixels with that bit, after what the list
        // held before
        let mut next = xorshift(99);
        for density in [1u64, 3, 10, 50, 64] {
            let mut cls = vec![0u8; 300];
            for i in 1..cls.len() {
                cls[i] = if next() % 64 < density {
                    cls[i - 1] ^ (1 << (next() % 8))
                } else {
                    cls[i - 1]
                };
            }
            for n in 0..=200 {
                let from = (next() % 40) as usize;
                // without room past the row: the last block is copied
                let tight = next() % 2 == 0;
                let row = if tight {
                    &cls[from..from + n]
                } else {
                    &cls[from..]
                };
                let (x0, y) = ((next() % 300) as usize, (next() % 500) as u16);
                let mut lists = Lists::default();
                lists.data[3].push((0, 0, 1));
                encode_row::<8>(row, n, x0, y, &mut lists);
                for k in 0..8 {
                    let mut want: Vec<(u16, u16, u16)> =
                        if k == 3 { vec![(0, 0, 1)] } else { Vec::new() };
                    let mut i = 0;
                    while i < n {
                        if row[i] >> k & 1 == 0 {
                            i += 1;
                            continue;
                        }
                        let a = i;
                        while i < n && row[i] >> k & 1 == 1 {
                            i += 1;
                        }
                        want.push((y, (x0 + a) as u16, (x0 + i) as u16));
                    }
                    assert_eq!(lists.get(k), &want[..], "bit {k}, {n} classes");
                }
                // the colours' bits only: the others stay empty
                let mut colours = Lists::default();
                encode_row::<COLOURS>(row, n, x0, y, &mut colours);
                assert_eq!(colours.get(2), lists.get(2));
                assert!((COLOURS..8).all(|k| colours.get(k).is_empty()));
            }
        }
    }

    #[test]
    fn bit_words_gather_one_bit_of_each_byte() {
        let mut next = xorshift(7);
        for _ in 0..200 {
            let words: [u64; 8] = std::array::from_fn(|_| next());
            for k in 0..8 {
                let want = (0..64).fold(0u64, |m, i| {
                    m | ((words[i / 8] >> (8 * (i % 8) + k)) & 1) << i
                });
                assert_eq!(bit_word(&words, k), want, "bit {k}");
                assert_eq!(bit_word_scalar(&words, k), want, "bit {k}");
            }
        }
    }

    #[test]
    fn merged_runs_are_in_order_and_touching_ones_joined() {
        // the runs of random rows split at random places into two lists:
        // merging them gives the runs of the whole rows
        let mut next = xorshift(4242);
        for _ in 0..300 {
            let (w, h) = (1 + (next() % 90) as usize, 1 + (next() % 6) as usize);
            let px: Vec<u8> = (0..w * h).map(|_| (next() % 3 == 0) as u8).collect();
            let mut whole = Lists::default();
            let (mut a, mut b) = (Lists::default(), Lists::default());
            for y in 0..h {
                let row = &px[y * w..(y + 1) * w];
                encode_row::<1>(row, w, 0, y as u16, &mut whole);
                // spans of the row alternately to each list
                let mut x = 0;
                let mut to_a = next() % 2 == 0;
                while x < w {
                    let len = 1 + (next() % 20) as usize;
                    let e = (x + len).min(w);
                    let l = if to_a { &mut a } else { &mut b };
                    encode_row::<1>(&row[x..e], e - x, x, y as u16, l);
                    to_a = !to_a;
                    x = e;
                }
            }
            let mut merged = Vec::new();
            let mut runs = a.data[0].clone();
            merge_runs(&mut runs, &b.data[0], &mut merged);
            assert_eq!(runs, whole.data[0]);
        }
    }

    #[test]
    fn wide_vector_code_gives_the_baseline_results() {
        // the AVX2 versions of the coarse and fine passes (where this CPU
        // has AVX2; else both segmenters run the baseline code)
        let lut = ColourLut::new(&Calibration::default());
        let colours = PALETTE;
        let mut next = xorshift(31337);
        for (w, h) in [(640, 480), (97, 61), (33, 5)] {
            let bw = 1 + (next() % 4) as usize;
            let pick: Vec<usize> = (0..w * h).map(|_| (next() % 5) as usize).collect();
            let rgb = image(w, h, |x, y| colours[pick[(y / bw) * w + x / bw]]);
            let rows: Vec<(u16, u16)> = (0..h)
                .map(|y| (if y % 3 == 1 { 3 } else { 0 }, w as u16))
                .collect();
            let rects = random_rects(&mut next, 12, (w, h), (70, 50));
            let mut wide = Segmenter::new();
            let mut base = Segmenter::new();
            base.set_wide_vectors(false);
            for sg in [&mut wide, &mut base] {
                sg.coarse(&rgb, w, h, &rows, &lut, 8);
                sg.fine(&rgb, w, h, &rows, &rects[..6], &lut, Smoothing::Binomial3x3);
                sg.extend(&rgb, w, h, &rows, &rects[6..], &lut, Smoothing::Binomial3x3);
                sg.region_blobs(w, h, &rows, 1, 26);
            }
            assert_eq!(wide.coarse_blobs, base.coarse_blobs, "{w} x {h}");
            for c in ColourName::ALL {
                assert_eq!(wide.colour_runs(c), base.colour_runs(c), "{w} x {h}");
            }
            assert_eq!(wide.blobs, base.blobs, "{w} x {h}");
            assert!(!base.colour_runs(ColourName::Yellow).is_empty());
            assert!(!base.coarse_blobs[1].is_empty());
        }
    }

    #[test]
    fn paired_rows_classify_as_single_rows() {
        // the fine pass smooths and classifies a cell row's two rows
        // together where their spans agree, one row at a time where the
        // crop makes them differ: the runs equal a full pass's, row by row
        let mut next = xorshift(12345);
        let colours = PALETTE;
        for (w, h) in [(64, 48), (97, 61), (5, 3), (33, 1)] {
            let noise: Vec<usize> = (0..w * h).map(|_| (next() % 5) as usize).collect();
            let rgb = image(w, h, |x, y| colours[noise[y * w + x]]);
            let lut = ColourLut::new(&Calibration::default());
            // odd rows of the lower half lose their first 5 columns
            let rows: Vec<(u16, u16)> = (0..h)
                .map(|y| (if y % 2 == 1 && y > h / 2 { 5 } else { 0 }, w as u16))
                .collect();
            let mut full = Segmenter::new();
            full.segment(&rgb, w, h, &rows, &lut, Smoothing::Binomial3x3, 1);
            let mut fine = Segmenter::new();
            let all = [(0, 0, w - 1, h - 1)];
            fine.fine(&rgb, w, h, &rows, &all, &lut, Smoothing::Binomial3x3);
            assert!(!full.colour_runs(ColourName::Yellow).is_empty());
            for c in ColourName::ALL {
                assert_eq!(fine.colour_runs(c), full.colour_runs(c), "{w} x {h}");
            }
        }
    }

    #[test]
    fn fine_region_is_the_union_of_the_rects_in_whole_cells() {
        // random rects in two calls (fine, then extend): the classified
        // pixels are those of the union, rounded out to 2 x 2 cells and cut
        // to the frame and the crop, each classified once
        let (w, h) = (97, 61);
        let rgb = image(w, h, |x, y| if (x + y) % 7 == 0 { YELLOW } else { GREY });
        let lut = ColourLut::new(&Calibration::default());
        // a crop that leaves out the first 3 columns of the odd rows
        let rows: Vec<(u16, u16)> = (0..h)
            .map(|y| (if y % 2 == 1 { 3 } else { 0 }, w as u16))
            .collect();
        let mut x = 99u64;
        let mut next = |n: usize| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x % n as u64) as usize
        };
        // how many rects each call gets, from a second sequence
        let mut x_count = 7u64;
        let seed_count = |c: &mut u64| {
            *c = c
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (*c >> 33) as usize
        };
        let mut runs = 0;
        let mut sg = Segmenter::new();
        for _ in 0..50 {
            let mut rects = |n: usize| -> Vec<(usize, usize, usize, usize)> {
                (0..n)
                    .map(|_| {
                        let (x0, y0) = (next(w + 10), next(h + 10));
                        (x0, y0, x0 + next(40), y0 + next(30))
                    })
                    .collect()
            };
            let (n1, n2) = (
                1 + (seed_count(&mut x_count) % 6),
                seed_count(&mut x_count) % 6,
            );
            let first = rects(n1);
            let more = rects(n2);
            // one segmenter for all: each frame's region starts empty
            sg.fine(&rgb, w, h, &rows, &first, &lut, Smoothing::Binomial3x3);
            sg.extend(&rgb, w, h, &rows, &more, &lut, Smoothing::Binomial3x3);
            let mut want = 0;
            for (y, r) in rows.iter().enumerate() {
                for x in r.0 as usize..w {
                    let inside = first.iter().chain(&more).any(|&(x0, y0, x1, y1)| {
                        x0 < w
                            && y0 < h
                            && x / 2 >= x0 / 2
                            && x / 2 <= x1.min(w - 1) / 2
                            && y / 2 >= y0 / 2
                            && y / 2 <= y1.min(h - 1) / 2
                    });
                    want += inside as usize;
                }
            }
            assert_eq!(sg.fine_pixels(), want, "{first:?} then {more:?}");
            // runs stay in row order, then x order, none touching
            // another, as union-find needs
            for c in ColourName::ALL {
                let r = sg.colour_runs(c);
                runs += r.len();
                assert!(r.windows(2).all(|p| (p[0].0, p[0].2) < (p[1].0, p[1].1)));
            }
        }
        assert!(runs > 0);
    }

    #[test]
    fn reused_blobs_are_those_found_again() {
        // a colour without new runs after `extend` keeps its blobs: reusing
        // them (clipped marks set again) gives what finding them again does
        let lut = ColourLut::new(&Calibration::default());
        let mut next = xorshift(777);
        let (w, h) = (53, 41);
        let rows: Vec<(u16, u16)> = (0..h).map(|y| ((y % 4) as u16, w as u16)).collect();
        let (mut reused, mut remarked) = (0, 0);
        for round in 0..200 {
            let (rgb, rects, more) = if round % 2 == 0 {
                // blocks of every colour, windows anywhere
                let bw = 2 + (next() % 6) as usize;
                let pick: Vec<usize> = (0..w * h).map(|_| (next() % 5) as usize).collect();
                let rgb = image(w, h, |x, y| PALETTE[pick[(y / bw) * w + x / bw]]);
                let (n, m) = (1 + (next() % 4) as usize, 1 + (next() % 2) as usize);
                let rects = random_rects(&mut next, n, (w, h), (25, 20));
                let more = random_rects(&mut next, m, (w, h), (8, 6));
                (rgb, rects, more)
            } else {
                // one block on grey, its box classified, then a margin
                // around it: no new runs of its colour, its ring now in
                let (bx, by) = (3 + (next() % 40) as usize, 3 + (next() % 28) as usize);
                let (bw, bh) = (3 + (next() % 6) as usize, 3 + (next() % 6) as usize);
                let colour = PALETTE[[0, 2, 3, 4][(next() % 4) as usize]];
                let rgb = image(w, h, |x, y| {
                    if (bx..bx + bw).contains(&x) && (by..by + bh).contains(&y) {
                        colour
                    } else {
                        GREY
                    }
                });
                let rects = vec![(bx, by, bx + bw - 1, by + bh - 1)];
                let more = vec![(bx - 3, by - 3, bx + bw + 2, by + bh + 2)];
                (rgb, rects, more)
            };
            let check_side = 4 + (next() % 20) as u32;
            let mut sg = Segmenter::new();
            sg.fine(&rgb, w, h, &rows, &rects, &lut, Smoothing::Binomial3x3);
            let before: Vec<Vec<Blob>> = ColourName::ALL
                .iter()
                .map(|&c| {
                    let mut out = Vec::new();
                    sg.region_colour_blobs(c, w, h, &rows, 1, check_side, &mut out);
                    out
                })
                .collect();
            let added = sg.extend(&rgb, w, h, &rows, &more, &lut, Smoothing::Binomial3x3);
            sg.region_blobs(w, h, &rows, 1, check_side);
            let again = sg.blobs.clone();
            for (i, c) in ColourName::ALL.into_iter().enumerate() {
                if added & colour_bit(c) != 0 {
                    continue;
                }
                let mut old = before[i].clone();
                remarked += (old != again[i]) as usize;
                sg.reuse_blobs(c, &mut old, w, h, &rows, check_side);
                assert_eq!(sg.blobs[i], again[i], "{c:?}");
                reused += 1;
            }
        }
        // colours were reused, and some had their clipped marks changed
        assert!(reused > 100 && remarked > 20, "{reused} {remarked}");
    }

    #[test]
    fn blobs_the_region_may_cut_are_those_whose_ring_leaves_it() {
        // blocks of colour in random windows: a blob is marked clipped when
        // a pixel of its box grown by one (in the frame and the crop) is
        // outside the region, and only then (blobs over `check_side` never)
        let lut = ColourLut::new(&Calibration::default());
        let mut next = xorshift(4242);
        let (w, h) = (37, 29);
        let mut marked = [0usize; 2];
        for _ in 0..300 {
            // a ragged crop: each row starts and ends up to 7 px in
            let rows: Vec<(u16, u16)> = (0..h)
                .map(|_| ((next() % 8) as u16, w as u16 - (next() % 8) as u16))
                .collect();
            let bw = 2 + (next() % 6) as usize;
            let pick: Vec<usize> = (0..w * h).map(|_| (next() % 5) as usize).collect();
            let rgb = image(w, h, |x, y| PALETTE[pick[(y / bw) * w + x / bw]]);
            let n = 1 + (next() % 5) as usize;
            let rects = random_rects(&mut next, n, (w, h), (20, 15));
            let check_side = 4 + (next() % 20) as u32;
            let mut sg = Segmenter::new();
            sg.fine(&rgb, w, h, &rows, &rects, &lut, Smoothing::Binomial3x3);
            sg.region_blobs(w, h, &rows, 1, check_side);
            let in_region = |x: usize, y: usize| {
                rects.iter().any(|&(x0, y0, x1, y1)| {
                    x / 2 >= x0 / 2
                        && x / 2 <= x1.min(w - 1) / 2
                        && y / 2 >= y0 / 2
                        && y / 2 <= y1.min(h - 1) / 2
                })
            };
            let in_crop = |x: usize, y: usize| x >= rows[y].0 as usize && x < rows[y].1 as usize;
            for b in sg.blobs.iter().flatten() {
                let (x0, y0) = (
                    (b.x_min as usize).saturating_sub(1),
                    (b.y_min as usize).saturating_sub(1),
                );
                let (x1, y1) = (
                    (b.x_max as usize + 1).min(w - 1),
                    (b.y_max as usize + 1).min(h - 1),
                );
                let ring = (x0..=x1)
                    .flat_map(|x| [(x, y0), (x, y1)])
                    .chain((y0..=y1).flat_map(|y| [(x0, y), (x1, y)]));
                let want = b.width() <= check_side
                    && b.height() <= check_side
                    && ring
                        .into_iter()
                        .any(|(x, y)| in_crop(x, y) && !in_region(x, y));
                assert_eq!(
                    b.clipped, want,
                    "{b:?} in {rects:?}, check_side {check_side}"
                );
                marked[want as usize] += 1;
            }
        }
        // both kinds were seen
        assert!(marked[0] > 50 && marked[1] > 50, "{marked:?}");
    }
}
