//! CSV read and written row by row, in memory independent of the file's length.
//!
//! [`CsvRows`] reads one line at a time into a reused buffer, splits it at its commas and parses
//! the numbers from its text (the `csv` crate reads what is not a plain line); [`CsvLine`] formats one row into a reused buffer with the shortest text that
//! reads back to the same `f64` ([`push_num`], Ryū), so a row costs no allocation. Errors name
//! the file, the line and the column, word for word as [`super::Table`]'s.

use std::collections::HashMap;
use std::fs::File;
use std::io::Write;
use std::path::Path;

use anyhow::{Context, Result, anyhow, bail};

/// A CSV file with a header row, read record by record.
///
/// Lines without quotes and carriage returns inside them (what parakin and every logger
/// write) are split at their commas here, at several times the CSV reader's speed; from the
/// first line that is not such a line (a quoted field, a lone carriage return, text that is not
/// UTF-8), the `csv` crate reads the rest, from that line on (the lines before it were plain:
/// the CSV reader would have ended its last record at that line's start), so every file reads as
/// the CSV reader reads it.
pub struct CsvRows {
    /// The file name, for messages.
    pub file: String,
    path: std::path::PathBuf,
    columns: HashMap<String, usize>,
    /// Fields in the header: every row must have as many.
    width: usize,
    source: Source,
    /// Data rows read so far.
    rows: u64,
}

/// Where [`CsvRows`] takes its rows from.
enum Source {
    /// The fast path's lines.
    Lines(Lines),
    /// The CSV reader (quoted fields and the like), and the current row's line.
    Csv { reader: Box<CsvReader>, record: csv::ByteRecord, line: u64 },
}

/// The fast path of [`CsvRows`]: a line at a time, its fields found by their commas.
struct Lines {
    reader: std::io::BufReader<File>,
    /// The current line, without its line end.
    text: String,
    /// Where each field of `text` ends (the next field starts one byte later).
    ends: Vec<usize>,
    /// The current line's number in the file (blank lines counted).
    line: u64,
    /// The header line as it is in the file, with its line end.
    header: Vec<u8>,
    /// Bytes of the file read so far, and where the current line starts.
    read: u64,
    start: u64,
}

/// What [`Lines::next`] found.
enum Next {
    Row,
    End,
    /// A line only the CSV reader reads right.
    Odd,
}

impl Lines {
    /// The fast path over `path` from its second line, where its first line is one plain line
    /// of `width` fields (the header the CSV reader read); `None` otherwise.
    fn after_plain_header(path: &Path, file: &str, width: usize) -> Result<Option<Self>> {
        let mut reader = std::io::BufReader::with_capacity(
            1 << 16,
            File::open(path).with_context(|| format!("cannot read {file}"))?,
        );
        let mut header = Vec::with_capacity(256);
        read_line(&mut reader, &mut header).with_context(|| format!("cannot read {file}"))?;
        let plain = !odd_line(&header)
            && header.ends_with(b"\n")
            && csv::ReaderBuilder::new()
                .has_headers(false)
                .from_reader(header.as_slice())
                .byte_records()
                .next()
                .and_then(|r| r.ok())
                .is_some_and(|r| r.len() == width);
        let read = header.len() as u64;
        Ok(plain.then(|| Self {
            reader,
            text: String::with_capacity(256),
            ends: Vec::new(),
            line: 1,
            header,
            read,
            start: read,
        }))
    }

    fn next(&mut self) -> std::io::Result<Next> {
        loop {
            let mut bytes = std::mem::take(&mut self.text).into_bytes();
            bytes.clear();
            let n = read_line(&mut self.reader, &mut bytes)?;
            if n == 0 {
                return Ok(Next::End);
            }
            self.line += 1;
            self.start = self.read;
            self.read += n as u64;
            // (a line longer than the bound: carriage returns alone as line ends, most likely)
            if odd_line(&bytes) || cut_short(&bytes) {
                return Ok(Next::Odd);
            }
            let body = bytes.strip_suffix(b"\n").unwrap_or(&bytes);
            let body = body.strip_suffix(b"\r").unwrap_or(body).len();
            bytes.truncate(body);
            self.text = match String::from_utf8(bytes) {
                Ok(text) => text,
                Err(_) => return Ok(Next::Odd),
            };
            // a blank line is no record, as in the CSV reader
            if self.text.is_empty() {
                continue;
            }
            self.ends.clear();
            self.ends.extend(memchr::memchr_iter(b',', self.text.as_bytes()));
            self.ends.push(self.text.len());
            return Ok(Next::Row);
        }
    }

