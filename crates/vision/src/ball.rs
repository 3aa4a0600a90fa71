//! The ball (spec 2.1): the largest red blob that is ball-sized and not
//! part of a plate.
//!
//! A ball can touch a robot: its centre is then at least 76 mm from the
//! plate centre in the mouth (chassis face at 50 mm plus the ball's
//! radius) and more beside or behind it, while the plate's own dots lie
//! within the 135 mm plate square (corner dots 55 mm out on its
//! diagonals). So a red blob is taken for part of a plate only when its
//! centroid lies on a plate candidate's square (pink markers overlap the
//! red thresholds on real frames), not when it is merely near the plate.
//! (For a weak candidate, whose orientation may be wrong, the disc of the
//! square's half side instead.) Dots that a plate candidate explains do not
//! make a ball beside it "one of a group of dots", and neither do blobs
//! much smaller than the ball (interference splinters, fringes of the
//! ball itself): only dots of a size comparable with the candidate count.

use crate::calibration::ColourName;
use crate::detect::{DetectorParams, Scene, centroid, dist, sized};
use crate::plate::PlateCandidate;
use crate::segment::Blob;
use crate::types::{BallDetection, RobotDetection};

/// Half the plate's side in dot spacings (135 mm / 2 / 55 mm = 1.23): a
/// red centroid this far (or less) from a plate's centre along both of its
/// sides is on the plate. Where the plate's orientation is doubtful (a
/// weak candidate, no odd dot), within this distance of its centre: its
/// dots sit at 1 spacing, a ball in the mouth at 1.39 or more.
const ON_PLATE: f64 = 1.25;
/// Candidates at least this confident have their orientation right (the
/// confidence includes the dots' angles).
const SURE_ORIENTATION: f64 = 0.3;
/// A marker blob within this many spacings of a candidate's centre belongs
/// to that plate (corner dots sit at 1, their rims reach 1.41).
const PLATE_DOT: f64 = 1.5;
/// Within this many nominal spacings of a reported robot's centre (its
/// candidate's square is checked as well).
const NEAR_ROBOT: f64 = 1.0;
/// Group-of-dots rule: neighbours count up to this many dot spacings from
/// the ball candidate (the disc classified around it, coarse to fine, is
/// this reach plus a dot; see `Detector::detect`).
pub(crate) const GROUP_REACH: f64 = 2.8;
/// Group-of-dots rule: neighbours count from this share of the ball
/// candidate's area (a plate's dots are of one size; interference splinters
/// and fringes beside a ball are much smaller than it).
const NEIGHBOUR_AREA_SHARE: f64 = 0.3;
/// The ball's diameter, mm (REFERENCE.md).
const BALL_MM: f64 = 49.0;

/// A plate candidate's square: centre, unit vectors along its sides, and
/// its dot spacing in px.
struct PlateSquare {
    c: [f64; 2],
    axes: Option<([f64; 2], [f64; 2])>,
    unit: f64,
}

impl PlateSquare {
    fn new(cand: &PlateCandidate, dd: f64) -> Self {
        let c = centroid(&cand.centre);
        let d = [cand.odd_px[0] - c[0], cand.odd_px[1] - c[1]];
        let len = (d[0] * d[0] + d[1] * d[1]).sqrt();
        // the odd dot is on a diagonal: the sides are 45 degrees either way
        let axes = (len > 1e-6 && cand.confidence >= SURE_ORIENTATION).then(|| {
            let (x, y) = (d[0] / len, d[1] / len);
            let h = std::f64::consts::FRAC_1_SQRT_2;
            ([h * (x - y), h * (x + y)], [h * (x + y), h * (y - x)])
        });
        // the candidate's own spacing (the lens shrinks plates towards the
        // corners), kept near the nominal one
        let dots: Vec<f64> = cand
            .role_dots
            .iter()
            .chain(cand.odd_dot.as_ref())
            .map(|b| dist(centroid(b), c))
            .collect();
        let unit = if dots.is_empty() {
            dd
        } else {
            (dots.iter().sum::<f64>() / dots.len() as f64).clamp(0.75 * dd, 1.25 * dd)
        };
        PlateSquare { c, axes, unit }
    }

    /// Distance from the centre, in dot spacings.
    fn radius(&self, p: [f64; 2]) -> f64 {
        dist(p, self.c) / self.unit
    }

