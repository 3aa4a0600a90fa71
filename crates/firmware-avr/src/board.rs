//! Pin map, actuator set-up and the `firmware::Hardware` implementation.
//! See the README for the pin table.
//!
//! Motors (one H-bridge channel each, L298N / TB6612 style: IN1, IN2, PWM):
//! forward = IN1 high, IN2 low, PWM = |speed|; backward = IN1 low, IN2 high;
//! coast (speed 0) = both low, PWM 0; brake = both high, PWM 255.
//! PWM: Timer1 phase-correct 8-bit, no prescaler: 16 MHz / 510 = 31.4 kHz,
//! OC1A (PB1, D9) left, OC1B (PB2, D10) right.
//! Grabber motor: the same kind of channel, PWM on OC2B (PD3, D3) from
//! Timer2 phase-correct 8-bit, 31.4 kHz; IN1 = PD5 (D5) opens, IN2 = PD6 (D6)
//! closes.
//! Kicker: PD4 (D4), high = on (drives the solenoid / kicker motor switch).

use avr_device::atmega328p::Peripherals;
use firmware::{GrabberMotion, Hardware};

use crate::{encoders, uart};

// Port B
pub const PB_RADIO_EN: u8 = 1 << 0; // D8, Xino RF radio enable, driven high
pub const PB_LEFT_PWM: u8 = 1 << 1; // D9, OC1A
pub const PB_RIGHT_PWM: u8 = 1 << 2; // D10, OC1B
pub const PB_LEFT_IN2: u8 = 1 << 3; // D11
pub const PB_RIGHT_IN1: u8 = 1 << 4; // D12
pub const PB_LED: u8 = 1 << 5; // D13, on board LED: radio set-up answered
// Port C: PC0..PC3 are the encoders (encoders.rs), nothing else on port C
// is written after init (PC4/PC5 = A4/A5 stay free for I2C).
// Port D
pub const PD_RIGHT_IN2: u8 = 1 << 2; // D2
pub const PD_GRAB_PWM: u8 = 1 << 3; // D3, OC2B
pub const PD_KICK: u8 = 1 << 4; // D4
pub const PD_GRAB_OPEN: u8 = 1 << 5; // D5
pub const PD_GRAB_CLOSE: u8 = 1 << 6; // D6
pub const PD_LEFT_IN1: u8 = 1 << 7; // D7

/// Grabber PWM duty for `CloseSlow` (of 255); `Open` and `CloseFast` use 255.
pub const GRAB_SLOW_DUTY: u8 = 96;

pub fn init(dp: &Peripherals) {
    // Outputs start low (everything off), then become outputs.
    dp.PORTB.portb().modify(|r, w| unsafe {
        w.bits((r.bits() & !(PB_LEFT_PWM | PB_RIGHT_PWM | PB_LEFT_IN2 | PB_RIGHT_IN1 | PB_LED)) | PB_RADIO_EN)
    });
    dp.PORTB.ddrb().modify(|r, w| unsafe {
        w.bits(r.bits() | PB_RADIO_EN | PB_LEFT_PWM | PB_RIGHT_PWM | PB_LEFT_IN2 | PB_RIGHT_IN1 | PB_LED)
    });
    let pd = PD_RIGHT_IN2 | PD_GRAB_PWM | PD_KICK | PD_GRAB_OPEN | PD_GRAB_CLOSE | PD_LEFT_IN1;
    dp.PORTD.portd().modify(|r, w| unsafe { w.bits(r.bits() & !pd) });
    dp.PORTD.ddrd().modify(|r, w| unsafe { w.bits(r.bits() | pd) });

    // Timer1: COM1A = COM1B = 2 (non-inverting), WGM1 = 1 (phase-correct
    // 8-bit), CS1 = 1 (clk/1).
    dp.TC1.ocr1a().write(|w| unsafe { w.bits(0) });
    dp.TC1.ocr1b().write(|w| unsafe { w.bits(0) });
    dp.TC1.tccr1a().write(|w| unsafe { w.bits(0b1010_0001) });
    dp.TC1.tccr1b().write(|w| unsafe { w.bits(0b0000_0001) });
    // Timer2: COM2B = 2, WGM2 = 1 (phase-correct), CS2 = 1.
    dp.TC2.ocr2b().write(|w| unsafe { w.bits(0) });
    dp.TC2.tccr2a().write(|w| unsafe { w.bits(0b0010_0001) });
    dp.TC2.tccr2b().write(|w| unsafe { w.bits(0b0000_0001) });
}

pub fn set_led(on: bool) {
    let dp = unsafe { Peripherals::steal() };
    dp.PORTB
        .portb()
        .modify(|r, w| unsafe { w.bits(if on { r.bits() | PB_LED } else { r.bits() & !PB_LED }) });
}

/// The robot's hardware. Only the main loop owns one; its registers
/// (PORTB/C/D outputs, OCR1A/B, OCR2B) are not touched by any interrupt
/// handler, and each port update is a single read-modify-write done with
/// interrupts off (`interrupt::free`), so handlers that read PINC cannot
/// interleave.
pub struct Board {
    /// Direction bits (IN1, IN2) now on the pins, per wheel.
    dir: [(bool, bool); 2],
}

