//! CSV tables read row by row, in memory independent of the file's length (docs/formats.md#csv-files).
//!
//! [`CsvRows`] reads one line at a time into a reused buffer, splits it at its commas and parses
//! the numbers from its text (the `csv` crate reads what is not a plain line), so a row costs no
//! allocation; [`Times`] checks the `t` column; [`scan_times`] and [`smallest_step`] pass over a
//! file's `t` column alone. Errors are [`TableError`]s: they name the file, the line and the
//! column. The writers ([`write_table`], [`CsvLine`]) write CSV and `.npy` row by row, with the
//! shortest text that reads back to the same number ([`push_num`]).

mod write;

pub use write::{CsvLine, Kind, TableOut, floats, push_num, write_header, write_table};

use std::collections::HashMap;
use std::fs::File;
use std::path::Path;

/// What is wrong with a table, or with reading it: each with the file (as named), and the line
/// and the column where there is one. The messages are the command's, word for word.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TableError {
    /// The file cannot be opened or read.
    #[error("cannot read {file}")]
    Read {
        /// The file.
        file: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A `.npy` file where CSV is read.
    #[error("{file}: a NumPy table: parakin reads CSV (write the input with a .csv name)")]
    Npy {
        /// The file.
        file: String,
    },
    /// No header row.
    #[error("{file}: empty: no header row (a CSV file starts with its column names)")]
    Empty {
        /// The file.
        file: String,
    },
    /// A column name twice in the header.
    #[error("{file} line 1: column '{column}' appears twice")]
    DuplicateColumn {
        /// The file.
        file: String,
        /// The name.
        column: String,
    },
    /// A row with another number of fields than the header.
    #[error("{file}: line {line}: {got} fields where the header has {want}")]
    Fields {
        /// The file.
        file: String,
        /// The row's line, 1-based (the header's is 1).
        line: u64,
        /// Its fields.
        got: usize,
        /// The header's.
        want: usize,
    },
    /// Text that is not UTF-8.
    #[error("{file}: line {line}: not valid UTF-8")]
    Utf8 {
        /// The file.
        file: String,
        /// The line, 1-based.
        line: u64,
    },
    /// Another CSV reader's error (its own message).
    #[error("{file}: {message}")]
    Csv {
        /// The file.
        file: String,
        /// The `csv` crate's message.
        message: String,
    },
    /// A header and no rows.
    #[error("{file}: no data rows after the header")]
    NoRows {
        /// The file.
        file: String,
    },
    /// A required column is missing (`why`: the caller's reason, from its first character, or
    /// empty).
    #[error("{file}: missing column '{column}'{why}")]
    MissingColumn {
        /// The file.
        file: String,
        /// The column.
        column: String,
        /// " (the robot has 4 drives)", or "".
        why: String,
    },
    /// A file without samples (a header alone) where samples are needed.
    #[error("{file}: has no samples")]
    NoSamples {
        /// The file.
        file: String,
    },
    /// A joints file with a drive column past the robot's drives (it would be silently ignored).
    #[error(
        "{file}: has a column {column} but robot '{robot}' has {drives} drives (q1..q{drives}): is it the robot the angles were measured on?"
    )]
    ExtraDrive {
        /// The file.
        file: String,
        /// The column (`q5`).
        column: String,
        /// The robot's name.
        robot: String,
        /// Its drives.
        drives: usize,
    },
    /// Some columns of a group that goes together, not all.
    #[error("{file}: has some of the columns {} but not '{missing}'", .group.join(","))]
    PartOfGroup {
        /// The file.
        file: String,
        /// The group.
        group: Vec<String>,
        /// The first one missing.
        missing: String,
    },
    /// A field that is not a number.
    #[error("{file} line {line}, column '{column}': '{text}' is not a number")]
    NotANumber {
        /// The file.
        file: String,
        /// The line, 1-based.
        line: u64,
        /// The column.
        column: String,
        /// The field as read.
        text: String,
    },
    /// NaN or an infinity where a finite number is needed.
    #[error("{file} line {line}, column '{column}': {value} is not a finite number")]
    NotFinite {
        /// The file.
        file: String,
        /// The line, 1-based.
        line: u64,
        /// The column.
        column: String,
        /// The value.
        value: f64,
    },
    /// A `t` that does not increase.
    #[error("{file} line {line}: t = {t} does not increase (previous {previous})")]
    TimeOrder {
        /// The file.
        file: String,
        /// The line, 1-based.
        line: u64,
        /// Its t \[s\].
        t: f64,
        /// The previous row's \[s\].
        previous: f64,
    },
}

