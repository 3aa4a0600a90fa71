//! Pitch geometry: vectors, angles, the pitch, its goals and zones.
//!
//! Pitch frame (docs/INTERFACES.md): millimetres, origin at the floor's
//! bottom-left corner as seen in the image, x right, y up; headings in
//! radians counter-clockwise from +x.

use std::f64::consts::{PI, TAU};
use std::ops::{Add, Mul, Neg, Sub};

use serde::{Deserialize, Serialize};

/// A point or vector on the pitch, mm (or mm/s for velocities).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vec2 {
    pub x: f64,
    pub y: f64,
}

impl Vec2 {
    pub const ZERO: Vec2 = Vec2 { x: 0.0, y: 0.0 };

    pub const fn new(x: f64, y: f64) -> Self {
        Vec2 { x, y }
    }

    /// Unit vector at `heading` radians CCW from +x.
    pub fn from_heading(heading: f64) -> Self {
        Vec2::new(heading.cos(), heading.sin())
    }

    pub fn from_array(a: [f64; 2]) -> Self {
        Vec2::new(a[0], a[1])
    }

    pub fn dot(self, o: Vec2) -> f64 {
        self.x * o.x + self.y * o.y
    }

    /// z of the 3-D cross product: positive when `o` is counter-clockwise of `self`.
    pub fn cross(self, o: Vec2) -> f64 {
        self.x * o.y - self.y * o.x
    }

    pub fn length(self) -> f64 {
        self.x.hypot(self.y)
    }

    pub fn distance(self, o: Vec2) -> f64 {
        (o - self).length()
    }

    /// Heading of this vector, radians CCW from +x, in (-pi, pi]; 0 for the zero vector.
    pub fn angle(self) -> f64 {
        self.y.atan2(self.x)
    }

    /// Heading from `self` towards `to`.
    pub fn angle_to(self, to: Vec2) -> f64 {
        (to - self).angle()
    }

    /// Both components finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }

    /// Express `self` (a pitch point) in the frame of a body at `origin`
    /// facing `heading`: x forward, y to the body's left.
    pub fn to_body(self, origin: Vec2, heading: f64) -> Vec2 {
        let d = self - origin;
        let (s, c) = heading.sin_cos();
        Vec2::new(d.x * c + d.y * s, -d.x * s + d.y * c)
    }
}

impl Add for Vec2 {
    type Output = Vec2;
    fn add(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x + o.x, self.y + o.y)
    }
}

impl Sub for Vec2 {
    type Output = Vec2;
    fn sub(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x - o.x, self.y - o.y)
    }
}

impl Mul<f64> for Vec2 {
    type Output = Vec2;
    fn mul(self, k: f64) -> Vec2 {
        Vec2::new(self.x * k, self.y * k)
    }
}

impl Neg for Vec2 {
    type Output = Vec2;
    fn neg(self) -> Vec2 {
        Vec2::new(-self.x, -self.y)
    }
}

/// `a` wrapped into (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    if !a.is_finite() {
        return 0.0;
    }
    let r = a.rem_euclid(TAU);
    if r > PI { r - TAU } else { r }
}

/// Signed smallest rotation from `from` to `to`, radians, in (-pi, pi];
/// positive is counter-clockwise.
pub fn angle_diff(to: f64, from: f64) -> f64 {
    wrap_angle(to - from)
}

/// Distance from `p` to the segment `a`-`b`, and the segment parameter
/// (0 at `a`, 1 at `b`) of the nearest point.
pub fn distance_to_segment(p: Vec2, a: Vec2, b: Vec2) -> (f64, f64) {
    let ab = b - a;
    let len2 = ab.dot(ab);
    let t = if len2 > 0.0 {
        ((p - a).dot(ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p.distance(a + ab * t), t)
}

/// An axis-aligned rectangle on the pitch.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rect {
    pub min: Vec2,
    pub max: Vec2,
}

impl Rect {
    pub fn contains(&self, p: Vec2) -> bool {
        p.x >= self.min.x && p.x <= self.max.x && p.y >= self.min.y && p.y <= self.max.y
    }

    pub fn centre(&self) -> Vec2 {
        (self.min + self.max) * 0.5
    }

    /// The point of the rectangle nearest to `p`.
    pub fn clamp(&self, p: Vec2) -> Vec2 {
        Vec2::new(
            p.x.clamp(self.min.x, self.max.x),
            p.y.clamp(self.min.y, self.max.y),
        )
    }
}

/// A short end of the pitch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// The goal at x = 0.
    Left,
    /// The goal at x = length.
    Right,
}

impl Side {
    pub fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }

    /// +1 for the direction from this side's goal into the pitch (+x from
    /// the left goal), -1 otherwise.
    pub fn inward(self) -> f64 {
        match self {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }
}

/// A goal mouth on a short end.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Goal {
    pub side: Side,
    /// Centre of the goal mouth, on the goal line.
    pub centre: Vec2,
    /// Mouth width, mm.
    pub width: f64,
}

impl Goal {
    /// The two posts, lower y first.
    pub fn posts(&self) -> (Vec2, Vec2) {
        let h = self.width / 2.0;
        (
            Vec2::new(self.centre.x, self.centre.y - h),
            Vec2::new(self.centre.x, self.centre.y + h),
        )
    }
}

