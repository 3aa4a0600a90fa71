//! Low-level commands (spec table 4.2) and their fixed-capacity queue.

/// Low-level opcodes, without the non-interruptible bit.
pub mod op {
    pub const WAIT: u8 = 0x00;
    pub const BRAKE: u8 = 0x01;
    pub const OPEN_GRABBERS: u8 = 0x02;
    pub const CLOSE_SLOW: u8 = 0x03;
    pub const CLOSE_FAST: u8 = 0x04;
    pub const KICK: u8 = 0x05;
    pub const MOVE: u8 = 0x08;
    pub const SPIN: u8 = 0x09;
    pub const SPEED: u8 = 0x0b;
    pub const NOP: u8 = 0x7f;
    /// Set on an opcode: the command is not interruptible.
    pub const NOT_INTERRUPTIBLE: u8 = 0x80;

    /// Name used by traces (`touchline firmware trace`).
    pub const fn name(op: u8) -> &'static str {
        match op & 0x7f {
            WAIT => "wait",
            BRAKE => "brake",
            OPEN_GRABBERS => "open_grabbers",
            CLOSE_SLOW => "close_slow",
            CLOSE_FAST => "close_fast",
            KICK => "kick",
            MOVE => "move",
            SPIN => "spin",
            SPEED => "speed",
            NOP => "nop",
            _ => "unknown",
        }
    }
}

/// One low-level command: opcode (bit 7 = not interruptible) and argument.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Command {
    op: u8,
    arg: u16,
}

impl Command {
    /// An interruptible command.
    pub const fn new(op: u8, arg: u16) -> Self {
        Command { op: op & 0x7f, arg }
    }

    /// A non-interruptible command.
    pub const fn uninterruptible(op: u8, arg: u16) -> Self {
        Command {
            op: op | op::NOT_INTERRUPTIBLE,
            arg,
        }
    }

    /// The raw opcode byte, interruptible bit included.
    pub const fn raw_op(&self) -> u8 {
        self.op
    }

    /// The opcode without the interruptible bit.
    pub const fn op(&self) -> u8 {
        self.op & 0x7f
    }

    /// Whether a new program may replace this command.
    pub const fn interruptible(&self) -> bool {
        self.op & op::NOT_INTERRUPTIBLE == 0
    }

    /// The argument as stored (u16).
    pub const fn arg(&self) -> u16 {
        self.arg
    }

    /// The argument in its own units: signed for move and spin, 0 for nop.
    pub const fn arg_value(&self) -> i32 {
        match self.op() {
            op::MOVE | op::SPIN => self.arg as i16 as i32,
            op::NOP => 0,
            _ => self.arg as i32,
        }
    }
}

/// A fixed-capacity ring of commands; the front is the one running.
#[derive(Clone, Debug)]
pub struct Queue<const N: usize> {
    items: [Command; N],
    head: u8,
    len: u8,
}

impl<const N: usize> Queue<N> {
    const CHECK: () = assert!(N > 0 && N <= 255, "queue capacity must be 1..=255");

    /// An empty queue.
    pub const fn new() -> Self {
        #[allow(clippy::let_unit_value)]
        let () = Self::CHECK;
        Queue {
            items: [Command::new(op::NOP, 0); N],
            head: 0,
            len: 0,
        }
    }

    /// Capacity in commands.
    pub const fn capacity(&self) -> usize {
        N
    }

    /// Commands queued.
    pub const fn len(&self) -> usize {
        self.len as usize
    }

    /// True when empty.
    pub const fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Room left.
    pub const fn free(&self) -> usize {
        N - self.len as usize
    }

    fn slot(&self, i: usize) -> usize {
        (usize::from(self.head) + i) % N
    }

    /// The `i`-th command from the front.
    pub fn get(&self, i: usize) -> Option<Command> {
        (i < self.len()).then(|| self.items[self.slot(i)])
    }

    /// The front command.
    pub fn front(&self) -> Option<Command> {
        self.get(0)
    }

    /// Append; hands the command back when full.
    pub fn try_push(&mut self, c: Command) -> Result<(), Command> {
        if self.len() >= N {
            return Err(c);
        }
        let s = self.slot(self.len());
        self.items[s] = c;
        self.len += 1;
        Ok(())
    }

    /// Remove the front command.
    pub fn pop_front(&mut self) -> Option<Command> {
        let c = self.front()?;
        self.head = (self.slot(1)) as u8;
        self.len -= 1;
        Some(c)
    }

    /// Keep only the first `n` commands.
    pub fn truncate(&mut self, n: usize) {
        if n < self.len() {
            self.len = n as u8;
        }
    }

    /// Index of the first interruptible command, or `len()` if none.
    pub fn first_interruptible(&self) -> usize {
        (0..self.len())
            .find(|&i| self.get(i).is_some_and(|c| c.interruptible()))
            .unwrap_or(self.len())
    }

    /// Iterate front to back.
    pub fn iter(&self) -> impl Iterator<Item = Command> + '_ {
        (0..self.len()).filter_map(|i| self.get(i))
    }
}

impl<const N: usize> Default for Queue<N> {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn push_pop_wraps_and_hands_back() {
        let mut q = Queue::<3>::new();
        for i in 0..3 {
            q.try_push(Command::new(op::WAIT, i)).unwrap();
        }
        assert_eq!(
            q.try_push(Command::new(op::WAIT, 9)),
            Err(Command::new(op::WAIT, 9))
        );
        assert_eq!(q.pop_front().map(|c| c.arg()), Some(0));
        q.try_push(Command::new(op::WAIT, 3)).unwrap();
        let args: [u16; 3] = core::array::from_fn(|i| q.get(i).unwrap().arg());
        assert_eq!(args, [1, 2, 3]);
        q.truncate(1);
        assert_eq!(q.len(), 1);
        assert_eq!(q.get(1), None);
    }

    #[test]
    fn first_interruptible_skips_uninterruptible() {
        let mut q = Queue::<4>::new();
        q.try_push(Command::uninterruptible(op::KICK, 1)).unwrap();
        q.try_push(Command::uninterruptible(op::OPEN_GRABBERS, 1))
            .unwrap();
        assert_eq!(q.first_interruptible(), 2);
        q.try_push(Command::new(op::NOP, 0)).unwrap();
        assert_eq!(q.first_interruptible(), 2);
    }

    #[test]
    fn signed_args() {
        assert_eq!(Command::new(op::MOVE, (-300i16) as u16).arg_value(), -300);
        assert_eq!(Command::new(op::WAIT, 60000).arg_value(), 60000);
        assert!(!Command::uninterruptible(op::KICK, 0).interruptible());
        assert_eq!(Command::uninterruptible(op::KICK, 0).raw_op(), 0x85);
    }
}