    /// Field `index` of the current line (empty past its end).
    fn field(&self, index: usize) -> &str {
        let start = match index {
            0 => 0,
            i => self.ends.get(i - 1).map_or(self.text.len(), |e| e + 1),
        };
        let end = self.ends.get(index).copied().unwrap_or(start);
        self.text.get(start..end).unwrap_or_default()
    }
}

/// The longest line the fast path gathers \[bytes\]: a longer one (a file whose lines end in
/// carriage returns alone has no `\n` at all) goes to the CSV reader, which streams it.
const LINE_BOUND: usize = 1 << 20;

/// The next line with its `\n`, appended to `bytes`, but at most [`LINE_BOUND`] bytes of it.
fn read_line(reader: &mut impl std::io::BufRead, bytes: &mut Vec<u8>) -> std::io::Result<usize> {
    use std::io::{BufRead, Read};
    reader.by_ref().take(LINE_BOUND as u64).read_until(b'\n', bytes)
}

/// Whether [`read_line`] stopped at its bound, not at a line end: what it read is no whole line.
fn cut_short(bytes: &[u8]) -> bool {
    bytes.len() == LINE_BOUND && !bytes.ends_with(b"\n")
}

/// What the CSV reader reads: a file, or a file's header line followed by the file from one of
/// its later lines on.
type CsvInput = std::io::Chain<std::io::Cursor<Vec<u8>>, File>;

/// The CSV reader of a file, its line ends counted.
type CsvReader = csv::Reader<LineCounter<CsvInput>>;

fn open(path: &Path, file: &str) -> Result<CsvReader> {
    use std::io::Read;
    let f = File::open(path).with_context(|| format!("cannot read {file}"))?;
    Ok(csv_reader(std::io::Cursor::new(Vec::new()).chain(f), 0))
}

/// The CSV reader of `input`, whose line ends are preceded in the file by `skipped` others.
fn csv_reader(input: CsvInput, skipped: u64) -> CsvReader {
    let mut counter = LineCounter::new(input);
    counter.passed = skipped;
    // no `Trim::All`: the csv crate trims by building a new record per row (an allocation and a
    // copy); the header names and the numbers are trimmed here instead
    csv::ReaderBuilder::new().flexible(false).from_reader(counter)
}

/// A reader that notes where the line ends (`\n`, `\r\n`, a lone `\r`) of what it reads lie, so
/// that a row that the CSV reader gives is named by its line in the file: the csv crate counts
/// neither blank lines nor the `\n` of a CRLF, nor lone carriage returns. Holds the line ends
/// between the last row asked about and what was read ahead (a few KiB of the file).
struct LineCounter<R> {
    inner: R,
    /// Bytes read so far.
    read: u64,
    /// A carriage return at the end of what was read, whose line end a `\n` may continue.
    pending_cr: Option<u64>,
    /// The line ends not yet passed by a row: (first byte, one past the last), in order.
    ends: std::collections::VecDeque<(u64, u64)>,
    /// The line ends passed.
    passed: u64,
}

impl<R> LineCounter<R> {
    fn new(inner: R) -> Self {
        Self { inner, read: 0, pending_cr: None, ends: std::collections::VecDeque::new(), passed: 0 }
    }

    /// The line of the row that the CSV reader started reading at byte `p` (its `Position`: the
    /// blank lines before the row and the `\n` of the previous row's CRLF lie from there on);
    /// rows are asked about in order.
    fn line_at(&mut self, p: u64) -> u64 {
        let mut first = p;
        while let Some(&(start, end)) = self.ends.front() {
            if end <= first {
                // a line end before the row
            } else if start <= first {
                // a blank line or the rest of a CRLF at the row's start: the row begins after it
                first = end;
            } else {
                break;
            }
            self.ends.pop_front();
            self.passed += 1;
        }
        self.passed + 1
    }
}

impl<R: std::io::Read> std::io::Read for LineCounter<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        let base = self.read;
        if n == 0 {
            if let Some(p) = self.pending_cr.take() {
                self.ends.push_back((p, p + 1));
            }
            return Ok(0);
        }
        for i in memchr::memchr2_iter(b'\n', b'\r', &buf[..n]) {
            let at = base + i as u64;
            if let Some(p) = self.pending_cr.take() {
                if buf[i] == b'\n' && p + 1 == at {
                    self.ends.push_back((p, at + 1));
                    continue;
                }
                self.ends.push_back((p, p + 1));
            }
            if buf[i] == b'\n' {
                self.ends.push_back((at, at + 1));
            } else {
                self.pending_cr = Some(at);
            }
        }
        // a carriage return followed by other bytes ends its line alone
        if let Some(p) = self.pending_cr
            && p + 1 < base + n as u64
        {
            self.ends.push_back((p, p + 1));
            self.pending_cr = None;
        }
        self.read += n as u64;
        Ok(n)
    }
}

