//! G-code as CAM programs write it (issue 12): each code of the dialect on its own, the refused
//! constructs with their messages, the summary warnings, the placement, and a corpus of real
//! programs (tests/gcode-corpus, origins in its ORIGINS.md) read end to end and checked against an
//! independent reading of their moves.

use parakin::{GcodeError, KinematicsError, PlanError};
use std::f64::consts::{PI, TAU};

use nalgebra::Vector2;
use parakin::checks::check_gcode;
use parakin::trajectory::Geometry;
use parakin::trajectory::gcode::{GcodeOptions, parse};
use parakin::trajectory::*;
use parakin::{Error, Pose, Robot};

fn v(x: f64, y: f64) -> Vector2<f64> {
    Vector2::new(x, y)
}

/// Program zero at (0.5, 0.5), the robot starting there too.
fn opts() -> GcodeOptions {
    GcodeOptions::at(v(0.5, 0.5), Pose::new(0.5, 0.5, 0.0), Limits::default())
}

fn mm(x: f64, y: f64) -> Vector2<f64> {
    v(0.5 + x * 1e-3, 0.5 + y * 1e-3)
}

fn segs(src: &str) -> Vec<SegmentSpec> {
    parse(src, &opts()).unwrap_or_else(|e| panic!("{e}")).path.segments
}

fn ends(src: &str) -> Vec<Vector2<f64>> {
    segs(src).iter().map(|s| s.geometry.end()).collect()
}

fn err(src: &str) -> String {
    parse(src, &opts()).unwrap_err().to_string()
}

fn close(a: &[Vector2<f64>], b: &[Vector2<f64>]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(p, q)| (p - q).norm() < 1e-12)
}

#[test]
fn units_and_distance_modes() {
    // G20 inches, G21 mm; G91 incremental from where the last move ended
    let e = ends("G21 G90 G1 X10 F100\nG20 X1\nG91 X1 Y1\nG21 X-5\nG90 X0 Y0\n");
    assert!(
        close(&e, &[mm(10.0, 0.0), mm(25.4, 0.0), mm(50.8, 25.4), mm(45.8, 25.4), mm(0.0, 0.0)]),
        "{e:?}"
    );
}

#[test]
fn arc_centres_absolute_and_relative() {
    // G91.1 (the default): I, J from the arc's start; G90.1: absolute in program coordinates
    let a = segs("G1 X10 Y0 F100\nG3 X0 Y10 I-10 J0\n");
    let b = segs("G1 X10 Y0 F100\nG90.1\nG3 X0 Y10 I0 J0\n");
    // G91.1 takes a centre word left out as an offset of 0 (J here)
    let c = segs("G1 X10 Y0 F100\nG3 X0 Y10 I-10\n");
    for s in [&a[1], &b[1], &c[1]] {
        let f = s.geometry.frame(s.geometry.length() / 2.0);
        assert!((f.point - mm(10.0 * (PI / 4.0).cos(), 10.0 * (PI / 4.0).sin())).norm() < 1e-12);
        assert!((s.geometry.length() - 10e-3 * PI / 2.0).abs() < 1e-15);
    }
    // in G91 the arc's end is incremental too, its centre still from its start
    let c = ends("G1 X10 Y0 F100\nG91 G3 X-10 Y10 I-10 J0\n");
    assert!((c[1] - mm(0.0, 10.0)).norm() < 1e-12);
    // R: positive the short way, negative the long way (ends and lengths)
    let short = segs("G1 X10 F100\nG2 X0 Y0 R5\n");
    let long = segs("G1 X10 F100\nG2 X0 Y0 R-5.0001\n");
    assert!((short[1].geometry.length() - 5e-3 * PI).abs() < 1e-12);
    assert!(long[1].geometry.length() > 5e-3 * PI * 0.99);
    // inches scale the centre words too
    let d = segs("G20 G1 X1 F10\nG3 X0 Y1 I-1 J0\n");
    assert!((d[1].geometry.length() - 25.4e-3 * PI / 2.0).abs() < 1e-14);
}

#[test]
fn work_offsets_g10_g92_g53() {
    // G10 L2 P2 sets G55's origin; G55 X0 goes there
    let e = ends("G10 L2 P2 X10 Y5\nG55 G1 X0 Y0 F100\nG54 X0 Y0\n");
    assert!(close(&e, &[mm(10.0, 5.0), mm(0.0, 0.0)]), "{e:?}");
    // G10 L20: the current point becomes the given coordinates in that system
    let e = ends("G1 X20 Y0 F100\nG10 L20 P1 X0 Y0\nX5\n");
    assert!(close(&e, &[mm(20.0, 0.0), mm(25.0, 0.0)]), "{e:?}");
    // G92: the current point gets the given coordinates; G92.1 cancels
    let e = ends("G1 X5 F100\nG92 X0\nX1\nG92.1\nX1\n");
    assert!(close(&e, &[mm(5.0, 0.0), mm(6.0, 0.0), mm(1.0, 0.0)]), "{e:?}");
    // G92.2 suspends, G92.3 restores
    let e = ends("G1 X5 F100\nG92 X0\nG92.2\nX1\nG92.3\nX1\n");
    assert!(close(&e, &[mm(5.0, 0.0), mm(1.0, 0.0), mm(6.0, 0.0)]), "{e:?}");
    // G53: machine coordinates for one move, the offset back after it
    let e = ends("G10 L2 P1 X10\nG1 X0 F100\nG53 G1 X2\nX0\n");
    assert!(close(&e, &[mm(10.0, 0.0), mm(2.0, 0.0), mm(10.0, 0.0)]), "{e:?}");
    assert_eq!(
        err("G91 G53 G1 X2 F100\n"),
        "line 1: `G53`: machine coordinates need absolute distances (G90)"
    );
    assert_eq!(
        err("G10 L2 P1 X1 R30\nG1 X1 F100\n"),
        "line 1: `G10` R: rotated coordinate systems cannot be followed"
    );
}

#[test]
fn g28_and_g30_go_to_the_robots_home() {
    let mut o = opts();
    o.home = Pose::new(0.55, 0.45, 0.1);
    let p = parse("G1 X10 F100\nG28\nG1 X0 Y0\nG91 G28 Z0\nG90 G30 X20 Y20\n", &o).unwrap();
    let s = &p.path.segments;
    // X10; home; back to program zero; Z alone: still; via (20, 20) to home
    let e: Vec<_> = s.iter().map(|s| s.geometry.end()).collect();
    assert!(close(&e, &[mm(10.0, 0.0), v(0.55, 0.45), mm(0.0, 0.0), mm(20.0, 20.0), v(0.55, 0.45)]), "{e:?}");
    assert_eq!(s[1].motion, Motion::Rapid);
    assert!((s[1].psi_end - 0.1).abs() < 1e-15, "home orientation");
    assert!(s.iter().all(|x| x.line != 4), "G28 Z0 alone leaves the robot still");
}