/// The result of a table's reading.
pub type Result<T, E = TableError> = core::result::Result<T, E>;

/// The error of an I/O call on `file`.
fn read_error(file: &str) -> impl FnOnce(std::io::Error) -> TableError + '_ {
    move |source| TableError::Read { file: file.to_string(), source }
}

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

impl core::fmt::Debug for CsvRows {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("CsvRows")
            .field("file", &self.file)
            .field("width", &self.width)
            .field("rows", &self.rows)
            .field("line", &self.line())
            .finish_non_exhaustive()
    }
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
        let mut reader =
            std::io::BufReader::with_capacity(1 << 16, File::open(path).map_err(read_error(file))?);
        let mut header = Vec::with_capacity(256);
        read_line(&mut reader, &mut header).map_err(read_error(file))?;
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
    let f = File::open(path).map_err(read_error(file))?;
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
            return Err(TableError::Npy { file });
        }
        let mut reader = open(path, &file)?;
        let headers = reader.headers().map_err(|e| csv_error(&file, e, 1))?.clone();
        if headers.iter().all(|h| h.trim().is_empty()) {
            return Err(TableError::Empty { file });
        }
        let mut columns = HashMap::new();
        for (i, h) in headers.iter().map(str::trim).enumerate() {
            if columns.insert(h.to_string(), i).is_some() {
                return Err(TableError::DuplicateColumn { file, column: h.to_string() });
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
            Source::Lines(lines) => match lines.next().map_err(read_error(&self.file))? {
                Next::Row if lines.ends.len() != self.width => {
                    return Err(TableError::Fields {
                        file: self.file.clone(),
                        line: lines.line,
                        got: lines.ends.len(),
                        want: self.width,
                    });
                }
                Next::Row => true,
                Next::End => false,
                Next::Odd => return self.read_on_by_csv(),
            },
            Source::Csv { reader, record, line } => next_csv_row(reader, record, line, &self.file)?,
        };
        if more {
            self.rows += 1;
        } else if self.rows == 0 {
            return Err(TableError::NoRows { file: self.file.clone() });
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
        let mut f = File::open(&self.path).map_err(read_error(&self.file))?;
        f.seek(std::io::SeekFrom::Start(start)).map_err(read_error(&self.file))?;
        // the file's line ends before the odd line: the header's, then `line - 2` more; the
        // header line read here brings the first
        let mut reader = csv_reader(std::io::Cursor::new(header).chain(f), line - 2);
        reader.headers().map_err(|e| csv_error(&self.file, e, 1))?;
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
                return Err(TableError::MissingColumn {
                    file: self.file.clone(),
                    column: n.clone(),
                    why: why.to_string(),
                });
            }
        }
        Ok(())
    }

    /// A joints file's drive columns `q1..qn` for `robot`: all present, and no `q(n+1)` (a file
    /// with more drives than the robot would have one silently ignored).
    pub fn drive_columns(&self, robot: &crate::Robot) -> Result<Vec<Column>> {
        let n = robot.n_legs();
        let names: Vec<String> = (1..=n).map(|i| format!("q{i}")).collect();
        self.require(&names, &format!(" (robot '{}' has {n} drives)", robot.name()))?;
        let extra = format!("q{}", n + 1);
        if self.has(&extra) {
            return Err(TableError::ExtraDrive {
                file: self.file.clone(),
                column: extra,
                robot: robot.name().to_string(),
                drives: n,
            });
        }
        self.columns(&names)
    }

    /// Whether all or none of `names` are present; an error if only some are.
    pub fn group(&self, names: &[String]) -> Result<bool> {
        let present = names.iter().filter(|n| self.has(n)).count();
        if present != 0 && present != names.len() {
            let missing = names.iter().find(|n| !self.has(n)).map_or("", |s| s.as_str());
            return Err(TableError::PartOfGroup {
                file: self.file.clone(),
                group: names.to_vec(),
                missing: missing.to_string(),
            });
        }
        Ok(present == names.len())
    }

    /// The columns `names` (which must be present), for [`CsvRows::number`].
    pub fn columns(&self, names: &[String]) -> Result<Vec<Column>> {
        names
            .iter()
            .map(|n| {
                let index = *self.columns.get(n).ok_or_else(|| TableError::MissingColumn {
                    file: self.file.clone(),
                    column: n.clone(),
                    why: String::new(),
                })?;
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
            TableError::NotANumber {
                file: self.file.clone(),
                line: self.line(),
                column: c.name.clone(),
                text: String::from_utf8_lossy(bytes).into_owned(),
            }
        })
    }

    /// Like [`CsvRows::number`], but NaN and infinities are errors too.
    pub fn finite(&self, c: &Column) -> Result<f64> {
        let v = self.number(c)?;
        if !v.is_finite() {
            return Err(TableError::NotFinite {
                file: self.file.clone(),
                line: self.line(),
                column: c.name.clone(),
                value: v,
            });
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
            return Err(TableError::TimeOrder {
                file: rows.file.clone(),
                line: rows.line(),
                t: v,
                previous: last,
            });
        }
        self.last = Some(v);
        Ok(v)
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
    let mut reader =
        std::io::BufReader::with_capacity(1 << 20, File::open(path).map_err(read_error(&rows.file))?);
    let mut line = Vec::with_capacity(256);
    read_line(&mut reader, &mut line).map_err(read_error(&rows.file))?;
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
    while let Some(t) = next_line_t(&mut reader, &mut line, index).map_err(read_error(&rows.file))? {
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
    let open = || File::open(path).map_err(read_error(&rows.file));
    // the header's end, and the end of the line that holds the middle byte
    let mut head = std::io::BufReader::new(open()?);
    let mut header = Vec::new();
    let start = read_line(&mut head, &mut header).map_err(read_error(&rows.file))? as u64;
    if odd_line(&header) || cut_short(&header) {
        return Ok(None);
    }
    let mut middle = open()?;
    middle.seek(SeekFrom::Start(len / 2)).map_err(read_error(&rows.file))?;
    let mut probe = vec![0u8; 1 << 16];
    let got = middle.read(&mut probe).map_err(read_error(&rows.file))?;
    let Some(newline) = memchr::memchr(b'\n', &probe[..got]) else { return Ok(None) };
    let split = len / 2 + newline as u64 + 1;
    if split <= start || split >= len {
        return Ok(None);
    }
    let half = |from: u64, to: u64| -> Result<Option<Half>> {
        let mut file = open()?;
        file.seek(SeekFrom::Start(from)).map_err(read_error(&rows.file))?;
        let mut reader = std::io::BufReader::with_capacity(1 << 20, file.take(to - from));
        let mut line = Vec::with_capacity(256);
        let mut seen: Option<Half> = None;
        loop {
            let Some(t) = next_line_t(&mut reader, &mut line, index).map_err(read_error(&rows.file))? else {
                return Ok(seen);
            };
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
        (first, second.join().unwrap_or(Ok(None)))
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
) -> std::io::Result<Option<LineT>> {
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

/// Whether `path` asks for the binary table (`*.npy`).
#[must_use]
pub fn is_npy(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("npy"))
}

/// The CSV reader's next row into `record` and its line (the file's own) into `line`; an error
/// with the file's line.
fn next_csv_row(
    reader: &mut CsvReader,
    record: &mut csv::ByteRecord,
    line: &mut u64,
    file: &str,
) -> Result<bool> {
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
            Err(csv_error(file, e, at))
        }
    }
}

/// A CSV reader's error, its row at `line` of the file (the header's: line 1).
fn csv_error(file: &str, e: csv::Error, line: u64) -> TableError {
    let file = file.to_string();
    let message = e.to_string();
    match e.into_kind() {
        csv::ErrorKind::UnequalLengths { expected_len, len, .. } => {
            TableError::Fields { file, line, got: len as usize, want: expected_len as usize }
        }
        csv::ErrorKind::Utf8 { .. } => TableError::Utf8 { file, line },
        // a failure of the reading itself (a folder opened as a file, a device): the system's
        csv::ErrorKind::Io(source) => TableError::Read { file, source },
        _ => TableError::Csv { file, message },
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
}
