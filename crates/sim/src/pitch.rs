//! The pitch of REFERENCE.md, in pitch millimetres (origin at the floor's
//! bottom-left corner as seen by the camera, x right, y up).
//!
//! Physics and renderer both read these numbers, so what the camera shows is
//! what the ball bounces off.

/// Floor length along x, mm.
pub const LENGTH_MM: f64 = 3000.0;
/// Floor width along y, mm.
pub const WIDTH_MM: f64 = 2200.0;
/// Goal mouth width (along y), centred on the short ends, mm.
pub const GOAL_WIDTH_MM: f64 = 600.0;
/// Depth of the goal pocket behind the goal line, to its back wall, mm.
pub const GOAL_DEPTH_MM: f64 = 150.0;
/// Defence box depth from the short end (along x), mm.
pub const BOX_DEPTH_MM: f64 = 750.0;
/// Defence box width (along y), centred, mm.
pub const BOX_WIDTH_MM: f64 = 1250.0;
/// Width of the painted white lines, mm (about 8 px at 5 mm/px, as on the
/// real frames).
pub const LINE_WIDTH_MM: f64 = 40.0;
/// Visible thickness of the wooden wall's top and inner face, mm.
pub const WALL_VISIBLE_MM: f64 = 110.0;
/// Wall height, mm (only used to explain shading; the sim is 2D).
pub const WALL_HEIGHT_MM: f64 = 100.0;

/// The pitch centre.
pub const CENTRE_MM: [f64; 2] = [LENGTH_MM / 2.0, WIDTH_MM / 2.0];

/// y range of the goal mouths (both ends), mm.
pub fn goal_mouth_y() -> (f64, f64) {
    (
        (WIDTH_MM - GOAL_WIDTH_MM) / 2.0,
        (WIDTH_MM + GOAL_WIDTH_MM) / 2.0,
    )
}

/// Which goal a point is in: past the goal line inside a goal pocket.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// The goal at x = 0.
    Left,
    /// The goal at x = 3000.
    Right,
}

/// The goal whose pocket contains `p` (entirely past the line by `margin_mm`).
pub fn in_goal(p: [f64; 2], margin_mm: f64) -> Option<Side> {
    let (y0, y1) = goal_mouth_y();
    if p[1] < y0 || p[1] > y1 {
        return None;
    }
    if p[0] < -margin_mm {
        Some(Side::Left)
    } else if p[0] > LENGTH_MM + margin_mm {
        Some(Side::Right)
    } else {
        None
    }
}

/// Is `p` on the floor, at least `margin_mm` from every wall?
pub fn on_floor(p: [f64; 2], margin_mm: f64) -> bool {
    p[0] >= margin_mm
        && p[0] <= LENGTH_MM - margin_mm
        && p[1] >= margin_mm
        && p[1] <= WIDTH_MM - margin_mm
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn goal_pockets_are_behind_the_lines_only() {
        assert_eq!(in_goal([-30.0, 1100.0], 24.5), Some(Side::Left));
        assert_eq!(in_goal([3030.0, 1100.0], 24.5), Some(Side::Right));
        assert_eq!(in_goal([-30.0, 700.0], 24.5), None);
        assert_eq!(in_goal([10.0, 1100.0], 24.5), None);
        assert!(on_floor([100.0, 100.0], 90.0));
        assert!(!on_floor([50.0, 100.0], 90.0));
    }
}