#[test]
fn dwells_stops_and_the_end() {
    let s = segs("G1 X10 F100\nG4 P0.5\nM0\nX20\nM1\nM30\nX30\n");
    let kinds: Vec<_> = s.iter().map(|x| (x.line, x.motion, x.timing)).collect();
    assert_eq!(kinds.len(), 5, "{kinds:?}");
    assert_eq!(kinds[1], (2, Motion::Dwell, Timing::Dwell { seconds: 0.5 }));
    assert_eq!(kinds[2], (3, Motion::Dwell, Timing::Dwell { seconds: 0.0 }));
    assert_eq!(kinds[4], (5, Motion::Dwell, Timing::Dwell { seconds: 0.0 }));
    assert!((s[3].geometry.end() - mm(20.0, 0.0)).norm() < 1e-12, "nothing after M30");
    // the dwell lasts, the stops stop: planned
    let path = parse("G1 X10 F600\nG4 P0.5\nX20\n", &opts()).unwrap().path;
    let plan = Plan::new(&path, 0.01).unwrap();
    let still = plan.samples().iter().filter(|s| s.motion == Motion::Dwell).count();
    assert!((50..=52).contains(&still), "{still} samples of dwell");
}

#[test]
fn path_control_modes_set_the_corner_tolerance() {
    let s = segs("G64 P0.05\nG1 X10 F100\nY10\nG61\nX0\nG64\nY0\nG61.1\nX5\n");
    let tol: Vec<_> = s.iter().map(|x| x.tolerance).collect();
    assert_eq!(tol, [Some(5e-5), Some(5e-5), Some(0.0), None, Some(0.0)]);
    // in inches, P is in inches
    let s = segs("G20 G64 P0.001\nG1 X1 F10\n");
    assert_eq!(s[0].tolerance, Some(0.0254e-3));
    // G64 Q: a run of short moves within q of one line becomes that line
    let s = segs("G64 P0.01 Q0.01\nG1 X1 Y0.001 F100\nX2 Y-0.002\nX3 Y0.001\nX4 Y0\nY5\n");
    assert_eq!(s.len(), 2, "{:?}", s.iter().map(|x| x.geometry.end()).collect::<Vec<_>>());
    assert!((s[0].geometry.end() - mm(4.0, 0.0)).norm() < 1e-12 && s[0].line == 2);
    // a corner breaks the run
    let s = segs("G64 P0.01 Q0.01\nG1 X1 F100\nX2 Y1\n");
    assert_eq!(s.len(), 2);
    // so does going back along the line or past its end (a stranger's trial: a V-carve's tips
    // were cut off, the spike to X30 and back became one line from X0 to X-10)
    let s = segs(
        "G21 G90 G64 P0.1 Q0.1\nG1 X0 Y0 F1200\nG1 X10 Y0\nG1 X20 Y0\nG1 X30 Y0.05\nG1 X5 Y0\nG1 X-10 Y0\n",
    );
    let length: f64 = s.iter().map(|x| x.geometry.length()).sum();
    assert!((length - 0.07005).abs() < 1e-4, "{length}: the spike is kept");
    assert!(
        s.iter().any(|x| (x.geometry.end() - mm(30.0, 0.05)).norm() < 1e-9),
        "its tip is a segment's end"
    );
    // a forward run with a small step back (within the merge's tolerance: Q, or half of P where
    // that is less) still merges, and a larger one does not
    let s = segs("G64 P0.01 Q0.01\nG1 X1 F100\nX0.997\nX3\nY5\n");
    assert_eq!(s.len(), 2);
    let s = segs("G64 P0.01 Q0.01\nG1 X1 F100\nX0.993\nX3\nY5\n");
    assert_eq!(s.len(), 4);
}

#[test]
fn other_axes_and_machine_codes_are_summarised_once() {
    let src = "G21 G90\nT1 M6\nS1000 M3\nG0 Z5\nG1 X10 Z-1 F100\nZ5\nG1 X20 Z-1\nG0 Z5 A10\nM5 M9\nM30\n";
    let p = parse(src, &opts()).unwrap();
    let w = &p.warnings;
    assert!(w.contains(&"Z moved in 5 blocks (first at line 4, from -1 to 5 mm): not an axis of the planar robot, its moves take no time here".to_string()), "{w:?}");
    // Z in mm across a switch of units (it used to mix -1 mm with 0.5 in as "-1 to 0.5"); A
    // is rotary: G20 does not change it
    let switch = parse("G21 G1 X1 Z-1 F100\nG20 G1 Z0.5 A2\nG1 A3\n", &opts()).unwrap();
    assert!(
        switch
            .warnings
            .iter()
            .any(|w| w.starts_with("Z moved in 2 blocks (first at line 1, from -1 to 12.7 mm)")),
        "{:?}",
        switch.warnings
    );
    assert!(
        switch
            .warnings
            .iter()
            .any(|w| w.starts_with("A moved in 2 blocks (first at line 2, from 2 to 3 program units)")),
        "{:?}",
        switch.warnings
    );
    // (A is given once: it is not said to move from 10 to 10)
    assert!(
        w.contains(
            &"A given in 1 block (first at line 8), always 10 program units: not an axis of the planar robot"
                .to_string()
        ),
        "{w:?}"
    );
    for code in [
        "T (tool select) in 1 block, first at line 2",
        "M6 (tool change) in 1 block, first at line 2",
        "M3 (spindle on) in 1 block, first at line 3",
        "M5 (spindle stop) in 1 block, first at line 9",
        "M9 (coolant off) in 1 block, first at line 9",
    ] {
        assert!(w.iter().any(|x| x.starts_with(code)), "{code}: {w:?}");
    }
    // Z-only moves leave the robot still: two segments in the plane
    assert_eq!(p.path.segments.len(), 2);
    // a feed above the speed limit: one warning with its line and the count
    let p = parse("G1 X10 F60000\nX20\nX30 F100\nX40 F30000\n", &opts()).unwrap();
    let capped: Vec<_> = p.warnings.iter().filter(|x| x.contains("above the speed limit")).collect();
    assert_eq!(capped, ["line 1: F is 1 m/s, above the speed limit 0.2 m/s: capped to it (2 blocks in all)"]);
    assert!(matches!(p.path.segments[1].timing, Timing::Feed { speed } if speed == 0.2));
}