impl Board {
    /// # Safety
    /// Call once, after `init`.
    pub unsafe fn new() -> Self {
        Board {
            dir: [(false, false); 2],
        }
    }

    fn dp(&self) -> Peripherals {
        // SAFETY: see the struct documentation.
        unsafe { Peripherals::steal() }
    }

    /// Direction bits of the left wheel (see the module documentation).
    fn left_dir(&self, in1: bool, in2: bool) {
        let dp = self.dp();
        avr_device::interrupt::free(|_| {
            dp.PORTD.portd().modify(|r, w| unsafe {
                w.bits(if in1 {
                    r.bits() | PD_LEFT_IN1
                } else {
                    r.bits() & !PD_LEFT_IN1
                })
            });
            dp.PORTB.portb().modify(|r, w| unsafe {
                w.bits(if in2 {
                    r.bits() | PB_LEFT_IN2
                } else {
                    r.bits() & !PB_LEFT_IN2
                })
            });
        });
    }

    /// Direction bits of the right wheel.
    fn right_dir(&self, in1: bool, in2: bool) {
        let dp = self.dp();
        avr_device::interrupt::free(|_| {
            dp.PORTB.portb().modify(|r, w| unsafe {
                w.bits(if in1 {
                    r.bits() | PB_RIGHT_IN1
                } else {
                    r.bits() & !PB_RIGHT_IN1
                })
            });
            dp.PORTD.portd().modify(|r, w| unsafe {
                w.bits(if in2 {
                    r.bits() | PD_RIGHT_IN2
                } else {
                    r.bits() & !PD_RIGHT_IN2
                })
            });
        });
    }

    fn wheel(v: i16) -> (bool, bool, u8) {
        let v = v.clamp(-255, 255);
        match v {
            0 => (false, false, 0),
            v if v > 0 => (true, false, v as u8),
            v => (false, true, (-v) as u8),
        }
    }
}

impl Hardware for Board {
    fn set_motors(&mut self, left: i16, right: i16) {
        let (l1, l2, lp) = Self::wheel(left);
        let (r1, r2, rp) = Self::wheel(right);
        let dp = self.dp();
        // On a direction change the PWM goes to 0 first, so the bridge never
        // drives the old way at the new speed; otherwise only the duty changes.
        if self.dir[0] != (l1, l2) {
            dp.TC1.ocr1a().write(|w| unsafe { w.bits(0) });
            self.left_dir(l1, l2);
            self.dir[0] = (l1, l2);
        }
        if self.dir[1] != (r1, r2) {
            dp.TC1.ocr1b().write(|w| unsafe { w.bits(0) });
            self.right_dir(r1, r2);
            self.dir[1] = (r1, r2);
        }
        dp.TC1.ocr1a().write(|w| unsafe { w.bits(lp as u16) });
        dp.TC1.ocr1b().write(|w| unsafe { w.bits(rp as u16) });
    }

    fn brake(&mut self) {
        let dp = self.dp();
        dp.TC1.ocr1a().write(|w| unsafe { w.bits(0) });
        dp.TC1.ocr1b().write(|w| unsafe { w.bits(0) });
        self.left_dir(true, true);
        self.right_dir(true, true);
        self.dir = [(true, true); 2];
        dp.TC1.ocr1a().write(|w| unsafe { w.bits(255) });
        dp.TC1.ocr1b().write(|w| unsafe { w.bits(255) });
    }

    fn encoders(&mut self) -> [i32; 2] {
        encoders::counts()
    }

    fn set_kicker(&mut self, on: bool) {
        let dp = self.dp();
        avr_device::interrupt::free(|_| {
            dp.PORTD
                .portd()
                .modify(|r, w| unsafe { w.bits(if on { r.bits() | PD_KICK } else { r.bits() & !PD_KICK }) });
        });
    }

    fn set_grabbers(&mut self, motion: GrabberMotion) {
        let (open, close, duty) = match motion {
            GrabberMotion::Stop => (false, false, 0),
            GrabberMotion::Open => (true, false, 255),
            GrabberMotion::CloseSlow => (false, true, GRAB_SLOW_DUTY),
            GrabberMotion::CloseFast => (false, true, 255),
        };
        let dp = self.dp();
        dp.TC2.ocr2b().write(|w| unsafe { w.bits(0) });
        avr_device::interrupt::free(|_| {
            dp.PORTD.portd().modify(|r, w| unsafe {
                let mut b = r.bits() & !(PD_GRAB_OPEN | PD_GRAB_CLOSE);
                if open {
                    b |= PD_GRAB_OPEN;
                }
                if close {
                    b |= PD_GRAB_CLOSE;
                }
                w.bits(b)
            });
        });
        dp.TC2.ocr2b().write(|w| unsafe { w.bits(duty) });
    }

    fn serial_write(&mut self, bytes: &[u8]) {
        uart::write(bytes);
    }
}
