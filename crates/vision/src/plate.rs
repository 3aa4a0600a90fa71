//! Plates (spec 2.1): a team-colour blob with pink and green marker dots
//! around it is a robot; role, heading and a confidence from the dots.

use crate::calibration::{ColourName, HsvRange};
use crate::colour::{ColourLut, RESEG_LEVELS, SHIFT};
use crate::detect::{Scene, angle_diff_deg, centroid, dist, screen_angle_deg, wrap_deg};
use crate::frame::RgbFrame;
use crate::segment::{Blob, MaskRegions};
use crate::types::{RobotDetection, Role, Team};

/// A robot candidate considered by the detector (exposed for diagnostics).
#[derive(Clone, Debug, PartialEq)]
pub struct PlateCandidate {
    pub team: Team,
    pub role: Role,
    pub centre: Blob,
    /// Role-coloured dots (three on a whole plate).
    pub role_dots: Vec<Blob>,
    /// The odd dot; `None` when it was not seen and its place was inferred.
    pub odd_dot: Option<Blob>,
    /// Where the heading was taken from (the odd dot, or its inferred place).
    pub odd_px: [f64; 2],
    pub heading_deg: f64,
    pub confidence: f64,
}

/// Every plate candidate of the frame, best first: one per team-colour blob
/// of centre-dot size on the pitch with marker dots around it.
pub(crate) fn candidates(scene: &Scene<'_>) -> Vec<PlateCandidate> {
    let p = scene.params;
    let (w, h) = (scene.frame.width(), scene.frame.height());
    let (s2, max_side) = (scene.s2, scene.max_side());
    let fg = scene.fg;
    let blobs = scene.blobs;
    let pinks: Vec<Blob> = scene
        .col(ColourName::Pink)
        .iter()
        .filter(|b| scene.sized(b, p.marker_area))
        .copied()
        .collect();
    let greens: Vec<Blob> = scene
        .col(ColourName::Green)
        .iter()
        .filter(|b| scene.sized(b, p.marker_area))
        .copied()
        .collect();
    let half = scene.half();
    let dd = scene.dd();
    let heading_offset = scene.cal.plate.heading_offset_deg;
    let markers = [(ColourName::Pink, &pinks), (ColourName::Green, &greens)];
    // every team-colour blob of centre size on the pitch, with the
    // candidate its dots give and, when that is weak, the marker colours
    // whose dots may have merged in its window
    struct Entry<'b> {
        team: Team,
        centre: &'b Blob,
        best: Option<PlateCandidate>,
        /// Per marker colour, the part of the window its merged blobs
        /// cover (their boxes, a pixel larger), to re-segment.
        merged: [Option<Rect>; 2],
    }
    let mut entries = Vec::new();
    let mut resegmented = 0usize;
    for team in Team::ALL {
        let colour = match team {
            Team::Yellow => ColourName::Yellow,
            Team::Blue => ColourName::Blue,
        };
        for c in scene
            .col(colour)
            .iter()
            .filter(|b| scene.sized(b, p.centre_area))
        {
            let cc = centroid(c);
            if !fg.on_pitch(cc) {
                continue;
            }
            let best = identify(team, c, &pinks, &greens, half, dd, s2, heading_offset);
            let win = window_rect(cc, half + 2.0, w, h);
            let mut merged = [None; 2];
            // a window with no dot at all is not a plate to rescue
            let some_dot = pinks
                .iter()
                .chain(&greens)
                .any(|b| (b.cx - cc[0]).abs() <= half && (b.cy - cc[1]).abs() <= half);
            if p.resegment
                && some_dot
                && resegmented < p.max_resegment
                && best.as_ref().is_none_or(|b| b.confidence < 0.5)
            {
                // marker dots merged into one large blob (blur, a white
                // line under the plate, the plate itself)
                for (m, (colour, _)) in merged.iter_mut().zip(markers) {
                    for b in scene.col(colour).iter().filter(|b| {
                        intersects(b, win)
                            && ((!scene.sized(b, p.marker_area)
                                && b.area as f64 > p.marker_area.1 * s2 * 0.5)
                                || b.width() as f64 > max_side
                                || b.height() as f64 > max_side)
                    }) {
                        let r = (
                            (b.x_min as usize).saturating_sub(1).max(win.0),
                            (b.y_min as usize).saturating_sub(1).max(win.1),
                            (b.x_max as usize + 1).min(win.2),
                            (b.y_max as usize + 1).min(win.3),
                        );
                        *m = Some(m.map_or(r, |u| union(u, r)));
                    }
                }
                resegmented += merged.iter().any(Option::is_some) as usize;
            }
            entries.push(Entry {
                team,
                centre: c,
                best,
                merged,
            });
        }
    }
    // merged dots are split with stricter thresholds where the merged
    // blobs are (their boxes within the windows; the window's other dots
    // keep their own blobs): once per group of overlapping parts (the
    // centre dot often shows as two blobs side by side, one of each team
    // colour, wanting the same split), over the group's bounding box, at
    // each level
    let mut found = Vec::new();
    let (mut win_levels, mut masks, mut regions) = (Vec::new(), Vec::new(), MaskRegions::default());
    let mut rows = RowScratch::default();
    for (j, (colour, list)) in markers.into_iter().enumerate() {
        // (bounding box, entries)
        let mut groups: Vec<(Rect, Vec<usize>)> = Vec::new();
        for (i, e) in entries.iter().enumerate() {
            let Some(part) = e.merged[j] else {
                continue;
            };
            match groups.iter_mut().find(|(r, _)| overlap(*r, part)) {
                Some((r, members)) => {
                    *r = union(*r, part);
                    members.push(i);
                }
                None => groups.push((part, vec![i])),
            }
        }
        for (rect, members) in groups {
            window_levels(&scene.frame, rect, scene.lut, &mut rows, &mut win_levels);
            // this colour's levels, level k at bit k - 1
            let shift = if colour == ColourName::Pink { 0 } else { 4 };
            masks.clear();
            masks.extend(win_levels.iter().map(|m| (m >> shift) & 0x0f));
            regions.encode(&masks, rect.2 + 1 - rect.0, rect.0, rect.1);
            // per level, the dots: those found in the rectangle, the
            // others outside it
            let levels: Vec<Vec<Blob>> = (0..RESEG_LEVELS)
                .map(|k| {
                    regions.blobs(1 << k, colour, &mut found);
                    found
                        .iter()
                        .copied()
                        .filter(|b| scene.sized(b, p.marker_area))
                        .chain(list.iter().copied().filter(|b| !intersects(b, rect)))
                        .collect()
                })
                .collect();
            for i in members {
                let e = &mut entries[i];
                for local in &levels {
                    let (pk, gr) = match colour {
                        ColourName::Pink => (local, &greens),
                        _ => (&pinks, local),
                    };
                    let Some(mut cand) =
                        identify(e.team, e.centre, pk, gr, half, dd, s2, heading_offset)
                    else {
                        continue;
                    };
                    // less certain than dots found directly
                    cand.confidence *= 0.85;
                    let good = cand.confidence >= 0.6;
                    if e.best
                        .as_ref()
                        .is_none_or(|b| cand.confidence > b.confidence)
                    {
                        e.best = Some(cand);
                    }
                    if good {
                        break;
                    }
                }
            }
        }
    }
    let mut cands: Vec<PlateCandidate> = entries
        .into_iter()
        .filter_map(|e| e.best)
        .map(|mut cand| {
            cand.confidence *= clutter_factor(&cand, blobs, half, s2);
            cand
        })
        .collect();
    cands.sort_by(|a, b| b.confidence.total_cmp(&a.confidence));
    cands
}