    /// Larger of the offsets along the two sides, in dot spacings (the
    /// plain distance if the plate's orientation is doubtful).
    fn norm(&self, p: [f64; 2]) -> f64 {
        let r = [p[0] - self.c[0], p[1] - self.c[1]];
        let n = match self.axes {
            Some((a, b)) => (r[0] * a[0] + r[1] * a[1])
                .abs()
                .max((r[0] * b[0] + r[1] * b[1]).abs()),
            None => (r[0] * r[0] + r[1] * r[1]).sqrt(),
        };
        n / self.unit
    }
}

/// The shorter and the longer side of a blob's box, px.
fn sides(b: &Blob) -> (f64, f64) {
    let (w, h) = (b.width() as f64, b.height() as f64);
    (w.min(h), w.max(h))
}

/// The ball's own rules: ball-sized, whole, about as wide as high, at
/// least 5 px (at 640 x 480) across and mostly filled.
pub(crate) fn ball_shaped(b: &Blob, p: &DetectorParams, s: f64) -> bool {
    let (lo, hi) = sides(b);
    sized(b, p.ball_area, p, s)
        && lo >= p.ball_min_side_px * s
        && hi <= 2.0 * lo
        && b.fill() >= 0.55
}

/// `(x - lo) / (hi - lo)`, held to 0..1.
fn ramp(x: f64, lo: f64, hi: f64) -> f64 {
    ((x - lo) / (hi - lo)).clamp(0.0, 1.0)
}

/// How sure a red blob that passed the ball's rules is the ball, 0 to 1:
/// the least of how well it fills its box (a disc fills 0.79, a small
/// pixelated one down to 0.67, full marks from 0.65; the rules take 0.55
/// and up), how near its width is to its height (the rules take
/// half and up) and how near its size is to a 49 mm ball's at that place
/// of the pitch, `expected_px` across (a whole ball, blurred, is about
/// that or somewhat more; a ball partly hidden, in shadow or darkened, is
/// less). A ball seen whole scores 1; a part of one, or a red thing of
/// another size or shape, less.
fn confidence(b: &Blob, expected_px: f64) -> f64 {
    let (lo, hi) = sides(b);
    let fill = ramp(b.fill(), 0.55, 0.65);
    let aspect = ramp(lo / hi, 0.5, 0.8);
    // the diameter of a disc of the blob's area, against the expected one
    let r = (4.0 * b.area as f64 / std::f64::consts::PI).sqrt() / expected_px;
    let size = ramp(r, 0.45, 0.8).min(1.0 - ramp(r, 1.7, 2.5));
    fill.min(aspect).min(size)
}

/// Where [`find`] got to.
pub(crate) enum Search {
    /// The ball, or that there is none.
    Done(Option<BallDetection>),
    /// The red blob of this centroid passes the rules that need no pixels
    /// beyond its own; the others need the reach of the group-of-dots rule
    /// (plus a dot) around it classified: after that, search again.
    Needs([f64; 2]),
}

