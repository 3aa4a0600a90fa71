//! Wheel encoders: two quadrature encoders on PC0..PC3 (Arduino A0..A3),
//! read by the pin-change interrupt PCINT1 on every edge of either channel
//! (x4 decoding). Left: A = PC0, B = PC1; right: A = PC2, B = PC3.
//!
//! Counting: the Gray sequence (A, B) = 00 -> 01 -> 11 -> 10 -> 00 counts +1
//! per step, the reverse -1; a jump of two steps (an edge missed) counts 0.
//! If a wheel counts backwards when the robot drives forward (mirrored
//! mounting), swap its A and B wires or flip its sign in `SIGN`.

use avr_device::atmega328p::{EXINT, PORTC};
use avr_device::interrupt::{self, Mutex};
use core::cell::Cell;

/// Per-wheel sign, `[left, right]`.
const SIGN: [i8; 2] = [1, 1];

/// Indexed by `prev << 2 | cur`, each a 2-bit (A << 1 | B) state.
const STEP: [i8; 16] = [0, 1, -1, 0, -1, 0, 0, 1, 1, 0, 0, -1, 0, -1, 1, 0];

static COUNTS: Mutex<Cell<[i32; 2]>> = Mutex::new(Cell::new([0; 2]));
static PREV: Mutex<Cell<u8>> = Mutex::new(Cell::new(0));

/// Bits 0..3 of port C: A/B of each encoder (A on the even bit).
const MASK: u8 = 0b0000_1111;

pub fn init(portc: &PORTC, exint: &EXINT) {
    // Inputs with pull-ups (open-collector encoder outputs).
    portc.ddrc().modify(|r, w| unsafe { w.bits(r.bits() & !MASK) });
    portc.portc().modify(|r, w| unsafe { w.bits(r.bits() | MASK) });
    let now = portc.pinc().read().bits() & MASK;
    interrupt::free(|cs| PREV.borrow(cs).set(now));
    exint.pcmsk1().write(|w| unsafe { w.bits(MASK) });
    // PCIE1: pin-change interrupt for PCINT8..14 (port C).
    exint.pcicr().modify(|r, w| unsafe { w.bits(r.bits() | 0b0000_0010) });
}

/// Counts since boot, `[left, right]`.
pub fn counts() -> [i32; 2] {
    interrupt::free(|cs| COUNTS.borrow(cs).get())
}

/// Swap A/B bit order: the pin map has A on the lower bit, the table wants A high.
#[inline(always)]
fn ab(bits: u8) -> u8 {
    ((bits & 1) << 1) | ((bits >> 1) & 1)
}

#[avr_device::interrupt(atmega328p)]
fn PCINT1() {
    interrupt::free(|cs| {
        // SAFETY: read-only access to PINC.
        let pins = unsafe { &*PORTC::ptr() }.pinc().read().bits() & MASK;
        let prev = PREV.borrow(cs).replace(pins);
        let c = COUNTS.borrow(cs);
        let mut v = c.get();
        let l = STEP[((ab(prev) << 2) | ab(pins)) as usize];
        let r = STEP[((ab(prev >> 2) << 2) | ab(pins >> 2)) as usize];
        v[0] = v[0].wrapping_add((l * SIGN[0]) as i32);
        v[1] = v[1].wrapping_add((r * SIGN[1]) as i32);
        c.set(v);
    });
}