/// Candidates (best first) to robots: at most one per team and role, a dot
/// belongs to one plate, plates at least 1.5 dot spacings apart, none below
/// the confidence floor, none whose odd dot was not seen. An accepted
/// plate's centre and odd dot are refined from the pixels around them
/// ([`refine_dot`]) and its heading taken from those.
///
/// Without its odd dot a plate's heading cannot be told to the 8 degree
/// bar: the real plates are not regular squares and their centre dot is
/// not on the diagonal, so the odd dot's place inferred from the other
/// three (the opposite dot mirrored through the centre) is off by up to
/// 44 degrees on the labelled frames (within 8 degrees for 6 of 17 plates;
/// the parallelogram's fourth corner is no better). Such a candidate stays
/// a candidate (its dots are not the ball) but is not reported.
pub(crate) fn select(scene: &Scene<'_>, cands: &[PlateCandidate]) -> Vec<RobotDetection> {
    let p = scene.params;
    let fg = scene.fg;
    let dd = scene.dd();
    // best first: one robot per (team, role); a dot belongs to one plate
    let mut robots: Vec<RobotDetection> = Vec::new();
    let mut used_dots: Vec<[f64; 2]> = Vec::new();
    let mut accepted_centres: Vec<[f64; 2]> = Vec::new();
    // refinement weights per colour, built when first needed
    let mut weights: [Option<DotWeight>; 5] = [None, None, None, None, None];
    let mut scratch = DotScratch::default();
    for cand in cands.iter().filter(|c| c.confidence >= p.min_confidence) {
        // no odd dot seen, no heading to report (see above)
        let Some(odd) = cand.odd_dot.as_ref() else {
            continue;
        };
        if robots
            .iter()
            .any(|r| r.team == cand.team && r.role == cand.role)
        {
            continue;
        }
        let cc = centroid(&cand.centre);
        if accepted_centres.iter().any(|&a| dist(a, cc) < 1.5 * dd) {
            continue;
        }
        let dots: Vec<[f64; 2]> = cand
            .role_dots
            .iter()
            .chain(cand.odd_dot.iter())
            .map(centroid)
            .collect();
        if dots
            .iter()
            .any(|d| used_dots.iter().any(|u| dist(*u, *d) < 0.5))
        {
            continue;
        }
        used_dots.extend(dots);
        accepted_centres.push(cc);
        let (team_colour, odd_colour) = colours(cand.team, cand.role);
        for c in [team_colour, odd_colour] {
            if weights[c as usize].is_none() {
                weights[c as usize] = Some(DotWeight::new(scene.cal.colour(c)));
            }
        }
        let weight = |c: ColourName| weights[c as usize].as_ref().expect("built above");
        let px = refine_dot(
            &scene.frame,
            &cand.centre,
            weight(team_colour),
            &mut scratch,
        );
        let o = refine_dot(&scene.frame, odd, weight(odd_colour), &mut scratch);
        let heading_deg = wrap_deg(screen_angle_deg(o, px) + scene.cal.plate.heading_offset_deg);
        robots.push(RobotDetection {
            team: cand.team,
            role: cand.role,
            px,
            heading_deg,
            pitch_mm: fg.geometry.px_to_pitch(px),
            confidence: cand.confidence,
        });
    }
    robots
}