#[test]
fn refused_constructs_name_line_word_and_why() {
    let cases = [
        (
            "G1 X1 F100\nG41 D1 X2\n",
            "line 2: `G41`: cutter radius compensation cannot be followed (program the tool's centre path)",
        ),
        (
            "G93 G1 X1 F2\n",
            "line 1: `G93`: inverse-time feed (G93) cannot be followed: only units per minute (G94)",
        ),
        (
            "G95 G1 X1 F2\n",
            "line 1: `G95`: feed per revolution (G95) cannot be followed: only units per minute (G94)",
        ),
        (
            "G1 X1 F100\nG81 X1 Y1 Z-1 R1\n",
            "line 2: `G81`: canned cycles cannot be followed (a planar robot has no drilling axis)",
        ),
        (
            "O100 sub\n",
            "line 1: `O100 sub`: O-word subroutines and control flow cannot be followed (expand them into moves)",
        ),
        ("#1=5\n", "line 1: `#1=5`: # parameters and expressions cannot be followed (write the numbers out)"),
        (
            "G1 X[1+2] F100\n",
            "line 1: `X[1+2]`: # parameters and [ ] expressions cannot be followed (write the numbers out)",
        ),
        (
            "G18\nG2 X1 Y1 Z1 I1 F100\n",
            "line 2: `G2`: a helix (Y moving with an arc in the XZ plane) cannot be followed: its projection on the robot's plane is a curve",
        ),
        (
            "G1 X1 E2 F100\n",
            "line 1: `E2`: E (an extruder) cannot be followed: this reads milling and plotting programs",
        ),
        ("G1 X1 X2 F100\n", "line 1: `X2`: X is given twice in the block"),
        ("G1 X F100\n", "line 1: `X`: X needs a number after it"),
        ("G1 X1 F100 (open\n", "line 1: `(open`: a comment that is not closed on its line"),
        // words that would change nothing here while the program means something by them
        (
            "G0 X10 Y0\nG3 X10 Y0 I-10 J0 P2.5 F1200\n",
            "line 2: `P2.5`: an arc's turns P must be a whole number of at least 1, got 2.5",
        ),
        (
            "G18\nG0 X10 Y0\nG3 X0 Z0 I-5 K0 P2 F1200\n",
            "line 3: `P2`: an arc of 2 turns in the XZ plane cannot be followed (its projection): give each turn as an arc of its own",
        ),
        ("G1 X1e3 F100\n", "line 1: `X1e3`: G-code numbers have no exponent (write the number out)"),
        // the character as written, and a long word cut to 24 characters
        ("G1 X5 \u{3a9} F100\n", "line 1: `\u{3a9}` is not a word of G-code here"),
        (
            &format!("G1 X{} F100\n", "1".repeat(5000)),
            "line 1: `X11111111111111111111111`: not a finite number",
        ),
        ("G1 X5 Y2.5E-2 F100\n", "line 1: `Y2.5E-2`: G-code numbers have no exponent (write the number out)"),
        (
            "G1 X5 E3 F100\n",
            "line 1: `E3`: E (an extruder) cannot be followed: this reads milling and plotting programs",
        ),
        ("G1 X5 K3 F100\n", "line 1: `G1`: I, J, K or R on a straight move"),
        (
            "G1 X10 F600 P3\n",
            "line 1: `P3`: no command of this block takes P (G4's dwell, G10, G64's tolerance, an arc's turns)",
        ),
        ("G0 X10 Y0\nG3 X0 Y10 I-10 J0 L2 F600\n", "line 2: `L2`: no command of this block takes L (G10)"),
        ("G1 X1 F100 Q2\n", "line 1: `Q2`: no command of this block takes Q (G64's naive-CAM tolerance)"),
        ("G1 G0 X10 F600\n", "line 1: `G1 G0`: two motion codes (G0, G1, G2, G3) in one block"),
        // two codes of one modal group: which one the block means would be a guess
        (
            "G17 G18 G2 X1 Y0 I0.5 F100\n",
            "line 1: `G17 G18`: two codes of the plane group (G17, G18, G19) in one block",
        ),
        (
            "G1 X1 F100\nG90 G91 X2\n",
            "line 2: `G90 G91`: two codes of the distance group (G90, G91) in one block",
        ),
        ("G21 G20 G1 X1 F100\n", "line 1: `G21 G20`: two codes of the units group (G20, G21) in one block"),
        (
            "G90.1 G91.1\nG1 X1 F100\n",
            "line 1: `G90.1 G91.1`: two codes of the arc distance group (G90.1, G91.1) in one block",
        ),
        (
            "G54 G55 G1 X1 F100\n",
            "line 1: `G54 G55`: two codes of the coordinate system group (G54 to G59.3) in one block",
        ),
        (
            "G61 G64 P0.01\nG1 X1 F100\n",
            "line 1: `G61 G64`: two codes of the path control group (G61, G61.1, G64) in one block",
        ),
        ("G64 P-1\nG1 X10 F600\n", "line 1: `P-1`: G64's tolerance must not be negative"),
        // G90.1: a centre word left out has no default (G91.1 takes it as an offset of 0)
        (
            "G1 X10 Y0 F100\nG90.1\nG3 X0 Y10 J0\n",
            "line 3: `G3`: I missing: in G90.1 an arc's centre needs both I and J (absolute)",
        ),
        (
            "G1 X10 Y0 F100\nG90.1\nG3 X0 Y10 I0\n",
            "line 3: `G3`: J missing: in G90.1 an arc's centre needs both I and J (absolute)",
        ),
        (
            "G21 G90\nG0 X0 Y0 Z5\nG18\nG90.1\nG3 X5 Z0 I5 F100\n",
            "line 5: `G3`: K missing: in G90.1 an arc's centre needs both I and K (absolute)",
        ),
    ];
    for (src, msg) in cases {
        assert_eq!(err(src), msg, "{src}");
    }
    // what stays accepted: an arc of one turn (P1), G4 P, G64 P Q, G10 L2 P, M66's P and L,
    // and `G80 G00` or `G0 G80` on a Fanuc-style safety line (the motion holds)
    assert_eq!(segs("G0 X10 Y0\nG3 X0 Y10 I-10 J0 P1 F600\nG4 P0.5\nG64 P0.01 Q0.01\nG1 X5 F600\n").len(), 4);
    assert_eq!(segs("G10 L2 P1 X0 Y0\nM66 P0 L3\nG80 G00 X1\nG0 G80 X2\n").len(), 2);
    // the same modal code twice says one thing, and codes of different groups go together
    assert_eq!(segs("G90 G90 G21 G17 G54 G1 X1 F100\nG91 G20 G1 X1\n").len(), 2);
    // block delete skips the line
    assert_eq!(segs("G1 X1 F100\n/M05\n/G81 X1\nX2\n").len(), 2);
    // nested comments (Estlcam) are one comment
    assert_eq!(segs("(drill, 0.5mm (R))\nG1 X1 F100\n").len(), 1);
}

#[test]
fn every_refusal_of_a_file_is_listed_at_once() {
    let src = "G21\nG1 X1 F100\nG81 X1\nG1 X2\nO100 sub\n#1=2\nG42 X3\n";
    let e = parse(src, &opts()).unwrap_err();
    match &e {
        Error::Gcode(program @ GcodeError::Program { refused, .. }) => {
            assert_eq!(program.refused_count(), 4);
            assert_eq!(
                refused.iter().map(|r| r.line).collect::<Vec<_>>(),
                [3, 5, 6, 7],
                "typed, with their lines"
            );
            let message = program.to_string();
            let lines: Vec<_> = message.lines().collect();
            assert_eq!(lines.len(), 4);
            assert!(lines[0].starts_with("line 3: `G81`") && lines[1].starts_with("line 5: `O100 sub`"));
            assert!(lines[2].starts_with("line 6: `#1=2`") && lines[3].starts_with("line 7: `G42`"));
        }
        other => panic!("{other:?}"),
    }
    // more than 20: the first 20 and a count of the rest
    let many: String = (0..30).map(|_| "G81 X1\n").collect();
    match parse(&many, &opts()).unwrap_err() {
        Error::Gcode(program @ GcodeError::Program { .. }) => {
            assert_eq!(program.refused_count(), 30);
            let message = program.to_string();
            assert_eq!(message.lines().count(), 21);
            assert_eq!(message.lines().last(), Some("... and 10 more"));
        }
        other => panic!("{other:?}"),
    }
}

