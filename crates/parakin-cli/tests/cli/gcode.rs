//! G-code programs: what is refused and warned about, their placement (`--origin`, `--scale`) and
//! their corners.

use crate::common::{fails, ok, parakin, read_csv, tmp};

#[test]
fn gcode_errors_warnings_placement() {
    let d = tmp();
    let p = d.path();
    // every refusal of the file, one line each as file:line, and nothing written
    std::fs::write(p.join("many.ngc"), "G21\nG1 X1 F100\nG81 X1 Y1\nO100 sub\n#1=2\nG41 X2\n").unwrap();
    let out = parakin(&["plan", "--path", "many.ngc", "--ts", "0.002", "--output", "m.csv"], p);
    assert_eq!(out.status.code(), Some(6), "a program that cannot be planned");
    let err = String::from_utf8_lossy(&out.stderr);
    let lines: Vec<_> = err.lines().collect();
    assert_eq!(
        lines,
        [
            "parakin: error: many.ngc:3: `G81`: canned cycles cannot be followed (a planar robot has no drilling axis)",
            "parakin: error: many.ngc:4: `O100 sub`: O-word subroutines and control flow cannot be followed (expand them into moves)",
            "parakin: error: many.ngc:5: `#1=2`: # parameters and expressions cannot be followed (write the numbers out)",
            "parakin: error: many.ngc:6: `G41`: cutter radius compensation cannot be followed (program the tool's centre path)",
        ],
        "{err}"
    );
    assert!(!p.join("m.csv").exists());
    // a G-code program named .txt: the path file's error says what it looks like
    std::fs::write(p.join("part.txt"), "G21 G90\nG1 X10 F600\n").unwrap();
    fails(
        &parakin(&["plan", "--path", "part.txt", "--ts", "0.002", "--output", "x.csv"], p),
        &["part.txt: ", "(this looks like G-code: name it *.ngc, *.nc, *.gcode or *.tap)"],
    );
    // and placed: named as a program under another name, not as a path file (a Fanuc O number
    // first, as CAM writes *.cnc)
    std::fs::write(p.join("part.cnc"), "%\nO1001 (PART)\nG21 G90\nG1 X10 F600\n").unwrap();
    fails(
        &parakin(
            &["plan", "--path", "part.cnc", "--ts", "0.002", "--origin", "0.5,0.5", "--output", "x.csv"],
            p,
        ),
        &["part.cnc looks like G-code, name it *.ngc, *.nc, *.gcode or *.tap"],
    );
    assert!(!p.join("x.csv").exists());
    // placement: --origin and --scale, the approach said on stderr, summaries once per code
    std::fs::write(
        p.join("part.ngc"),
        "G21 G90\nG0 Z5\nG0 X0 Y0\nG1 Z-1 F100\nG1 X40 F600\nY40\nG0 Z5\nM30\n",
    )
    .unwrap();
    let out = parakin(
        &[
            "plan",
            "--robot",
            "paper",
            "--path",
            "part.ngc",
            "--ts",
            "0.002",
            "--output",
            "g.csv",
            "--origin",
            "0.45,0.45",
            "--scale",
            "0.5",
            "--tolerance",
            "0.0001",
        ],
        p,
    );
    ok(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("plan: approach: a G0 move from the robot's start (0.500000, 0.500000) to the program's first position (0.450000, 0.450000), 70.711 mm, before line 3"), "{err}");
    assert!(
        err.contains("warning: part.ngc: Z moved in 3 blocks (first at line 2, from -1 to 5 mm)"),
        "{err}"
    );
    assert!(err.contains("corners: 2 blended within 0.0001 m"), "{err}"); // the approach into the first cut, and the cut's corner
    let (h, rows) = read_csv(&p.join("g.csv"));
    assert_eq!(h[11..], ["line", "motion"]);
    let last = rows.last().unwrap();
    // 40 mm at scale 0.5 from (0.45, 0.45): the part ends at (0.47, 0.47)
    let (x, y): (f64, f64) = (last[1].parse().unwrap(), last[2].parse().unwrap());
    assert!((x - 0.47).abs() < 1e-12 && (y - 0.47).abs() < 1e-12, "{x} {y}");
    assert!(
        rows.iter().any(|r| r[12] == "rapid" && r[11] == "3")
            && rows.iter().any(|r| r[12] == "feed" && r[11] == "5")
    );
    // a part that does not fit: the line, the margin and the hint
    std::fs::write(p.join("big.ngc"), "G21 G90\nG0 X0 Y0\nG1 X100 F600\nX450\n").unwrap();
    fails(
        &parakin(&["plan", "--robot", "paper", "--path", "big.ngc", "--ts", "0.002", "--output", "x.csv"], p),
        &[
            "big.ngc:4: the toolpath leaves the robot's workspace at (",
            "place the part with --origin X,Y (now 0.5, 0.5) or shrink it with --scale (now 1)",
        ],
    );
    fails(
        &parakin(&["plan", "--path", "big.ngc", "--ts", "0.002", "--output", "x.csv", "--scale", "0"], p),
        &["--scale must be a positive number, got 0"],
    );
    // the workspace map draws the placed part, here halved so that it fits
    ok(&parakin(
        &[
            "workspace",
            "--robot",
            "paper",
            "--path",
            "big.ngc",
            "--scale",
            "0.5",
            "--origin",
            "0.5,0.5",
            "--resolution",
            "20",
            "--output",
            "w.svg",
        ],
        p,
    ));
    assert!(p.join("w.svg").exists());
}