/// The centre dot's colour and the odd dot's colour of a plate.
fn colours(team: Team, role: Role) -> (ColourName, ColourName) {
    let t = match team {
        Team::Yellow => ColourName::Yellow,
        Team::Blue => ColourName::Blue,
    };
    let o = match role {
        Role::Pink => ColourName::Green,
        Role::Green => ColourName::Pink,
    };
    (t, o)
}

/// Plate identification around one team-colour blob: marker dots in the
/// window, role by majority, heading from the odd dot (or, when it is
/// missing and three role dots are seen, from the place it must be), and a
/// confidence from how well the evidence fits a whole plate.
#[allow(clippy::too_many_arguments)]
fn identify(
    team: Team,
    centre: &Blob,
    pinks: &[Blob],
    greens: &[Blob],
    half: f64,
    dd: f64,
    s2: f64,
    heading_offset_deg: f64,
) -> Option<PlateCandidate> {
    let cc = centroid(centre);
    let near = |b: &&Blob| {
        let (dx, dy) = (b.cx - cc[0], b.cy - cc[1]);
        let d = (dx * dx + dy * dy).sqrt();
        dx.abs() <= half && dy.abs() <= half && d >= 0.4 * dd && d <= 1.9 * dd
    };
    let pk: Vec<Blob> = pinks.iter().filter(near).copied().collect();
    let gr: Vec<Blob> = greens.iter().filter(near).copied().collect();
    if pk.is_empty() && gr.is_empty() {
        return None;
    }
    let area = |v: &[Blob]| v.iter().map(|b| b.area as f64).sum::<f64>();
    let role = match pk.len().cmp(&gr.len()) {
        std::cmp::Ordering::Greater => Role::Pink,
        std::cmp::Ordering::Less => Role::Green,
        std::cmp::Ordering::Equal => {
            if pk.len() < 2 {
                // one dot of each: no way to tell which is the odd one
                return None;
            }
            if area(&pk) >= area(&gr) {
                Role::Pink
            } else {
                Role::Green
            }
        }
    };
    let (mut same, mut other) = match role {
        Role::Pink => (pk, gr),
        Role::Green => (gr, pk),
    };
    // closest to the expected dot distance first
    let fit = |b: &Blob| (dist(centroid(b), cc) - dd).abs();
    same.sort_by(|a, b| fit(a).total_cmp(&fit(b)));
    other.sort_by(|a, b| fit(a).total_cmp(&fit(b)));
    let extra = same.len().saturating_sub(3) + other.len().saturating_sub(1);
    same.truncate(3);
    other.truncate(1);
    let odd_dot = other.first().copied();
    let odd_px = match odd_dot {
        Some(b) => centroid(&b),
        None => {
            if same.len() < 3 {
                return None;
            }
            // the two dots furthest apart are diagonal; the third is
            // opposite the missing odd dot
            let pairs = [(0, 1, 2), (0, 2, 1), (1, 2, 0)];
            let (_, _, k) = pairs
                .into_iter()
                .max_by(|a, b| {
                    dist(centroid(&same[a.0]), centroid(&same[a.1]))
                        .total_cmp(&dist(centroid(&same[b.0]), centroid(&same[b.1])))
                })
                .unwrap();
            let o = centroid(&same[k]);
            [2.0 * cc[0] - o[0], 2.0 * cc[1] - o[1]]
        }
    };
    let heading_deg = wrap_deg(screen_angle_deg(odd_px, cc) + heading_offset_deg);

    // confidence
    let mut conf: f64 = match (same.len(), odd_dot.is_some()) {
        (3, true) => 1.0,
        // one role dot missing: at most half. The geometry factors below
        // can rise when a dot goes (real plates' dots are up to 44 degrees
        // off the square, an angle factor of 0.68 that a missing dot no
        // longer pays), so the drop must be larger than theirs to stay
        // clear: 0.5 / 0.68 keeps it below 3/4 of the whole plate's.
        (2, true) => 0.5,
        // heading from the odd dot's inferred place, which the real
        // plates do not allow (see `select`): never reported
        (3, false) => 0.25,
        (1, true) => 0.35,
        _ => 0.3,
    };
    conf *= 0.7f64.powi(extra as i32);
    // dot distances near the expected one
    let all: Vec<[f64; 2]> = same
        .iter()
        .map(centroid)
        .chain(odd_dot.iter().map(centroid))
        .collect();
    let dev = all
        .iter()
        .map(|d| (dist(*d, cc) / dd - 1.0).abs())
        .sum::<f64>()
        / all.len() as f64;
    conf *= (-(dev / 0.35).powi(2)).exp().max(0.2);
    // role dots at about 90, 180, 270 degrees from the odd dot
    let a_odd = screen_angle_deg(cc, odd_px);
    let mut worst = 0.0f64;
    for d in &same {
        let a = screen_angle_deg(cc, centroid(d));
        let rel = angle_diff_deg(a, a_odd);
        let err = (rel - 90.0).abs().min((rel - 180.0).abs());
        worst = worst.max(err);
    }
    if odd_dot.is_some() {
        conf *= (1.0 - (worst - 25.0).max(0.0) / 60.0).clamp(0.3, 1.0);
    }
    // centre dot size: a 50 mm dot is about 10 px across at 640 x 480
    let expected_area = 70.0 * s2;
    let r = centre.area as f64 / expected_area;
    conf *= (r.min(1.0 / r) * 2.0).clamp(0.4, 1.0);
    Some(PlateCandidate {
        team,
        role,
        centre: *centre,
        role_dots: same,
        odd_dot,
        odd_px,
        heading_deg,
        confidence: conf.clamp(0.0, 1.0),
    })
}

