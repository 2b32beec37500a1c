//! CSV and `.npy` tables written row by row, in memory independent of the file's length, each
//! written atomically ([`super::super::atomic`]).
//!
//! [`CsvLine`] formats one row into a reused buffer with the shortest text that reads back to the
//! same `f64` ([`push_num`], Ryū), so a row costs no allocation.

use std::fs::File;
use std::io::Write;
use std::path::Path;

use super::is_npy;
use crate::files::atomic::{WriteError, write_atomic_file};

type Result<T> = std::io::Result<T>;

/// Whether the exact decimal expansion of `v` has at most 18 significant digits (0.5, 3.0,
/// 1 + 2^-17, ...): only then can two shortest texts be equally near `v`, a tie that Ryū breaks
/// to even and `{:?}` upwards. Full-mantissa values, the usual ones, answer in a few integer
/// operations.
fn has_short_expansion(v: f64) -> bool {
    let bits = v.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i32;
    let fraction = bits & ((1 << 52) - 1);
    let (mut m, mut e) = if biased == 0 { (fraction, -1074) } else { (fraction | (1 << 52), biased - 1075) };
    if m == 0 {
        return false;
    }
    let tz = m.trailing_zeros();
    m >>= tz;
    e += tz as i32;
    let digits = |x: u128| x.checked_ilog10().map_or(1, |d| d + 1);
    if e >= 0 {
        // an integer m 2^e: below 10^18 only if it has at most 60 bits
        64 - m.leading_zeros() + e as u32 <= 60 && digits(u128::from(m) << e) <= 18
    } else {
        // m 2^e = m 5^-e / 10^-e: m 5^-e has at least 0.7 (-e) digits
        -e <= 30 && digits(u128::from(m) * 5u128.pow((-e) as u32)) <= 18
    }
}

/// Appends the shortest text that reads back to `v` exactly, as Rust's `{:?}` writes it (the CSV
/// files' number format since the first release): Ryū's digits, with `{:?}`'s notation.
pub fn push_num(out: &mut Vec<u8>, v: f64) {
    let a = v.abs();
    // Ryū writes 1e-5 <= |v| < 1e-4 as 0.0000ddd where `{:?}` writes d.dde-5, and breaks the
    // ties of short expansions differently: those (and the non-finite values) take the standard
    // formatter, everything else Ryū's (3x faster); the test compares the two on every class
    if v.is_finite() && !(1e-5..1e-4).contains(&a) && !has_short_expansion(v) {
        out.extend_from_slice(ryu::Buffer::new().format_finite(v).as_bytes());
    } else {
        // writing into a Vec cannot fail
        let _ = write!(out, "{v:?}");
    }
}

/// A column's type in a binary (`.npy`) table; CSV writes every column as text.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// A 64-bit float (`<f8`); a blank field is NaN.
    F64,
    /// A 64-bit integer (`<i8`).
    I64,
    /// Text of at most this many bytes (`|S<n>`, zero-padded).
    Text(usize),
}

/// One row being formatted, then written whole: CSV text (fields separated by commas), or for
/// an `.npy` table the row's fixed-size record. The same calls write both.
#[derive(Debug, Clone, Default)]
pub struct CsvLine {
    buf: Vec<u8>,
    fields: usize,
    /// The record's columns for `.npy`; `None` for CSV.
    npy: Option<std::sync::Arc<[Kind]>>,
    scratch: Vec<u8>,
}

impl CsvLine {
    fn sep(&mut self) {
        if self.fields > 0 {
            self.buf.push(b',');
        }
        self.fields += 1;
    }

    /// The binary column of the next field.
    fn kind(&self) -> Option<Kind> {
        self.npy.as_ref().map(|k| k.get(self.fields).copied().unwrap_or(Kind::F64))
    }

    /// A binary field from its text.
    fn binary_text(&mut self, kind: Kind, text: &[u8]) {
        match kind {
            Kind::F64 => {
                let v =
                    std::str::from_utf8(text).ok().and_then(|t| t.parse::<f64>().ok()).unwrap_or(f64::NAN);
                self.buf.extend_from_slice(&v.to_le_bytes());
            }
            Kind::I64 => {
                let v = std::str::from_utf8(text).ok().and_then(|t| t.parse::<i64>().ok()).unwrap_or(0);
                self.buf.extend_from_slice(&v.to_le_bytes());
            }
            Kind::Text(width) => {
                let n = text.len().min(width);
                self.buf.extend_from_slice(&text[..n]);
                self.buf.resize(self.buf.len() + width - n, 0);
            }
        }
        self.fields += 1;
    }

    /// A number field.
    pub fn num(&mut self, v: f64) -> &mut Self {
        match self.kind() {
            None => {
                self.sep();
                push_num(&mut self.buf, v);
            }
            Some(Kind::F64) => {
                self.buf.extend_from_slice(&v.to_le_bytes());
                self.fields += 1;
            }
            Some(kind) => {
                let mut text = std::mem::take(&mut self.scratch);
                text.clear();
                push_num(&mut text, v);
                self.binary_text(kind, &text);
                self.scratch = text;
            }
        }
        self
    }

