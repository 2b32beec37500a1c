//! `_simulate`, the native part of `parakin.simulate`: a scenario run in Rust with the GIL
//! released, its records kept as columns ([`Columns`]) and handed to NumPy.

use std::path::PathBuf;
use std::sync::Arc;

use numpy::IntoPyArray;
use numpy::ndarray::Array1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::to_array;
use crate::errors::{ParakinError, ScenarioError, any_err, lib_err};
use crate::interrupt::interrupted;
use crate::labels::Labels;

/// Collects a simulation's records as columns.
#[derive(Debug, Default)]
struct Columns {
    t: Vec<f64>,
    desired: Vec<f64>,
    plant: Vec<f64>,
    velocity: Vec<f64>,
    q: Vec<f64>,
    dq: Vec<f64>,
    torque: Vec<f64>,
    estimates: Vec<Vec<f64>>,
    codes: Vec<Vec<u32>>,
    labels: Vec<Labels>,
}

impl parakin::simulation::Sink for Columns {
    fn record(&mut self, r: &parakin::simulation::Record<'_>) {
        self.t.push(r.t);
        match r.desired {
            Some(d) => self.desired.extend_from_slice(&[d.pose.x, d.pose.y, d.pose.z]),
            None => self.desired.extend_from_slice(&[f64::NAN; 3]),
        }
        let (p, v) = (r.plant.pose, r.plant.velocity);
        self.plant.extend_from_slice(&[p.x, p.y, p.z]);
        self.velocity.extend_from_slice(&[v.x, v.y, v.z]);
        self.q.extend_from_slice(r.q);
        self.dq.extend_from_slice(r.dq);
        self.torque.extend_from_slice(r.torques);
        for (i, (x, status)) in r.estimates.iter().enumerate() {
            self.estimates[i].extend_from_slice(&[x.x, x.y, x.z]);
            let c = self.labels[i].code(*status);
            self.codes[i].push(c);
        }
    }
}

/// Runs a scenario (the native part of `parakin.simulate`): `text` is the scenario file's
/// text, `origin_name` names it, `base` resolves its file names; `max_periods` bounds the arrays
/// kept.
#[pyfunction]
#[pyo3(signature = (text, origin_name, base, max_periods = parakin::trajectory::SAMPLE_BUDGET))]
pub(crate) fn _simulate<'py>(
    py: Python<'py>,
    text: &str,
    origin_name: &str,
    base: PathBuf,
    max_periods: u64,
) -> PyResult<Bound<'py, PyDict>> {
    // the G-code reader's notes on the scenario's path: Python warnings (in `parakin.simulate`)
    let mut notes = Vec::new();
    let scenario = parakin::files::load_scenario(
        text,
        origin_name,
        &base,
        parakin::files::Overrides::default(),
        &mut |w| notes.push(w),
    )
    .map_err(|e| any_err(&e))?;
    let scenario = Arc::new(scenario);
    let n = scenario.model.n_legs();
    let mut sim =
        parakin::simulation::Simulation::new(scenario.clone()).map_err(|e| lib_err(origin_name, &e))?;
    let names = sim.names().to_vec();
    let k = names.len();
    let name = origin_name.to_string();
    let periods = sim.steps().saturating_add(1);
    if periods > max_periods {
        return Err(ScenarioError::new_err(format!(
            "{name}: {periods} control periods (duration / ts) is more than max_periods = {max_periods}: a shorter duration, a larger ts, or a larger max_periods (the command `parakin simulate` streams any length to files)"
        )));
    }
    let (cols, summary) = py.detach(move || -> PyResult<(Columns, parakin::simulation::Summary)> {
        let mut c = Columns {
            estimates: vec![Vec::new(); k],
            codes: vec![Vec::new(); k],
            labels: (0..k).map(|_| Labels::default()).collect(),
            ..Columns::default()
        };
        let steps = sim.steps();
        let fail = |e: parakin::Error| lib_err(&name, &e);
        for j in 0..=steps {
            sim.control(j, &mut c).map_err(fail)?;
            if j < steps {
                sim.advance(j).map_err(fail)?;
            }
            if j % 4096 == 4095 {
                interrupted()?;
            }
        }
        Ok((c, sim.summary()))
    })?;
    let rows = cols.t.len();
    let d = PyDict::new(py);
    d.set_item("names", names.clone())?;
    d.set_item("notes", notes)?;
    d.set_item("t", Array1::from_vec(cols.t).into_pyarray(py))?;
    d.set_item("desired", to_array(py, cols.desired, rows, 3, false)?)?;
    d.set_item("plant", to_array(py, cols.plant, rows, 3, false)?)?;
    d.set_item("plant_velocity", to_array(py, cols.velocity, rows, 3, false)?)?;
    d.set_item("q", to_array(py, cols.q, rows, n, false)?)?;
    d.set_item("dq", to_array(py, cols.dq, rows, n, false)?)?;
    d.set_item("torque", to_array(py, cols.torque, rows, n, false)?)?;
    let estimates = PyDict::new(py);
    let status = PyDict::new(py);
    for (i, ((e, codes), labels)) in cols.estimates.into_iter().zip(cols.codes).zip(&cols.labels).enumerate()
    {
        estimates.set_item(&names[i], to_array(py, e, rows, 3, false)?)?;
        status.set_item(&names[i], labels.array(py, codes)?)?;
    }
    d.set_item("estimates", estimates)?;
    d.set_item("status", status)?;
    let json = serde_json::to_string(&summary).map_err(|e| ParakinError::new_err(e.to_string()))?;
    d.set_item("summary_json", json)?;
    Ok(d)
}