/// Evidence against a plate beyond its own dots: stray blobs of any colour
/// in its window (noise, fringes, another object), and tiny markers (noise
/// specks rather than 45 mm dots, which are about 60 px at 640 x 480).
fn clutter_factor(cand: &PlateCandidate, blobs: &[Vec<Blob>; 5], half: f64, s2: f64) -> f64 {
    let cc = centroid(&cand.centre);
    let own: Vec<&Blob> = std::iter::once(&cand.centre)
        .chain(cand.role_dots.iter())
        .chain(cand.odd_dot.iter())
        .collect();
    let overlaps = |a: &Blob, b: &Blob| {
        a.x_max + 1 >= b.x_min
            && b.x_max + 1 >= a.x_min
            && a.y_max + 1 >= b.y_min
            && b.y_max + 1 >= a.y_min
    };
    let stray = blobs
        .iter()
        .flatten()
        .filter(|b| b.area as f64 >= 8.0 * s2)
        .filter(|b| (b.cx - cc[0]).abs() <= half && (b.cy - cc[1]).abs() <= half)
        .filter(|b| !own.iter().any(|o| overlaps(o, b)))
        .count();
    let smallest = cand
        .role_dots
        .iter()
        .chain(cand.odd_dot.iter())
        .map(|b| b.area as f64)
        .fold(f64::INFINITY, f64::min);
    let size = if smallest.is_finite() {
        (smallest / (20.0 * s2)).clamp(0.3, 1.0)
    } else {
        1.0
    };
    0.9f64.powi(stray.min(10) as i32) * size
}

/// Inclusive pixel rectangle `(x0, y0, x1, y1)` of a square window.
fn window_rect(c: [f64; 2], half: f64, w: usize, h: usize) -> (usize, usize, usize, usize) {
    let x0 = (c[0] - half).floor().max(0.0) as usize;
    let y0 = (c[1] - half).floor().max(0.0) as usize;
    let x1 = ((c[0] + half).ceil().max(0.0) as usize).min(w - 1);
    let y1 = ((c[1] + half).ceil().max(0.0) as usize).min(h - 1);
    (x0, y0, x1, y1)
}

/// An inclusive pixel rectangle `(x0, y0, x1, y1)`.
type Rect = (usize, usize, usize, usize);

/// The bounding box of two rectangles.
fn union(a: Rect, b: Rect) -> Rect {
    (a.0.min(b.0), a.1.min(b.1), a.2.max(b.2), a.3.max(b.3))
}

/// Do two rectangles share a pixel?
fn overlap(a: Rect, b: Rect) -> bool {
    a.0 <= b.2 && b.0 <= a.2 && a.1 <= b.3 && b.1 <= a.3
}

