//! USART0 to the radio: 115200 baud 8N1, interrupt driven both ways.
//!
//! Baud: U2X0 = 1 (double speed), UBRR0 = 16, so the bit rate is
//! 16 MHz / (8 * (16 + 1)) = 117 647 baud, +2.1 % from 115 200 (the datasheet's
//! table lists the same 2.1 %; without U2X the best setting, UBRR0 = 8, is
//! -3.5 %). A receiver tolerates about +-4.5 % total for 8N1 frames.
//!
//! RX: the USART_RX interrupt moves each byte into a 64-byte ring; bytes
//! arriving while the ring is full are dropped and counted (the radio
//! protocol resends). TX: `write` queues into a 64-byte ring and enables the
//! data-register-empty interrupt, which sends the queue; bytes that do not fit
//! are dropped (the `Hardware::serial_write` contract) unless the caller
//! uses `write_blocking` (boot-time radio set-up only).

use avr_device::atmega328p::USART0;
use avr_device::interrupt::{self, CriticalSection, Mutex};
use core::cell::RefCell;

const CAP: usize = 64;

pub struct Ring {
    buf: [u8; CAP],
    head: u8, // next write
    len: u8,
}

impl Ring {
    const fn new() -> Self {
        Ring {
            buf: [0; CAP],
            head: 0,
            len: 0,
        }
    }
    fn push(&mut self, b: u8) -> bool {
        if self.len as usize == CAP {
            return false;
        }
        self.buf[self.head as usize] = b;
        self.head = ((self.head as usize + 1) % CAP) as u8;
        self.len += 1;
        true
    }
    fn pop(&mut self) -> Option<u8> {
        if self.len == 0 {
            return None;
        }
        let tail = (self.head as usize + CAP - self.len as usize) % CAP;
        self.len -= 1;
        Some(self.buf[tail])
    }
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

pub static RX: Mutex<RefCell<Ring>> = Mutex::new(RefCell::new(Ring::new()));
static TX: Mutex<RefCell<Ring>> = Mutex::new(RefCell::new(Ring::new()));
/// Bytes lost: RX ring full, RX hardware overrun/frame error, TX ring full.
pub static LOST: Mutex<core::cell::Cell<[u16; 3]>> = Mutex::new(core::cell::Cell::new([0; 3]));

const RXCIE0: u8 = 1 << 7;
const UDRIE0: u8 = 1 << 5;
const RXEN0: u8 = 1 << 4;
const TXEN0: u8 = 1 << 3;
const U2X0: u8 = 1 << 1;
const FE0: u8 = 1 << 4;
const DOR0: u8 = 1 << 3;

pub fn init(u: &USART0) {
    u.ucsr0a().write(|w| unsafe { w.bits(U2X0) });
    u.ubrr0().write(|w| unsafe { w.bits(16) });
    // UCSZ0 = 3: 8 data bits, no parity, 1 stop bit.
    u.ucsr0c().write(|w| unsafe { w.bits(0b0000_0110) });
    u.ucsr0b().write(|w| unsafe { w.bits(RXCIE0 | RXEN0 | TXEN0) });
}

fn usart() -> USART0 {
    // SAFETY: the USART registers are only touched here and in init, each
    // access inside a critical section or an interrupt handler.
    unsafe { avr_device::atmega328p::Peripherals::steal().USART0 }
}

fn lost(cs: CriticalSection, which: usize) {
    let c = LOST.borrow(cs);
    let mut v = c.get();
    v[which] = v[which].saturating_add(1);
    c.set(v);
}

/// Move up to `out.len()` received bytes into `out`; returns how many.
pub fn read(out: &mut [u8]) -> usize {
    interrupt::free(|cs| {
        let mut rx = RX.borrow(cs).borrow_mut();
        let mut n = 0;
        while n < out.len() {
            match rx.pop() {
                Some(b) => {
                    out[n] = b;
                    n += 1;
                }
                None => break,
            }
        }
        n
    })
}

/// Queue bytes; those that do not fit are dropped. Returns how many were queued.
pub fn write(bytes: &[u8]) -> usize {
    interrupt::free(|cs| {
        let mut tx = TX.borrow(cs).borrow_mut();
        let mut n = 0;
        for &b in bytes {
            if !tx.push(b) {
                lost(cs, 2);
                break;
            }
            n += 1;
        }
        if n > 0 {
            let u = usart();
            u.ucsr0b().modify(|r, w| unsafe { w.bits(r.bits() | UDRIE0) });
        }
        n
    })
}

/// Queue all bytes, waiting for room (boot-time use only).
pub fn write_blocking(mut bytes: &[u8]) {
    while !bytes.is_empty() {
        let room = interrupt::free(|cs| CAP - TX.borrow(cs).borrow().len as usize);
        if room == 0 {
            continue;
        }
        let n = write(&bytes[..room.min(bytes.len())]);
        bytes = &bytes[n..];
    }
}

/// Wait until every queued byte has been handed to the USART.
pub fn flush() {
    while !interrupt::free(|cs| TX.borrow(cs).borrow().is_empty()) {}
}

/// Forget every received byte not read yet.
pub fn discard_input() {
    interrupt::free(|cs| {
        let mut rx = RX.borrow(cs).borrow_mut();
        while rx.pop().is_some() {}
    });
}

#[avr_device::interrupt(atmega328p)]
fn USART_RX() {
    interrupt::free(|cs| {
        let u = usart();
        let status = u.ucsr0a().read().bits();
        let byte = u.udr0().read().bits();
        if status & (FE0 | DOR0) != 0 {
            lost(cs, 1);
            if status & FE0 != 0 {
                return; // framing error: the byte itself is garbage
            }
        }
        if !RX.borrow(cs).borrow_mut().push(byte) {
            lost(cs, 0);
        }
    });
}

#[avr_device::interrupt(atmega328p)]
fn USART_UDRE() {
    interrupt::free(|cs| {
        let u = usart();
        match TX.borrow(cs).borrow_mut().pop() {
            Some(b) => u.udr0().write(|w| unsafe { w.bits(b) }),
            None => u.ucsr0b().modify(|r, w| unsafe { w.bits(r.bits() & !UDRIE0) }),
        }
    });
}
