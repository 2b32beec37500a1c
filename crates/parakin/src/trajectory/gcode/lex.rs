//! The lexer: a block's words, checked against the dialect (the RS274/NGC word grammar).

#[allow(unused_imports)]
use crate::prelude::*;

use super::*;

/// One word of a block: its letter, value and text as written.
#[derive(Debug, Clone)]
pub(super) struct Word<'a> {
    pub(super) letter: char,
    pub(super) value: Real,
    pub(super) text: &'a str,
}

/// One block's words, sorted: the G codes (number, minor, text), the M codes, and the value and
/// text of every other letter.
pub(super) struct Block<'a> {
    pub(super) words: Vec<Word<'a>>,
    pub(super) gs: Vec<(u32, u32, &'a str)>,
    pub(super) ms: Vec<(u32, &'a str)>,
    pub(super) val: [Option<Real>; 26],
    pub(super) texts: [&'a str; 26],
}

impl<'a> Block<'a> {
    /// The words of one line, checked against the dialect; `None`: nothing to do.
    pub(super) fn read(text: &'a str) -> core::result::Result<Option<Self>, String> {
        let Some(words) = lex(text)? else {
            return Ok(None);
        };
        let mut gs: Vec<(u32, u32, &str)> = Vec::new();
        let mut ms: Vec<(u32, &str)> = Vec::new();
        let mut val: [Option<Real>; 26] = [None; 26];
        let mut texts: [&str; 26] = [""; 26];
        for w in &words {
            match w.letter {
                'N' => {}
                'G' | 'M' => {
                    let whole = w.value.trunc();
                    let digits = w.text.chars().filter(char::is_ascii_digit).count();
                    if w.value < 0.0 || digits > 5 {
                        return Err(format!("the code number after {} is too long", w.letter));
                    }
                    let minor = ((w.value - whole) * 10.0).round() as u32;
                    if w.letter == 'G' {
                        gs.push((whole as u32, minor, w.text));
                    } else {
                        ms.push((whole as u32, w.text));
                    }
                }
                l => {
                    let k = (l as u8 - b'A') as usize;
                    if val[k].is_some() {
                        return Err(format!("`{}`: {l} is given twice in the block", w.text));
                    }
                    val[k] = Some(w.value);
                    texts[k] = w.text;
                }
            }
        }
        for (k, v) in val.iter().enumerate() {
            let letter = (b'A' + k as u8) as char;
            if v.is_some() && !"XYZABCUVWIJKRFSTPQLHDE".contains(letter) {
                return Err(format!("`{}`: the word {letter} is not part of the dialect", texts[k]));
            }
        }
        if val[(b'E' - b'A') as usize].is_some() {
            return Err(format!(
                "`{}`: E (an extruder) cannot be followed: this reads milling and plotting programs",
                texts[(b'E' - b'A') as usize]
            ));
        }
        // Codes that cannot be followed, whatever else the block says.
        for &(g, minor, t) in &gs {
            let why = match (g, minor) {
                (41 | 42, _) => {
                    Some("cutter radius compensation cannot be followed (program the tool's centre path)")
                }
                (93, 0) => Some("inverse-time feed (G93) cannot be followed: only units per minute (G94)"),
                (95, 0) => Some("feed per revolution (G95) cannot be followed: only units per minute (G94)"),
                (73 | 76 | 81..=89, 0) => {
                    Some("canned cycles cannot be followed (a planar robot has no drilling axis)")
                }
                (33 | 38 | 7 | 8 | 96 | 5, _) => Some("is not a code of the planar dialect"),
                _ => None,
            };
            if let Some(why) = why {
                return Err(format!("`{t}`: {why}"));
            }
        }
        Ok(Some(Self { words, gs, ms, val, texts }))
    }

    /// The value of letter `c`, if the block gives it.
    pub(super) fn get(&self, c: char) -> Option<Real> {
        self.val[(c as u8 - b'A') as usize]
    }

    /// The text of letter `c`'s word ("" if none).
    pub(super) fn text_of(&self, c: char) -> &'a str {
        self.texts[(c as u8 - b'A') as usize]
    }
}

/// The keywords of LinuxCNC's O-words (o-code.html): an O number followed by one of them is a
/// subroutine or control flow, not a program number.
pub(super) const O_KEYWORDS: [&str; 15] = [
    "sub",
    "endsub",
    "call",
    "do",
    "while",
    "endwhile",
    "if",
    "elseif",
    "else",
    "endif",
    "repeat",
    "endrepeat",
    "return",
    "break",
    "continue",
];

/// The words of one line, or why it cannot be read. `None`: nothing to do (empty, a comment, a
/// deleted block, `%`).
///
/// Long on purpose: one scanner loop over the line's bytes whose arms are the grammar's cases
/// (comments, a letter and its number, the O keywords, what the dialect refuses), read top to
/// bottom like the grammar; split, each part would pass the position back and forth.
pub(super) fn lex(line: &str) -> core::result::Result<Option<Vec<Word<'_>>>, String> {
    let trimmed = line.trim_start();
    // Block delete (LinuxCNC overview, "Block Delete"): a line starting with `/` is skipped, as
    // with the block-delete switch on.
    if trimmed.starts_with('/') || trimmed.starts_with('%') {
        return Ok(None);
    }
    let bytes = line.as_bytes();
    let mut words = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i] as char;
        match c {
            ' ' | '\t' | '\r' => i += 1,
            ';' => break,
            '(' => {
                // Comments do not nest in RS274/NGC, but CAM output (Estlcam) writes
                // "(Drill, 0.5mm (R))": the comment ends where its parentheses balance.
                match balanced_end(&line[i..], '(', ')', &[]) {
                    Some(e) => i += e,
                    None => {
                        return Err(format!(
                            "`{}`: a comment that is not closed on its line",
                            line[i..].trim_end()
                        ));
                    }
                }
            }
            ')' => return Err("`)` closes a comment that was not opened".into()),
            '#' => {
                let end = line[i..].find([';', '(']).map_or(line.len(), |e| i + e);
                return Err(format!(
                    "`{}`: # parameters and expressions cannot be followed (write the numbers out)",
                    line[i..end].trim()
                ));
            }
            '[' => {
                return Err(format!(
                    "`{}`: [ ] expressions cannot be followed (write the numbers out)",
                    line[i..].trim_end()
                ));
            }
            c if c.is_ascii_alphabetic() => {
                let letter = c.to_ascii_uppercase();
                let start = i;
                i += 1;
                if letter == 'O' {
                    let end = line[i..].find([';', '(']).map_or(line.len(), |e| i + e);
                    let rest = &line[i..end];
                    let after =
                        rest.trim_start_matches(|c: char| c.is_ascii_digit() || c == ' ' || c == '\t');
                    let number = rest[..rest.len() - after.len()].trim();
                    let keyword = after.split(|c: char| !c.is_ascii_alphabetic()).next().unwrap_or("");
                    let control = O_KEYWORDS.iter().any(|k| k.eq_ignore_ascii_case(keyword));
                    if words.iter().all(|w: &Word<'_>| w.letter == 'N') && !number.is_empty() && !control {
                        // A program number (Fanuc, Haas, Mastercam: `O0001 (PART)` after `%`, also
                        // behind a line number or before the first codes) names the program and
                        // does nothing; LinuxCNC's O-words carry a keyword (`o100 sub`, `o100
                        // call`) and stay refused below.
                        i = end - after.len();
                        continue;
                    }
                    return Err(format!(
                        "`{}`: O-word subroutines and control flow cannot be followed (expand them into moves)",
                        line[start..end].trim()
                    ));
                }
                // the number: spaces are allowed anywhere inside it (RS274/NGC)
                let mut digits = String::new();
                while i < bytes.len() {
                    let d = bytes[i] as char;
                    if d == ' ' || d == '\t' {
                        i += 1;
                    } else if d.is_ascii_digit() || d == '.' || ((d == '-' || d == '+') && digits.is_empty())
                    {
                        digits.push(d);
                        i += 1;
                    } else {
                        break;
                    }
                }
                // (a word as the messages echo it: its first 24 characters where it is longer)
                let text = clip(line[start..i].trim_end());
                // `X1e3`: an exponent written right after the number (no space), not an E word
                if !digits.is_empty()
                    && (bytes[i - 1].is_ascii_digit() || bytes[i - 1] == b'.')
                    && i + 1 < bytes.len()
                    && matches!(bytes[i], b'e' | b'E')
                    && (bytes[i + 1].is_ascii_digit() || matches!(bytes[i + 1], b'-' | b'+'))
                {
                    let end = line[i + 1..]
                        .find(|c: char| !(c.is_ascii_digit() || c == '-' || c == '+'))
                        .map_or(line.len(), |e| i + 1 + e);
                    return Err(format!(
                        "`{}`: G-code numbers have no exponent (write the number out)",
                        &line[start..end]
                    ));
                }
                if i < bytes.len() && (bytes[i] == b'#' || bytes[i] == b'[') {
                    // the word as written: through its balanced brackets, or to the next space
                    let end = balanced_end(&line[i..], '[', ']', &[' ', '\t', ';', '('])
                        .map_or(line.len(), |e| i + e);
                    return Err(format!(
                        "`{}`: # parameters and [ ] expressions cannot be followed (write the numbers out)",
                        &line[start..end]
                    ));
                }
                let value: Real =
                    digits.parse().map_err(|_| format!("`{text}`: {letter} needs a number after it"))?;
                if !value.is_finite() {
                    return Err(format!("`{text}`: not a finite number"));
                }
                words.push(Word { letter, value, text });
                if letter == 'M' && matches!(value, 17.0 | 18.0 | 84.0) {
                    // Marlin's `M84 X Y E`: the letters after it name motors, not a move
                    break;
                }
            }
            // Fanuc's ISO form of a program number, `:1001` (also written `:O1001`), at the start of
            // a block: skipped as `O1001` is
            ':' if words.iter().all(|w: &Word<'_>| w.letter == 'N') => {
                i += 1;
                let rest = &line[i..];
                let after = rest.trim_start_matches(|c: char| c.is_ascii_digit());
                if after.len() < rest.len() {
                    i += rest.len() - after.len();
                } else if !after.starts_with(['O', 'o']) {
                    return Err(format!(
                        "`{}`: `:` is a program number here, and needs digits after it",
                        line[i - 1..].trim_end()
                    ));
                }
            }
            _ => {
                // the character as written (its bytes read one by one made `Ω` read `Î`)
                let other = line[i..].chars().next().unwrap_or(c);
                return Err(format!("`{other}` is not a word of G-code here"));
            }
        }
    }
    Ok(if words.is_empty() { None } else { Some(words) })
}

/// Where a run that starts at `text`'s beginning ends (exclusive): just after the `close` that
/// balances its `open`s, or, outside any of them, at the first of `stops`. `None` if neither
/// comes.
pub(super) fn balanced_end(text: &str, open: char, close: char, stops: &[char]) -> Option<usize> {
    let mut depth = 0i32;
    for (k, ch) in text.char_indices() {
        if ch == open {
            depth += 1;
        } else if ch == close {
            depth -= 1;
            if depth == 0 {
                return Some(k + ch.len_utf8());
            }
        } else if depth == 0 && stops.contains(&ch) {
            return Some(k);
        }
    }
    None
}

/// A word for a message: the word itself, or its first 24 characters where it is longer (a number
/// of 5000 digits was echoed whole). The words here are ASCII (anything else is refused
/// before), so a byte index is a character's.
fn clip(word: &str) -> &str {
    if word.len() > 24 && word.is_char_boundary(24) { &word[..24] } else { word }
}
