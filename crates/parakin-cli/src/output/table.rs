//! A numeric CSV table read whole, with errors that name the file, the line and the column.

use std::collections::HashMap;
use std::path::Path;

use anyhow::{Context, Result, anyhow, bail};

/// A CSV file of numbers: header names and rows, each row with its line number in the file.
#[derive(Debug, Clone)]
pub struct Table {
    /// The file name, for messages.
    pub file: String,
    columns: HashMap<String, usize>,
    /// Rows of raw text fields.
    rows: Vec<(u64, Vec<String>)>,
}

impl Table {
    /// Reads a CSV file with a header row.
    pub fn read(path: &Path) -> Result<Self> {
        let file = path.display().to_string();
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .flexible(false)
            .from_path(path)
            .with_context(|| format!("cannot read {file}"))?;
        let headers = reader.headers().map_err(|e| anyhow!("{file}: {}", csv_error(&e)))?.clone();
        let mut columns = HashMap::new();
        for (i, h) in headers.iter().enumerate() {
            if columns.insert(h.to_string(), i).is_some() {
                bail!("{file} line 1: column '{h}' appears twice");
            }
        }
        let mut rows = Vec::new();
        for record in reader.records() {
            let record = record.map_err(|e| anyhow!("{file}: {}", csv_error(&e)))?;
            let line = record.position().map_or(0, |p| p.line());
            rows.push((line, record.iter().map(str::to_string).collect()));
        }
        if rows.is_empty() {
            bail!("{file}: no data rows after the header");
        }
        Ok(Self { file, columns, rows })
    }

    /// Number of data rows.
    #[must_use]
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether the header has `name`.
    #[must_use]
    pub fn has(&self, name: &str) -> bool {
        self.columns.contains_key(name)
    }

    /// The line number of data row `row` in the file.
    #[must_use]
    pub fn line(&self, row: usize) -> u64 {
        self.rows[row].0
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

    /// The number in column `name` of row `row`; NaN and infinities are returned as read, so the
    /// caller decides (finite-only columns use [`Table::finite`]).
    pub fn number(&self, row: usize, name: &str) -> Result<f64> {
        let col = *self.columns.get(name).ok_or_else(|| anyhow!("{}: missing column '{name}'", self.file))?;
        let (line, fields) = &self.rows[row];
        let text = &fields[col];
        text.parse::<f64>()
            .map_err(|_| anyhow!("{} line {line}, column '{name}': '{text}' is not a number", self.file))
    }

    /// Like [`Table::number`], but NaN and infinities are errors too.
    pub fn finite(&self, row: usize, name: &str) -> Result<f64> {
        let v = self.number(row, name)?;
        if !v.is_finite() {
            bail!("{} line {}, column '{name}': {v} is not a finite number", self.file, self.line(row));
        }
        Ok(v)
    }

    /// The `t` column, finite and strictly increasing.
    pub fn times(&self) -> Result<Vec<f64>> {
        self.require(&["t".to_string()], "")?;
        let mut t = Vec::with_capacity(self.len());
        for row in 0..self.len() {
            let v = self.finite(row, "t")?;
            if let Some(&last) = t.last()
                && v <= last
            {
                bail!("{} line {}: t = {v} does not increase (previous {last})", self.file, self.line(row));
            }
            t.push(v);
        }
        Ok(t)
    }
}

fn csv_error(e: &csv::Error) -> String {
    match e.kind() {
        csv::ErrorKind::UnequalLengths { pos, expected_len, len } => format!(
            "line {}: {len} fields where the header has {expected_len}",
            pos.as_ref().map_or(0, |p| p.line())
        ),
        csv::ErrorKind::Utf8 { pos, .. } => {
            format!("line {}: not valid UTF-8", pos.as_ref().map_or(0, |p| p.line()))
        }
        _ => e.to_string(),
    }
}
