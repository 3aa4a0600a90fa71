//! Base64, standard alphabet, no padding.
//!
//! Encoding pads the input with zero bits to a multiple of 6; decoding drops
//! the bits left over at the end (REFERENCE.md, Radio).

use crate::{Error, Result};

/// The base64 character for a value in 0..64 (higher bits are ignored).
///
/// Computed rather than looked up: on the AVR a 64-byte table would sit in
/// SRAM.
pub const fn char_of(value: u8) -> u8 {
    match value & 63 {
        v @ 0..=25 => b'A' + v,
        v @ 26..=51 => b'a' + (v - 26),
        v @ 52..=61 => b'0' + (v - 52),
        62 => b'+',
        _ => b'/',
    }
}

/// The value 0..64 of a base64 character, or `None`.
pub const fn value_of(c: u8) -> Option<u8> {
    match c {
        b'A'..=b'Z' => Some(c - b'A'),
        b'a'..=b'z' => Some(c - b'a' + 26),
        b'0'..=b'9' => Some(c - b'0' + 52),
        b'+' => Some(62),
        b'/' => Some(63),
        _ => None,
    }
}

/// Characters needed to encode `n` bytes.
pub const fn encoded_len(n: usize) -> usize {
    (n * 8).div_ceil(6)
}

/// Bytes that `n` characters decode to (excess bits dropped).
pub const fn decoded_len(n: usize) -> usize {
    n * 6 / 8
}

/// Encode `input` into `out`; returns the number of characters written.
pub fn encode(input: &[u8], out: &mut [u8]) -> Result<usize> {
    let n = encoded_len(input.len());
    let out = out.get_mut(..n).ok_or(Error::BufferTooSmall)?;
    let mut acc: u16 = 0;
    let mut bits = 0u8;
    let mut o = 0;
    for &b in input {
        acc = (acc << 8) | u16::from(b);
        bits += 8;
        while bits >= 6 {
            bits -= 6;
            out[o] = char_of((acc >> bits) as u8);
            o += 1;
        }
        acc &= (1 << bits) - 1;
    }
    if bits > 0 {
        out[o] = char_of((acc << (6 - bits)) as u8);
        o += 1;
    }
    Ok(o)
}

/// Decode the base64 text `input` into `out`; returns the number of bytes
/// written. `InvalidBase64 { index }` counts from the start of `input`.
pub fn decode(input: &[u8], out: &mut [u8]) -> Result<usize> {
    let n = decoded_len(input.len());
    let out = out.get_mut(..n).ok_or(Error::BufferTooSmall)?;
    let mut acc: u16 = 0;
    let mut bits = 0u8;
    let mut o = 0;
    for (index, &c) in input.iter().enumerate() {
        let v = value_of(c).ok_or(Error::InvalidBase64 { index, byte: c })?;
        acc = (acc << 6) | u16::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out[o] = (acc >> bits) as u8;
            o += 1;
            acc &= (1 << bits) - 1;
        }
    }
    // The length after the alphabet: a stray character is what the caller
    // needs named, not the length it leads to. (4k + 1 characters fill only
    // the 3k bytes of `out` checked above.)
    if input.len() % 4 == 1 {
        return Err(Error::InvalidBase64Length);
    }
    Ok(o)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standard_vectors_without_padding() {
        let mut out = [0u8; 16];
        for (plain, enc) in [
            (&b""[..], &b""[..]),
            (b"f", b"Zg"),
            (b"fo", b"Zm8"),
            (b"foo", b"Zm9v"),
            (b"foob", b"Zm9vYg"),
            (b"\xff\xfe", b"//4"),
        ] {
            let n = encode(plain, &mut out).unwrap();
            assert_eq!(&out[..n], enc);
            let mut back = [0u8; 16];
            let m = decode(enc, &mut back).unwrap();
            assert_eq!(&back[..m], plain);
        }
    }

    #[test]
    fn alphabet_is_standard() {
        let alphabet = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        for (v, &c) in alphabet.iter().enumerate() {
            assert_eq!(char_of(v as u8), c);
            assert_eq!(value_of(c), Some(v as u8));
        }
        assert_eq!(value_of(b'='), None);
    }

    #[test]
    fn decoding_drops_excess_bits() {
        // "Zh" has non-zero excess bits; they are ignored.
        let mut out = [0u8; 4];
        assert_eq!(decode(b"Zh", &mut out), Ok(1));
        assert_eq!(out[0], b'f');
    }

    #[test]
    fn errors() {
        let mut out = [0u8; 4];
        assert_eq!(
            decode(b"Zm=v", &mut out),
            Err(Error::InvalidBase64 {
                index: 2,
                byte: b'='
            })
        );
        assert_eq!(decode(b"Zm9vY", &mut out), Err(Error::InvalidBase64Length));
        // A bad character is named even when the length is bad too.
        assert_eq!(
            decode(b"A4\rQD", &mut out),
            Err(Error::InvalidBase64 {
                index: 2,
                byte: b'\r'
            })
        );
        // Indices are not capped.
        let mut long = [b'A'; 400];
        long[300] = b'*';
        assert_eq!(
            decode(&long, &mut [0u8; 300]),
            Err(Error::InvalidBase64 {
                index: 300,
                byte: b'*'
            })
        );
        assert_eq!(encode(b"foo", &mut out[..3]), Err(Error::BufferTooSmall));
    }
}