/// What comes before a program's first move in the plane (a Z move, a dwell, a stop) happens at
/// the robot's start, and the approach goes to the first programmed point, not to program zero.
#[test]
fn a_dwell_before_the_first_move_happens_at_the_start() {
    let start = Pose::new(0.45, 0.52, 0.0);
    let o = GcodeOptions::at(v(0.5, 0.5), start, Limits::default());
    let program = parse("G21 G90\nG0 Z5\nG4 P1\nM0\nG0 X10 Y10\nG1 X20 F600\nM2\n", &o).unwrap();
    let s = &program.path.segments;
    let ends: Vec<Vector2<f64>> = s.iter().map(|x| x.geometry.end()).collect();
    assert_eq!(s[0].motion, Motion::Dwell, "{ends:?}");
    assert!((ends[0] - start.xy()).norm() < 1e-12 && (ends[1] - start.xy()).norm() < 1e-12, "{ends:?}");
    assert!(
        s.iter().all(|x| (x.geometry.end() - v(0.5, 0.5)).norm() > 1e-3),
        "program zero visited: {ends:?}"
    );
    let approach = s.iter().find(|x| x.place.contains("approach")).unwrap();
    assert!((approach.geometry.end() - mm(10.0, 10.0)).norm() < 1e-12);
    assert!((approach.geometry.frame(0.0).point - start.xy()).norm() < 1e-12);
    Plan::new(&program.path, 0.002).unwrap();
}

/// A G64 Q run that comes back to its start (out and back within Q, then a rapid) is not merged
/// into a line of no length: "line 3 (G1): has neither length nor rotation" refused a LinuxCNC
/// test program of short moves with Q added.
#[test]
fn a_merged_run_back_to_its_start_keeps_its_moves() {
    let src = "G21 G90 G64 P0.1 Q0.1\nG1 X0 Y0 F1000\nG1 X0.05 Y0\nG1 X0 Y0\nG0 X5 Y0\nM2\n";
    let program = parse(src, &opts()).unwrap();
    let lengths: Vec<f64> = program.path.segments.iter().map(|s| s.geometry.length()).collect();
    // the two short moves out and back and the rapid, each with its length
    assert!(lengths.iter().all(|&l| l > 1e-9), "{lengths:?}");
    assert!((lengths.iter().sum::<f64>() - 0.0051).abs() < 1e-9, "{lengths:?}");
    Plan::new(&program.path, 0.002).unwrap();
}

/// A machine code that is followed as a warning takes its words with it: a printer's `M73 P100`
/// (progress) was refused as "no command of this block takes P".
#[test]
fn ignored_machine_codes_take_their_words() {
    let p = parse("G21 G90\nM73 P100\nM3 S1000 P2\nG1 X5 F100\nM2\n", &opts()).unwrap();
    assert_eq!(p.path.segments.len(), 1);
    let report = parakin::trajectory::gcode::check("G21 G90\nM73 P100\nG1 X5 F100\n", &opts()).unwrap();
    assert!(report.warnings.iter().any(|w| w.contains("M73")), "{:?}", report.warnings);
    // a stop takes none: M0 P1 is still refused
    assert!(err("M0 P1\nG1 X5 F100\n").contains("no command of this block takes P"));
}

/// An arc of P turns (LinuxCNC's full turns): P - 1 full circles about its centre, then the arc
/// as written, one path of the whole length, the orientation turning over all of it.
#[test]
fn an_arc_of_p_turns_goes_round_the_circle_first() {
    let s = segs("G0 X0 Y0\nG2 X10 Y0 I5 J0 P3 C30 F600\n");
    let arcs: Vec<&SegmentSpec> = s.iter().filter(|x| matches!(x.geometry, Geometry::Spiral(_))).collect();
    assert_eq!(arcs.len(), 3, "{:?}", s.iter().map(|x| x.place.clone()).collect::<Vec<_>>());
    let length: f64 = arcs.iter().map(|x| x.geometry.length()).sum();
    let r = 5e-3;
    assert!((length - (2.0 * TAU * r + PI * r)).abs() < 1e-9, "{length}");
    assert!(
        (arcs[0].geometry.end() - mm(0.0, 0.0)).norm() < 1e-12
            && (arcs[2].geometry.end() - mm(10.0, 0.0)).norm() < 1e-12
    );
    // the orientation shares the turns by length, ending at C
    let psi: Vec<f64> = arcs.iter().map(|x| x.psi_end).collect();
    let c = 30f64.to_radians();
    assert!(
        (psi[0] - c * 2.0 / 5.0).abs() < 1e-12
            && (psi[1] - c * 4.0 / 5.0).abs() < 1e-12
            && (psi[2] - c).abs() < 1e-12,
        "{psi:?}"
    );
    // P1 is the arc as written
    assert_eq!(
        segs("G0 X0 Y0\nG2 X10 Y0 I5 J0 P1 F600\n")
            .iter()
            .filter(|x| matches!(x.geometry, Geometry::Spiral(_)))
            .count(),
        1
    );
    let program = parse("G0 X0 Y0\nG2 X10 Y0 I5 J0 P3 F600\n", &opts()).unwrap();
    let plan = Plan::new(&program.path, 0.002).unwrap();
    assert!((plan.length() - (2.0 * TAU * r + PI * r + 0.0)).abs() < 1e-9, "{}", plan.length());
}

#[test]
fn approach_move_and_scale() {
    // the robot starts at its home (0.5, 0.5); program zero placed at (0.45, 0.5)
    let mut o = GcodeOptions::at(v(0.45, 0.5), Pose::new(0.5, 0.5, 0.0), Limits::default());
    let p = parse("G21 G90\nG0 X10 Y10\nG1 X20 F100\n", &o).unwrap();
    let s = &p.path.segments;
    // the first G0 is the approach itself: from home straight to (10, 10) mm
    assert_eq!(s.len(), 2);
    assert_eq!((s[0].motion, s[0].line), (Motion::Rapid, 2));
    assert!((s[0].geometry.frame(0.0).point - v(0.5, 0.5)).norm() < 1e-15);
    assert!((s[0].geometry.end() - v(0.46, 0.51)).norm() < 1e-12);
    assert_eq!(p.report.notes.len(), 1);
    assert!(p.report.notes[0].starts_with("approach: a G0 move from the robot's start (0.500000, 0.500000) to the program's first position (0.460000, 0.510000)"), "{:?}", p.report.notes);
    // a program that starts with a cut: the approach goes to program zero first
    let p = parse("G1 X10 F100\n", &o).unwrap();
    assert_eq!(p.path.segments.len(), 2);
    assert!((p.path.segments[0].geometry.end() - v(0.45, 0.5)).norm() < 1e-15);
    assert_eq!(p.path.segments[0].motion, Motion::Rapid);
    // --scale multiplies program lengths (not the feed)
    o.scale = 0.5;
    let p = parse("G0 X0 Y0\nG1 X10 F600\nG2 X20 Y0 I5 J0\n", &o).unwrap();
    let s = &p.path.segments;
    assert!((s[1].geometry.end() - v(0.455, 0.5)).norm() < 1e-15);
    assert!((s[2].geometry.length() - 2.5e-3 * PI).abs() < 1e-15);
    assert!(matches!(s[1].timing, Timing::Feed { speed } if (speed - 0.01).abs() < 1e-15));
    // a G91 program moves from where the robot is placed: program zero
    let o = opts();
    let e: Vec<_> =
        parse("G91 G1 X1 F100\nX1\n", &o).unwrap().path.segments.iter().map(|s| s.geometry.end()).collect();
    assert!(close(&e, &[mm(1.0, 0.0), mm(2.0, 0.0)]));
}

