//! The HTML report: one self-contained file (no network, everything inlined) with the summary
//! table, the plots as inline SVG, and an animation of the robot — frame, drives, all arms,
//! platform, the path and the trace — with play/pause and a time slider, in plain SVG and
//! JavaScript. Opened with `#selftest` it moves its own slider and writes the outcome into
//! `<pre id="selftest">` (the browser test reads it).

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;
use parakin::Robot;
use parakin::kinematics::leg_ik;
use parakin::nalgebra::Vector2;
use parakin::simulation::Summary;

use super::write_atomic;

/// What the animation shows.
#[derive(Debug, Clone)]
pub struct Animation {
    /// Times \[s\].
    pub t: Vec<f64>,
    /// Poses of the robot to draw (the plant's true poses).
    pub poses: Vec<parakin::Pose>,
    /// The desired path in the plane.
    pub path: Vec<(f64, f64)>,
    /// Its rapid (G0) stretches, drawn apart from the cutting moves.
    pub rapids: Vec<Vec<(f64, f64)>>,
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

fn json_points(points: &[Vector2<f64>]) -> String {
    let mut s = String::from("[");
    for (i, p) in points.iter().enumerate() {
        if i > 0 {
            s.push(',');
        }
        let _ = write!(s, "[{:.6},{:.6}]", p.x, p.y);
    }
    s.push(']');
    s
}

/// The report as HTML text: the template filled with the summary table, the plots, and the
/// animation's data.
pub fn html(
    title: &str,
    robot: &Robot,
    summary: &Summary,
    plots: &[(String, String)],
    anim: &Animation,
) -> String {
    let frames = frames_json(robot, anim);
    let bases = json_points(&robot.legs().iter().map(|l| l.base).collect::<Vec<_>>());
    let path = path_json(robot, &anim.path);
    let rapids = format!(
        "[{}]",
        anim.rapids
            .iter()
            .map(|r| json_points(&r.iter().map(|p| Vector2::new(p.0, p.1)).collect::<Vec<_>>()))
            .collect::<Vec<_>>()
            .join(",")
    );
    let table = summary_table(summary);
    let figures = figures_html(plots);
    let view = view_box(robot);
    let platform_order = platform_order(robot);
    fill(
        REPORT_TEMPLATE,
        &[
            ("title", escape(title).as_str()),
            ("table", table.as_str()),
            ("view", view.as_str()),
            ("figures", figures.as_str()),
            ("frames", frames.as_str()),
            ("bases", bases.as_str()),
            ("path", path.as_str()),
            ("rapids", rapids.as_str()),
            ("order", format!("{platform_order:?}").as_str()),
        ],
    )
}

/// The animation's frames as JSON, at most 800: per frame its time, the platform's pose and the
/// legs' joints B and C (at the base where a leg cannot reach the pose).
fn frames_json(robot: &Robot, anim: &Animation) -> String {
    let n = robot.n_legs();
    // At most 800 frames.
    let stride = anim.t.len().div_ceil(800).max(1);
    let mut frames = String::from("[");
    let mut first = true;
    for (k, (t, x)) in anim.t.iter().zip(&anim.poses).enumerate().step_by(stride) {
        let _ = k;
        let mut b = Vec::with_capacity(n);
        let mut c = Vec::with_capacity(n);
        for i in 0..n {
            match leg_ik(robot, i, x) {
                Ok(ik) => {
                    b.push(ik.b);
                    c.push(ik.c);
                }
                Err(_) => {
                    b.push(robot.legs()[i].base);
                    c.push(robot.legs()[i].base);
                }
            }
        }
        if !first {
            frames.push(',');
        }
        first = false;
        let _ = write!(
            frames,
            "{{\"t\":{t:.6},\"e\":[{:.6},{:.6}],\"psi\":{:.6},\"b\":{},\"c\":{}}}",
            x.x,
            x.y,
            x.z,
            json_points(&b),
            json_points(&c)
        );
    }
    frames.push(']');
    frames
}

/// The desired path as JSON, as the 600 px animation can show it (Douglas–Peucker within a
/// quarter pixel).
fn path_json(robot: &Robot, path: &[(f64, f64)]) -> String {
    let extent = robot
        .legs()
        .iter()
        .flat_map(|a| robot.legs().iter().map(move |b| (a.base - b.base).norm()))
        .fold(0.1, f64::max)
        * 1.2;
    let per_px = extent / 600.0;
    let drawn = crate::output::plots::decimate(path, 600, per_px, per_px);
    json_points(&drawn.iter().map(|p| Vector2::new(p.0, p.1)).collect::<Vec<_>>())
}

/// The summary as an HTML table, a row per estimator, then the tracking error where there is one.
fn summary_table(summary: &Summary) -> String {
    let mut table = String::from(
        "<table><tr><th>estimator</th><th>max |e| vs true<br>x, y [mm]</th><th>psi [mrad]</th><th>RMS vs true<br>x, y [mm]</th><th>psi [mrad]</th><th>max |e| vs desired<br>x, y [mm]</th><th>psi [mrad]</th><th>mean step [ns]</th><th>worst step [ns]</th><th>flagged</th></tr>",
    );
    for e in &summary.estimators {
        let d = e.max_error_desired.map_or_else(
            || "<td>-</td><td>-</td>".to_string(),
            |d| format!("<td>{:.4}, {:.4}</td><td>{:.4}</td>", d[0] * 1e3, d[1] * 1e3, d[2] * 1e3),
        );
        let _ = write!(
            table,
            "<tr><td>{}</td><td>{:.4}, {:.4}</td><td>{:.4}</td><td>{:.4}, {:.4}</td><td>{:.4}</td>{d}<td>{:.0}</td><td>{:.0}</td><td>{}</td></tr>",
            escape(&e.name),
            e.max_error_true[0] * 1e3,
            e.max_error_true[1] * 1e3,
            e.max_error_true[2] * 1e3,
            e.rms_error_true[0] * 1e3,
            e.rms_error_true[1] * 1e3,
            e.rms_error_true[2] * 1e3,
            e.mean_step_ns,
            e.worst_step_ns,
            e.flagged
        );
    }
    table.push_str("</table>");
    // a scenario with faults: how long each estimator took to notice, and what it did then
    for e in &summary.estimators {
        let (Some(err), name) = (&e.max_error_after_fault, escape(&e.name)) else { continue };
        match e.fault_detected_after {
            Some(t) => {
                let isolated =
                    e.isolated_drive.map_or_else(String::new, |d| format!(", drive q{d} isolated"));
                let _ = write!(
                    table,
                    "<p>Fault: {name} detected it {:.1} ms after it began{isolated}; from then, max error x {:.4} mm, y {:.4} mm, psi {:.4} mrad.</p>",
                    t * 1e3,
                    err[0] * 1e3,
                    err[1] * 1e3,
                    err[2] * 1e3
                );
            }
            None => {
                let _ = write!(
                    table,
                    "<p>Fault: {name} did not detect it; from its start, max error x {:.4} mm, y {:.4} mm, psi {:.4} mrad.</p>",
                    err[0] * 1e3,
                    err[1] * 1e3,
                    err[2] * 1e3
                );
            }
        }
    }
    if let Some(t) = summary.max_tracking_error {
        let _ = write!(
            table,
            "<p>Tracking error (true vs desired): max x {:.4} mm, y {:.4} mm, psi {:.4} mrad. Torque saturations per drive: {:?}. {} periods of Ts = {} s.</p>",
            t[0] * 1e3,
            t[1] * 1e3,
            t[2] * 1e3,
            summary.saturations,
            summary.steps,
            summary.ts
        );
    }
    table
}

/// The plots (title, SVG text) as captioned figures, their SVG inline.
fn figures_html(plots: &[(String, String)]) -> String {
    let mut figures = String::new();
    for (name, svg) in plots {
        let _ = write!(
            figures,
            "<figure><figcaption>{}</figcaption>{}</figure>",
            escape(name),
            svg.trim_start_matches("<?xml version=\"1.0\" encoding=\"UTF-8\"?>")
        );
    }
    figures
}

/// The animation's SVG viewBox: the base joints' bounding box, padded, with y up.
fn view_box(robot: &Robot) -> String {
    let (lo, hi) = robot.legs().iter().fold(
        (Vector2::new(f64::INFINITY, f64::INFINITY), Vector2::new(f64::NEG_INFINITY, f64::NEG_INFINITY)),
        |(lo, hi), l| (lo.inf(&l.base), hi.sup(&l.base)),
    );
    let pad = 0.1 * (hi - lo).norm().max(0.1);
    format!(
        "{:.4} {:.4} {:.4} {:.4}",
        lo.x - pad,
        -(hi.y + pad),
        hi.x - lo.x + 2.0 * pad,
        hi.y - lo.y + 2.0 * pad
    )
}

/// The platform polygon's corners: the legs' platform joints sorted by angle around E.
fn platform_order(robot: &Robot) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..robot.n_legs()).collect();
    idx.sort_by(|&a, &b| {
        let (pa, pb) = (robot.legs()[a].platform, robot.legs()[b].platform);
        pa.y.atan2(pa.x).total_cmp(&pb.y.atan2(pb.x))
    });
    idx
}

