//! What the outputs show: the SVG plots, the HTML report (in a browser where there is one), the
//! workspace maps (`parakin workspace`) and its progress line on a terminal.

use std::process::Command;

use crate::common::{fails, main_job, ok, parakin, read_csv, tmp};

#[test]
fn rapids_and_feeds_are_drawn_apart() {
    let d = tmp();
    let p = d.path();
    std::fs::write(p.join("part.ngc"), "G21 G90\nG0 X10 Y0\nG1 X10 Y10 F1200\nG0 X0 Y10\nG1 X0 Y0\nM30\n")
        .unwrap();
    std::fs::write(
        p.join("s.toml"),
        "robot = \"paper\"\nduration = 1.5\nts = 0.002\npath = \"part.ngc\"\n[controller]\nkind = \"pd\"\n[[estimator]]\nmethod = \"newton\"\n",
    )
    .unwrap();
    ok(&parakin(&["simulate", "s.toml", "--output", "out"], p));
    let svg = std::fs::read_to_string(p.join("out/path.svg")).unwrap();
    // the rapids: dashed (many short strokes), grey (127, 127, 127); the cuts solid in the first
    // colour (the legend's text is drawn as glyph paths, so it is not read here)
    assert!(svg.matches("stroke=\"#7F7F7F\"").count() > 10, "dashed grey rapids");
    assert!(svg.contains("stroke=\"#1F77B4\""), "solid cuts");
    // each estimator has one colour in every plot: newton the palette's third, feedback its fourth
    std::fs::write(
        p.join("s2.toml"),
        "robot = \"paper\"\nduration = 1.5\nts = 0.002\npath = \"part.ngc\"\n[controller]\nkind = \"pd\"\n[[estimator]]\nmethod = \"newton\"\n[[estimator]]\nmethod = \"feedback\"\n",
    )
    .unwrap();
    ok(&parakin(&["simulate", "s2.toml", "--output", "out2"], p));
    for plot in ["path.svg", "errors.svg", "tracking.svg"] {
        let svg = std::fs::read_to_string(p.join("out2").join(plot)).unwrap();
        for color in ["#2CA02C", "#FF7F0E"] {
            assert!(svg.contains(&format!("stroke=\"{color}\"")), "{plot}: {color}");
        }
    }
    let html = std::fs::read_to_string(p.join("out/report.html")).unwrap();
    // the RMS column has psi too: max x,y | psi | RMS x,y | psi | max vs desired x,y | psi
    let header = html.split("<table><tr>").nth(1).unwrap().split("</tr>").next().unwrap();
    assert_eq!(header.matches("psi [mrad]").count(), 3, "{header}");
    let rapids = html.split("const RAPIDS = ").nth(1).unwrap().split(';').next().unwrap();
    assert!(
        rapids.starts_with("[[[") && rapids.matches("]],[[").count() >= 1,
        "two rapid stretches: {}",
        &rapids[..rapids.len().min(80)]
    );
}

/// The points of every `<polyline points="...">` of an SVG, as counts.
fn polyline_counts(svg: &str) -> Vec<usize> {
    svg.split("<polyline")
        .skip(1)
        .filter_map(|p| p.split("points=\"").nth(1))
        .map(|p| p.split('"').next().unwrap_or("").split_whitespace().count())
        .collect()
}

