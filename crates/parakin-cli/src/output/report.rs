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
use parakin::math::Vector2;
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

/// The report as HTML text.
pub fn html(
    title: &str,
    robot: &Robot,
    summary: &Summary,
    plots: &[(String, String)],
    anim: &Animation,
) -> String {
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
    let bases = json_points(&robot.legs().iter().map(|l| l.base).collect::<Vec<_>>());
    let path = json_points(&anim.path.iter().map(|p| Vector2::new(p.0, p.1)).collect::<Vec<_>>());
    let rapids = format!(
        "[{}]",
        anim.rapids
            .iter()
            .map(|r| json_points(&r.iter().map(|p| Vector2::new(p.0, p.1)).collect::<Vec<_>>()))
            .collect::<Vec<_>>()
            .join(",")
    );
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
    let mut figures = String::new();
    for (name, svg) in plots {
        let _ = write!(
            figures,
            "<figure><figcaption>{}</figcaption>{}</figure>",
            escape(name),
            svg.trim_start_matches("<?xml version=\"1.0\" encoding=\"UTF-8\"?>")
        );
    }
    let (lo, hi) = robot.legs().iter().fold(
        (Vector2::new(f64::INFINITY, f64::INFINITY), Vector2::new(f64::NEG_INFINITY, f64::NEG_INFINITY)),
        |(lo, hi), l| (lo.inf(&l.base), hi.sup(&l.base)),
    );
    let pad = 0.1 * (hi - lo).norm().max(0.1);
    let view = format!(
        "{:.4} {:.4} {:.4} {:.4}",
        lo.x - pad,
        -(hi.y + pad),
        hi.x - lo.x + 2.0 * pad,
        hi.y - lo.y + 2.0 * pad
    );
    let platform_order: Vec<usize> = {
        // platform polygon: joints sorted by angle around E
        let mut idx: Vec<usize> = (0..n).collect();
        idx.sort_by(|&a, &b| {
            let (pa, pb) = (robot.legs()[a].platform, robot.legs()[b].platform);
            pa.y.atan2(pa.x).total_cmp(&pb.y.atan2(pb.x))
        });
        idx
    };
    format!(
        r##"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ font-family: sans-serif; margin: 1.5em; color: #222; max-width: 1100px; }}
table {{ border-collapse: collapse; margin: 1em 0; }} td, th {{ border: 1px solid #bbb; padding: 0.3em 0.6em; text-align: right; }}
th {{ background: #eee; }} td:first-child {{ text-align: left; }}
figure {{ margin: 1.5em 0; }} figcaption {{ font-weight: bold; margin-bottom: 0.3em; }}
figure svg {{ max-width: 100%; height: auto; }}
#anim {{ width: 600px; height: 600px; border: 1px solid #ccc; background: #fcfcfc; }}
.controls {{ margin: 0.5em 0; }} #slider {{ width: 420px; vertical-align: middle; }}
</style></head><body>
<h1>{title}</h1>
<h2>Summary</h2>
{table}
<h2>The robot moving</h2>
<svg id="anim" viewBox="{view}" xmlns="http://www.w3.org/2000/svg">
<g transform="scale(1,-1)">
<polygon id="frame" fill="none" stroke="#888" stroke-width="0.004"/>
<polyline id="path" fill="none" stroke="#1f77b4" stroke-width="0.003"/>
<g id="rapids" fill="none" stroke="#7f7f7f" stroke-width="0.003" stroke-dasharray="0.01 0.006"></g>
<polyline id="trace" fill="none" stroke="#d62728" stroke-width="0.003"/>
<g id="arms"></g>
<polygon id="platform" fill="#ffbf7f" fill-opacity="0.7" stroke="#b35900" stroke-width="0.004"/>
<circle id="centre" r="0.008" fill="#b35900"/>
</g></svg>
<div class="controls"><button id="play">Play</button> <input id="slider" type="range" min="0" value="0"> <span id="time">t = 0 s</span></div>
<h2>Plots</h2>
{figures}
<pre id="selftest"></pre>
<pre id="errors"></pre>
<script>
"use strict";
window.addEventListener("error", function (e) {{ document.getElementById("errors").textContent += "error: " + e.message + "\n"; }});
const FRAMES = {frames};
const BASES = {bases};
const PATH = {path};
const RAPIDS = {rapids};
const ORDER = {order:?};
const NS = "http://www.w3.org/2000/svg";
const pts = a => a.map(p => p[0] + "," + p[1]).join(" ");
document.getElementById("frame").setAttribute("points", pts(BASES));
document.getElementById("path").setAttribute("points", pts(PATH));
RAPIDS.forEach(function (r) {{
  const l = document.createElementNS(NS, "polyline"); l.setAttribute("points", pts(r));
  document.getElementById("rapids").appendChild(l);
}});
const arms = document.getElementById("arms");
const prox = [], dist = [];
BASES.forEach(function (a) {{
  const p = document.createElementNS(NS, "line"); p.setAttribute("stroke", "#2ca02c"); p.setAttribute("stroke-width", "0.008"); arms.appendChild(p); prox.push(p);
  const d = document.createElementNS(NS, "line"); d.setAttribute("stroke", "#9467bd"); d.setAttribute("stroke-width", "0.006"); arms.appendChild(d); dist.push(d);
  const m = document.createElementNS(NS, "rect"); m.setAttribute("x", a[0] - 0.015); m.setAttribute("y", a[1] - 0.015); m.setAttribute("width", 0.03); m.setAttribute("height", 0.03); m.setAttribute("fill", "#444"); arms.appendChild(m);
}});
const slider = document.getElementById("slider");
slider.max = FRAMES.length - 1;
function draw(k) {{
  const f = FRAMES[k];
  f.b.forEach(function (b, i) {{
    const a = BASES[i], c = f.c[i];
    prox[i].setAttribute("x1", a[0]); prox[i].setAttribute("y1", a[1]); prox[i].setAttribute("x2", b[0]); prox[i].setAttribute("y2", b[1]);
    dist[i].setAttribute("x1", b[0]); dist[i].setAttribute("y1", b[1]); dist[i].setAttribute("x2", c[0]); dist[i].setAttribute("y2", c[1]);
  }});
  document.getElementById("platform").setAttribute("points", pts(ORDER.map(i => f.c[i])));
  const e = document.getElementById("centre"); e.setAttribute("cx", f.e[0]); e.setAttribute("cy", f.e[1]);
  document.getElementById("trace").setAttribute("points", pts(FRAMES.slice(0, k + 1).map(g => g.e)));
  document.getElementById("time").textContent = "t = " + f.t.toFixed(3) + " s";
  slider.value = k;
}}
let playing = false, last = null, k = 0;
function tick(now) {{
  if (!playing) return;
  if (last !== null) {{
    const t = FRAMES[k].t + (now - last) / 1000;
    while (k < FRAMES.length - 1 && FRAMES[k + 1].t <= t) k++;
    if (k >= FRAMES.length - 1) {{ playing = false; document.getElementById("play").textContent = "Play"; }}
  }}
  last = now; draw(k);
  if (playing) requestAnimationFrame(tick);
}}
document.getElementById("play").addEventListener("click", function () {{
  playing = !playing; this.textContent = playing ? "Pause" : "Play"; last = null;
  if (playing) {{ if (k >= FRAMES.length - 1) k = 0; requestAnimationFrame(tick); }}
}});
slider.addEventListener("input", function () {{ k = +slider.value; draw(k); }});
draw(0);
if (location.hash === "#selftest") {{
  const before = document.getElementById("platform").getAttribute("points");
  slider.value = String(Math.floor((FRAMES.length - 1) / 2));
  slider.dispatchEvent(new Event("input"));
  const after = document.getElementById("platform").getAttribute("points");
  const moved = before !== after;
  document.getElementById("selftest").textContent = (moved ? "ok" : "FAIL") + " frames=" + FRAMES.length + " moved=" + moved + " time=" + document.getElementById("time").textContent;
}}
</script>
</body></html>
"##,
        title = escape(title),
        order = platform_order,
    )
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