fn intersects(b: &Blob, (x0, y0, x1, y1): (usize, usize, usize, usize)) -> bool {
    (b.x_max as usize) >= x0
        && (b.x_min as usize) <= x1
        && (b.y_max as usize) >= y0
        && (b.y_min as usize) <= y1
}

/// Per pixel of a small inclusive rectangle, row by row, the stricter
/// marker levels of its 3 x 3 binomial-smoothed colour
/// ([`ColourLut::levels_bins`]; the bins the fine pass classifies), for
/// re-segmenting a plate's window at several thresholds.
fn window_levels(
    frame: &RgbFrame<'_>,
    win: (usize, usize, usize, usize),
    lut: &ColourLut,
    scratch: &mut RowScratch,
    out: &mut Vec<u8>,
) {
    out.clear();
    out.reserve((win.2 + 1 - win.0) * (win.3 + 1 - win.1));
    smoothed_rows(frame, win, scratch, |_, row| {
        out.extend(
            row.chunks_exact(3)
                .map(|p| lut.levels_bins(p[0] >> SHIFT, p[1] >> SHIFT, p[2] >> SHIFT)),
        );
    });
}

/// A dot's centre refined from the frame's pixels around its blob: a
/// mean shift, started at the blob's centroid, over a disc of the dot's
/// radius + 2 px, each pixel weighted by how far it is in the colour (1
/// inside the thresholds, falling to 0 a little outside them) times its
/// brightness above 0.8 x the colour's V minimum.
///
/// Dots are bright paint on a dark plate: blur mixes their rim with the
/// plate (dull, low weight), and a white line or a neighbouring dot of
/// another colour bleeding into them gives pale or mixed pixels that pass
/// the hard thresholds (a pink-green blend can look yellow) but sit off the
/// bright core, outside the disc the shift settles on. Measured during
/// development on the labelled real frames (every click choice of the
/// tests, a variant with a 3 px window margin), against the blob centroid:
/// centre dots 0.49 -> 0.39 px mean error (worst 1.77 -> 1.04), odd dots
/// 0.57 -> 0.35 (1.64 -> 0.84), role dots 0.84 -> 0.51. About 3.6 us a
/// dot (pitch1 on a 2.0 GHz Zen 1, 23 December: 8.8 % of the detection's
/// wall-time samples), two dots per reported robot.
/// A shift further than the dot's radius from the centroid is not trusted
/// (the centroid is kept).
fn refine_dot(
    frame: &RgbFrame<'_>,
    blob: &Blob,
    wt: &DotWeight,
    scratch: &mut DotScratch,
) -> [f64; 2] {
    let c0 = centroid(blob);
    let (w, h) = (frame.width(), frame.height());
    let radius = (blob.area as f64 / std::f64::consts::PI).sqrt();
    let r = radius + 2.0;
    let e = 2usize;
    let win = (
        (blob.x_min as usize).saturating_sub(e),
        (blob.y_min as usize).saturating_sub(e),
        (blob.x_max as usize + e).min(w - 1),
        (blob.y_max as usize + e).min(h - 1),
    );
    // pixels the shift can reach (it is not trusted beyond `radius`)
    let reach = (r + 1.0).powi(2);
    // the weighted pixels: (x, y, weight)
    let DotScratch { rows, px, ks } = scratch;
    px.clear();
    smoothed_rows(frame, win, rows, |y, row| {
        wt.of_row_fast(row, ks);
        let yf = y as f64;
        for (i, &k) in ks.iter().enumerate() {
            let xf = (win.0 + i) as f64;
            if (xf - c0[0]).powi(2) + (yf - c0[1]).powi(2) > reach {
                continue;
            }
            if k > 0.0 {
                px.push((xf as f32, yf as f32, k));
            }
        }
    });
    let mut c = c0;
    let r2 = (r * r) as f32;
    for _ in 0..5 {
        let (cx, cy) = (c[0] as f32, c[1] as f32);
        let (mut sw, mut sx, mut sy) = (0.0f32, 0.0f32, 0.0f32);
        for &(x, y, wt) in px.iter() {
            // branch-free: the disc's pixels count
            let inside = ((x - cx) * (x - cx) + (y - cy) * (y - cy) <= r2) as u8 as f32;
            let k = wt * inside;
            sw += k;
            sx += k * x;
            sy += k * y;
        }
        if sw <= 0.0 {
            break;
        }
        let n = [(sx / sw) as f64, (sy / sw) as f64];
        let moved = dist(n, c);
        c = n;
        if moved < 0.01 {
            break;
        }
    }
    if dist(c, c0) > radius { c0 } else { c }
}

/// The weight of a pixel for [`refine_dot`] in one colour: hue,
/// saturation and value each 1 inside the colour's thresholds, falling
/// linearly to 0 over a margin outside them (6 hue units; 20 % of the
/// minimum + 10 for S and V), times the brightness above 0.8 x the V
/// minimum.
struct DotWeight {
    /// Hue bounds, OpenCV units; `hi` may exceed 180 (a range through 0).
    lo: f32,
    hi: f32,
    s_min: f32,
    s_max: f32,
    v_min: f32,
    v_max: f32,
    inv_s_margin: f32,
    inv_v_margin: f32,
    v_floor: f32,
}