    /// A text field, quoted where CSV needs it (a comma, a quote or a line break in it).
    pub fn text(&mut self, s: &str) -> &mut Self {
        if let Some(kind) = self.kind() {
            self.binary_text(kind, s.as_bytes());
            return self;
        }
        self.sep();
        if s.contains([',', '"', '\n', '\r']) {
            self.buf.push(b'"');
            self.buf.extend_from_slice(s.replace('"', "\"\"").as_bytes());
            self.buf.push(b'"');
        } else {
            self.buf.extend_from_slice(s.as_bytes());
        }
        self
    }

    /// A field in its `Display` text, for values whose text has no comma, quote or line break
    /// (numbers, status words): no `String` is made.
    pub fn display(&mut self, v: impl std::fmt::Display) -> &mut Self {
        // writing into a Vec cannot fail
        self.with(|b| _ = write!(b, "{v}"))
    }

    /// A field written by `f` (e.g. a `Display` value without a `String`).
    pub fn with(&mut self, f: impl FnOnce(&mut Vec<u8>)) -> &mut Self {
        if let Some(kind) = self.kind() {
            let mut text = std::mem::take(&mut self.scratch);
            text.clear();
            f(&mut text);
            self.binary_text(kind, &text);
            self.scratch = text;
            return self;
        }
        self.sep();
        f(&mut self.buf);
        self
    }

    /// An empty field (NaN in a binary float column).
    pub fn blank(&mut self) -> &mut Self {
        match self.kind() {
            None => self.sep(),
            Some(kind) => self.binary_text(kind, b""),
        }
        self
    }

    /// Writes the row (with its line end in CSV), and empties the buffer.
    ///
    /// # Errors
    /// The writer's.
    pub fn end(&mut self, w: &mut dyn Write) -> Result<()> {
        if self.npy.is_none() {
            self.buf.push(b'\n');
        }
        w.write_all(&self.buf)?;
        self.buf.clear();
        self.fields = 0;
        Ok(())
    }
}

/// The `.npy` header (NumPy's format 1.0: a magic string, then a Python dict literal padded to
/// a multiple of 64 bytes) of a one-dimensional array of `rows` records with `columns`. Its
/// length does not depend on `rows`: it is written first with 0 and again at the end.
fn npy_header(columns: &[(String, Kind)], rows: u64) -> Vec<u8> {
    let descr: Vec<String> = columns
        .iter()
        .map(|(name, kind)| {
            let t = match kind {
                Kind::F64 => "<f8".to_string(),
                Kind::I64 => "<i8".to_string(),
                Kind::Text(n) => format!("|S{n}"),
            };
            format!("('{}', '{t}')", name.replace('\'', ""))
        })
        .collect();
    // the row count in a field of fixed width (spaces are allowed inside the tuple)
    let dict =
        format!("{{'descr': [{}], 'fortran_order': False, 'shape': ({rows:<20},), }}", descr.join(", "));
    // magic (6), version (2), the header's length (2 bytes in format 1.0; 4 in 2.0, for a dict
    // over 64 KiB: a robot of thousands of legs), the dict and its newline: 64-byte aligned
    let fits = |prefix: usize| (prefix + dict.len() + 1).div_ceil(64) * 64 - prefix <= usize::from(u16::MAX);
    let prefix = if fits(10) { 10 } else { 12 };
    let total = (prefix + dict.len() + 1).div_ceil(64) * 64;
    let header_len = total - prefix;
    let mut header = b"\x93NUMPY".to_vec();
    if prefix == 10 {
        header.extend_from_slice(&[1, 0]);
        header.extend_from_slice(&(header_len as u16).to_le_bytes());
    } else {
        header.extend_from_slice(&[2, 0]);
        header.extend_from_slice(&(header_len as u32).to_le_bytes());
    }
    header.extend_from_slice(dict.as_bytes());
    header.resize(total - 1, b' ');
    header.push(b'\n');
    header
}

/// A table being written: its columns first ([`TableOut::header`]), then its rows.
#[derive(Debug)]
pub struct TableOut<'a> {
    w: &'a mut std::io::BufWriter<File>,
    npy: bool,
    columns: Vec<(String, Kind)>,
}

impl TableOut<'_> {
    /// Writes the header (CSV) or the placeholder header (`.npy`) and gives the row formatter.
    ///
    /// # Errors
    /// The writer's.
    pub fn header(&mut self, columns: &[(String, Kind)]) -> Result<CsvLine> {
        self.columns = columns.to_vec();
        if self.npy {
            self.w.write_all(&npy_header(columns, 0))?;
            let kinds: Vec<Kind> = columns.iter().map(|c| c.1).collect();
            Ok(CsvLine { npy: Some(kinds.into()), ..CsvLine::default() })
        } else {
            let names: Vec<String> = columns.iter().map(|c| c.0.clone()).collect();
            write_header(self.w, &names)?;
            Ok(CsvLine::default())
        }
    }

    /// Where the rows go (a thread of their own may write them).
    pub fn writer(&mut self) -> &mut (dyn Write + Send) {
        self.w
    }
}