impl CsvRows {
    /// Opens `path` and reads its header.
    pub fn open(path: &Path) -> Result<Self> {
        Self::open_with(path, true)
    }

    /// [`CsvRows::open`], with the fast path or (`fast` false) the CSV reader alone.
    fn open_with(path: &Path, fast: bool) -> Result<Self> {
        let file = path.display().to_string();
        if is_npy(path) {
            bail!("{file}: a NumPy table: parakin reads CSV (write the input with a .csv name)");
        }
        let mut reader = open(path, &file)?;
        let headers = reader.headers().map_err(|e| anyhow!("{file}: {}", csv_error(&e, 1)))?.clone();
        if headers.iter().all(|h| h.trim().is_empty()) {
            bail!("{file}: empty: no header row (a CSV file starts with its column names)");
        }
        let mut columns = HashMap::new();
        for (i, h) in headers.iter().map(str::trim).enumerate() {
            if columns.insert(h.to_string(), i).is_some() {
                bail!("{file} line 1: column '{h}' appears twice");
            }
        }
        // the fast path where the file is a regular one (a pipe cannot be opened twice: the CSV
        // reader alone reads it) and its header one plain line (what the CSV reader read of it)
        let regular = std::fs::metadata(path).is_ok_and(|m| m.is_file());
        let lines =
            if fast && regular { Lines::after_plain_header(path, &file, headers.len())? } else { None };
        let source = match lines {
            Some(lines) => Source::Lines(lines),
            None => Source::Csv { reader: Box::new(reader), record: csv::ByteRecord::new(), line: 0 },
        };
        Ok(Self { file, path: path.to_path_buf(), columns, width: headers.len(), source, rows: 0 })
    }

    /// Reads the next data row; `false` at the end of the file. A file without data rows is an
    /// error at its end.
    pub fn next_row(&mut self) -> Result<bool> {
        let more = match &mut self.source {
            Source::Lines(lines) => {
                match lines.next().with_context(|| format!("cannot read {}", self.file))? {
                    Next::Row if lines.ends.len() != self.width => bail!(
                        "{}: line {}: {} fields where the header has {}",
                        self.file,
                        lines.line,
                        lines.ends.len(),
                        self.width
                    ),
                    Next::Row => true,
                    Next::End => false,
                    Next::Odd => return self.read_on_by_csv(),
                }
            }
            Source::Csv { reader, record, line } => {
                next_csv_row(reader, record, line).map_err(|e| anyhow!("{}: {e}", self.file))?
            }
        };
        if more {
            self.rows += 1;
        } else if self.rows == 0 {
            bail!("{}: no data rows after the header", self.file);
        }
        Ok(more)
    }

    /// From here on the CSV reader reads the file, from the start of the line the fast path
    /// could not take: it reads the header line first (so that it holds every row to the
    /// header's width), then the file from that line on. (The lines before were plain, whole and
    /// of the header's width: the CSV reader, had it read them, would be at that line's start,
    /// their line ends counted as [`LineCounter`] counts them.)
    fn read_on_by_csv(&mut self) -> Result<bool> {
        use std::io::{Read, Seek};
        let Source::Lines(lines) = &mut self.source else { return self.next_row() };
        let (header, start, line) = (std::mem::take(&mut lines.header), lines.start, lines.line);
        let mut f = File::open(&self.path).with_context(|| format!("cannot read {}", self.file))?;
        f.seek(std::io::SeekFrom::Start(start)).with_context(|| format!("cannot read {}", self.file))?;
        // the file's line ends before the odd line: the header's, then `line - 2` more; the
        // header line read here brings the first
        let mut reader = csv_reader(std::io::Cursor::new(header).chain(f), line - 2);
        reader.headers().map_err(|e| anyhow!("{}: {}", self.file, csv_error(&e, 1)))?;
        self.source = Source::Csv { reader: Box::new(reader), record: csv::ByteRecord::new(), line };
        self.next_row()
    }

    /// Data rows read so far.
    #[must_use]
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// The line number of the current row in the file.
    #[must_use]
    pub fn line(&self) -> u64 {
        match &self.source {
            Source::Lines(lines) => lines.line,
            Source::Csv { line, .. } => *line,
        }
    }

    /// Whether the header has `name`.
    #[must_use]
    pub fn has(&self, name: &str) -> bool {
        self.columns.contains_key(name)
    }