/// `--origin` takes two numbers and nothing else (a word among them was once dropped silently).
#[test]
fn origin_refuses_words_among_its_numbers() {
    let d = tmp();
    for bad in ["0.5,0.5,x", "0.5,x", "0.5"] {
        fails(
            &parakin(
                &["workspace", "--robot", "paper", "--path", "demo", "--origin", bad, "--output", "m.svg"],
                d.path(),
            ),
            &[&format!("--origin '{bad}' is not two numbers x,y")],
        );
    }
    assert!(!d.path().join("m.svg").exists());
}

/// A program that leaves every corner an exact stop (a bare G64, no tolerance anywhere) plans, with
/// a hint on how to blend them (dense CAM output crawled: 61 s of plan for 0.9 s of moves).
#[test]
fn plan_hints_at_a_tolerance_when_every_corner_stops() {
    let d = tmp();
    let p = d.path();
    std::fs::write(
        p.join("bare.ngc"),
        "G20 G90 G64\nG0 X0 Y0\nG1 X1 Y0 F60\nG1 X1.0005 Y0.0004\nG1 X1.0010 Y0.0009\nG1 X1.0015 Y0.0013\nG1 X1.0020 Y0.0018\nM2\n",
    )
    .unwrap();
    let plan = ["plan", "--path", "bare.ngc", "--ts", "0.002", "--output", "t.csv", "--origin", "0.48,0.5"];
    let out = parakin(&plan, p);
    ok(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("plan: hint: the robot stops at each of the 5 corners"), "{err}");
    let out = parakin(&[&plan[..], &["--tolerance", "0.00005"]].concat(), p);
    ok(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("4 blended") && !err.contains("hint"), "{err}");
}

/// The blending defaults as docs/gcode.md states them beside LinuxCNC's: a program starts with
/// `--tolerance` (0: exact stops, with the hint), `G64` alone is `--tolerance` too, `G64 P0` a
/// tolerance of 0 whatever `--tolerance` says.
#[test]
fn the_blending_defaults_are_the_documented_ones() {
    let d = tmp();
    let p = d.path();
    let corners = |program: &str, tolerance: Option<&str>| -> (String, bool) {
        std::fs::write(p.join("b.ngc"), program).unwrap();
        let mut args = vec!["plan", "--path", "b.ngc", "--ts", "0.002", "--output", "b.csv"];
        if let Some(t) = tolerance {
            args.extend(["--tolerance", t]);
        }
        let out = parakin(&args, p);
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert!(out.status.success(), "{err}");
        let line = err.lines().find(|l| l.starts_with("plan: corners:")).unwrap().to_string();
        (line, err.contains("plan: hint: the robot stops at each of the"))
    };
    let (plain, hint) = corners("G21\nG1 X10 F600\nG1 Y10\nM2\n", None);
    assert!(plain.contains("0 blended") && plain.contains("1 exact") && hint, "{plain}");
    for program in ["G21\nG1 X10 F600\nG1 Y10\nM2\n", "G21\nG64\nG1 X10 F600\nG1 Y10\nM2\n"] {
        let (line, _) = corners(program, Some("0.0001"));
        assert!(line.contains("1 blended within 0.0001 m"), "{program}: {line}");
    }
    let (line, _) = corners("G21\nG64 P0\nG1 X10 F600\nG1 Y10\nM2\n", Some("0.0001"));
    assert!(line.contains("0 blended") && line.contains("1 exact"), "{line}");
}
