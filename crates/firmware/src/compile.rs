//! High-level instructions (spec 4.1) to low-level commands (spec 4.2).
//! The tables in the crate README mirror this file.

use protocol::Instruction;

use crate::command::{Command, op};

/// Grabber timings, ms. Chosen for the 2016 LEGO grabbers: a full stroke of
/// the grabber motor takes roughly 300 ms; "partly" is half of that.
pub mod timing {
    /// Force-close before a kick or an open, so the stroke starts from a
    /// known position.
    pub const FORCE_CLOSE_MS: u16 = 300;
    /// Open partly: the kicker's arm must clear the grabbers.
    pub const OPEN_PARTLY_MS: u16 = 150;
    /// Open fully (from partly open, with margin).
    pub const OPEN_FULLY_MS: u16 = 350;
    /// Close: slow close, back off, fast close, slow close to hold.
    pub const CLOSE_SLOW_MS: u16 = 300;
    pub const CLOSE_BACKOFF_MS: u16 = 100;
    pub const CLOSE_FAST_MS: u16 = 200;
    pub const CLOSE_HOLD_MS: u16 = 200;
}

/// Most low-level commands one instruction compiles to.
pub const MAX_EXPANSION: usize = 5;

/// The low-level commands for one instruction (`seq` compiles to none).
pub fn compile(i: Instruction) -> ([Command; MAX_EXPANSION], usize) {
    use timing::*;
    let u = Command::uninterruptible;
    let nop = Command::new(op::NOP, 0);
    let mut out = [nop; MAX_EXPANSION];
    let list: &[Command] = match i {
        Instruction::Wait(t) => &[Command::new(op::WAIT, t)],
        Instruction::Brake(t) => &[Command::new(op::BRAKE, t)],
        Instruction::Move(d) => &[Command::new(op::MOVE, d as u16)],
        Instruction::Spin(a) => &[Command::new(op::SPIN, a as u16)],
        Instruction::Speed(s) => &[Command::new(op::SPEED, s as u16)],
        Instruction::Kick(t) => &[
            u(op::CLOSE_FAST, FORCE_CLOSE_MS),
            u(op::OPEN_GRABBERS, OPEN_PARTLY_MS),
            u(op::KICK, t),
            u(op::OPEN_GRABBERS, OPEN_FULLY_MS),
            nop,
        ],
        Instruction::OpenGrabbers => &[
            u(op::CLOSE_FAST, FORCE_CLOSE_MS),
            u(op::OPEN_GRABBERS, OPEN_PARTLY_MS),
            u(op::OPEN_GRABBERS, OPEN_FULLY_MS),
            nop,
        ],
        Instruction::CloseGrabbers => &[
            u(op::CLOSE_SLOW, CLOSE_SLOW_MS),
            u(op::OPEN_GRABBERS, CLOSE_BACKOFF_MS),
            u(op::CLOSE_FAST, CLOSE_FAST_MS),
            u(op::CLOSE_SLOW, CLOSE_HOLD_MS),
            nop,
        ],
        Instruction::Seq(_) => &[],
    };
    out[..list.len()].copy_from_slice(list);
    (out, list.len())
}

/// How many low-level commands `i` compiles to.
pub fn expansion_len(i: Instruction) -> usize {
    compile(i).1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kick_is_uninterruptible_then_nop() {
        let (c, n) = compile(Instruction::Kick(200));
        assert_eq!(n, 5);
        assert!(c[..4].iter().all(|c| !c.interruptible()));
        assert_eq!((c[2].op(), c[2].arg()), (op::KICK, 200));
        assert_eq!(c[4], Command::new(op::NOP, 0));
        assert!(c[4].interruptible());
    }

    #[test]
    fn motion_is_interruptible() {
        for i in [
            Instruction::Move(-5),
            Instruction::Spin(3),
            Instruction::Wait(1),
            Instruction::Brake(1),
            Instruction::Speed(9),
        ] {
            let (c, n) = compile(i);
            assert_eq!(n, 1);
            assert!(c[0].interruptible());
        }
        assert_eq!(compile(Instruction::Move(-5)).0[0].arg_value(), -5);
        assert_eq!(expansion_len(Instruction::Seq(1)), 0);
    }
}
