//! Touchline robot firmware for the ATmega328P at 16 MHz (Arduino Uno, Xino RF).
//! Board support around the `firmware` core; see README.md.
#![no_std]
#![no_main]
#![feature(abi_avr_interrupt)]
#![feature(asm_experimental_arch)]

mod board;
mod clock;
mod encoders;
mod radio;
mod settings;
mod uart;
mod watchdog;

use firmware::{Config, Firmware};

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    // Everything off, then halt with interrupts disabled.
    avr_device::interrupt::disable();
    let dp = unsafe { avr_device::atmega328p::Peripherals::steal() };
    dp.TC1.ocr1a().write(|w| unsafe { w.bits(0) });
    dp.TC1.ocr1b().write(|w| unsafe { w.bits(0) });
    dp.TC2.ocr2b().write(|w| unsafe { w.bits(0) });
    dp.PORTD.portd().write(|w| unsafe { w.bits(0) });
    loop {}
}

pub const CONFIG: Config = Config::new(settings::ROBOT_ID);

/// The whole robot state, a static so that avr-size counts it (.bss/.data)
/// instead of it hiding in the stack. Only `main` names it, once.
static mut FIRMWARE: Firmware = Firmware::new(CONFIG);

#[avr_device::entry]
fn main() -> ! {
    let dp = avr_device::atmega328p::Peripherals::take().unwrap();
    let reset_flags = watchdog::start(&dp.CPU);
    board::init(&dp);
    clock::init(&dp.TC0);
    uart::init(&dp.USART0);
    encoders::init(&dp.PORTC, &dp.EXINT);
    // SMCR: sleep mode idle (SM = 0), sleep enable.
    dp.CPU.smcr().write(|w| unsafe { w.bits(0b0000_0001) });
    // SAFETY: all shared state is set up; handlers may run from here on.
    unsafe { avr_device::interrupt::enable() };

    let setup = radio::setup();
    board::set_led(setup.ok());
    radio::report_boot(reset_flags, setup);

    // SAFETY: init done, and this is the only Board.
    let mut hw = unsafe { board::Board::new() };
    // SAFETY: main runs once and is the only code that names FIRMWARE.
    let fw: &'static mut Firmware = unsafe { &mut *core::ptr::addr_of_mut!(FIRMWARE) };
    let mut last_poll = clock::millis();
    fw.poll(last_poll, &mut hw);
    let mut buf = [0u8; 16];
    loop {
        watchdog::feed();
        let n = uart::read(&mut buf);
        let now = clock::millis();
        for &b in &buf[..n] {
            fw.on_byte(b, now, &mut hw);
        }
        if now != last_poll {
            last_poll = now;
            fw.poll(now, &mut hw);
        }
        idle(last_poll);
    }
}

/// Sleep (idle mode: timers and USART keep running) until an interrupt,
/// unless a byte is waiting or the millisecond changed. `sei; sleep` is
/// atomic on AVR (the instruction after SEI runs before any interrupt), so a
/// byte that arrives after the check still wakes the loop.
#[inline(always)]
fn idle(last_poll: u32) {
    avr_device::interrupt::disable();
    let busy = uart::rx_pending() || clock::millis() != last_poll;
    if busy {
        unsafe { avr_device::interrupt::enable() };
    } else {
        unsafe { core::arch::asm!("sei", "sleep") };
    }
}