#[test]
fn a_part_outside_the_workspace_is_refused_with_its_line_and_margin() {
    let robot = Robot::builtin("paper").unwrap();
    let o = GcodeOptions::at(v(0.5, 0.5), robot.home(), Limits::default());
    let src = "G21 G90\nG0 X0 Y0\nG1 X100 F600\nX450\nX0\n";
    let error = check_gcode(src, &o, &robot).unwrap_err();
    // the numbers, typed: the front ends word the placement with their own names
    let parakin::Error::Gcode(GcodeError::OutOfReach(reach)) = &error else { panic!("{error:?}") };
    assert_eq!((reach.line, reach.origin, reach.scale), (4, [0.5, 0.5], 1.0));
    assert!(
        matches!(
            reach.cause,
            parakin::Error::Kinematics(KinematicsError::Unreachable { side: "beyond", .. })
        ),
        "{:?}",
        reach.cause
    );
    assert!(
        reach
            .describe("ORIGIN", "SCALE")
            .contains("with ORIGIN (now 0.5, 0.5) or shrink it with SCALE (now 1)")
    );
    let e = error.to_string();
    assert!(e.starts_with("line 4: the toolpath leaves the robot's workspace at ("), "{e}");
    assert!(e.contains("mm more than its arm range; place the part with `origin` (now 0.5, 0.5) or shrink it with `scale` (now 1)"), "{e}");
    let mut o = o;
    o.scale = 0.5;
    assert!(check_gcode(src, &o, &robot).is_ok(), "half the size fits");
}

// ---------------------------------------------------------------------------------------------
// The corpus, against an independent reading

/// A move as read independently: straight or an arc with its centre and sense, in program units
/// converted to metres (mm or inch), before placement.
#[derive(Debug)]
enum Move {
    Line { from: Vector2<f64>, to: Vector2<f64> },
    Arc { from: Vector2<f64>, to: Vector2<f64>, centre: Vector2<f64>, ccw: bool },
}

/// A deliberately plain reader of the subset the corpus uses: G0-G3 (I/J relative or absolute, R),
/// G20/G21, G90/G91, G90.1/G91.1, comments, block delete, M2/M30; Z and everything else
/// skipped. No work offsets (none in the corpus is non-zero).
fn independent_moves(src: &str) -> Vec<Move> {
    let mut moves = Vec::new();
    let (mut unit, mut abs, mut arc_abs, mut mode) = (1e-3, true, false, -1i32);
    let mut pos = Vector2::zeros();
    let mut end = false;
    for raw in src.lines() {
        if end {
            break;
        }
        // drop comments: (...) with nesting, and ; to the end
        let mut text = String::new();
        let mut depth = 0;
        for ch in raw.chars() {
            match ch {
                '(' => depth += 1,
                ')' => depth -= 1,
                ';' if depth == 0 => break,
                c if depth == 0 && !c.is_whitespace() => text.push(c.to_ascii_uppercase()),
                _ => {}
            }
        }
        if text.starts_with('/') || text.starts_with('%') || text.is_empty() {
            continue;
        }
        let mut words: Vec<(char, f64)> = Vec::new();
        let chars: Vec<char> = text.chars().collect();
        let mut i = 0;
        while i < chars.len() {
            let l = chars[i];
            let mut j = i + 1;
            while j < chars.len() && (chars[j].is_ascii_digit() || ".+-".contains(chars[j])) {
                j += 1;
            }
            let n: String = chars[i + 1..j].iter().collect();
            words.push((l, n.parse().unwrap()));
            i = j;
        }
        let w = |c: char| words.iter().find(|x| x.0 == c).map(|x| x.1);
        for &(l, n) in &words {
            match (l, (n * 10.0).round() as i64) {
                ('G', 0) | ('G', 10) | ('G', 20) | ('G', 30) => mode = (n as i32).min(3),
                ('G', 200) => unit = 0.0254,
                ('G', 210) => unit = 1e-3,
                ('G', 900) => abs = true,
                ('G', 910) => abs = false,
                ('G', 901) => arc_abs = true,
                ('G', 911) => arc_abs = false,
                // the end comes last in a block (after a G28 on the same line)
                ('M', 20) | ('M', 300) => end = true,
                _ => {}
            }
        }
        // G28/G30 alone: to the robot's home, which these tests place at program zero
        if words.iter().any(|x| x.0 == 'G' && [28.0, 30.0].contains(&x.1))
            && w('X').is_none()
            && w('Y').is_none()
            && w('Z').is_none()
        {
            moves.push(Move::Line { from: pos, to: Vector2::zeros() });
            pos = Vector2::zeros();
            continue;
        }
        // blocks that use axis words for something else
        if words.iter().any(|x| x.0 == 'G' && [10.0, 28.0, 30.0, 92.0].contains(&x.1)) {
            continue;
        }
        if w('X').is_none() && w('Y').is_none() {
            continue;
        }
        let coord = |c: char, cur: f64| match w(c) {
            None => cur,
            Some(x) if abs => x * unit,
            Some(x) => cur + x * unit,
        };
        let to = Vector2::new(coord('X', pos.x), coord('Y', pos.y));
        match mode {
            0 | 1 => moves.push(Move::Line { from: pos, to }),
            2 | 3 => {
                let centre = match w('R') {
                    Some(r) => {
                        let r = r * unit;
                        let mid = (pos + to) / 2.0;
                        let d = to - pos;
                        let h = (r * r - d.norm_squared() / 4.0).max(0.0).sqrt();
                        let left = Vector2::new(-d.y, d.x) / d.norm();
                        let side = if (mode == 3) == (r > 0.0) { 1.0 } else { -1.0 };
                        mid + left * (side * h)
                    }
                    None => {
                        let ij = Vector2::new(w('I').unwrap_or(0.0), w('J').unwrap_or(0.0)) * unit;
                        if arc_abs { ij } else { pos + ij }
                    }
                };
                moves.push(Move::Arc { from: pos, to, centre, ccw: mode == 3 });
            }
            _ => panic!("a move without a mode: {raw}"),
        }
        pos = to;
    }
    moves
}

