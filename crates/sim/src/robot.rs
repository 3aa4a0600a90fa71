//! A simulated robot: the real `firmware::Firmware` core driving the
//! physics' actuators through the `firmware::Hardware` trait, its radio an
//! endpoint of a `comms::sim_radio::Channel`.

use std::cell::RefCell;
use std::rc::Rc;
use std::time::Duration;

use comms::{Channel, EndpointId};
use firmware::{Config, Firmware, GrabberMotion, Hardware};
use vision::{Role, Team};

use crate::physics::{Grabber, Physics};

/// Radio id of a robot: the pink robot (2016 attacker) is `b'1'`, the green
/// one (defender) `b'2'`.
pub fn radio_id(role: Role) -> u8 {
    match role {
        Role::Pink => b'1',
        Role::Green => b'2',
    }
}

/// Endpoint of a robot on its team's channel; the computer is endpoint 0.
pub fn endpoint(role: Role) -> EndpointId {
    match role {
        Role::Pink => EndpointId(1),
        Role::Green => EndpointId(2),
    }
}

/// One robot on the pitch: identity, firmware, radio.
pub struct SimRobot {
    pub team: Team,
    pub role: Role,
    /// Index in [`Physics`].
    pub body: usize,
    firmware: Firmware,
    channel: Rc<RefCell<Channel>>,
    endpoint: EndpointId,
    rx: Vec<u8>,
    /// Bytes this robot's firmware has written to its radio.
    pub bytes_sent: u64,
}

/// The hardware as one robot's firmware sees it during a call.
struct Hw<'a> {
    physics: &'a mut Physics,
    body: usize,
    channel: &'a RefCell<Channel>,
    endpoint: EndpointId,
    now: Duration,
    bytes_sent: &'a mut u64,
}

impl Hardware for Hw<'_> {
    fn set_motors(&mut self, left: i16, right: i16) {
        let mut a = self.physics.actuators(self.body);
        a.motors = [left.clamp(-255, 255), right.clamp(-255, 255)];
        a.brake = false;
        self.physics.set_actuators(self.body, a);
    }

    fn brake(&mut self) {
        let mut a = self.physics.actuators(self.body);
        a.motors = [0, 0];
        a.brake = true;
        self.physics.set_actuators(self.body, a);
    }

    fn encoders(&mut self) -> [i32; 2] {
        self.physics.encoders(self.body)
    }

    fn set_kicker(&mut self, on: bool) {
        let mut a = self.physics.actuators(self.body);
        a.kicker = on;
        self.physics.set_actuators(self.body, a);
    }

    fn set_grabbers(&mut self, motion: GrabberMotion) {
        let mut a = self.physics.actuators(self.body);
        a.grabber = match motion {
            GrabberMotion::Stop => Grabber::Stop,
            GrabberMotion::Open => Grabber::Open,
            GrabberMotion::CloseSlow => Grabber::CloseSlow,
            GrabberMotion::CloseFast => Grabber::CloseFast,
        };
        self.physics.set_actuators(self.body, a);
    }

    fn serial_write(&mut self, bytes: &[u8]) {
        *self.bytes_sent += bytes.len() as u64;
        self.channel
            .borrow_mut()
            .send(self.endpoint, bytes, self.now);
    }
}

impl SimRobot {
    /// A robot at boot whose body is `body` in the physics, on `channel`.
    pub fn new(
        team: Team,
        role: Role,
        body: usize,
        channel: Rc<RefCell<Channel>>,
        physics: &Physics,
    ) -> Self {
        let rp = &physics.params().robot;
        let config = Config {
            um_per_tick: rp.um_per_tick.round() as u32,
            wheel_base_mm: rp.wheel_base_mm.round() as u16,
            ..Config::new(radio_id(role))
        };
        SimRobot {
            team,
            role,
            body,
            firmware: Firmware::new(config),
            channel,
            endpoint: endpoint(role),
            rx: Vec::new(),
            bytes_sent: 0,
        }
    }

    pub fn firmware(&self) -> &Firmware {
        &self.firmware
    }

    /// Feed the bytes that have reached this robot's radio by `now` to the
    /// firmware, then poll it.
    pub fn tick(&mut self, physics: &mut Physics, now: Duration) {
        let now_ms = now.as_millis() as u32;
        self.rx.clear();
        self.channel
            .borrow_mut()
            .receive(self.endpoint, now, &mut self.rx);
        let mut hw = Hw {
            physics,
            body: self.body,
            channel: &self.channel,
            endpoint: self.endpoint,
            now,
            bytes_sent: &mut self.bytes_sent,
        };
        for &b in &self.rx {
            self.firmware.on_byte(b, now_ms, &mut hw);
        }
        self.firmware.poll(now_ms, &mut hw);
    }
}