/// The report page: HTML, CSS and the animation's script, with `{{name}}` where [`html`] puts
/// its data.
const REPORT_TEMPLATE: &str = include_str!("../../assets/report.html");

/// `template` with every `{{name}}` replaced by its value, in one pass (a value is never read
/// again, so data that happens to contain braces stays as it is).
fn fill(template: &str, values: &[(&str, &str)]) -> String {
    let mut out = String::with_capacity(template.len() + values.iter().map(|(_, v)| v.len()).sum::<usize>());
    let mut rest = template;
    while let Some(open) = rest.find("{{") {
        out.push_str(&rest[..open]);
        let after = &rest[open + 2..];
        match after
            .find("}}")
            .and_then(|close| values.iter().find(|(n, _)| *n == &after[..close]).map(|v| (close, v)))
        {
            Some((close, (_, value))) => {
                out.push_str(value);
                rest = &after[close + 2..];
            }
            None => {
                out.push_str("{{");
                rest = after;
            }
        }
    }
    out.push_str(rest);
    out
}

/// Writes the report to `path`, atomically.
pub fn write_report(
    path: &Path,
    title: &str,
    robot: &Robot,
    summary: &Summary,
    plots: &[(String, String)],
    anim: &Animation,
) -> Result<()> {
    let text = html(title, robot, summary, plots, anim);
    write_atomic(path, |w| Ok(w.write_all(text.as_bytes())?))
}