/// Pitch dimensions. Defaults: the 2016 pitch (REFERENCE.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PitchParams {
    /// Floor length along x, mm. Default 3000.
    pub length: f64,
    /// Floor width along y, mm. Default 2200.
    pub width: f64,
    /// Goal mouth width, centred on each short end, mm. Default 600.
    pub goal_width: f64,
    /// Defence box depth (along x, from the goal line), mm. Default 750.
    pub defence_box_depth: f64,
    /// Defence box width (along y, centred on the goal), mm. Default 1250.
    pub defence_box_width: f64,
    /// Score zone depth: the band in front of the opponents' defence box
    /// from which the attacker shoots, mm. Default 500.
    pub score_zone_depth: f64,
    /// Score zone width (along y, centred), mm. Default 1250 (the box's width).
    pub score_zone_width: f64,
}

impl Default for PitchParams {
    fn default() -> Self {
        PitchParams {
            length: 3000.0,
            width: 2200.0,
            goal_width: 600.0,
            defence_box_depth: 750.0,
            defence_box_width: 1250.0,
            score_zone_depth: 500.0,
            score_zone_width: 1250.0,
        }
    }
}

/// The pitch and its zones, derived from [`PitchParams`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pitch {
    pub params: PitchParams,
}

impl Default for Pitch {
    fn default() -> Self {
        Pitch::new(PitchParams::default())
    }
}

impl Pitch {
    pub fn new(params: PitchParams) -> Self {
        Pitch { params }
    }

    pub fn bounds(&self) -> Rect {
        Rect {
            min: Vec2::ZERO,
            max: Vec2::new(self.params.length, self.params.width),
        }
    }

    pub fn centre(&self) -> Vec2 {
        self.bounds().centre()
    }

    /// x of a side's goal line.
    pub fn goal_line_x(&self, side: Side) -> f64 {
        match side {
            Side::Left => 0.0,
            Side::Right => self.params.length,
        }
    }

    pub fn goal(&self, side: Side) -> Goal {
        Goal {
            side,
            centre: Vec2::new(self.goal_line_x(side), self.params.width / 2.0),
            width: self.params.goal_width,
        }
    }

    /// A band of `depth` mm in front of `side`'s goal line starting `from` mm
    /// out, `width` wide, centred on the goal.
    fn band(&self, side: Side, from: f64, depth: f64, width: f64) -> Rect {
        let x0 = self.goal_line_x(side) + side.inward() * from;
        let x1 = x0 + side.inward() * depth;
        let cy = self.params.width / 2.0;
        Rect {
            min: Vec2::new(x0.min(x1), cy - width / 2.0),
            max: Vec2::new(x0.max(x1), cy + width / 2.0),
        }
    }

    pub fn defence_box(&self, side: Side) -> Rect {
        let p = &self.params;
        self.band(side, 0.0, p.defence_box_depth, p.defence_box_width)
    }

    /// The zone the attacker shoots from when attacking `side`'s goal:
    /// just outside that side's defence box.
    pub fn score_zone(&self, attacking: Side) -> Rect {
        let p = &self.params;
        self.band(
            attacking,
            p.defence_box_depth,
            p.score_zone_depth,
            p.score_zone_width,
        )
    }

    /// The half of the pitch on `side`.
    pub fn half(&self, side: Side) -> Rect {
        let b = self.bounds();
        let mid = self.params.length / 2.0;
        match side {
            Side::Left => Rect {
                min: b.min,
                max: Vec2::new(mid, b.max.y),
            },
            Side::Right => Rect {
                min: Vec2::new(mid, b.min.y),
                max: b.max,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angles_wrap() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI / 2.0 - TAU) + PI / 2.0).abs() < 1e-12);
        assert!((angle_diff(0.1, TAU - 0.1) - 0.2).abs() < 1e-12);
        assert_eq!(wrap_angle(f64::NAN), 0.0);
    }

    #[test]
    fn body_frame() {
        let p = Vec2::new(100.0, 200.0).to_body(Vec2::new(100.0, 100.0), PI / 2.0);
        assert!((p.x - 100.0).abs() < 1e-9 && p.y.abs() < 1e-9);
        let q = Vec2::new(0.0, 100.0).to_body(Vec2::new(100.0, 100.0), PI / 2.0);
        assert!(q.x.abs() < 1e-9 && (q.y - 100.0).abs() < 1e-9, "{q:?}");
    }

    #[test]
    fn zones_of_the_default_pitch() {
        let pitch = Pitch::default();
        let g = pitch.goal(Side::Right);
        assert_eq!(g.centre, Vec2::new(3000.0, 1100.0));
        assert_eq!(g.posts().0, Vec2::new(3000.0, 800.0));
        let b = pitch.defence_box(Side::Left);
        assert_eq!(b.min, Vec2::new(0.0, 475.0));
        assert_eq!(b.max, Vec2::new(750.0, 1725.0));
        let s = pitch.score_zone(Side::Right);
        assert_eq!(s.min, Vec2::new(1750.0, 475.0));
        assert_eq!(s.max, Vec2::new(2250.0, 1725.0));
        assert!(s.contains(Vec2::new(2000.0, 1100.0)));
        assert!(
            !pitch
                .defence_box(Side::Right)
                .contains(Vec2::new(2000.0, 1100.0))
        );
    }

    #[test]
    fn segment_distance() {
        let (d, t) = distance_to_segment(
            Vec2::new(50.0, 30.0),
            Vec2::new(0.0, 0.0),
            Vec2::new(100.0, 0.0),
        );
        assert!((d - 30.0).abs() < 1e-12 && (t - 0.5).abs() < 1e-12);
        let (d, t) = distance_to_segment(Vec2::new(-30.0, 40.0), Vec2::ZERO, Vec2::ZERO);
        assert!((d - 50.0).abs() < 1e-12 && t == 0.0);
    }
}