/// The arc length of an independent move.
fn move_length(m: &Move) -> f64 {
    match m {
        Move::Line { from, to } => (to - from).norm(),
        Move::Arc { from, to, centre, ccw } => {
            let (a, b) = (from - centre, to - centre);
            let mut sweep =
                if *ccw { b.y.atan2(b.x) - a.y.atan2(a.x) } else { a.y.atan2(a.x) - b.y.atan2(b.x) };
            sweep = sweep.rem_euclid(TAU);
            if sweep < 1e-12 {
                sweep = TAU;
            }
            // radius as the mean of both ends (CAM rounding)
            0.5 * (a.norm() + b.norm()) * sweep
        }
    }
}

fn corpus_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/gcode-corpus")
}

#[test]
fn corpus_programs_read_as_an_independent_reading_says() {
    let robot = Robot::builtin("paper").unwrap();
    let mut seen = 0;
    let mut files: Vec<_> = std::fs::read_dir(corpus_dir()).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    for path in files {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if name.ends_with(".md") {
            continue;
        }
        let src = std::fs::read_to_string(&path).unwrap();
        // placed at the robot's home with scale 1, 0.5 or 0.2: the first that fits
        let mut outcome = None;
        for scale in [1.0, 0.5, 0.2] {
            let mut o =
                GcodeOptions::at(v(0.5, 0.5), robot.home(), Limits { tolerance: 1e-4, ..Limits::default() });
            o.scale = scale;
            match check_gcode(&src, &o, &robot) {
                Ok(report) => {
                    outcome = Some(Ok((o, report)));
                    break;
                }
                Err(e @ (Error::Gcode(GcodeError::Program { .. }) | Error::Plan(PlanError::NoMotion)))
                    if !e.to_string().contains("workspace") =>
                {
                    outcome = Some(Err(e));
                    break;
                }
                Err(e) => outcome = Some(Err(e)),
            }
        }
        let (o, report) = match outcome.unwrap() {
            Ok(x) => x,
            Err(e) => {
                // the files that must be refused, and why
                let msg = e.to_string();
                match name.as_str() {
                    "err-pcb2gcode-drill-g81.ngc" => assert!(msg.contains("`G81`: canned cycles"), "{msg}"),
                    "err-handwritten-spool-owords.nc" => {
                        assert!(msg.contains("O-word subroutines") && msg.contains("# parameters"), "{msg}");
                        assert!(msg.lines().count() > 5, "all listed: {msg}");
                    }
                    "linuxcnc-reset-g10l2.ngc" => assert_eq!(msg, "program: has no motion in the plane"),
                    other => panic!("{other}: {msg}"),
                }
                eprintln!("{name}: refused as it should be: {}", msg.lines().next().unwrap());
                continue;
            }
        };
        assert!(!name.starts_with("err-"), "{name} should be refused");
        let program = parse(&src, &o).unwrap();
        let ours: Vec<&SegmentSpec> =
            program.path.segments.iter().filter(|s| s.motion != Motion::Dwell).collect();
        let theirs = independent_moves(&src);
        // the approach (if any) comes first, and zero-length moves are dropped
        let theirs: Vec<&Move> = theirs.iter().filter(|m| move_length(m) > 1e-12).collect();
        let ours_moves: Vec<&&SegmentSpec> = ours.iter().filter(|s| !s.place.contains("approach")).collect();
        let place = |p: &Vector2<f64>| o.origin + p * o.scale;
        // Each of our segments ends where one of the independent moves ends, in order: one to
        // one, or (G64 Q merged a run of collinear moves) one for several.
        // the approach may be the program's first G0 itself (from the robot's start, not from
        // program zero): it stands for the first independent move
        let mut j = 0;
        if let (Some(a), Some(Move::Line { to, .. })) =
            (ours.first().filter(|s| s.place.contains("approach")), theirs.first())
            && (a.geometry.end() - place(to)).norm() < 1e-9
        {
            j = 1;
        }
        let mut total_ours = 0.0;
        let mut total_theirs = 0.0;
        for s in &ours_moves {
            let mut len = 0.0;
            let first = j;
            while j < theirs.len() {
                let m = theirs[j];
                len += move_length(m) * o.scale;
                j += 1;
                let to = match m {
                    Move::Line { to, .. } | Move::Arc { to, .. } => *to,
                };
                if (s.geometry.end() - place(&to)).norm() < 1e-9 {
                    break;
                }
            }
            assert!(j > first, "{name} line {}: no independent move left", s.line);
            assert!(
                j <= theirs.len()
                    && (s.geometry.end()
                        - place(&match theirs[j - 1] {
                            Move::Line { to, .. } | Move::Arc { to, .. } => *to,
                        }))
                    .norm()
                        < 1e-9,
                "{name} line {}: no move ends at {:?}",
                s.line,
                s.geometry.end()
            );
            if j - first == 1 {
                if let Move::Arc { centre, .. } = theirs[first] {
                    let Geometry::Spiral(_) = &s.geometry else {
                        panic!("{name} line {}: an arc read as {:?}", s.line, s.geometry)
                    };
                    // the centre: the arc's points keep their distance to it
                    let c = place(centre);
                    let r0 = (s.geometry.frame(0.0).point - c).norm();
                    let rm = (s.geometry.frame(s.geometry.length() * 0.5).point - c).norm();
                    assert!((r0 - rm).abs() < 2e-5, "{name} line {}: radius {r0} vs {rm}", s.line);
                }
                assert!(
                    (s.geometry.length() - len).abs() < 1e-6 * (1.0 + len),
                    "{name} line {}: length {} vs {len}",
                    s.line,
                    s.geometry.length()
                );
            } else {
                // merged (G64 Q): the chord of a run whose points stay within q of it (the
                // corpus's largest Q is 0.005 inch = 0.127 mm)
                let (a, b) = (s.geometry.frame(0.0).point, s.geometry.end());
                for m in &theirs[first..j - 1] {
                    let (Move::Line { to, .. } | Move::Arc { to, .. }) = m;
                    let p = place(to);
                    let d = ((b - a).perp(&(p - a)) / (b - a).norm()).abs();
                    assert!(
                        d <= 0.127e-3 * o.scale + 1e-9,
                        "{name} line {}: a merged point {d} m off",
                        s.line
                    );
                }
                assert!(s.geometry.length() <= len + 1e-12, "{name} line {}: merged length", s.line);
            }
            total_ours += s.geometry.length();
            total_theirs += len;
        }
        // the approach (not in the program) is the only move ours has before the program's own
        assert_eq!(j, theirs.len(), "{name}: moves left over");
        assert!(
            (total_ours - total_theirs).abs() < 1e-3 * (1.0 + total_theirs),
            "{name}: {total_ours} vs {total_theirs}"
        );
        // Planned end to end at a servo period of 2 ms: the duration against the feed-time
        // estimate. (The planner keeps the acceleration's change between two samples within
        // `accel`, so a coarser period slows short moves: at 20 ms the Fanuc-style file's
        // millimetre moves took 11.1 times their feed time.)
        let plan = Plan::with_options(&program.path, PlanOptions::of(&program.path, 0.002)).unwrap();
        let ratio = plan.duration() / report.feed_time;
        eprintln!(
            "{name}: {} segments, {:.3} m, scale {}, planned {:.3} s, at the feeds {:.3} s: ratio {ratio:.3}; {} blends, {} exact stops",
            ours.len(),
            total_ours,
            o.scale,
            plan.duration(),
            report.feed_time,
            plan.summary.blends,
            plan.summary.exact_stops
        );
        // Blends shorten the path a little, acceleration lengthens the time: within a few per
        // cent of the feed time where the moves are long enough to reach their feeds (most of
        // the corpus: 1.000-1.025); the Fanuc-style file asks for 2.5 m/s (capped to 0.2) on
        // moves of a millimetre, where the acceleration limit, not the feed, sets the time.
        // Each stop (an exact corner, a dwell, M0, the start and the end) adds at most a ramp down
        // and up at the speed limit: 1.5 v / a (and a period).
        let stops = plan.summary.exact_stops
            + program.path.segments.iter().filter(|s| s.motion == Motion::Dwell).count()
            + 1;
        let ramps = stops as f64 * (1.5 * 0.2 / 2.0 + 0.02);
        // Short moves between stops never reach their feeds (pcb2gcode's many `G04 P0`): the
        // bound is loose, the ratio is printed for the record.
        let bound = 6.0 * report.feed_time + 2.0 * ramps;
        assert!(
            ratio > 0.98 && plan.duration() < bound,
            "{name}: ratio {ratio}, {} s against {bound} s",
            plan.duration()
        );
        seen += 1;
    }
    assert!(seen >= 12, "{seen} programs planned");
}