#[test]
fn plots_are_valid_and_carry_their_data() {
    let dir = main_job().join("out/sim");
    let d = tmp();
    let p = d.path();
    let samples = read_csv(&dir.join("true.csv")).1.len();
    for f in ["path.svg", "kinematics.svg", "errors.svg", "tracking.svg", "drives.svg"] {
        let svg = std::fs::read_to_string(dir.join(f)).unwrap();
        assert!(svg.trim_start().starts_with("<svg") && svg.trim_end().ends_with("</svg>"), "{f}");
        let labels: &[&str] = if f == "path.svg" { &["x [m]", "y [m]"] } else { &["t [s]"] };
        for label in labels {
            assert!(svg.contains(label), "{f}: axis label {label}");
        }
        let counts = polyline_counts(&svg);
        assert!(
            counts.iter().filter(|&&c| c == samples).count() >= 3,
            "{f}: polylines with every sample: {counts:?} (samples {samples})"
        );
    }
    let errors = std::fs::read_to_string(dir.join("errors.svg")).unwrap();
    for name in ["newton", "feedforward", "feedback", "[mm]", "[mrad]"] {
        assert!(errors.contains(name), "legend/unit {name}");
    }
    // The report is self-contained: no external resource.
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    for bad in ["src=\"http", "href=\"http", "<script src", "<link"] {
        assert!(!html.contains(bad), "report references {bad}");
    }
    assert!(html.contains("id=\"slider\"") && html.contains("id=\"play\""));
    // PNG: the workspace map.
    ok(&parakin(
        &[
            "workspace",
            "--robot",
            "paper",
            "--path",
            "demo",
            "--resolution",
            "30",
            "--psi-samples",
            "12",
            "--output",
            "w.png",
        ],
        p,
    ));
    let png = std::fs::read(p.join("w.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(u32::from_be_bytes([png[16], png[17], png[18], png[19]]), 1400, "IHDR width");
    ok(&parakin(
        &["workspace", "--robot", "paper", "--resolution", "20", "--psi-samples", "8", "--output", "w.svg"],
        p,
    ));
    let svg = std::fs::read_to_string(p.join("w.svg")).unwrap();
    assert!(
        svg.contains("orientation range") && svg.matches("<rect").count() >= 2 * 400,
        "a cell per grid point in each map"
    );
    fails(
        &parakin(&["workspace", "--robot", "paper", "--resolution", "1", "--output", "x.svg"], p),
        &["--resolution"],
    );
    // an SVG's grid is capped (a rectangle a cell: 2000 a side made 690 MB); a PNG takes it
    fails(
        &parakin(&["workspace", "--robot", "paper", "--resolution", "2000", "--output", "x.svg"], p),
        &["--resolution 2000", "write a PNG (--output x.png)"],
    );
    assert!(!p.join("x.svg").exists());
    // finer than a panel's pixels, a PNG map is drawn in blocks, the worst of each, and says so
    // (the grid's points all counted): memory stays that of the drawn cells (plan_memory.rs)
    let out = parakin(
        &[
            "workspace",
            "--robot",
            "paper",
            "--resolution",
            "1001",
            "--psi-samples",
            "1",
            "--output",
            "fine.png",
        ],
        p,
    );
    ok(&out);
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(
        said.contains("of 1002001 grid points reachable")
            && said.contains("(drawn 3 x 3 points a cell, the worst of them)"),
        "{said}"
    );
    assert_eq!(&std::fs::read(p.join("fine.png")).unwrap()[..8], b"\x89PNG\r\n\x1a\n");
}

fn chromium() -> Option<std::path::PathBuf> {
    if let Ok(p) = std::env::var("CHROMIUM") {
        return Some(p.into());
    }
    ["/usr/bin/chromium", "/usr/bin/chromium-browser", "/usr/bin/google-chrome"]
        .iter()
        .map(std::path::PathBuf::from)
        .find(|p| p.exists())
}

/// (Ignored, with the reason, where no Chromium is installed: build.rs; where
/// PARAKIN_REQUIRE_BROWSER is set, as in CI, it runs, and fails without one.)
#[test]
#[cfg_attr(no_chromium, ignore = "Chromium is not installed (apt-get install chromium)")]
fn report_works_in_a_browser() {
    let browser =
        chromium().expect("no Chromium found (PARAKIN_REQUIRE_BROWSER is set, or CHROMIUM names none)");
    let report = main_job().join("out/rt/report.html");
    let url = format!("file://{}#selftest", report.display());
    let profile = tempfile::tempdir().unwrap();
    let flags = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--enable-logging=stderr",
        "--v=0",
    ];
    let out = Command::new(&browser)
        .args(flags)
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .args(["--virtual-time-budget=5000", "--dump-dom", &url])
        .output()
        .expect("chromium runs");
    let dom = String::from_utf8_lossy(&out.stdout);
    let log = String::from_utf8_lossy(&out.stderr);
    // The page moved its slider and the robot moved with it.
    let selftest =
        dom.split("<pre id=\"selftest\">").nth(1).and_then(|s| s.split("</pre>").next()).unwrap_or("");
    assert!(selftest.starts_with("ok ") && selftest.contains("moved=true"), "selftest: {selftest:?}\n{log}");
    let errors =
        dom.split("<pre id=\"errors\">").nth(1).and_then(|s| s.split("</pre>").next()).unwrap_or("?");
    assert_eq!(errors, "", "script errors in the page");
    let console_errors: Vec<&str> = log
        .lines()
        .filter(|l| l.contains("CONSOLE") && (l.contains("Uncaught") || l.contains("Error")))
        .collect();
    assert!(console_errors.is_empty(), "console errors: {console_errors:?}");
    // A screenshot, as a person would see it.
    let shot = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("report.png");
    let status = Command::new(&browser)
        .args(&flags[..8])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .args([
            "--window-size=1200,1400",
            &format!("--screenshot={}", shot.display()),
            &format!("file://{}", report.display()),
        ])
        .output()
        .expect("chromium runs");
    assert!(status.status.success());
    let png = std::fs::read(&shot).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    eprintln!("screenshot: {}", shot.display());
}

/// Long jobs show progress on a terminal (and only there): one line within 80 columns with the
/// remaining time labelled (issue 17). Run under `script`, which gives the command a terminal.
#[test]
#[cfg_attr(no_script, ignore = "no `script` (util-linux) to give the command a terminal")]
fn progress_fits_80_columns_on_a_terminal() {
    let d = tmp();
    let exe = env!("CARGO_BIN_EXE_parakin");
    let cmd = format!("{exe} workspace --robot paper --resolution 400 --output m.svg");
    let out = Command::new("script")
        .args(["-qc", &cmd, "/dev/null"])
        .current_dir(d.path())
        .env("COLUMNS", "80")
        .output()
        .expect("util-linux's `script` runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout).replace('\r', "\n");
    let strip = |l: &str| {
        // drop ANSI escape sequences
        let mut s = String::new();
        let mut esc = false;
        for c in l.chars() {
            match (esc, c) {
                (false, '\u{1b}') => esc = true,
                (true, c) if c.is_ascii_alphabetic() => esc = false,
                (true, _) => {}
                (false, c) => s.push(c),
            }
        }
        s.trim_end().to_string()
    };
    let bars: Vec<String> = text.lines().map(strip).filter(|l| l.contains(" rows, ETA ")).collect();
    assert!(!bars.is_empty(), "no progress line in: {text}");
    for b in &bars {
        assert!(b.chars().count() <= 80, "{} columns: {b}", b.chars().count());
    }
    // and none where stderr is not a terminal
    let plain =
        parakin(&["workspace", "--robot", "paper", "--resolution", "50", "--output", "n.svg"], d.path());
    assert!(!String::from_utf8_lossy(&plain.stderr).contains("ETA"));
}

/// Curves are drawn finer than a pixel (issue 17: whole-pixel coordinates made them look
/// stepped): the SVG is shown at its size through a viewBox 8 times larger, and the curves'
/// points fall between the pixels.
#[test]
fn svg_curves_have_sub_pixel_coordinates() {
    let svg = std::fs::read_to_string(main_job().join("out/sim/errors.svg")).unwrap();
    let head = svg.lines().next().unwrap();
    let num = |key: &str| -> Vec<f64> {
        let at = head.find(&format!("{key}=\"")).unwrap() + key.len() + 2;
        head[at..].split('"').next().unwrap().split(' ').map(|v| v.parse().unwrap()).collect()
    };
    let (w, view) = (num("width")[0], num("viewBox"));
    let k = view[2] / w;
    assert!(k >= 4.0, "{head}");
    let mut fractional = 0usize;
    let mut all = 0usize;
    for poly in svg.split("points=\"").skip(1) {
        let pts: Vec<f64> = poly
            .split('"')
            .next()
            .unwrap()
            .split([' ', ','])
            .filter(|s| !s.is_empty())
            .map(|v| v.parse().unwrap())
            .collect();
        if pts.len() > 40 {
            all += pts.len();
            fractional += pts.iter().filter(|v| (*v / k).fract() != 0.0).count();
        }
    }
    assert!(all > 0 && fractional * 2 > all, "{fractional} of {all} coordinates between pixels");
}

/// A fault's time is marked in the error plots, and the kinematics plot has one unit per axis
/// (issue 17).
#[test]
fn fault_markers_and_one_unit_per_axis() {
    let d = tmp();
    let sc = "robot = \"paper\"\nduration = 1.0\nts = 0.002\npath = \"demo\"\n[controller]\nkind = \"pd\"\n[[estimator]]\nmethod = \"newton-fdi\"\n[[fault]]\ndrive = 2\ntime = 0.5\nkind = \"jump\"\nsize = 0.05\n";
    std::fs::write(d.path().join("f.toml"), sc).unwrap();
    ok(&parakin(&["simulate", "f.toml", "--output", "out"], d.path()));
    // every plot over time that shows what the fault did: the estimates' errors, the tracking,
    // the drives (a stuck q2 shows in drives.svg)
    for plot in ["errors.svg", "tracking.svg", "drives.svg"] {
        let svg = std::fs::read_to_string(d.path().join("out").join(plot)).unwrap();
        assert!(svg.contains("fault on q2 at 0.5 s"), "no fault marker in {plot}'s legend");
    }
    let kin = std::fs::read_to_string(d.path().join("out/kinematics.svg")).unwrap();
    for label in
        ["x, y [m]", "psi [rad]", "vx, vy [m/s]", "omega [rad/s]", "ax, ay [m/s^2]", "alpha [rad/s^2]"]
    {
        assert!(kin.contains(label), "{label} not an axis of kinematics.svg");
    }
    assert!(!kin.contains("; psi"), "mixed units on one axis");
}

/// The workspace maps carry their colour bars and the base joints (issue 17).
#[test]
fn workspace_maps_have_colour_bars_and_base_joints() {
    let d = tmp();
    ok(&parakin(&["workspace", "--robot", "paper", "--resolution", "40", "--output", "m.svg"], d.path()));
    let svg = std::fs::read_to_string(d.path().join("m.svg")).unwrap();
    assert_eq!(svg.matches("base joints (drives)").count(), 2, "the bases' legend on both maps");
    // the bases: four black dots on each map
    assert!(svg.matches("<circle").count() >= 8, "{} circles", svg.matches("<circle").count());
    // each colour bar: 64 steps of the scale, and its value labels
    let rects = svg.matches("<rect").count();
    assert!(rects >= 2 * 40 * 40 + 2 * 64, "{rects} rectangles");
    assert!(
        svg.contains("\n300\n") && svg.matches("degrees, 0 to 360").count() >= 2,
        "the orientation bar and its labels"
    );
}
