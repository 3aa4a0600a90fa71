//! Watchdog: resets the chip when the main loop stops running for
//! 0.5 s (a hang in the core or here would otherwise leave the motors or
//! the kicker at their last setting). After the reset `board::init` turns
//! every actuator off and the firmware starts again, radio set-up included.
//! A panic halts with everything off and is then reset the same way.

/// WDTCSR, data-space address.
const WDTCSR: u16 = 0x60;
const WDCE: u8 = 1 << 4;
const WDE: u8 = 1 << 3;
/// WDP2 | WDP0: 64 k cycles of the 128 kHz watchdog oscillator, 0.5 s.
const WDP_500MS: u8 = 0b0000_0101;

/// Reset-cause bits of MCUSR.
pub const PORF: u8 = 1 << 0;
pub const EXTRF: u8 = 1 << 1;
pub const BORF: u8 = 1 << 2;
pub const WDRF: u8 = 1 << 3;

/// Read and clear the reset-cause flags (MCUSR), then start the watchdog in
/// reset mode; returns the flags. Call first thing in `main`, with
/// interrupts still disabled: after a watchdog reset the watchdog keeps
/// running, and the timed sequence below must not be interrupted.
/// (A bootloader such as optiboot may clear MCUSR itself before `main`.)
pub fn start(cpu: &avr_device::atmega328p::CPU) -> u8 {
    let flags = cpu.mcusr().read().bits();
    // WDRF must be cleared before WDE can be; clear them all so the next
    // boot sees only its own cause.
    cpu.mcusr().write(|w| unsafe { w.bits(0) });
    // SAFETY: the datasheet's timed sequence: set WDCE and WDE, then within
    // four cycles write the new prescaler with WDE (two consecutive `sts`).
    unsafe {
        core::arch::asm!(
            "wdr",
            "sts {addr}, {a}",
            "sts {addr}, {b}",
            addr = const WDTCSR,
            a = in(reg) WDCE | WDE,
            b = in(reg) WDE | WDP_500MS,
        );
    }
    flags & (PORF | EXTRF | BORF | WDRF)
}

/// Restart the watchdog's count.
#[inline(always)]
pub fn feed() {
    avr_device::asm::wdr();
}