    /// Requires the columns `names`, or says which is missing.
    pub fn require(&self, names: &[String], why: &str) -> Result<()> {
        for n in names {
            if !self.has(n) {
                bail!("{}: missing column '{n}'{why}", self.file);
            }
        }
        Ok(())
    }

    /// Whether all or none of `names` are present; an error if only some are.
    pub fn group(&self, names: &[String]) -> Result<bool> {
        let present = names.iter().filter(|n| self.has(n)).count();
        if present != 0 && present != names.len() {
            let missing = names.iter().find(|n| !self.has(n)).map_or("", |s| s.as_str());
            bail!("{}: has some of the columns {} but not '{missing}'", self.file, names.join(","));
        }
        Ok(present == names.len())
    }

    /// The columns `names` (which must be present), for [`CsvRows::number`].
    pub fn columns(&self, names: &[String]) -> Result<Vec<Column>> {
        names
            .iter()
            .map(|n| {
                let index =
                    *self.columns.get(n).ok_or_else(|| anyhow!("{}: missing column '{n}'", self.file))?;
                Ok(Column { index, name: n.clone() })
            })
            .collect()
    }

    /// The number in column `c` of the current row; NaN and infinities are returned as read, so
    /// the caller decides (finite-only columns use [`CsvRows::finite`]).
    pub fn number(&self, c: &Column) -> Result<f64> {
        let bytes = match &self.source {
            Source::Lines(lines) => {
                let text = lines.field(c.index).trim_ascii();
                if let Ok(v) = text.parse::<f64>() {
                    return Ok(v);
                }
                text.as_bytes()
            }
            Source::Csv { record, .. } => record.get(c.index).unwrap_or_default().trim_ascii(),
        };
        std::str::from_utf8(bytes).ok().and_then(|s| s.parse::<f64>().ok()).ok_or_else(|| {
            anyhow!(
                "{} line {}, column '{}': '{}' is not a number",
                self.file,
                self.line(),
                c.name,
                String::from_utf8_lossy(bytes)
            )
        })
    }

    /// Like [`CsvRows::number`], but NaN and infinities are errors too.
    pub fn finite(&self, c: &Column) -> Result<f64> {
        let v = self.number(c)?;
        if !v.is_finite() {
            bail!("{} line {}, column '{}': {v} is not a finite number", self.file, self.line(), c.name);
        }
        Ok(v)
    }
}

/// A column of a [`CsvRows`]: its place and name.
#[derive(Debug, Clone)]
pub struct Column {
    index: usize,
    name: String,
}

/// The `t` column read row by row: finite and strictly increasing.
#[derive(Debug, Clone)]
pub struct Times {
    column: Column,
    last: Option<f64>,
}

impl Times {
    /// The `t` column of `rows` (required).
    pub fn of(rows: &CsvRows) -> Result<Self> {
        rows.require(&["t".to_string()], "")?;
        Ok(Self { column: rows.columns(&["t".to_string()])?.remove(0), last: None })
    }

    /// The current row's t, checked against the previous row's.
    pub fn next(&mut self, rows: &CsvRows) -> Result<f64> {
        let v = rows.finite(&self.column)?;
        if let Some(last) = self.last
            && v <= last
        {
            bail!("{} line {}: t = {v} does not increase (previous {last})", rows.file, rows.line());
        }
        self.last = Some(v);
        Ok(v)
    }
}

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

