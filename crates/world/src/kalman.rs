//! A constant-velocity Kalman filter on one axis (state: position and
//! velocity), driven by white-noise acceleration. Two of them track a point
//! on the pitch; a third, with wrapped innovations, tracks a heading.

use crate::geometry::wrap_angle;

/// One axis: position `x`, velocity `v`, covariance `p`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kalman1 {
    pub x: f64,
    pub v: f64,
    pub p: [[f64; 2]; 2],
}

impl Kalman1 {
    /// Start at `x` (variance `var_x`) with unknown velocity (variance `var_v`).
    pub fn new(x: f64, var_x: f64, var_v: f64) -> Self {
        Kalman1 {
            x,
            v: 0.0,
            p: [[var_x, 0.0], [0.0, var_v]],
        }
    }

    /// Advance by `dt` seconds. `q`: acceleration noise spectral density
    /// (units^2 / s^3).
    pub fn predict(&mut self, dt: f64, q: f64) {
        if !dt.is_finite() || dt <= 0.0 {
            return;
        }
        self.x += self.v * dt;
        let [[p00, p01], [p10, p11]] = self.p;
        // F P F^T with F = [[1, dt], [0, 1]], plus the discretised noise.
        let n00 = p00 + dt * (p10 + p01) + dt * dt * p11;
        let n01 = p01 + dt * p11;
        let n10 = p10 + dt * p11;
        let (dt2, dt3) = (dt * dt, dt * dt * dt);
        self.p = [
            [n00 + q * dt3 / 3.0, n01 + q * dt2 / 2.0],
            [n10 + q * dt2 / 2.0, p11 + q * dt],
        ];
    }

    /// State `dt` seconds ahead, without changing the filter.
    pub fn extrapolate(&self, dt: f64) -> f64 {
        self.x + self.v * dt
    }

    /// Fuse a measurement `z` of variance `r`.
    pub fn update(&mut self, z: f64, r: f64) {
        self.update_innovation(z - self.x, r);
    }

    /// Fuse an angle measurement: the innovation is wrapped into (-pi, pi]
    /// and the state kept wrapped.
    pub fn update_angle(&mut self, z: f64, r: f64) {
        self.update_innovation(wrap_angle(z - self.x), r);
        self.x = wrap_angle(self.x);
    }

    fn update_innovation(&mut self, y: f64, r: f64) {
        let [[p00, p01], [p10, p11]] = self.p;
        let s = p00 + r;
        if !s.is_finite() || s <= 0.0 || !y.is_finite() {
            return;
        }
        let (k0, k1) = (p00 / s, p10 / s);
        self.x += k0 * y;
        self.v += k1 * y;
        self.p = [
            [(1.0 - k0) * p00, (1.0 - k0) * p01],
            [p10 - k1 * p00, p11 - k1 * p01],
        ];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn learns_a_constant_velocity() {
        let mut k = Kalman1::new(0.0, 25.0, 1e6);
        for i in 1..=50 {
            k.predict(0.04, 1e3);
            k.update(500.0 * 0.04 * i as f64, 25.0);
        }
        assert!((k.v - 500.0).abs() < 5.0, "v = {}", k.v);
        assert!((k.x - 1000.0).abs() < 2.0, "x = {}", k.x);
    }

    #[test]
    fn angle_update_takes_the_short_way_round() {
        let mut k = Kalman1::new(3.1, 0.01, 1.0);
        k.update_angle(-3.1, 0.01);
        // Halfway between 3.1 and -3.1 the short way is pi, not 0.
        assert!(k.x.abs() > 3.0, "x = {}", k.x);
    }

    #[test]
    fn ignores_bad_input() {
        let mut k = Kalman1::new(1.0, 1.0, 1.0);
        let before = k;
        k.update(f64::NAN, 1.0);
        k.predict(f64::NAN, 1.0);
        k.predict(-1.0, 1.0);
        assert_eq!(k, before);
    }
}
