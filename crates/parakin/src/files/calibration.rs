//! Self-calibration's files: the logged drive readings it reads (one or more joints files, each a
//! recording of its own) and the two files it writes, the calibrated robot file (with a header
//! saying where it came from) and the suggested exciting motion as a path file.

use std::fmt::Write as _;
use std::path::Path;

use super::table::{CsvRows, TableError};
use crate::Robot;
use crate::calibration::{Identification, Suggestion};

/// Logged drive readings of one or more files, row by row, and where each sample came from.
#[derive(Debug, Clone, Default)]
pub struct Readings {
    /// The readings, n a sample \[rad\] (as the encoders read them).
    pub readings: Vec<f64>,
    /// The samples where a file (a recording) begins.
    pub starts: Vec<usize>,
    /// Per sample: the file's index and the line.
    origin: Vec<(usize, u64)>,
    /// The files, as named.
    pub files: Vec<String>,
}

impl Readings {
    /// The drive columns `q1..qn` of every file in `inputs`, for `robot`.
    ///
    /// # Errors
    /// A [`TableError`]: a file that cannot be read, a column missing or beyond the robot's drives,
    /// a reading that is not a finite number, a file without samples.
    pub fn read(inputs: &[&Path], robot: &Robot) -> Result<Self, TableError> {
        let mut log = Readings::default();
        for (f, path) in inputs.iter().enumerate() {
            let mut rows = CsvRows::open(path)?;
            let cols = rows.drive_columns(robot)?;
            log.starts.push(log.origin.len());
            while rows.next_row()? {
                for c in &cols {
                    log.readings.push(rows.finite(c)?);
                }
                log.origin.push((f, rows.line()));
            }
            if rows.rows() == 0 {
                return Err(TableError::NoSamples { file: rows.file.clone() });
            }
            log.files.push(rows.file.clone());
        }
        Ok(log)
    }

    /// The file (as named) and the line of sample `sample` (0-based over all the files).
    #[must_use]
    pub fn origin_of(&self, sample: usize) -> Option<(&str, u64)> {
        let &(f, line) = self.origin.get(sample)?;
        Some((self.files.get(f)?.as_str(), line))
    }
}

/// The calibrated robot file: a header saying what it was identified from (the samples of
/// `files`, the residuals, the condition number, what was kept at its nominal value), then the
/// robot as a robot file.
#[must_use]
pub fn calibrated_robot_file(id: &Identification, files: &[String]) -> String {
    let r = &id.report;
    let mut text = String::new();
    // (writing into a String cannot fail)
    let _ =
        writeln!(text, "# parakin calibrate: identified from {} samples of {}", r.samples, files.join(", "));
    let _ = writeln!(
        text,
        "# residual RMS {:.3e} rad before, {:.3e} rad after; condition number {:.1}",
        r.residual_rms_before, r.residual_rms_after, r.condition.number
    );
    let _ =
        writeln!(text, "# kept at the nominal values (what drive angles cannot see): {}", r.fixed.join(", "));
    text.push_str(&id.robot.to_toml());
    text
}

/// The suggested exciting motion as a path file, its first comment line `title` (what made it:
/// the front end's command), then what the motion is and how to plan it.
#[must_use]
pub fn suggested_path_file(title: &str, s: &Suggestion) -> String {
    let e = &s.excitation;
    let mut t = String::new();
    let _ = writeln!(t, "# {title}");
    let _ = writeln!(
        t,
        "# A motion that excites every identifiable parameter: a 5 x 5 grid of positions (±{:.3} m about",
        s.reach
    );
    let _ = writeln!(
        t,
        "# home), the platform turned at each to 80 % of its orientation range there, alternately."
    );
    let _ = writeln!(
        t,
        "# Identification condition number {:.1}; the least determined combination's standard deviation",
        e.condition
    );
    let _ = writeln!(
        t,
        "# is {:.0} x the encoders' noise / sqrt(samples). Plan it with a Ts of 0.004 s or coarser: samples a few",
        e.worst_std_per_noise * (s.poses.len() as f64).sqrt()
    );
    let _ = writeln!(t, "# encoder counts apart keep the quantisation errors independent.");
    let start = s.waypoints[0];
    let _ = writeln!(t, "start = [{:?}, {:?}, {:?}]", start.x, start.y, start.z);
    t.push_str("[limits]\nspeed = 0.1\naccel = 1.0\nomega = 1.0\nalpha = 5.0\n");
    for w in &s.waypoints[1..] {
        let _ = writeln!(
            t,
            "\n[[segment]]\nkind = \"line\"\nto = [{:?}, {:?}]\npsi_end = {:?}\nspeed = 0.1",
            w.x, w.y, w.z
        );
    }
    t
}
