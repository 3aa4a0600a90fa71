//! Build-time settings, read from environment variables when the ELF is built
//! (`option_env!`), checked at compile time.
//!
//! | variable                 | default                       | meaning |
//! |--------------------------|-------------------------------|---------|
//! | `TOUCHLINE_ROBOT_ID`     | `2`                           | radio device id, `1` or `2` |
//! | `TOUCHLINE_RADIO_CHANNEL`| `60` for robot 1, `67` for 2  | `ATCN` argument (2016: group 11 = 60, group 12 = 67) |
//! | `TOUCHLINE_RADIO_KEY`    | 32 zeros                      | `ATEK` encryption key, 32 hex digits |
//! | `TOUCHLINE_RADIO_GUARD`  | `~~~`                         | string that puts the radio in command mode |

/// This robot's radio device id.
pub const ROBOT_ID: u8 = match option_env!("TOUCHLINE_ROBOT_ID") {
    None => b'2',
    Some(s) => {
        let b = s.as_bytes();
        assert!(
            b.len() == 1 && (b[0] == b'1' || b[0] == b'2'),
            "TOUCHLINE_ROBOT_ID must be 1 or 2"
        );
        b[0]
    }
};

/// `ATCN` argument (decimal digits).
pub const RADIO_CHANNEL: &str = match option_env!("TOUCHLINE_RADIO_CHANNEL") {
    Some(s) => {
        assert!(
            all_digits(s) && !s.is_empty() && s.len() <= 3,
            "TOUCHLINE_RADIO_CHANNEL: decimal"
        );
        s
    }
    None => {
        if ROBOT_ID == b'1' {
            "60"
        } else {
            "67"
        }
    }
};

/// `ATEK` argument: 32 hex digits.
pub const RADIO_KEY: &str = match option_env!("TOUCHLINE_RADIO_KEY") {
    Some(s) => {
        assert!(s.len() == 32 && all_hex(s), "TOUCHLINE_RADIO_KEY: 32 hex digits");
        s
    }
    None => "00000000000000000000000000000000",
};

/// Command-mode guard string (sent without a line end).
pub const RADIO_GUARD: &str = match option_env!("TOUCHLINE_RADIO_GUARD") {
    Some(s) => {
        assert!(
            !s.is_empty() && s.len() <= 8,
            "TOUCHLINE_RADIO_GUARD: 1 to 8 characters"
        );
        s
    }
    None => "~~~",
};

const fn all_digits(s: &str) -> bool {
    let b = s.as_bytes();
    let mut i = 0;
    while i < b.len() {
        if !b[i].is_ascii_digit() {
            return false;
        }
        i += 1;
    }
    true
}

const fn all_hex(s: &str) -> bool {
    let b = s.as_bytes();
    let mut i = 0;
    while i < b.len() {
        if !b[i].is_ascii_hexdigit() {
            return false;
        }
        i += 1;
    }
    true
}