/// What real controllers' programs carry around the moves (the stranger's corpus of the fourth
/// session): a Fanuc/Haas program number is skipped, M17/M18/M84 are summarised, a Z that never
/// changes is not said to move "from 0 to 0", and a dwell of 10 s or more is pointed out.
#[test]
fn program_numbers_stepper_codes_still_axes_and_long_dwells() {
    let p = parse(
        "%\nO0001 (PART 7)\nG21 G90\nM17\nG1 X10 Z0 F100\nX20 Z0\nG4 P150\nM18\nM84\nM30\n%\n",
        &opts(),
    )
    .unwrap();
    let moves: Vec<_> =
        p.path.segments.iter().filter(|s| !matches!(s.timing, Timing::Dwell { .. })).collect();
    assert_eq!(moves.len(), 2);
    assert!((moves[1].geometry.end() - mm(20.0, 0.0)).norm() < 1e-12);
    let w = &p.warnings;
    assert!(
        w.contains(
            &"Z given in 2 blocks (first at line 5), always 0 mm: not an axis of the planar robot"
                .to_string()
        ),
        "{w:?}"
    );
    assert!(
        w.iter().any(|x| x.starts_with("M17 (stepper motors on or off) in 1 block, first at line 4")),
        "{w:?}"
    );
    assert!(
        w.iter().any(|x| x.starts_with("M84 (stepper motors on or off) in 1 block, first at line 9")),
        "{w:?}"
    );
    assert!(w.contains(&"G4 P of 10 s or more in 1 block, first at line 7 (P150), 150 s of dwells in all: P is seconds here, as in LinuxCNC and Fanuc; a program for Marlin or a plotter means milliseconds (P150 would be 0.15 s)".to_string()), "{w:?}");
    // a plotter's pen lifts: one warning with the count, not one a block
    let p = parse(&"G1 X1 F100\nG4 P150\n".repeat(40), &opts()).unwrap();
    let dwells: Vec<_> = p.warnings.iter().filter(|x| x.contains("G4 P of 10 s")).collect();
    assert_eq!(dwells.len(), 1, "{:?}", p.warnings);
    assert!(
        dwells[0].contains("in 40 blocks, first at line 2 (P150), 6000 s of dwells in all"),
        "{dwells:?}"
    );
    // Marlin's end code names motors after M84/M17: not a move, not an error
    let p = parse("G1 X10 F100\nM84 X Y E\nM17 X0\nM18\n", &opts()).unwrap();
    assert!(close(&p.path.segments.iter().map(|s| s.geometry.end()).collect::<Vec<_>>(), &[mm(10.0, 0.0)]));
    // a short dwell and a moving Z say nothing new
    let p = parse("G1 X10 Z1 F100\nX20 Z2\nG4 P2\n", &opts()).unwrap();
    assert!(!p.warnings.iter().any(|x| x.contains("dwells") || x.contains("given in")), "{:?}", p.warnings);
    // a program number behind a line number, or before the first codes of its line
    assert!(close(&ends("N10 O0001 (NAME)\nO0002 G21 G90\nG1 X10 F100\n"), &[mm(10.0, 0.0)]));
    // Fanuc's ISO program number, with or without its O
    assert!(close(&ends("%\n:1001 (NAME)\n:O1002\nN5 :1003 G21\nG1 X10 F100\n"), &[mm(10.0, 0.0)]));
    assert!(err(":(X)\n").contains("`:(X)`: `:` is a program number here"));
    assert!(err("G1 X1 :12\n").contains("`:` is not a word"));
    assert!(err("O100 SUB\n").contains("`O100 SUB`: O-word subroutines"));
    assert!(err("N5 o101 if [1]\n").contains("O-word subroutines"));
    // LinuxCNC's O-words stay refused, a program number after other words too
    assert!(err("o100 call\n").contains("`o100 call`: O-word subroutines"));
    assert!(err("G1 X1 O12 F100\n").contains("`O12 F100`: O-word subroutines"));
}

