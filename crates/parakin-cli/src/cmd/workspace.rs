//! `parakin workspace`: the reachable region with a heat map of log10 of the condition number at
//! one orientation, and the range of reachable, well-conditioned orientations over the plane, with
//! a planned path on top when `--path` is given.

use anyhow::{Context, Result, bail};
use parakin::kinematics::workspace_map_blocks;
use parakin::trajectory::{Limits, Plan};
use plotters::prelude::*;

use crate::cli::WorkspaceArgs;
use crate::output::plots::{HeatMap, Overlay, heat_map, write_png_atomic};
use crate::output::write_atomic;

/// The finest grid an SVG map is drawn at (cells a side); PNG takes up to 2000.
const MAX_SVG_RESOLUTION: usize = 400;

/// The most cells a side a map is drawn with: a panel's plot area is about 540 pixels wide, so
/// a finer grid is drawn a block of grid points a cell, the worst of them
/// ([`workspace_map_blocks`]), and its memory stays that of 500 x 500 cells.
const MAX_DRAWN_CELLS: usize = 500;

/// Runs `parakin workspace`.
pub fn run(args: &WorkspaceArgs) -> Result<()> {
    let most = parakin::kinematics::MAX_MAP_RESOLUTION;
    if args.resolution < 2 || args.resolution > most {
        bail!("--resolution must be between 2 and {most}, got {}", args.resolution);
    }
    parakin::direct::max_condition(args.max_condition).map_err(super::option_error)?;
    if !(1..=3600).contains(&args.psi_samples) {
        bail!(
            "--psi-samples must be between 1 and 3600 (the orientations scanned at each point), got {}",
            args.psi_samples
        );
    }
    if !args.psi.is_finite() {
        bail!("--psi must be a finite angle [rad], got {}", args.psi);
    }
    let ext = args.output.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
    if !matches!(ext.as_deref(), Some("svg" | "png")) {
        bail!("--output {}: the map is written as SVG (*.svg) or PNG (*.png)", args.output.display());
    }
    // an SVG draws a rectangle a cell (three maps of them): 2000 x 2000 made 690 MB in 105 s
    if ext.as_deref() == Some("svg") && args.resolution > MAX_SVG_RESOLUTION {
        bail!(
            "--resolution {} draws {} cells into an SVG (at most {MAX_SVG_RESOLUTION} a side, about 28 MB): write a PNG (--output {}) for a finer map",
            args.resolution,
            args.resolution * args.resolution * 3,
            args.output.with_extension("png").display()
        );
    }
    let robot = crate::load_robot(&args.robot)?;
    let rows = args.resolution.max(2);
    let progress = crate::output::progress::bar(robot.name(), rows as u64, "rows");
    let block = args.resolution.div_ceil(MAX_DRAWN_CELLS);
    let (map, reachable) = workspace_map_blocks(
        &robot,
        args.psi,
        args.resolution,
        block,
        args.psi_samples.max(1),
        args.max_condition,
        &|| {
            progress.inc(1);
        },
    );
    progress.finish();
    let mut overlay = Vec::new();
    if let Some(p) = &args.path {
        if !(args.scale.is_finite() && args.scale > 0.0) {
            bail!("--scale must be a positive number, got {}", args.scale);
        }
        let origin = args.origin;
        let spec = super::plan::read_path(p, robot.home(), origin, args.scale, Limits::default())?;
        let plan = Plan::new(&spec, 0.01).with_context(|| p.to_string())?;
        overlay.push((
            format!("path {p}"),
            plan.samples().iter().map(|s| (s.pose.x, s.pose.y)).collect::<Vec<_>>(),
        ));
    }
    let log_cond: Vec<Vec<f64>> =
        map.condition.iter().map(|r| r.iter().map(|c| c.map_or(f64::NAN, f64::log10)).collect()).collect();
    let range_deg: Vec<Vec<f64>> = map
        .orientation_range
        .iter()
        .map(|r| r.iter().map(|v| if *v > 0.0 { v.to_degrees() } else { f64::NAN }).collect())
        .collect();
    let top = args.max_condition.log10();
    let title_c = format!("condition number at psi = {} rad", parakin::Readable(args.psi));
    // what the second map measures, on the map itself: of the whole turn, the orientations at
    // which the point is reached with a condition number at most --max-condition
    let title_r = format!(
        "orientation range: psi of [-180, 180) deg with condition <= {} ({} sampled)",
        args.max_condition, args.psi_samples
    );
    let maps = Maps {
        name: robot.name().to_string(),
        title_c,
        title_r,
        xs: map.xs.clone(),
        ys: map.ys.clone(),
        log_cond,
        range_deg,
        top,
        overlay,
        bases: robot.legs().iter().map(|l| (l.base.x, l.base.y)).collect(),
    };
    crate::output::plots::ensure_fonts();
    let size = (1400, 760);
    if args.output.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")) {
        write_png_atomic(&args.output, size, |root| draw(root, &maps))?;
    } else {
        let mut s = String::new();
        draw(SVGBackend::with_string(&mut s, size).into_drawing_area(), &maps)?;
        write_atomic(&args.output, |w| Ok(w.write_all(s.as_bytes())?))?;
    }
    eprintln!(
        "workspace: {} of {} grid points reachable at psi = {}{}",
        reachable,
        args.resolution * args.resolution,
        parakin::Readable(args.psi),
        if block > 1 {
            format!(" (drawn {block} x {block} points a cell, the worst of them)")
        } else {
            String::new()
        }
    );
    Ok(())
}

struct Maps {
    name: String,
    title_c: String,
    title_r: String,
    xs: Vec<f64>,
    ys: Vec<f64>,
    log_cond: Vec<Vec<f64>>,
    range_deg: Vec<Vec<f64>>,
    top: f64,
    overlay: Vec<(String, Vec<(f64, f64)>)>,
    bases: Vec<(f64, f64)>,
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, plotters::coord::Shift>, m: &Maps) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).context("plot")?;
    let root = root
        .titled(&format!("Workspace of robot '{}' (grey: out of reach)", m.name), ("sans-serif", 22))
        .context("plot")?;
    let (a, b) = root.split_horizontally(root.dim_in_pixel().0 / 2);
    let overlay = Overlay { paths: &m.overlay, bases: &m.bases };
    let conditions = HeatMap {
        title: &m.title_c,
        xs: &m.xs,
        ys: &m.ys,
        values: &m.log_cond,
        scale: (0.0, m.top),
        legend: &format!("log10, 0 to {:.1}", m.top),
    };
    heat_map(&a, &conditions, &overlay)?;
    let orientations = HeatMap {
        title: &m.title_r,
        xs: &m.xs,
        ys: &m.ys,
        values: &m.range_deg,
        scale: (0.0, 360.0),
        legend: "degrees, 0 to 360",
    };
    heat_map(&b, &orientations, &overlay)?;
    root.present().context("plot")?;
    Ok(())
}