impl DotWeight {
    fn new(range: HsvRange) -> Self {
        let (lo, mut hi) = (range.min[0] as f32, range.max[0] as f32);
        if lo > hi {
            hi += 180.0;
        }
        let (s_min, v_min) = (range.min[1] as f32, range.min[2] as f32);
        DotWeight {
            lo,
            hi,
            s_min,
            s_max: range.max[1] as f32,
            v_min,
            v_max: range.max[2] as f32,
            inv_s_margin: 1.0 / (0.2 * s_min + 10.0),
            inv_v_margin: 1.0 / (0.2 * v_min + 10.0),
            v_floor: 0.8 * v_min,
        }
    }

    /// [`DotWeight::of_row`] as 256-bit vector code where the CPU has
    /// AVX2 (the same weights: the same operations, eight lanes at once).
    fn of_row_fast(&self, row: &[u8], out: &mut Vec<f32>) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2, checked just above
            #[allow(unsafe_code)]
            unsafe {
                self.of_row_avx2(row, out)
            };
            return;
        }
        self.of_row(row, out)
    }

    /// [`DotWeight::of_row`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn of_row_avx2(&self, row: &[u8], out: &mut Vec<f32>) {
        self.of_row(row, out)
    }

    /// The weights of a row of pixels (3 bytes each) to `out` (one per
    /// pixel): eight at a time, as vector code (every step is the same
    /// arithmetic for every pixel, so the weights do not depend on it).
    #[inline(always)]
    fn of_row(&self, row: &[u8], out: &mut Vec<f32>) {
        let n = row.len() / 3;
        out.clear();
        out.resize(n, 0.0);
        for (chunk, o) in row.chunks(24).zip(out.chunks_mut(8)) {
            let (mut r, mut g, mut b) = ([0f32; 8], [0f32; 8], [0f32; 8]);
            for (k, p) in chunk.chunks_exact(3).enumerate() {
                (r[k], g[k], b[k]) = (p[0] as f32, p[1] as f32, p[2] as f32);
            }
            let mut k = [0f32; 8];
            for i in 0..8 {
                k[i] = self.of_f32(r[i], g[i], b[i]);
            }
            o.copy_from_slice(&k[..o.len()]);
        }
    }

    /// The weight of one pixel, without branches (selects only, so that
    /// [`DotWeight::of_row`]'s loop is vector code).
    #[inline(always)]
    fn of_f32(&self, r: f32, g: f32, b: f32) -> f32 {
        // max and min as plain selects: no operand is NaN where the
        // result counts (f32::max's NaN handling costs five instructions
        // a step). `s` is NaN for black (0 / 0), whose weight is 0 by `d`
        // below, and a NaN's select gives the same 0 as f32::max.
        let max = |a: f32, b: f32| if a > b { a } else { b };
        let min = |a: f32, b: f32| if a < b { a } else { b };
        let v = max(max(r, g), b);
        let kv = 1.0 - (max(self.v_min - v, 0.0) + max(v - self.v_max, 0.0)) * self.inv_v_margin;
        let d = v - min(min(r, g), b);
        let s = 255.0 * d / v;
        let ks = 1.0 - (max(self.s_min - s, 0.0) + max(s - self.s_max, 0.0)) * self.inv_s_margin;
        // hue in OpenCV units (0..180), as `rgb_to_hsv`
        // (g - b) / d, 2 + (b - r) / d or 4 + (r - g) / d, with one
        // division
        let (num, off) = if v == r {
            (g - b, 0.0)
        } else if v == g {
            (b - r, 2.0)
        } else {
            (r - g, 4.0)
        };
        let q = num / d;
        let h6 = if v == r { q } else { off + q };
        let h = if h6 < 0.0 {
            h6 * 30.0 + 180.0
        } else {
            h6 * 30.0
        };
        // distance outside [lo, hi], hue being circular
        let circ = |a: f32, b: f32| {
            let x = (a - b).abs();
            let x = if x >= 180.0 { x - 180.0 } else { x };
            min(x, 180.0 - x)
        };
        let inside = (h >= self.lo && h <= self.hi) || h + 180.0 <= self.hi;
        let out = if inside {
            0.0
        } else {
            min(circ(h, self.lo), circ(h, self.hi))
        };
        let kh = 1.0 - out * (1.0 / 6.0);
        // every factor is computed (no early exits, whose branches the
        // predictor misses on a dot's rim); a pixel that is dull, or out
        // of any range by its margin, or grey (no hue) weighs nothing
        let counts = (v > self.v_floor) & (kv > 0.0) & (ks > 0.0) & (d > 0.0) & (kh > 0.0);
        if counts {
            kh * ks * kv * (v - self.v_floor)
        } else {
            0.0
        }
    }
}

