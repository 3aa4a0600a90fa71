//! Millisecond clock: Timer0 in CTC mode, clk/64, OCR0A = 249, so the
//! compare-match A interrupt fires every 250 * 64 = 16 000 cycles = 1 ms at
//! 16 MHz exactly.

use avr_device::atmega328p::TC0;
use avr_device::interrupt::{self, Mutex};
use core::cell::Cell;

static MILLIS: Mutex<Cell<u32>> = Mutex::new(Cell::new(0));

pub fn init(tc0: &TC0) {
    // WGM0 = 2 (CTC, TOP = OCR0A); no compare outputs (PD5/PD6 stay GPIO).
    tc0.tccr0a().write(|w| unsafe { w.bits(0b0000_0010) });
    tc0.ocr0a().write(|w| unsafe { w.bits(249) });
    // CS0 = 3: clk/64.
    tc0.tccr0b().write(|w| unsafe { w.bits(0b0000_0011) });
    // OCIE0A.
    tc0.timsk0().write(|w| unsafe { w.bits(0b0000_0010) });
}

/// Milliseconds since the clock started (wraps after 49 days).
#[inline]
pub fn millis() -> u32 {
    interrupt::free(|cs| MILLIS.borrow(cs).get())
}

#[avr_device::interrupt(atmega328p)]
fn TIMER0_COMPA() {
    interrupt::free(|cs| {
        let m = MILLIS.borrow(cs);
        m.set(m.get().wrapping_add(1));
    });
}
