//! Internally tagged TOML tables (`kind = "arc"` beside the kind's own keys), read so that each
//! mistake keeps its own line.
//!
//! Serde's `#[serde(tag = "kind")]` reads such a table into a buffer before it knows the kind, and
//! the buffer has no spans: every error would point at the table's header. Here the table is taken
//! from toml's spanned tree (`toml::de::DeTable`), its tag read first, each key checked against the
//! kind's (the fields of the kind's struct), and only then the kind's struct deserialized from the
//! spanned table, so that a wrong value is reported at its line. The types keep the serde derive
//! too (a user may read them with plain serde, with coarser messages).

use core::fmt::Display;
use core::str::FromStr;

use serde::Deserializer;
use toml::Spanned;
use toml::de::{DeTable, DeValue};

use crate::error::{Error, Place, SyntaxError, SyntaxFault};

/// A tagged enum over one struct per kind.
pub(crate) trait Tagged: Sized {
    /// The kinds (a `named_enum!`).
    type Kind: Copy + Display + FromStr<Err = Error> + 'static;
    /// The name of the tag key.
    const TAG: &'static str;
    /// Every kind.
    const KINDS: &'static [Self::Kind];
    /// The keys a kind takes, beside the tag (its struct's fields).
    fn keys(kind: Self::Kind) -> &'static [&'static str];
    /// Deserializes the kind's struct (the tag removed).
    fn deserialize_kind<'de, D: Deserializer<'de>>(kind: Self::Kind, de: D) -> Result<Self, D::Error>;
}

/// A file's line starts, found in one pass, so that the line of any byte offset is a binary search:
/// a file of N tables is located in O(N log N), where counting the newlines before each offset
/// took O(N^2) (a 16 000-segment path file spent half a minute there).
#[derive(Debug)]
pub(crate) struct Lines {
    /// The byte offset of each line's first character (the first is 0).
    starts: Vec<usize>,
}

impl Lines {
    /// Indexes `text`.
    pub(crate) fn new(text: &str) -> Self {
        let newlines = text.bytes().enumerate().filter(|&(_, b)| b == b'\n').map(|(i, _)| i + 1);
        Self { starts: core::iter::once(0).chain(newlines).collect() }
    }

    /// The line (1-based) of a byte offset.
    pub(crate) fn line_of(&self, offset: usize) -> usize {
        self.starts.partition_point(|&start| start <= offset)
    }

    /// A toml error at its line (at `otherwise` without a span), its message on one line.
    pub(crate) fn toml_error(&self, e: &toml::de::Error, otherwise: &'static str) -> Box<SyntaxError> {
        let place = e.span().map_or(Place::Part(otherwise), |s| Place::Line(self.line_of(s.start)));
        SyntaxError::at(place, toml_fault(e))
    }
}

/// A toml error's message, on one line.
pub(crate) fn toml_fault(e: &toml::de::Error) -> SyntaxFault {
    SyntaxFault::Toml { message: e.message().trim().replace('\n', "; ") }
}

/// Removes `key` from a table, with its span.
pub(crate) fn take<'i>(table: &mut DeTable<'i>, key: &str) -> Option<Spanned<DeValue<'i>>> {
    let found = table.keys().find(|k| k.get_ref() == key).cloned()?;
    table.remove(&found)
}

/// Which table is read: its key, its number in its array (`None` for a lone table) and what a
/// kind of it is called (`segment`, `controller`).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Entry {
    /// The table's key.
    pub(crate) table: &'static str,
    /// Its number, 1-based.
    pub(crate) number: Option<usize>,
    /// What a kind of it is called.
    pub(crate) noun: &'static str,
}

/// Reads one tagged table of the text that `lines` indexes, each mistake at its own line where it
/// has one, else at the table's.
pub(crate) fn read<T: Tagged>(
    lines: &Lines,
    value: Spanned<DeValue<'_>>,
    entry: Entry,
) -> Result<T, Box<SyntaxError>> {
    let span = value.span();
    let line = lines.line_of(span.start);
    let Entry { table: key, number, noun } = entry;
    let at_entry =
        |kind: Option<String>, fault| SyntaxError::at(Place::Entry { table: key, number, kind, line }, fault);
    let DeValue::Table(mut table) = value.into_inner() else {
        return Err(SyntaxError::at(
            Place::Line(line),
            SyntaxFault::NotTable { key, array: number.is_some() },
        ));
    };
    let Some(tag) = take(&mut table, T::TAG) else {
        return Err(at_entry(None, SyntaxFault::MissingTag { tag: T::TAG }));
    };
    let tag_line = Place::Line(lines.line_of(tag.span().start));
    let kind: T::Kind = match tag.get_ref() {
        DeValue::String(name) => name.parse().map_err(|e: Error| {
            let fault = match e {
                Error::Input(e) => SyntaxFault::UnknownKind(e),
                other => SyntaxFault::Toml { message: other.to_string() },
            };
            SyntaxError::at(tag_line.clone(), fault)
        })?,
        _ => {
            let kinds = T::KINDS.iter().map(ToString::to_string).collect();
            return Err(SyntaxError::at(tag_line, SyntaxFault::TagNotName { tag: T::TAG, kinds }));
        }
    };
    let keys = T::keys(kind);
    for k in table.keys() {
        let name: &str = k.get_ref();
        if keys.contains(&name) {
            continue;
        }
        let key = name.to_string();
        let fault = if T::KINDS.iter().any(|other| T::keys(*other).contains(&name)) {
            SyntaxFault::ForeignKey { key, kind: kind.to_string(), noun }
        } else {
            SyntaxFault::UnknownKey {
                key,
                expected: core::iter::once(T::TAG).chain(keys.iter().copied()).collect(),
            }
        };
        return Err(SyntaxError::at(Place::Line(lines.line_of(k.span().start)), fault));
    }
    T::deserialize_kind(kind, toml::de::Deserializer::from(Spanned::new(span, table))).map_err(|e| {
        let message = e.message().trim().replace('\n', "; ");
        match message.strip_prefix("missing field ") {
            Some(missing) => at_entry(
                Some(kind.to_string()),
                SyntaxFault::MissingKey {
                    key: missing.trim_matches('`').to_string(),
                    kind: kind.to_string(),
                    noun,
                },
            ),
            None => match e.span() {
                Some(s) => {
                    SyntaxError::at(Place::Line(lines.line_of(s.start)), SyntaxFault::Toml { message })
                }
                None => at_entry(Some(kind.to_string()), SyntaxFault::Toml { message }),
            },
        }
    })
}

