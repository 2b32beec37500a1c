//! The status strings of an estimator's samples (`Robot.fk`'s and `parakin.simulate`'s), each
//! stored once: a code a sample, then one NumPy array of strings ([`Labels`]).

use numpy::IntoPyArray;
use numpy::ndarray::Array1;
use pyo3::prelude::*;

use parakin::direct::{SampleLabel, Status};

use crate::errors::ParakinError;

/// Status strings, each stored once: codes per sample, then one NumPy array of strings.
#[derive(Debug, Default)]
pub(crate) struct Labels {
    names: Vec<String>,
    last: Option<(Status, u32)>,
}

impl Labels {
    /// Relabels the good samples (`ok`) as `parakin fk` does ([`SampleLabel`]): out of the robot's
    /// reach `unreachable:legI`, a condition number not at most `limit` `near-singular`.
    pub(crate) fn near_singular(
        &mut self,
        codes: &mut [u32],
        conditions: &[(f64, Option<usize>)],
        limit: f64,
    ) {
        let Some(ok) = self.names.iter().position(|n| n == "ok") else { return };
        // (every good status reads `ok`: `Updated` stands for them)
        let status = Status::Updated;
        let mut near = None;
        for (c, &(condition, out_of_reach)) in codes.iter_mut().zip(conditions) {
            if *c != ok as u32 {
                continue;
            }
            match SampleLabel::of(status, out_of_reach, condition, limit, 0) {
                SampleLabel::Status(s) if s != status => *c = self.code(s),
                SampleLabel::NearSingular => {
                    *c = *near.get_or_insert_with(|| {
                        self.names.push(SampleLabel::NearSingular.to_string());
                        (self.names.len() - 1) as u32
                    });
                }
                _ => {}
            }
        }
    }

    /// The labels of an array of [`Status::code`]s, which become the labels' numbers (in the
    /// order the labels first appear).
    pub(crate) fn of_codes(codes: &mut [u32]) -> Self {
        let mut labels = Labels::default();
        for c in codes.iter_mut() {
            // (`code` keeps the last status's number: a run of equal codes is one comparison each)
            *c = labels.code(Status::from_code(*c).unwrap_or(Status::Dimension));
        }
        labels
    }

    pub(crate) fn code(&mut self, status: Status) -> u32 {
        if let Some((s, c)) = self.last
            && s == status
        {
            return c;
        }
        let name = status.to_string();
        let c = match self.names.iter().position(|n| *n == name) {
            Some(i) => i as u32,
            None => {
                self.names.push(name);
                (self.names.len() - 1) as u32
            }
        };
        self.last = Some((status, c));
        c
    }

    /// numpy.asarray(names)[codes]: an array of strings (NumPy's `<U` of the longest label),
    /// written here as its UCS-4 bytes and viewed, not gathered by NumPy (a tenth of the time
    /// for 10^6 rows).
    pub(crate) fn array<'py>(&self, py: Python<'py>, codes: Vec<u32>) -> PyResult<Bound<'py, PyAny>> {
        let width = self.names.iter().map(|n| n.chars().count()).max().unwrap_or(0).max(1);
        let templates: Vec<Vec<u8>> = self
            .names
            .iter()
            .map(|n| {
                let mut t: Vec<u8> = n.chars().flat_map(|c| u32::from(c).to_le_bytes()).collect();
                t.resize(4 * width, 0);
                t
            })
            .collect();
        let mut bytes = Vec::with_capacity(codes.len() * 4 * width);
        for &c in &codes {
            match templates.get(c as usize) {
                Some(t) => bytes.extend_from_slice(t),
                None => return Err(ParakinError::new_err(format!("internal: status code {c} has no label"))),
            }
        }
        Array1::from_vec(bytes).into_pyarray(py).call_method1("view", (format!("<U{width}"),))
    }
}