/// Calls `each(line, t)` for every row of the `t` column of a CSV file, in order (a pass over
/// a file for its sampling period). It splits the lines itself (5x faster than a CSV reader over
/// all the columns) and hands a file it cannot read that way (quotes, a lone carriage return, a
/// field that is not a finite number, a `t` that does not increase) to the CSV reader, whose
/// errors name the line. `each` returns `false` to stop.
pub fn scan_times(path: &Path, mut each: impl FnMut(u64, f64) -> bool) -> Result<()> {
    let rows = CsvRows::open(path)?;
    let column = rows.columns(&["t".to_string()]);
    let fallback = |each: &mut dyn FnMut(u64, f64) -> bool| -> Result<()> {
        let mut rows = CsvRows::open(path)?;
        let mut times = Times::of(&rows)?;
        while rows.next_row()? {
            let t = times.next(&rows)?;
            if !each(rows.line(), t) {
                break;
            }
        }
        Ok(())
    };
    let Ok(column) = column else { return fallback(&mut each) };
    let mut reader = std::io::BufReader::with_capacity(
        1 << 20,
        File::open(path).with_context(|| format!("cannot read {}", rows.file))?,
    );
    let mut line = Vec::with_capacity(256);
    read_line(&mut reader, &mut line)?;
    if odd_line(&line) || cut_short(&line) {
        return fallback(&mut each);
    }
    let index = column[0].index;
    // the rows are first checked whole, then given to `each`: a fallback starts from the top
    let (mut number, mut last, mut pending) = (1u64, None::<f64>, Vec::<(u64, f64)>::with_capacity(4096));
    let flush = |pending: &mut Vec<(u64, f64)>, each: &mut dyn FnMut(u64, f64) -> bool| -> bool {
        let go = pending.iter().all(|&(l, t)| each(l, t));
        pending.clear();
        go
    };
    let mut given = 0usize;
    loop {
        let Some(t) = next_line_t(&mut reader, &mut line, index)? else { break };
        number += 1;
        // this line's t, or `None` where the fast path cannot take it (the CSV reader then reads
        // the file from the top, past the rows already given)
        let t = match t {
            // a blank line ends nothing in a CSV file
            LineT::Blank => continue,
            LineT::T(t) => Some(t).filter(|t| last.is_none_or(|l| *t > l)),
            LineT::Other => None,
        };
        let Some(t) = t else { return fallback(&mut skip_first(given, &mut each)) };
        last = Some(t);
        pending.push((number, t));
        if pending.len() == pending.capacity() {
            given += pending.len();
            if !flush(&mut pending, &mut each) {
                return Ok(());
            }
        }
    }
    flush(&mut pending, &mut each);
    Ok(())
}

/// `each`, but the first `n` rows are skipped (they were given already).
fn skip_first<'a>(
    mut n: usize,
    each: &'a mut dyn FnMut(u64, f64) -> bool,
) -> impl FnMut(u64, f64) -> bool + 'a {
    move |l, t| {
        if n > 0 {
            n -= 1;
            true
        } else {
            each(l, t)
        }
    }
}

/// The smallest step of the `t` column: infinite for one row. A large file is read in two halves
/// on two threads where every line takes the fast path of [`scan_times`]; otherwise (quotes, a
/// bad or decreasing `t`: what only the CSV reader names well) in one pass by [`scan_times`].
pub fn smallest_step(path: &Path) -> Result<f64> {
    match smallest_step_in_halves(path)? {
        Some(step) => Ok(step),
        None => smallest_step_in_one_pass(path),
    }
}

/// [`smallest_step`] by one pass of [`scan_times`].
fn smallest_step_in_one_pass(path: &Path) -> Result<f64> {
    let (mut last, mut smallest) = (None, f64::INFINITY);
    scan_times(path, |_, t| {
        if let Some(l) = last {
            smallest = smallest.min(t - l);
        }
        last = Some(t);
        true
    })?;
    Ok(smallest)
}

/// Files smaller than this are read in one pass \[bytes\] (two threads would not pay).
const SPLIT_AT_LEAST: u64 = 1 << 22;

/// What one half of a file says of its `t` column: the first and last t and the smallest step
/// between its rows.
#[derive(Debug, Clone, Copy)]
struct Half {
    first: f64,
    last: f64,
    smallest: f64,
}

/// [`smallest_step`] from two halves read at once, or `None` where the fast path cannot take the
/// file (the one-pass reading then decides, and names any error).
fn smallest_step_in_halves(path: &Path) -> Result<Option<f64>> {
    use std::io::{Read, Seek, SeekFrom};
    let len = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
    if len < SPLIT_AT_LEAST {
        return Ok(None);
    }
    let rows = CsvRows::open(path)?;
    let Ok(column) = rows.columns(&["t".to_string()]) else { return Ok(None) };
    let index = column[0].index;
    let open = || File::open(path).with_context(|| format!("cannot read {}", rows.file));
    // the header's end, and the end of the line that holds the middle byte
    let mut head = std::io::BufReader::new(open()?);
    let mut header = Vec::new();
    let start = read_line(&mut head, &mut header)? as u64;
    if odd_line(&header) || cut_short(&header) {
        return Ok(None);
    }
    let mut middle = open()?;
    middle.seek(SeekFrom::Start(len / 2))?;
    let mut probe = vec![0u8; 1 << 16];
    let got = middle.read(&mut probe)?;
    let Some(newline) = memchr::memchr(b'\n', &probe[..got]) else { return Ok(None) };
    let split = len / 2 + newline as u64 + 1;
    if split <= start || split >= len {
        return Ok(None);
    }
    let half = |from: u64, to: u64| -> Result<Option<Half>> {
        let mut file = open()?;
        file.seek(SeekFrom::Start(from))?;
        let mut reader = std::io::BufReader::with_capacity(1 << 20, file.take(to - from));
        let mut line = Vec::with_capacity(256);
        let mut seen: Option<Half> = None;
        loop {
            let Some(t) = next_line_t(&mut reader, &mut line, index)? else { return Ok(seen) };
            let t = match t {
                LineT::Blank => continue,
                LineT::Other => return Ok(None),
                LineT::T(t) => t,
            };
            seen = match seen {
                None => Some(Half { first: t, last: t, smallest: f64::INFINITY }),
                Some(h) if t > h.last => Some(Half { last: t, smallest: h.smallest.min(t - h.last), ..h }),
                Some(_) => return Ok(None),
            };
        }
    };
    let (a, b) = std::thread::scope(|scope| {
        let second = scope.spawn(|| half(split, len));
        let first = half(start, split);
        (first, second.join().unwrap_or_else(|_| Ok(None)))
    });
    Ok(match (a?, b?) {
        (Some(a), Some(b)) if b.first > a.last => Some(a.smallest.min(b.smallest).min(b.first - a.last)),
        _ => None,
    })
}