/// Calls `f(y, row)` for each row `y` of a small inclusive rectangle with
/// its pixels' 3 x 3 binomial-smoothed colours (3 bytes a pixel, from the
/// rectangle's left edge; computed separably; the values a full-resolution
/// pass classifies).
fn smoothed_rows(
    frame: &RgbFrame<'_>,
    (x0, y0, x1, y1): (usize, usize, usize, usize),
    scratch: &mut RowScratch,
    mut f: impl FnMut(usize, &[u8]),
) {
    let (w, h) = (frame.width(), frame.height());
    let data = frame.data();
    let rw = x1 + 1 - x0;
    let n = 3 * rw;
    let (ya, yb) = (y0.saturating_sub(1), (y1 + 1).min(h - 1));
    // horizontal [1 2 1] sums of rows ya..=yb, 3 values a pixel; the
    // frame's edge pixels stand in for their missing neighbours
    let (a, b) = (3 * x0, 3 * (x1 + 1));
    let (la, rb) = (a.saturating_sub(3), (b + 3).min(3 * w));
    // every value of both buffers is written before it is read
    let RowScratch {
        sums: hs,
        row: rgb_row,
    } = scratch;
    hs.resize(n * (yb + 1 - ya), 0);
    rgb_row.resize(n, 0);
    let (hs, rgb_row) = (&mut hs[..n * (yb + 1 - ya)], &mut rgb_row[..n]);
    for (y, out) in (ya..=yb).zip(hs.chunks_exact_mut(n)) {
        let row = &data[y * w * 3..(y + 1) * w * 3];
        // bytes a..b, with a left and a right neighbour 3 bytes away
        let left = |i: usize| if i >= 3 { row[i - 3] } else { row[i] };
        let right = |i: usize| if i + 3 < 3 * w { row[i + 3] } else { row[i] };
        // the interior, where both neighbours exist
        let (ia, ib) = (la + 3, rb.saturating_sub(3).max(la + 3));
        let (ia, ib) = (ia.max(a), ib.min(b).max(ia.max(a)));
        for (((o, &l), &m), &r) in out[ia - a..ib - a]
            .iter_mut()
            .zip(&row[ia - 3..ib - 3])
            .zip(&row[ia..ib])
            .zip(&row[ia + 3..ib + 3])
        {
            *o = l as u16 + 2 * m as u16 + r as u16;
        }
        for i in (a..ia).chain(ib..b) {
            out[i - a] = left(i) as u16 + 2 * row[i] as u16 + right(i) as u16;
        }
    }
    for y in y0..=y1 {
        let (ra, rm, rb) = (y.saturating_sub(1) - ya, y - ya, (y + 1).min(h - 1) - ya);
        let (up, mid, down) = (
            &hs[ra * n..(ra + 1) * n],
            &hs[rm * n..(rm + 1) * n],
            &hs[rb * n..(rb + 1) * n],
        );
        for (((o, &u), &m), &d) in rgb_row.iter_mut().zip(up).zip(mid).zip(down) {
            *o = ((u as u32 + 2 * m as u32 + d as u32 + 8) >> 4) as u8;
        }
        f(y, rgb_row);
    }
}

/// Buffers of [`refine_dot`], kept between calls.
#[derive(Default)]
struct DotScratch {
    rows: RowScratch,
    /// The weighted pixels: (x, y, weight).
    px: Vec<(f32, f32, f32)>,
    /// A row's weights.
    ks: Vec<f32>,
}

