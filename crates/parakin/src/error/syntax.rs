//! A file whose text is not the file it claims to be (its TOML, its keys, its tagged tables):
//! [`SyntaxError`], one type for the robot, path and scenario readers, so that the same mistake
//! reads the same in each file.

#[allow(unused_imports)]
use crate::prelude::*;

use super::InputError;

/// Where in a file a mistake is.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum Place {
    /// A line, 1-based.
    Line(usize),
    /// A line and a column, 1-based.
    LineColumn {
        /// The line.
        line: usize,
        /// The column (in characters of the line's bytes, as the TOML parser counts).
        column: usize,
    },
    /// A table of the file, or one table of an array of tables: `segment 3 (arc, line 12)`,
    /// `controller (pid, line 4)`.
    Entry {
        /// The table's key: `segment`, `controller`, `estimator`, `fault`.
        table: &'static str,
        /// Its number in its array, 1-based (`None` for a table that is not in an array).
        number: Option<usize>,
        /// The kind its tag names, where the tag was read.
        kind: Option<String>,
        /// The line of its header.
        line: usize,
    },
    /// A part of the file without a line: `path`, `scenario`, `limits`.
    Part(&'static str),
}

impl core::fmt::Display for Place {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Place::Line(line) => write!(f, "line {line}"),
            Place::LineColumn { line, column } => write!(f, "line {line}, column {column}"),
            Place::Entry { table, number, kind, line } => {
                f.write_str(table)?;
                if let Some(n) = number {
                    write!(f, " {n}")?;
                }
                match kind {
                    Some(kind) => write!(f, " ({kind}, line {line})"),
                    None => write!(f, " (line {line})"),
                }
            }
            Place::Part(part) => f.write_str(part),
        }
    }
}

/// What is wrong with a file's text.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum SyntaxFault {
    /// The TOML parser's or the deserializer's own words: text that is not TOML, a value of the
    /// wrong type, a key that the file's format does not have.
    Toml {
        /// What the parser said, on one line.
        message: String,
    },
    /// A key that must hold a table (or an array of tables) holds something else.
    NotTable {
        /// The key.
        key: &'static str,
        /// Whether it must be an array of tables (`[[key]]`).
        array: bool,
    },
    /// A tagged table without its tag.
    MissingTag {
        /// The tag's key (`kind`).
        tag: &'static str,
    },
    /// A tag that is not a string.
    TagNotName {
        /// The tag's key (`kind`).
        tag: &'static str,
        /// The kinds it may name.
        kinds: Vec<String>,
    },
    /// A tag that names no kind.
    UnknownKind(InputError),
    /// A key of no kind of the table.
    UnknownKey {
        /// The key.
        key: String,
        /// The keys the table's kind takes, its tag first.
        expected: Vec<&'static str>,
    },
    /// A key that belongs to another kind of the table than the one its tag names.
    ForeignKey {
        /// The key.
        key: String,
        /// The kind the tag names.
        kind: String,
        /// What a kind of this table is called: `segment`, `controller`, `estimator`, `fault`.
        noun: &'static str,
    },
    /// A key the table's kind needs and does not have.
    MissingKey {
        /// The key.
        key: String,
        /// The kind the tag names.
        kind: String,
        /// What a kind of this table is called.
        noun: &'static str,
    },
}

/// "a" or "an" before a word.
fn article(word: &str) -> &'static str {
    if word.starts_with(['a', 'e', 'i', 'o', 'u']) { "an" } else { "a" }
}

impl core::fmt::Display for SyntaxFault {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SyntaxFault::Toml { message } => f.write_str(message),
            SyntaxFault::NotTable { key, array: true } => {
                write!(f, "`{key}` must be an array of tables ([[{key}]])")
            }
            SyntaxFault::NotTable { key, array: false } => write!(f, "`{key}` must be a table"),
            SyntaxFault::MissingTag { tag } => write!(f, "missing key `{tag}`"),
            SyntaxFault::TagNotName { tag, kinds } => {
                write!(f, "`{tag}` must be a name ({})", kinds.join(", "))
            }
            SyntaxFault::UnknownKind(e) => write!(f, "{e}"),
            SyntaxFault::UnknownKey { key, expected } => {
                let expected: Vec<String> = expected.iter().map(|k| format!("`{k}`")).collect();
                write!(f, "unknown field `{key}`, expected one of {}", expected.join(", "))
            }
            SyntaxFault::ForeignKey { key, kind, noun } => {
                write!(f, "key `{key}` does not apply to {} {kind} {noun}", article(kind))
            }
            SyntaxFault::MissingKey { key, kind, noun } => {
                write!(f, "{} {kind} {noun} needs `{key}`", article(kind))
            }
        }
    }
}

/// A file's text that is not the file it claims to be: where, and what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{fault}", place.as_ref().map(|p| format!("{p}: ")).unwrap_or_default())]
pub struct SyntaxError {
    /// Where (`None` where the parser knows no place).
    pub place: Option<Place>,
    /// What.
    pub fault: SyntaxFault,
}

impl SyntaxError {
    /// A fault at a place, boxed (as the errors that carry it hold it: it is large beside them).
    #[must_use]
    pub fn at(place: Place, fault: SyntaxFault) -> Box<Self> {
        Box::new(Self { place: Some(place), fault })
    }
}
