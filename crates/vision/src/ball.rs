//! The ball (spec 2.1): the largest red blob that is ball-sized and not
//! part of a plate.

use crate::calibration::ColourName;
use crate::detect::{Scene, centroid, dist};
use crate::plate::PlateCandidate;
use crate::types::{BallDetection, RobotDetection};

/// The ball of the frame, if one is seen: the largest red blob on the pitch
/// that is ball-sized and shaped, not near a plate candidate or robot
/// (pink markers overlap red thresholds), not one of a group of dots and
/// not mostly pink.
pub(crate) fn find(
    scene: &Scene<'_>,
    cands: &[PlateCandidate],
    robots: &[RobotDetection],
) -> Option<BallDetection> {
    let p = scene.params;
    let fg = scene.fg;
    let (s, dd) = (scene.s, scene.dd());
    // ball: largest red blob on the pitch that is not part of a plate
    // (near any candidate's centre: pink markers overlap red thresholds)
    let plate_r = 1.9 * dd;
    scene
        .col(ColourName::Red)
        .iter()
        .filter(|b| scene.sized(b, p.ball_area))
        .filter(|b| {
            let (lo, hi) = (
                b.width().min(b.height()) as f64,
                b.width().max(b.height()) as f64,
            );
            lo >= p.ball_min_side_px * s && hi <= 2.0 * lo && b.fill() >= 0.55
        })
        .filter(|b| {
            let bc = centroid(b);
            !cands
                .iter()
                .any(|c| dist(centroid(&c.centre), bc) < plate_r)
                && !robots.iter().any(|r| dist(r.px, bc) < plate_r)
        })
        .filter(|b| {
            // one of a group of dots (a plate whose centre dot was not
            // seen): other dot-sized marker or red blobs a dot spacing away
            let bc = centroid(b);
            let near = [ColourName::Red, ColourName::Pink, ColourName::Green]
                .iter()
                .flat_map(|&c| scene.col(c).iter())
                .filter(|o| scene.sized(o, p.marker_area))
                .filter(|o| {
                    let d = dist(centroid(o), bc);
                    d > 0.6 * dd && d < 2.8 * dd
                })
                .count();
            near < 2
        })
        .filter(|b| {
            // a pink dot whose redder pixels pass the red thresholds is
            // mostly pink, unlike the ball, which is red throughout
            let bc = centroid(b);
            !scene
                .col(ColourName::Pink)
                .iter()
                .any(|pb| dist(centroid(pb), bc) < 3.0 && (b.area as f64) < 0.7 * pb.area as f64)
        })
        .find(|b| fg.on_pitch(centroid(b)))
        .map(|b| {
            let bc = centroid(b);
            BallDetection {
                px: bc,
                pitch_mm: fg.geometry.px_to_pitch(bc),
            }
        })
}
