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
use core::cell::UnsafeCell;
use core::sync::atomic::{AtomicU8, AtomicU16, Ordering};

/// Ring capacity; a power of two that divides 256, so free-running `u8`
/// indices wrap correctly.
const CAP: u8 = 64;
const MASK: u8 = CAP - 1;

/// Single-producer single-consumer byte ring: one side is an interrupt
/// handler, the other the main loop. `head` is written only by the producer,
/// `tail` only by the consumer; both are free-running `u8`s (the AVR loads and
/// stores a byte in one instruction, and `AtomicU8` keeps the compiler from
/// reordering the slot accesses around them).
struct Ring {
    buf: UnsafeCell<[u8; CAP as usize]>,
    head: AtomicU8,
    tail: AtomicU8,
}

// SAFETY: the producer writes only the free slot at `head` before publishing
// it with a store to `head`; the consumer reads only published slots between
// `tail` and `head` and releases them with a store to `tail`. There is one
// producer and one consumer per ring (see `RX` and `TX`), and one core.
unsafe impl Sync for Ring {}

impl Ring {
    const fn new() -> Self {
        Ring {
            buf: UnsafeCell::new([0; CAP as usize]),
            head: AtomicU8::new(0),
            tail: AtomicU8::new(0),
        }
    }
    #[inline(always)]
    fn len(&self) -> u8 {
        self.head
            .load(Ordering::Acquire)
            .wrapping_sub(self.tail.load(Ordering::Acquire))
    }
    /// Producer side.
    #[inline(always)]
    fn push(&self, b: u8) -> bool {
        let h = self.head.load(Ordering::Relaxed);
        if h.wrapping_sub(self.tail.load(Ordering::Acquire)) == CAP {
            return false;
        }
        // SAFETY: slot `h` is free and owned by the producer (see `Sync`).
        unsafe { (*self.buf.get())[(h & MASK) as usize] = b };
        self.head.store(h.wrapping_add(1), Ordering::Release);
        true
    }
    /// Consumer side.
    #[inline(always)]
    fn pop(&self) -> Option<u8> {
        let t = self.tail.load(Ordering::Relaxed);
        if self.head.load(Ordering::Acquire) == t {
            return None;
        }
        // SAFETY: slot `t` is published and owned by the consumer.
        let b = unsafe { (*self.buf.get())[(t & MASK) as usize] };
        self.tail.store(t.wrapping_add(1), Ordering::Release);
        Some(b)
    }
}

/// Producer: USART_RX handler; consumer: main loop (`read`, `discard_input`).
static RX: Ring = Ring::new();
/// Producer: main loop (`write`); consumer: USART_UDRE handler.
static TX: Ring = Ring::new();
/// Bytes lost because the RX ring was full (written by the RX handler only).
pub static LOST_RX_FULL: AtomicU16 = AtomicU16::new(0);
/// Bytes with a framing error or after a hardware overrun (RX handler only).
pub static LOST_RX_ERROR: AtomicU16 = AtomicU16::new(0);
/// Bytes dropped by `write` because the TX ring was full (main loop only).
pub static LOST_TX_FULL: AtomicU16 = AtomicU16::new(0);

fn bump(c: &AtomicU16) {
    c.store(c.load(Ordering::Relaxed).saturating_add(1), Ordering::Relaxed);
}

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

fn usart() -> &'static avr_device::atmega328p::usart0::RegisterBlock {
    // SAFETY: USART0 registers: UDR0 is read only by the RX handler and
    // written only by the UDRE handler; UCSR0B is modified by the UDRE
    // handler and, with interrupts off, by `write`.
    unsafe { &*USART0::ptr() }
}

/// Whether received bytes are waiting.
#[inline(always)]
pub fn rx_pending() -> bool {
    RX.len() != 0
}

/// Move up to `out.len()` received bytes into `out`; returns how many.
pub fn read(out: &mut [u8]) -> usize {
    let mut n = 0;
    while n < out.len() {
        match RX.pop() {
            Some(b) => {
                out[n] = b;
                n += 1;
            }
            None => break,
        }
    }
    n
}

/// Queue bytes; those that do not fit are dropped. Returns how many were queued.
pub fn write(bytes: &[u8]) -> usize {
    let mut n = 0;
    for &b in bytes {
        if !TX.push(b) {
            bump(&LOST_TX_FULL);
            break;
        }
        n += 1;
    }
    if n > 0 {
        let u = usart();
        avr_device::interrupt::free(|_| u.ucsr0b().modify(|r, w| unsafe { w.bits(r.bits() | UDRIE0) }));
    }
    n
}

/// Queue all bytes, waiting for room (boot-time use only).
pub fn write_blocking(mut bytes: &[u8]) {
    while !bytes.is_empty() {
        let n = write(bytes);
        bytes = &bytes[n..];
    }
}

/// Wait until every queued byte has been handed to the USART.
pub fn flush() {
    while TX.len() != 0 {}
}

/// Forget every received byte not read yet.
pub fn discard_input() {
    while RX.pop().is_some() {}
}

#[avr_device::interrupt(atmega328p)]
fn USART_RX() {
    let u = usart();
    let status = u.ucsr0a().read().bits();
    let byte = u.udr0().read().bits();
    if status & (FE0 | DOR0) != 0 {
        bump(&LOST_RX_ERROR);
        if status & FE0 != 0 {
            return; // framing error: the byte itself is garbage
        }
    }
    if !RX.push(byte) {
        bump(&LOST_RX_FULL);
    }
}

#[avr_device::interrupt(atmega328p)]
fn USART_UDRE() {
    let u = usart();
    match TX.pop() {
        Some(b) => {
            u.udr0().write(|w| unsafe { w.bits(b) });
        }
        None => {
            u.ucsr0b().modify(|r, w| unsafe { w.bits(r.bits() & !UDRIE0) });
        }
    }
}