/// Arcs in the XZ and YZ planes (CAM's lead-ins and lead-outs) are followed as their projection
/// on the robot's plane: a line along X (G18) or Y (G19), out to the arc's extreme and back where
/// the arc passes one. The sense is G2 clockwise seen from +Y (G18) or +X (G19).
#[test]
fn arcs_in_the_xz_and_yz_planes_are_followed_as_their_projection() {
    // from (x 0, z 5) about (5, 5) to (5, 0): G2 the quarter below the centre, straight to x 5;
    // G3 the other three quarters, out to x 10 first
    let head = "G21 G90\nG0 X0 Y0 Z5\nG18\n";
    assert!(close(&ends(&format!("{head}G2 X5 Z0 I5 K0 F100\n")), &[mm(5.0, 0.0)]));
    assert!(close(&ends(&format!("{head}G3 X5 Z0 I5 K0 F100\n")), &[mm(10.0, 0.0), mm(5.0, 0.0)]));
    // the same arcs by their radius (R > 0 the short way), and a full circle from its left end
    assert!(close(&ends(&format!("{head}G2 X5 Z0 R5 F100\n")), &[mm(5.0, 0.0)]));
    assert!(close(&ends(&format!("{head}G2 X0 Z5 I5 K0 F100\n")), &[mm(10.0, 0.0), mm(0.0, 0.0)]));
    // in G91 and with the absolute centre of G90.1
    assert!(close(&ends("G21 G91\nG0 Z5\nG18\nG3 X5 Z-5 I5 K0 F100\n"), &[mm(10.0, 0.0), mm(5.0, 0.0)]));
    assert!(close(&ends(&format!("{head}G90.1\nG3 X5 Z0 I5 K5 F100\n")), &[mm(10.0, 0.0), mm(5.0, 0.0)]));
    // YZ: a half circle down in Z about (y 0, z -2.5), Y out to +2.5 (G2) or -2.5 (G3) and back
    let head = "G21 G90\nG0 X0 Y0 Z0\nG19\n";
    assert!(close(&ends(&format!("{head}G2 Z-5 K-2.5 F100\n")), &[mm(0.0, 2.5), mm(0.0, 0.0)]));
    assert!(close(&ends(&format!("{head}G3 Z-5 K-2.5 F100\n")), &[mm(0.0, -2.5), mm(0.0, 0.0)]));
    // at F along the projection, with one note per plane
    let p = parse("G21 G90\nG18\nG2 X5 Z5 I5 F120\nG2 X10 Z0 I5 F120\nG19\nG2 Z-5 K-2.5\n", &opts()).unwrap();
    assert!(
        p.path
            .segments
            .iter()
            .all(|s| matches!(s.timing, Timing::Feed { speed } if (speed - 0.002).abs() < 1e-15))
    );
    let notes: Vec<_> = p
        .warnings
        .iter()
        .filter(|w| w.contains("followed as their projection on the robot's plane"))
        .collect();
    assert_eq!(notes.len(), 2, "{:?}", p.warnings);
    assert!(
        notes[0].starts_with("line 3: arcs in the XZ plane (G18)") && notes[0].contains("a line along X")
    );
    assert!(
        notes[1].starts_with("line 6: arcs in the YZ plane (G19)") && notes[1].contains("a line along Y")
    );
    // refused: an end off the circle, the wrong centre word, C
    let off = err("G21\nG18\nG2 X5 Z1 I5 F100\n");
    assert!(
        off.contains("`G2`: the arc's end is 0.001000000 m from the centre but its start is 0.005000000 m: not on one circle (tolerance 0.00001 m)"),
        "{off}"
    );
    assert!(
        err("G21\nG18\nG2 X0 Z0 I0 K0 F100\n").contains("`G2`: an arc's centre must not be its start point")
    );
    // a Y that moves by rounding only (0.1 nm) is not a helix; one that moves 0.1 mm is
    assert!(close(
        &ends("G21 G90\nG0 X0 Y0 Z5\nG18\nG2 X5 Y0.0000001 Z0 I5 K0 F100\n"),
        &[mm(5.0, 0.0000001)]
    ));
    assert!(err("G21 G90\nG0 X0 Y0 Z5\nG18\nG2 X5 Y0.1 Z0 I5 K0 F100\n").contains("a helix"));
    // the arc's dip in Z counts in Z's range; the plane codes are not listed as ignored
    let p = parse("G21 G90\nG0 X0 Y0 Z0\nG18 G2 X10 Z0 I5 K0 F600\n", &opts()).unwrap();
    assert!(
        p.warnings.iter().any(|w| w.starts_with("Z moved in 2 blocks (first at line 2, from -5 to 0 mm)")),
        "{:?}",
        p.warnings
    );
    assert!(!p.warnings.iter().any(|w| w.starts_with("G18")), "{:?}", p.warnings);
    assert!(
        err("G21\nG18\nG2 X5 J5 F100\n").contains("`G2`: J is not a centre word of an arc in the XZ plane")
    );
    assert!(
        err("G21\nG19\nG2 Z5 K2.5 C10 F100\n")
            .contains("`G2`: C with an arc in the YZ plane cannot be followed")
    );
}

/// The distance from `p` to the segment from `a` to `b`.
fn distance_to_segment(p: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    let d = b - a;
    let t = if d.norm_squared() > 0.0 { ((p - a).dot(&d) / d.norm_squared()).clamp(0.0, 1.0) } else { 0.0 };
    (p - (a + d * t)).norm()
}

/// Off the programmed path only where the plan says so, and within the tolerance: on runs of
/// short CAM moves with noise-sized wiggles (merged by G64 Q) and corners between them (blended
/// within G64 P), every sample that leaves the programmed polyline is labelled `blend`, and none
/// leaves it by more than P. (A plasma program had samples 4.4 um off labelled `feed`, and a
/// blend at a merged line's end 11.7 um off with P = 10 um: the merge's deviation and the
/// blend's added up.)
#[test]
fn off_the_programmed_path_only_in_blends_and_within_the_tolerance() {
    let mut state = 0xffa7_u64;
    let mut next = || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for (p, q) in [(0.01, 0.01), (0.02, 0.005), (0.005, 0.02)] {
        let mut text = format!("G21 G90 G64 P{p} Q{q}\nG1 X0 Y0 F1200\n");
        let mut points = vec![(0.0_f64, 0.0_f64)];
        let (mut x, mut y, mut heading) = (0.0_f64, 0.0_f64, 0.0_f64);
        for _ in 0..12 {
            // a run of 10-20 moves of 0.3-1 mm along one direction, each point off it by up to 4 um
            let n = 10 + (next() * 10.0) as usize;
            for _ in 0..n {
                let len = 0.3 + 0.7 * next();
                x += len * heading.cos();
                y += len * heading.sin();
                let wiggle = (next() - 0.5) * 0.008;
                let (px, py) = (x - wiggle * heading.sin(), y + wiggle * heading.cos());
                text += &format!("G1 X{px:.4} Y{py:.4}\n");
                points.push(((px * 1e4).round() / 1e4, (py * 1e4).round() / 1e4));
            }
            heading += (30.0 + 60.0 * next()).to_radians();
        }
        let program = parse(&text, &opts()).unwrap();
        let plan = Plan::new(&program.path, 0.002).unwrap();
        assert!(plan.summary.blends > 5, "P {p} Q {q}: {} blends", plan.summary.blends);
        let poly: Vec<Vector2<f64>> = points.iter().map(|&(x, y)| mm(x, y)).collect();
        let (mut off, mut worst) = (0, 0.0_f64);
        for s in plan.samples() {
            let at = s.pose.xy();
            let d =
                poly.windows(2).map(|w| distance_to_segment(&at, &w[0], &w[1])).fold(f64::INFINITY, f64::min);
            worst = worst.max(d);
            if d > 1e-9 {
                off += 1;
                assert_eq!(
                    s.motion,
                    Motion::Blend,
                    "P {p} Q {q}: t = {} s is {d} m off the program, labelled {:?}",
                    s.t,
                    s.motion
                );
            }
        }
        assert!(off > 0, "P {p} Q {q}: no sample left the program");
        assert!(worst <= p * 1e-3 + 1e-9, "P {p} Q {q}: {worst} m off the program");
    }
}

/// G94 (units per minute) is the feed mode this reader follows: taken without a warning, as G21
/// and G90 are (it was warned of as "ignored", the warning calling it "the one followed").
#[test]
fn g94_is_taken_without_a_warning() {
    let p = parse("G21 G90 G94\nG1 X5 Y0 F600\nM2\n", &opts()).unwrap();
    assert!(p.warnings.iter().all(|w| !w.contains("G94")), "{:?}", p.warnings);
}