/// Writes a table to `path` atomically: CSV, or NumPy's `.npy` (a record array with the same
/// columns) for `*.npy`. `fill` writes the header and the rows and returns how many rows.
///
/// # Errors
/// `fill`'s, an I/O error of the header's rewrite, or a [`WriteError`].
pub fn write_table<E: From<WriteError> + From<std::io::Error>>(
    path: &Path,
    fill: impl FnOnce(&mut TableOut<'_>) -> core::result::Result<u64, E>,
) -> core::result::Result<(), E> {
    use std::io::{Seek, SeekFrom};
    let npy = is_npy(path);
    write_atomic_file(path, |w| {
        let mut out = TableOut { w, npy, columns: Vec::new() };
        let rows = fill(&mut out)?;
        if npy {
            let header = npy_header(&out.columns, rows);
            out.w.seek(SeekFrom::Start(0))?;
            out.w.write_all(&header)?;
        }
        Ok(())
    })
}

/// Float columns named `names`.
#[must_use]
pub fn floats(names: &[String]) -> Vec<(String, Kind)> {
    names.iter().map(|n| (n.clone(), Kind::F64)).collect()
}

/// The header row.
///
/// # Errors
/// The writer's.
pub fn write_header(w: &mut dyn Write, header: &[String]) -> Result<()> {
    let mut line = CsvLine::default();
    for h in header {
        line.text(h);
    }
    line.end(w)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_written_as_rusts_debug_writes_them() {
        // the CSV format is `{:?}`'s: every bit pattern class, the notation thresholds and the
        // specials (a seeded LCG over raw bits covers the exponents evenly)
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        let check = |v: f64| {
            let mut out = Vec::new();
            push_num(&mut out, v);
            assert_eq!(String::from_utf8(out).unwrap(), format!("{v:?}"), "{:#x}", v.to_bits());
        };
        for _ in 0..200_000 {
            x = x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            check(f64::from_bits(x));
        }
        for v in [
            0.0,
            -0.0,
            1.0,
            0.1,
            1e-4,
            9.99e-5,
            1e-5,
            9.99e-6,
            1.5e-5,
            1e15,
            1e16,
            9.999e15,
            5e-324,
            f64::MAX,
        ] {
            check(v);
            check(-v);
        }
        for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            check(v);
        }
        for e in -330..310 {
            check(10f64.powi(e));
            check(1.5 * 10f64.powi(e));
        }
        // dyadic values, where the ties are: 1 + k 2^-d, k 2^d, and realistic data (poses, times)
        for k in 0..20_000u64 {
            for d in [3, 10, 17, 20, 24, 30, 40, 45, 50, 52] {
                check(1.0 + (2 * k + 1) as f64 / 2f64.powi(d));
                check(0.5 + (2 * k + 1) as f64 / 2f64.powi(d + 1));
                check((2 * k + 1) as f64 * 2f64.powi(d));
            }
            check(k as f64 * 0.0000105);
            check((k as f64 * 0.618_033_988_749_895).sin() * 3.0);
        }
    }

    #[test]
    fn text_fields_are_quoted_as_csv_needs() {
        let mut l = CsvLine::default();
        l.text("ok").text("a,b").text("say \"x\"").num(0.5);
        let mut out = Vec::new();
        l.end(&mut out).unwrap();
        assert_eq!(String::from_utf8(out).unwrap(), "ok,\"a,b\",\"say \"\"x\"\"\",0.5\n");
    }

    #[test]
    fn npy_headers_are_aligned_whatever_the_row_count_and_width() {
        for columns in [1usize, 13, 5000] {
            let cols: Vec<(String, Kind)> = (0..columns)
                .map(|i| (format!("column{i}"), if i % 3 == 0 { Kind::Text(20) } else { Kind::F64 }))
                .collect();
            let (a, b) = (npy_header(&cols, 0), npy_header(&cols, u64::MAX));
            assert_eq!(a.len(), b.len(), "the length does not depend on the rows");
            assert_eq!(a.len() % 64, 0);
            assert!(a.starts_with(b"\x93NUMPY") && a.ends_with(b"\n"));
            let (version, len) = if a[6] == 1 {
                (1, usize::from(u16::from_le_bytes([a[8], a[9]])) + 10)
            } else {
                (2, u32::from_le_bytes([a[8], a[9], a[10], a[11]]) as usize + 12)
            };
            assert_eq!(len, a.len(), "version {version}");
            assert_eq!(version, if columns == 5000 { 2 } else { 1 });
        }
    }
}