/// What the fast path makes of a line: its `t`, a blank line, or something only the CSV reader
/// can judge (a quote, a lone carriage return, a missing or non-numeric or non-finite `t`).
#[derive(Debug, Clone, Copy, PartialEq)]
enum LineT {
    T(f64),
    Blank,
    Other,
}

/// The next line's [`LineT`] (`None` at the end), read in place from the reader's buffer where
/// the line lies whole there (no copy), else gathered into `line`.
fn next_line_t(
    reader: &mut impl std::io::BufRead,
    line: &mut Vec<u8>,
    index: usize,
) -> Result<Option<LineT>> {
    let buf = reader.fill_buf()?;
    if buf.is_empty() {
        return Ok(None);
    }
    let (t, used) = match memchr::memchr(b'\n', buf) {
        Some(end) => (line_t(&buf[..=end], index), end + 1),
        None => {
            line.clear();
            read_line(reader, line)?;
            // (a line longer than the bound: carriage returns alone as line ends, most likely)
            (if cut_short(line) { LineT::Other } else { line_t(line, index) }, 0)
        }
    };
    reader.consume(used);
    Ok(Some(t))
}

/// A line the fast path cannot take: a quote, or a carriage return that does not end it.
fn odd_line(line: &[u8]) -> bool {
    let body = line.strip_suffix(b"\n").unwrap_or(line);
    let body = body.strip_suffix(b"\r").unwrap_or(body);
    memchr::memchr2(b'"', b'\r', body).is_some()
}

/// The `t` (column `index`) of one line, by the fast path's split.
fn line_t(line: &[u8], index: usize) -> LineT {
    if odd_line(line) {
        return LineT::Other;
    }
    let field = if index == 0 {
        Some(&line[..memchr::memchr(b',', line).unwrap_or(line.len())])
    } else {
        line.split(|&c| c == b',').nth(index)
    };
    match field.and_then(|f| std::str::from_utf8(f.trim_ascii()).ok()?.parse::<f64>().ok()) {
        Some(t) if t.is_finite() => LineT::T(t),
        None if line.trim_ascii().is_empty() => LineT::Blank,
        _ => LineT::Other,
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
pub struct TableOut<'a> {
    w: &'a mut std::io::BufWriter<File>,
    npy: bool,
    columns: Vec<(String, Kind)>,
}

impl TableOut<'_> {
    /// Writes the header (CSV) or the placeholder header (`.npy`) and gives the row formatter.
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

/// Whether `path` asks for the binary table (`*.npy`).
#[must_use]
pub fn is_npy(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("npy"))
}

