//! Numbers in messages.

#[allow(unused_imports)]
use crate::prelude::*;

type Real = f64;

/// A number as a person reads it in a message: ten significant digits, trailing zeros left out
/// (`t = 2.776 s`, not `2.7760000000000002`; `Ts = 0.002 s`, not `0.00199999999995`), in exponent
/// form below 1e-4 and from 1e9 on (`3.2e-9 m`, not `0.000000 m`). Not for numbers that must
/// read back exactly: the files keep every digit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Readable(pub Real);

impl core::fmt::Display for Readable {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        use core::fmt::Write as _;
        let x = self.0;
        if x == 0.0 || !x.is_finite() {
            return write!(f, "{}", if x == 0.0 { 0.0 } else { x });
        }
        let a = x.abs();
        let mut buf = Buf { bytes: [0; 64], len: 0 };
        let exponent = !(1e-4..1e9).contains(&a);
        if exponent {
            let _ = write!(buf, "{x:.9e}");
        } else {
            let whole = a.log10().floor() as i32 + 1;
            let decimals = (10 - whole).clamp(0, 17) as usize;
            let _ = write!(buf, "{x:.decimals$}");
        }
        let text = core::str::from_utf8(&buf.bytes[..buf.len]).unwrap_or("?");
        // trailing zeros of the mantissa (and a point left alone) go
        let (mantissa, tail) = match text.find('e') {
            Some(i) => text.split_at(i),
            None => (text, ""),
        };
        let mantissa = if mantissa.contains('.') {
            mantissa.trim_end_matches('0').trim_end_matches('.')
        } else {
            mantissa
        };
        write!(f, "{mantissa}{tail}")
    }
}

/// A small buffer for [`Readable`] (no allocation: the library builds without `std`).
struct Buf {
    bytes: [u8; 64],
    len: usize,
}

impl core::fmt::Write for Buf {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        let end = self.len + s.len();
        if end > self.bytes.len() {
            return Err(core::fmt::Error);
        }
        self.bytes[self.len..end].copy_from_slice(s.as_bytes());
        self.len = end;
        Ok(())
    }
}

#[cfg(test)]
mod readable_tests {
    use super::Readable;

    /// Issue 33's numbers, and the forms around them.
    #[test]
    fn numbers_read_as_a_person_reads_them() {
        for (x, shown) in [
            (2.7760000000000002, "2.776"),
            (0.00199999999995, "0.002"),
            (3.2e-9, "3.2e-9"),
            (0.27047, "0.27047"),
            (-0.5, "-0.5"),
            (12345.678, "12345.678"),
            (1e12, "1e12"),
            (0.0, "0"),
            (1.0, "1"),
            (100.0, "100"),
        ] {
            let mut s = String::new();
            core::fmt::write(&mut s, format_args!("{}", Readable(x))).unwrap();
            assert_eq!(s, shown, "{x:?}");
        }
    }
}