/// Declares a tagged enum `$enum` over one struct per kind (each kind of the `named_enum!`
/// `$kind`, variant for variant), with serde's `#[serde(tag = ...)]` and [`Tagged`]. Each struct
/// gets its own keys and the `common` ones; the keys a kind takes are generated from the same
/// lists, so there is no separate table of keys.
macro_rules! tagged_enum {
    // one kind's struct: its own keys, then the common ones (passed as one token tree, so that
    // they can be repeated in every kind)
    (@kind $(#[$vm:meta])* $name:ident { $( $(#[$fm:meta])* $field:ident: $ty:ty ),* }
        { $( $(#[$cm:meta])* $cfield:ident: $cty:ty ),* $(,)? }) => {
        $(#[$vm])*
        #[derive(Debug, Clone, PartialEq, serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        pub struct $name {
            $( $(#[$fm])* pub $field: $ty, )*
            $( $(#[$cm])* pub $cfield: $cty, )*
        }

        impl $name {
            /// The keys of this kind's table, beside the tag.
            const KEYS: &'static [&'static str] = &[$(stringify!($field),)* $(stringify!($cfield),)*];
        }
    };
    (
        $(#[$em:meta])*
        pub enum $enum:ident: $kind:ident, tag $tag:literal;
        common $common:tt
        $( $(#[$vm:meta])* $variant:ident($name:ident) = $serde_name:literal {
            $( $(#[$fm:meta])* $field:ident: $ty:ty ),* $(,)?
        } )*
    ) => {
        $( tagged_enum!(@kind $(#[$vm])* $name { $( $(#[$fm])* $field: $ty ),* } $common); )*

        $(#[$em])*
        #[derive(Debug, Clone, PartialEq, serde::Deserialize)]
        #[serde(tag = $tag)]
        pub enum $enum {
            $( $(#[$vm])* #[serde(rename = $serde_name)] $variant($name), )*
        }

        impl $enum {
            /// The kind.
            #[must_use]
            pub fn kind(&self) -> $kind {
                match self { $( Self::$variant(_) => $kind::$variant, )* }
            }

            /// The keys a kind's table takes, beside the tag.
            #[must_use]
            pub fn keys(kind: $kind) -> &'static [&'static str] {
                match kind { $( $kind::$variant => $name::KEYS, )* }
            }
        }

        impl $crate::syntax::tagged_tables::Tagged for $enum {
            type Kind = $kind;
            const TAG: &'static str = $tag;
            const KINDS: &'static [$kind] = &$kind::ALL;
            fn keys(kind: $kind) -> &'static [&'static str] {
                Self::keys(kind)
            }
            fn deserialize_kind<'de, D: serde::Deserializer<'de>>(
                kind: $kind,
                de: D,
            ) -> core::result::Result<Self, D::Error> {
                use serde::Deserialize as _;
                Ok(match kind { $( $kind::$variant => Self::$variant($name::deserialize(de)?), )* })
            }
        }
    };
}
pub(crate) use tagged_enum;

#[cfg(test)]
mod tests {
    use super::Lines;

    /// The index gives the line that counting the newlines before the offset gives, at every offset
    /// (line ends, empty lines, CRLF, a text without a final newline, offsets past the end).
    #[test]
    fn lines_agree_with_counting_newlines() {
        for text in ["", "\n", "a", "a\nb", "a\n\nb\n", "x\r\ny\r\n", "\n\n\nlast", "é\nü\n"] {
            let lines = Lines::new(text);
            for offset in 0..=text.len() + 2 {
                let counted =
                    text.as_bytes()[..offset.min(text.len())].iter().filter(|&&b| b == b'\n').count() + 1;
                assert_eq!(lines.line_of(offset), counted, "{text:?} at {offset}");
            }
        }
    }
}
