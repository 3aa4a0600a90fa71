use crate::base64;
use crate::{Error, Result};

/// The two checksum characters of `text` (target, source and base64 data):
/// the XOR of the base64 values of the characters at even indices, then at
/// odd indices, each encoded back as a base64 character.
///
/// Every character must be in the base64 alphabet (device ids are).
pub fn checksum(text: &[u8]) -> Result<[u8; 2]> {
    let mut sums = [0u8; 2];
    for (i, &c) in text.iter().enumerate() {
        let v = base64::value_of(c).ok_or(Error::InvalidBase64 { index: i, byte: c })?;
        sums[i % 2] ^= v;
    }
    Ok([base64::char_of(sums[0]), base64::char_of(sums[1])])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_example() {
        assert_eq!(checksum(b"dt6bas2"), Ok(*b"La"));
    }

    #[test]
    fn empty_is_aa() {
        assert_eq!(checksum(b""), Ok(*b"AA"));
    }

    #[test]
    fn rejects_non_base64() {
        assert_eq!(
            checksum(b"2c$"),
            Err(Error::InvalidBase64 {
                index: 2,
                byte: b'$'
            })
        );
    }
}