/// Buffers of [`smoothed_rows`], kept between calls.
#[derive(Default)]
struct RowScratch {
    sums: Vec<u16>,
    row: Vec<u8>,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pseudo-random bytes (a fixed xorshift sequence).
    fn bytes(n: usize, seed: u64) -> Vec<u8> {
        let mut x = seed | 1;
        (0..n)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                (x >> 24) as u8
            })
            .collect()
    }

    /// A dot pixel's weight as first written (branches, three divisions).
    fn weight_by_branches(w: &DotWeight, [r, g, b]: [u8; 3]) -> f32 {
        let (r, g, b) = (r as f32, g as f32, b as f32);
        let v = r.max(g).max(b);
        let kv = 1.0 - ((w.v_min - v).max(0.0) + (v - w.v_max).max(0.0)) * w.inv_v_margin;
        let d = v - r.min(g).min(b);
        let s = 255.0 * d / v;
        let ks = 1.0 - ((w.s_min - s).max(0.0) + (s - w.s_max).max(0.0)) * w.inv_s_margin;
        let h6 = if v == r {
            (g - b) / d
        } else if v == g {
            2.0 + (b - r) / d
        } else {
            4.0 + (r - g) / d
        };
        let h = if h6 < 0.0 {
            h6 * 30.0 + 180.0
        } else {
            h6 * 30.0
        };
        let circ = |a: f32, b: f32| {
            let x = (a - b).abs();
            let x = if x >= 180.0 { x - 180.0 } else { x };
            x.min(180.0 - x)
        };
        let inside = (h >= w.lo && h <= w.hi) || h + 180.0 <= w.hi;
        let out = if inside {
            0.0
        } else {
            circ(h, w.lo).min(circ(h, w.hi))
        };
        let kh = 1.0 - out * (1.0 / 6.0);
        let counts = (v > w.v_floor) & (kv > 0.0) & (ks > 0.0) & (d > 0.0) & (kh > 0.0);
        if counts {
            kh * ks * kv * (v - w.v_floor)
        } else {
            0.0
        }
    }

    #[test]
    fn row_weights_are_those_of_the_pixel_formula() {
        // ranges of every kind: through hue 0, wide, narrow, dull
        let ranges = [
            HsvRange {
                min: [170, 90, 100],
                max: [10, 255, 255],
            },
            HsvRange {
                min: [20, 80, 90],
                max: [35, 255, 255],
            },
            HsvRange {
                min: [95, 60, 50],
                max: [125, 230, 250],
            },
            HsvRange {
                min: [40, 0, 0],
                max: [80, 255, 255],
            },
            HsvRange {
                min: [150, 30, 200],
                max: [172, 120, 255],
            },
        ];
        // random colours, plus greys, primaries and the extremes
        let mut rgb = bytes(3 * 4000, 11);
        for v in [0u8, 1, 127, 254, 255] {
            rgb.extend_from_slice(&[v, v, v, v, 0, 0, 0, v, 0, 0, 0, v, v, v, 0]);
        }
        let mut ks = Vec::new();
        let mut nonzero = 0;
        for range in ranges {
            let w = DotWeight::new(range);
            // rows of every length up to 40 pixels, at every offset
            let mut at = 0;
            while at < rgb.len() {
                let n = 3 * (1 + (at / 3) % 40);
                let row = &rgb[at..(at + n).min(rgb.len()) / 3 * 3];
                // the baseline code, and the AVX2 code where the CPU has it
                w.of_row(row, &mut ks);
                let mut fast = Vec::new();
                w.of_row_fast(row, &mut fast);
                assert_eq!(ks.len(), row.len() / 3);
                assert_eq!(fast.len(), row.len() / 3);
                for ((p, k), f) in row.chunks_exact(3).zip(&ks).zip(&fast) {
                    let want = weight_by_branches(&w, [p[0], p[1], p[2]]);
                    assert_eq!(
                        k.to_bits(),
                        want.to_bits(),
                        "{range:?} {p:?}: {k} vs {want}"
                    );
                    assert_eq!(
                        f.to_bits(),
                        want.to_bits(),
                        "{range:?} {p:?}: {f} vs {want}"
                    );
                    nonzero += (want > 0.0) as usize;
                }
                at += n;
            }
        }
        assert!(nonzero > 500, "only {nonzero} pixels weighed anything");
    }

    #[test]
    fn smoothed_window_equals_the_3x3_binomial_with_repeated_edges() {
        let (w, h) = (23, 17);
        let data = bytes(w * h * 3, 7);
        let frame = RgbFrame::new_checked(w, h, &data).unwrap();
        let px = |x: i64, y: i64, ch: usize| {
            let (x, y) = (x.clamp(0, w as i64 - 1), y.clamp(0, h as i64 - 1));
            data[(y as usize * w + x as usize) * 3 + ch] as u32
        };
        // windows inside, at every edge and corner, one pixel, whole frame
        // (one scratch for all: what the last call left is overwritten)
        let mut scratch = RowScratch::default();
        for win in [
            (3, 4, 10, 9),
            (0, 0, 5, 5),
            (17, 11, 22, 16),
            (0, 5, 22, 6),
            (8, 0, 8, 16),
            (22, 16, 22, 16),
            (0, 0, 22, 16),
        ] {
            let mut seen = 0;
            smoothed_rows(&frame, win, &mut scratch, |y, row| {
                for (i, rgb) in row.chunks_exact(3).enumerate() {
                    seen += 1;
                    let x = win.0 + i;
                    for (ch, &v) in rgb.iter().enumerate() {
                        let (x, y) = (x as i64, y as i64);
                        let sum = |y| px(x - 1, y, ch) + 2 * px(x, y, ch) + px(x + 1, y, ch);
                        let want = (sum(y - 1) + 2 * sum(y) + sum(y + 1) + 8) >> 4;
                        assert_eq!(v as u32, want, "{win:?} at {x},{y} channel {ch}");
                    }
                }
            });
            assert_eq!(seen, (win.2 + 1 - win.0) * (win.3 + 1 - win.1));
        }
    }
}
