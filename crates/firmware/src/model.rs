//! A host model robot implementing [`Hardware`]: integrates motor commands
//! into encoder counts with simple acceleration limits and records the
//! serial output. `no_std`, for tests, the CLI and benchmarks; the simulator
//! has its own physics.

use crate::hardware::{Event, GrabberMotion, Hardware};

/// Physical parameters; every field documents its default.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelParams {
    /// Micrometres per encoder tick. Default 698 (as `Config::new`).
    pub um_per_tick: u32,
    /// Distance between the wheels, mm. Default 155.
    pub wheel_base_mm: u16,
    /// Wheel speed at motor output 255, mm/s. Default 1000 (2016 robots).
    pub max_speed_mm_s: f64,
    /// Largest change of wheel speed while driven or coasting, mm/s^2.
    /// Default 2500 (2016 robots).
    pub accel_mm_s2: f64,
    /// Deceleration while braking, mm/s^2. Default 6000.
    pub brake_mm_s2: f64,
}

impl Default for ModelParams {
    fn default() -> Self {
        ModelParams {
            um_per_tick: 698,
            wheel_base_mm: 155,
            max_speed_mm_s: 1000.0,
            accel_mm_s2: 2500.0,
            brake_mm_s2: 6000.0,
        }
    }
}

/// Bytes of serial output kept; later bytes are dropped (and counted), as a
/// full UART buffer would.
pub const SERIAL_CAPACITY: usize = 1024;

/// The model robot.
#[derive(Clone, Debug)]
pub struct ModelRobot {
    params: ModelParams,
    motors: [i16; 2],
    braking: bool,
    vel_mm_s: [f64; 2],
    pos_um: [f64; 2],
    heading_rad: f64,
    kicker: bool,
    grabbers: GrabberMotion,
    serial: [u8; SERIAL_CAPACITY],
    serial_len: usize,
    serial_dropped: usize,
}

impl ModelRobot {
    /// At rest, at the origin.
    pub fn new(params: ModelParams) -> Self {
        ModelRobot {
            params,
            motors: [0; 2],
            braking: false,
            vel_mm_s: [0.0; 2],
            pos_um: [0.0; 2],
            heading_rad: 0.0,
            kicker: false,
            grabbers: GrabberMotion::Stop,
            serial: [0; SERIAL_CAPACITY],
            serial_len: 0,
            serial_dropped: 0,
        }
    }

    /// Integrate `dt_ms` of physics.
    pub fn advance(&mut self, dt_ms: u32) {
        let dt = f64::from(dt_ms) / 1000.0;
        for w in 0..2 {
            let (target, rate) = if self.braking {
                (0.0, self.params.brake_mm_s2)
            } else {
                (
                    f64::from(self.motors[w]) / 255.0 * self.params.max_speed_mm_s,
                    self.params.accel_mm_s2,
                )
            };
            let dv = (target - self.vel_mm_s[w]).clamp(-rate * dt, rate * dt);
            let v0 = self.vel_mm_s[w];
            self.vel_mm_s[w] += dv;
            // Trapezoid: the speed changed linearly over the step.
            self.pos_um[w] += (v0 + self.vel_mm_s[w]) / 2.0 * dt * 1000.0;
        }
        let wb = f64::from(self.params.wheel_base_mm.max(1));
        self.heading_rad = (self.pos_um[0] - self.pos_um[1]) / 1000.0 / wb;
    }

    /// Wheel speeds, mm/s.
    pub fn wheel_speeds(&self) -> [f64; 2] {
        self.vel_mm_s
    }

    /// Mean distance travelled forward, mm.
    pub fn distance_mm(&self) -> f64 {
        (self.pos_um[0] + self.pos_um[1]) / 2.0 / 1000.0
    }

    /// Heading change since start, clockwise, arc-minutes.
    pub fn heading_arcmin(&self) -> f64 {
        self.heading_rad * 10800.0 / core::f64::consts::PI
    }

    /// Last motor command.
    pub fn motors(&self) -> [i16; 2] {
        self.motors
    }

    /// Whether the motors are braking.
    pub fn braking(&self) -> bool {
        self.braking
    }

    /// Kicker on?
    pub fn kicker(&self) -> bool {
        self.kicker
    }

    /// Grabber motor state.
    pub fn grabbers(&self) -> GrabberMotion {
        self.grabbers
    }

    /// Serial bytes written so far (up to [`SERIAL_CAPACITY`]).
    pub fn serial(&self) -> &[u8] {
        &self.serial[..self.serial_len]
    }

    /// Bytes dropped because the serial record was full.
    pub fn serial_dropped(&self) -> usize {
        self.serial_dropped
    }

    /// Forget the recorded serial output.
    pub fn clear_serial(&mut self) {
        self.serial_len = 0;
    }
}

impl Hardware for ModelRobot {
    fn set_motors(&mut self, left: i16, right: i16) {
        self.motors = [left.clamp(-255, 255), right.clamp(-255, 255)];
        self.braking = false;
    }

    fn brake(&mut self) {
        self.braking = true;
    }

    fn encoders(&mut self) -> [i32; 2] {
        let t = f64::from(self.params.um_per_tick.max(1));
        // `as` saturates; wrap like a real counter instead.
        self.pos_um.map(|p| ((p / t) as i64) as i32)
    }

    fn set_kicker(&mut self, on: bool) {
        self.kicker = on;
    }

    fn set_grabbers(&mut self, motion: GrabberMotion) {
        self.grabbers = motion;
    }

    fn serial_write(&mut self, bytes: &[u8]) {
        let room = SERIAL_CAPACITY - self.serial_len;
        let n = bytes.len().min(room);
        self.serial[self.serial_len..self.serial_len + n].copy_from_slice(&bytes[..n]);
        self.serial_len += n;
        self.serial_dropped += bytes.len() - n;
    }
}

/// Hardware `hw` with every [`Event`] the firmware reports also added to
/// `events` (any [`Extend`], e.g. a `Vec<Event>` on the host): traces and
/// tests see what happened, `hw` does the rest.
#[derive(Debug, Clone, Default)]
pub struct Recorded<H, E> {
    pub hw: H,
    pub events: E,
}

impl<H: Hardware, E: Extend<Event>> Hardware for Recorded<H, E> {
    fn set_motors(&mut self, left: i16, right: i16) {
        self.hw.set_motors(left, right)
    }
    fn brake(&mut self) {
        self.hw.brake()
    }
    fn encoders(&mut self) -> [i32; 2] {
        self.hw.encoders()
    }
    fn set_kicker(&mut self, on: bool) {
        self.hw.set_kicker(on)
    }
    fn set_grabbers(&mut self, motion: GrabberMotion) {
        self.hw.set_grabbers(motion)
    }
    fn serial_write(&mut self, bytes: &[u8]) {
        self.hw.serial_write(bytes)
    }
    fn event(&mut self, event: Event) {
        self.hw.event(event);
        self.events.extend(core::iter::once(event));
    }
}