/// The ball of the frame, if one is seen: the largest red blob on the pitch
/// that is ball-sized and shaped, not on a plate candidate's square or a
/// robot's plate (pink markers overlap red thresholds), not one of a group
/// of dots no plate explains, and not mostly pink. `classified(c)`: are
/// the pixels around the red blob of centroid `c` classified (see
/// [`Search::Needs`])?
pub(crate) fn find(
    scene: &Scene<'_>,
    cands: &[PlateCandidate],
    robots: &[RobotDetection],
    classified: impl Fn([f64; 2]) -> bool,
) -> Search {
    let p = scene.params;
    let fg = scene.fg;
    let (s, dd) = (scene.s, scene.dd());
    let plates: Vec<PlateSquare> = cands.iter().map(|c| PlateSquare::new(c, dd)).collect();
    let on_plate = |q: [f64; 2]| {
        plates.iter().any(|pl| pl.norm(q) <= ON_PLATE)
            || robots.iter().any(|r| dist(r.px, q) <= NEAR_ROBOT * dd)
    };
    let explained = |q: [f64; 2]| plates.iter().any(|pl| pl.radius(q) <= PLATE_DOT);
    // marker-sized blobs of the colours a plate's dots can take (a pink
    // dot's redder pixels pass red), for the group-of-dots rule
    let dots: Vec<&Blob> = [ColourName::Red, ColourName::Pink, ColourName::Green]
        .iter()
        .flat_map(|&c| scene.col(c).iter())
        .filter(|o| scene.sized(o, p.marker_area) && !o.clipped)
        .collect();
    // one of a group of dots (a plate whose centre dot was not seen): two
    // or more other dots a dot spacing or two away, of a size comparable
    // with this blob, that no plate explains
    let in_group = |b: &Blob| {
        let bc = centroid(b);
        let mut near: Vec<[f64; 2]> = Vec::new();
        for o in &dots {
            let oc = centroid(o);
            let d = dist(oc, bc);
            if d > 0.6 * dd
                && d < GROUP_REACH * dd
                && o.area as f64 >= NEIGHBOUR_AREA_SHARE * b.area as f64
                && !explained(oc)
                // a dot seen in two colours (pink and red) is one dot
                && near.iter().all(|&n| dist(n, oc) > 0.3 * dd)
            {
                near.push(oc);
            }
        }
        near.len() >= 2
    };
    // a pink dot whose redder pixels pass the red thresholds is mostly
    // pink, unlike the ball, which is red throughout
    let mostly_pink = |b: &Blob| {
        let bc = centroid(b);
        scene
            .col(ColourName::Pink)
            .iter()
            .any(|pb| dist(centroid(pb), bc) < 3.0 && (b.area as f64) < 0.7 * pb.area as f64)
    };
    let red = scene
        .col(ColourName::Red)
        .iter()
        .filter(|b| ball_shaped(b, p, s) && !on_plate(centroid(b)) && fg.on_pitch(centroid(b)));
    for b in red {
        let bc = centroid(b);
        if !classified(bc) {
            return Search::Needs(bc);
        }
        if !in_group(b) && !mostly_pink(b) {
            let [mm_x, mm_y] = fg.geometry.mm_per_px(bc);
            let expected_px = BALL_MM / (mm_x * mm_y).sqrt().max(1e-9);
            return Search::Done(Some(BallDetection {
                px: bc,
                pitch_mm: fg.geometry.px_to_pitch(bc),
                confidence: confidence(b, expected_px),
            }));
        }
    }
    Search::Done(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The blob of the pixels within `r` of (0, 0) for which `keep` holds.
    fn disc(r: f64, keep: impl Fn(f64, f64) -> bool) -> Blob {
        let (mut area, mut sx, mut sy) = (0u32, 0.0, 0.0);
        let (mut x0, mut y0, mut x1, mut y1) = (i32::MAX, i32::MAX, i32::MIN, i32::MIN);
        let n = r.ceil() as i32;
        for y in -n..=n {
            for x in -n..=n {
                let (fx, fy) = (x as f64, y as f64);
                if fx * fx + fy * fy <= r * r && keep(fx, fy) {
                    area += 1;
                    sx += fx;
                    sy += fy;
                    (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
                }
            }
        }
        let at = |v: i32| (v + 50) as u16;
        Blob {
            colour: ColourName::Red,
            area,
            cx: 50.0 + sx / area as f64,
            cy: 50.0 + sy / area as f64,
            x_min: at(x0),
            y_min: at(y0),
            x_max: at(x1),
            y_max: at(y1),
            clipped: false,
        }
    }

    #[test]
    fn a_whole_ball_is_certain_and_a_part_or_a_wrong_size_is_not() {
        // a whole ball of about the expected size, a little blurred or not
        for r in [4.5, 5.0, 5.5, 6.5, 8.0] {
            let c = confidence(&disc(r, |_, _| true), 10.0);
            assert_eq!(c, 1.0, "radius {r}");
        }
        // half a ball (hidden by a robot, or only its lit side in the dark)
        let half = confidence(&disc(5.0, |x, _| x >= 0.0), 10.0);
        assert!(half < 0.3, "{half}");
        // two thirds of it
        let most = confidence(&disc(5.0, |x, _| x >= -1.7), 10.0);
        assert!(most < 1.0 && most > half, "{most} {half}");
        // a red disc far too small or far too large for the ball here
        for (r, e) in [(2.0, 10.0), (14.0, 10.0)] {
            let c = confidence(&disc(r, |_, _| true), e);
            assert!(c < 0.2, "radius {r}: {c}");
        }
        // a ring (a red thing with a hole) fills its box less
        let ring = confidence(&disc(6.0, |x, y| x * x + y * y >= 12.0), 12.0);
        assert!(ring < 0.5, "{ring}");
    }
}