/// Writes a table to `path` atomically: CSV, or NumPy's `.npy` (a record array with the same
/// columns) for `*.npy`. `fill` writes the header and the rows and returns how many rows.
pub fn write_table(path: &Path, fill: impl FnOnce(&mut TableOut<'_>) -> Result<u64>) -> Result<()> {
    use std::io::{Seek, SeekFrom};
    let npy = is_npy(path);
    super::write::write_atomic_file(path, |w| {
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
pub fn write_header(w: &mut dyn Write, header: &[String]) -> Result<()> {
    let mut line = CsvLine::default();
    for h in header {
        line.text(h);
    }
    line.end(w)
}

/// The CSV reader's next row into `record` and its line (the file's own) into `line`; an error
/// as its message, with the file's line.
fn next_csv_row(
    reader: &mut CsvReader,
    record: &mut csv::ByteRecord,
    line: &mut u64,
) -> Result<bool, String> {
    match reader.read_byte_record(record) {
        Ok(more) => {
            if more {
                *line = reader.get_mut().line_at(record.position().map_or(0, csv::Position::byte));
            }
            Ok(more)
        }
        Err(e) => {
            let at = match e.kind() {
                csv::ErrorKind::UnequalLengths { pos: Some(p), .. }
                | csv::ErrorKind::Utf8 { pos: Some(p), .. } => reader.get_mut().line_at(p.byte()),
                _ => 0,
            };
            Err(csv_error(&e, at))
        }
    }
}

/// A CSV reader's error as a message, its row at `line` of the file (the header's: line 1).
fn csv_error(e: &csv::Error, line: u64) -> String {
    match e.kind() {
        csv::ErrorKind::UnequalLengths { expected_len, len, .. } => {
            format!("line {line}: {len} fields where the header has {expected_len}")
        }
        csv::ErrorKind::Utf8 { .. } => format!("line {line}: not valid UTF-8"),
        _ => e.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The smallest step read in two halves is the one-pass reading's, wherever the smallest
    /// step lies (the seeds put it in either half and, in one file, by the split), with CRLF
    /// line ends, blank lines and `t` in another column; a file the fast path cannot take (a
    /// quote, a `t` that goes back) is left to the one-pass reading, which names the line.
    #[test]
    fn the_smallest_step_in_halves_is_the_one_pass_reading() {
        let dir = tempfile::tempdir().unwrap();
        let rows = 90_000usize;
        let mut x = 0x2545_f491_4f6c_dd1d_u64;
        for case in 0..8 {
            let path = dir.path().join(format!("t{case}.csv"));
            let crlf = case % 3 == 1;
            let t_second = case % 4 == 2;
            let mut text = String::from(if t_second { "q1,t,q2" } else { "t,q1,q2" });
            text.push_str(if crlf { "\r\n" } else { "\n" });
            let mut t = 0.0f64;
            // the smallest step somewhere: a row chosen by the seed (case 7: the middle row)
            x = x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            let short = if case == 7 { rows / 2 } else { (x >> 33) as usize % rows };
            for k in 0..rows {
                t += if k == short { 0.0004 } else { 0.001 + 1e-7 * ((k * 7919) % 13) as f64 };
                let q = 1.234_567_890_123_456_7 + k as f64 * 1e-6;
                let line = if t_second { format!("{q:?},{t:?},{q:?}") } else { format!("{t:?},{q:?},{q:?}") };
                text.push_str(&line);
                text.push_str(if crlf { "\r\n" } else { "\n" });
                if k % 20_000 == 5 {
                    text.push('\n');
                }
            }
            std::fs::write(&path, &text).unwrap();
            assert!(text.len() as u64 > SPLIT_AT_LEAST, "{}", text.len());
            let halves = smallest_step_in_halves(&path).unwrap().expect("the fast path takes it");
            assert_eq!(halves, smallest_step_in_one_pass(&path).unwrap(), "case {case}");
            assert_eq!(smallest_step(&path).unwrap(), halves);
        }
        // a quote in the second half, and a t that goes back there: the one-pass reading decides
        let mut text = String::from("t,q1\n");
        for k in 0..300_000 {
            text.push_str(&format!("{:?},1.0000000000001\n", k as f64 * 0.001));
        }
        let quoted = text.replacen("250.0,", "\"250.0\",", 1);
        std::fs::write(dir.path().join("q.csv"), &quoted).unwrap();
        assert_eq!(smallest_step_in_halves(&dir.path().join("q.csv")).unwrap(), None);
        let back = text.replacen("250.0,", "0.5,", 1);
        std::fs::write(dir.path().join("b.csv"), &back).unwrap();
        assert_eq!(smallest_step_in_halves(&dir.path().join("b.csv")).unwrap(), None);
        assert!(smallest_step(&dir.path().join("b.csv")).unwrap_err().to_string().contains("line "));
    }

    /// Everything [`CsvRows`] gives for a file: per row its line and each column's number or
    /// message, then how the reading ended.
    fn read_all(path: &Path, fast: bool) -> (Vec<(u64, Vec<String>)>, String) {
        let mut rows = match CsvRows::open_with(path, fast) {
            Ok(rows) => rows,
            Err(e) => return (Vec::new(), format!("{e:#}")),
        };
        let names: Vec<String> = {
            let mut n: Vec<(&String, &usize)> = rows.columns.iter().collect();
            n.sort_by_key(|(_, i)| **i);
            n.into_iter().map(|(name, _)| name.clone()).collect()
        };
        let columns = rows.columns(&names).unwrap();
        let mut got = Vec::new();
        loop {
            match rows.next_row() {
                Ok(true) => {}
                Ok(false) => return (got, "end".into()),
                Err(e) => return (got, format!("{e:#}")),
            }
            let values = columns
                .iter()
                .map(|c| match rows.number(c) {
                    Ok(v) => format!("{:#x}", v.to_bits()),
                    Err(e) => format!("{e:#}"),
                })
                .collect();
            got.push((rows.line(), values));
        }
    }

    /// The fast path reads what the CSV reader reads: the same rows, numbers (bit for bit),
    /// messages and line numbers, over seeded random files with LF, CRLF and CR-only line ends,
    /// blank and whitespace-only lines, quoted fields (some over two lines), lone carriage
    /// returns, missing and extra fields, words, empty fields, bytes that are not UTF-8, a byte
    /// order mark and a last line without its line end. Both name every row by its own line in
    /// the file, blank lines counted (the csv crate's own count skips blank lines and CRLF's LF:
    /// [`LineCounter`] counts them).
    #[test]
    fn the_fast_path_reads_what_the_csv_reader_reads() {
        let dir = tempfile::tempdir().unwrap();
        let mut x = 0x853c_49e6_748f_ea9b_u64;
        let mut next = move |n: u64| {
            x = x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            (x >> 33) % n
        };
        let (mut fell_back, mut fast_whole, mut named_ends) = (0, 0, 0);
        for case in 0..400 {
            let nl: &[u8] = match next(6) {
                0 | 1 => b"\r\n",
                2 => b"\r",
                _ => b"\n",
            };
            let mut text: Vec<u8> = Vec::new();
            if next(20) == 0 {
                text.extend_from_slice(b"\xef\xbb\xbf");
            }
            text.extend_from_slice(b"t, q1 ,q2");
            text.extend_from_slice(nl);
            // the file's own line of each data row (its first)
            let (mut line, mut true_lines, mut quoted) = (1u64, Vec::new(), false);
            // mostly clean files; an odd line in some
            let odd_rate = if case % 2 == 0 { 0 } else { 40 };
            for k in 0..(5 + next(60)) {
                line += 1;
                let r = if odd_rate == 0 { 100 } else { next(odd_rate) };
                let row: Vec<u8> = match r {
                    0 => b"\"1.5\",2,3".to_vec(),
                    1 => b"1.5,\"2\n.5\",3".to_vec(),
                    2 => b"1.5,2\r3,4".to_vec(),
                    3 => b"1.5,2".to_vec(),
                    4 => b"1.5,2,3,4".to_vec(),
                    5 => b"1.5,x,3".to_vec(),
                    6 => b"1.5,,3".to_vec(),
                    7 => b"1.5,\xff,3".to_vec(),
                    8 => b"   ".to_vec(),
                    _ => format!(
                        "{:?}, {:?} ,{}",
                        k as f64 * 0.001,
                        (k as f64).sin(),
                        ["nan", "inf", "-0.0", "1e-7", "+3"][k as usize % 5]
                    )
                    .into_bytes(),
                };
                // from the first odd line on, the CSV reader reads (and numbers) the rows
                quoted |= matches!(r, 0 | 1 | 2 | 7);
                text.extend_from_slice(&row);
                true_lines.push(line);
                if r == 1 {
                    line += 1;
                }
                text.extend_from_slice(nl);
                if next(8) == 0 {
                    text.extend_from_slice(nl);
                    line += 1;
                }
            }
            if next(4) == 0 {
                text.truncate(text.len() - nl.len());
            }
            let path = dir.path().join(format!("f{case}.csv"));
            std::fs::write(&path, &text).unwrap();
            let (fast, fast_end) = read_all(&path, true);
            let (csv, csv_end) = read_all(&path, false);
            let show = String::from_utf8_lossy(&text);
            assert_eq!(fast, csv, "{show}");
            assert_eq!(fast_end, csv_end, "{show}");
            // the lines are the file's
            let lines: Vec<u64> = fast.iter().map(|r| r.0).collect();
            assert_eq!(lines, true_lines[..lines.len()], "{show}");
            if let Some(at) = fast_end.find(" line ").filter(|_| fast.len() < true_lines.len()) {
                // a message about the row after the last one given names that row's line
                let named: u64 =
                    fast_end[at + 6..].split(|c: char| !c.is_ascii_digit()).next().unwrap().parse().unwrap();
                assert_eq!(named, true_lines[fast.len()], "{show}: {fast_end}");
                named_ends += 1;
            }
            if quoted || nl == b"\r" {
                fell_back += 1;
            } else {
                fast_whole += 1;
            }
        }
        assert!(
            fell_back > 50 && fast_whole > 150 && named_ends > 50,
            "{fell_back} {fast_whole} {named_ends}"
        );
    }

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
