//! parakin inside LinuxCNC itself (issue 32): the module built and installed, a --sim
//! configuration, a program with lines, arcs and C moves run headless, and a fault on one joint.
//! Needs LinuxCNC (Debian's linuxcnc-uspace and linuxcnc-uspace-dev): where it is missing the
//! test is ignored with the reason (build.rs), unless PARAKIN_REQUIRE_LINUXCNC is set (CI sets it after installing
//! LinuxCNC), where that is a failure. One test: LinuxCNC runs one instance at a time.

use std::path::Path;

use parakin::direct::{Newton, NewtonOptions};
use parakin::kinematics::inverse_kinematics;
use parakin::{Pose, Robot};

use crate::common::{fails, ok, parakin, read_csv, tmp};

/// Program zero at the robot's home (the config's G54), millimetres and degrees.
const PROGRAM: &str = "G21 G90 G64 P0.01
G0 X0 Y0 C0
G1 X60 Y0 F6000
G3 X60 Y60 I0 J30
G1 X0 Y60 C10
G2 X-30 Y30 I0 J-30
G1 X-30 Y-30 C-8
G1 X0 Y0 C0
M2
";

fn column(h: &[String], rows: &[Vec<String>], name: &str) -> Vec<f64> {
    let c = h.iter().position(|x| x == name).unwrap_or_else(|| panic!("no column {name} in {h:?}"));
    rows.iter().map(|r| r[c].parse().unwrap()).collect()
}

/// Each drive angle on the turn within pi of its home angle (the module's rule).
fn joints(robot: &Robot, pose: &Pose, home: &[f64]) -> Vec<f64> {
    let q = inverse_kinematics(robot, pose).unwrap().q1();
    let tau = std::f64::consts::TAU;
    q.iter().zip(home).map(|(q, h)| q + tau * ((h - q) / tau).round()).collect()
}

/// The tests here need LinuxCNC: where it is not installed they are ignored with the reason
/// (build.rs); where PARAKIN_REQUIRE_LINUXCNC is set (CI, after installing it) they run, and
/// fail without it. This says why a part of LinuxCNC a test needs is missing.
fn require(present: bool, what: &str) {
    assert!(present, "{what} is missing (apt-get install linuxcnc-uspace linuxcnc-uspace-dev)");
}

/// A recording of a fault-free run: the joint commands are LinuxCNC's interpolation of our
/// inverse kinematics of its axis commands (1e-9 rad), the module's estimate is Newton's method on
/// the joints it was given (1e-9), every period's status `ok`, and the drives within the limits
/// given to `config` (6 rad/s, 60 rad/s^2).
fn check_recording(file: &Path, robot: &Robot, newton: &mut Newton) {
    let (h, rows) = read_csv(file);
    assert!(rows.len() > 1000, "{} periods", rows.len());
    let home = inverse_kinematics(robot, &robot.home()).unwrap().q1();
    let (x, y, c) = (column(&h, &rows, "x"), column(&h, &rows, "y"), column(&h, &rows, "c"));
    let q: Vec<Vec<f64>> = (1..=4).map(|i| column(&h, &rows, &format!("q{i}"))).collect();
    let fb: Vec<Vec<f64>> = (1..=4).map(|i| column(&h, &rows, &format!("q{i}_fb"))).collect();
    let est = [column(&h, &rows, "x_est"), column(&h, &rows, "y_est"), column(&h, &rows, "psi_est")];
    let pose = |k: usize| Pose::new(x[k] / 1000.0, y[k] / 1000.0, c[k].to_radians());
    let ik: Vec<Vec<f64>> = (0..rows.len()).map(|k| joints(robot, &pose(k), &home)).collect();
    let mut worst: f64 = 0.0;
    for k in 3..rows.len() {
        for i in 0..4 {
            let cubic = (ik[k - 3][i] + 4.0 * ik[k - 2][i] + ik[k - 1][i]) / 6.0;
            worst = worst.max((q[i][k] - cubic).abs());
        }
    }
    assert!(
        worst <= 1e-9,
        "{}: joint commands against the interpolated inverse kinematics: {worst} rad",
        file.display()
    );
    let mut worst: f64 = 0.0;
    for k in 1..rows.len() {
        let given: Vec<f64> = (0..4).map(|i| fb[i][k]).collect();
        newton.solve(&given, &Pose::new(est[0][k - 1], est[1][k - 1], est[2][k - 1]));
        let n = newton.pose();
        worst = worst.max((n.x - est[0][k]).abs()).max((n.y - est[1][k]).abs()).max((n.z - est[2][k]).abs());
    }
    assert!(
        worst <= 1e-9,
        "{}: the module's estimate against Newton's method on its joints: {worst}",
        file.display()
    );
    let ts = 0.001;
    let (mut speed, mut accel): (f64, f64) = (0.0, 0.0);
    for qi in &q {
        for k in 1..rows.len() - 1 {
            speed = speed.max((qi[k + 1] - qi[k - 1]).abs() / (2.0 * ts));
            accel = accel.max((qi[k + 1] - 2.0 * qi[k] + qi[k - 1]).abs() / (ts * ts));
        }
    }
    // (the axis limits hold the worst pose of the box: near its centre the drives keep well below)
    eprintln!(
        "{}: largest drive speed {speed:.4} rad/s (limit 6), acceleration {accel:.4} rad/s^2 (limit 60)",
        file.display()
    );
    assert!(speed <= 6.0 && accel <= 60.0, "drive speed {speed} rad/s, acceleration {accel} rad/s^2");
    assert!(speed > 0.1, "the program moves the drives ({speed} rad/s)");
    let status = h.iter().position(|x| x == "status").unwrap();
    assert!(rows.iter().all(|r| r[status] == "ok"), "{:?}", rows.iter().find(|r| r[status] != "ok"));
}

#[test]
#[cfg_attr(
    no_linuxcnc,
    ignore = "LinuxCNC is not installed (apt-get install linuxcnc-uspace linuxcnc-uspace-dev)"
)]
fn linuxcnc_runs_the_module_and_its_fault_isolation() {
    let present = Path::new("/usr/share/linuxcnc/Makefile.modinc").exists()
        && std::process::Command::new("linuxcnc").arg("-h").output().is_ok();
    require(present, "LinuxCNC");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let d = tmp();
    let p = d.path();
    // the module, built in a target folder of its own (this test runs inside cargo's)
    let target = root.join("target/linuxcnc-module");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_parakin"))
        .args(["linuxcnc", "install", "--source", root.to_str().unwrap()])
        .env("CARGO_TARGET_DIR", &target)
        .output()
        .unwrap();
    ok(&out);
    ok(&parakin(
        &[
            "linuxcnc",
            "config",
            "--robot",
            "paper",
            "--sim",
            "--output",
            "sim",
            "--drive-speed",
            "6",
            "--drive-accel",
            "60",
        ],
        p,
    ));
    let ini = std::fs::read_to_string(p.join("sim/parakin.ini")).unwrap();
    assert!(ini.contains("# The axis limits.") && ini.contains("KINEMATICS = parakinkins robot="), "{ini}");
    std::fs::write(p.join("part.ngc"), PROGRAM).unwrap();
    ok(&parakin(&["linuxcnc", "run", "--config", "sim", "--program", "part.ngc", "--output", "s.csv"], p));
    let robot = Robot::builtin("paper").unwrap();
    let mut newton = Newton::new(std::sync::Arc::new(robot.clone()), NewtonOptions::default());
    check_recording(&p.join("s.csv"), &robot, &mut newton);
    // a CAM-style program as shipped: Z moves, a tool change, spindle words, a dwell
    let part = root.join("examples/part.ngc");
    ok(&parakin(
        &["linuxcnc", "run", "--config", "sim", "--program", part.to_str().unwrap(), "--output", "part.csv"],
        p,
    ));
    check_recording(&p.join("part.csv"), &robot, &mut newton);
    let (hp, rp) = read_csv(&p.join("part.csv"));
    let (px, py) = (column(&hp, &rp, "x"), column(&hp, &rp, "y"));
    // its outline ends at (-10, -10) mm from program zero, the robot's home
    let last = rp.len() - 1;
    assert!((px[last] - 490.0).abs() < 1e-9 && (py[last] - 490.0).abs() < 1e-9, "{} {}", px[last], py[last]);

    // a step of 0.05 rad on joint 2's feedback half a second into the program
    ok(&parakin(
        &[
            "linuxcnc",
            "run",
            "--config",
            "sim",
            "--program",
            "part.ngc",
            "--output",
            "f.csv",
            "--fault",
            "2:0.05@0.5",
        ],
        p,
    ));
    let (h, rows) = read_csv(&p.join("f.csv"));
    let q: Vec<Vec<f64>> = (1..=4).map(|i| column(&h, &rows, &format!("q{i}"))).collect();
    let fb2 = column(&h, &rows, "q2_fb");
    let est = [column(&h, &rows, "x_est"), column(&h, &rows, "y_est"), column(&h, &rows, "psi_est")];
    let status: Vec<String> =
        rows.iter().map(|r| r[h.iter().position(|x| x == "status").unwrap()].clone()).collect();
    let step = (1..rows.len()).find(|&k| (fb2[k] - q[1][k - 1]).abs() > 0.04).expect("the fault's step");
    let named = (step..rows.len()).find(|&k| status[k] == "isolated:q2").expect("joint 2 isolated");
    assert!(named - step < 5, "isolated {} periods after the step", named - step);
    assert!(status[..step].iter().all(|s| s == "ok"));
    let mut worst: f64 = 0.0;
    for k in named..rows.len() {
        // the joints commanded a period before (the loopback's feedback), without the fault
        let cmd: Vec<f64> = (0..4).map(|i| q[i][k - 1]).collect();
        newton.solve(&cmd, &Pose::new(est[0][k], est[1][k], est[2][k]));
        let n = newton.pose();
        worst = worst.max((n.x - est[0][k]).abs()).max((n.y - est[1][k]).abs()).max((n.z - est[2][k]).abs());
    }
    assert!(worst <= 1e-6, "the estimate with joint 2 isolated: {worst} from the commanded pose");

    // docs/linuxcnc.md's commands as written (but `install`, done above into a target folder of
    // this test's, and the apt line), from a folder with the repository's examples/
    let (page, q) = crate::docs::page_and_folder("docs/linuxcnc.md");
    let mut ran = 0;
    for args in crate::docs::page_commands(&page) {
        if args[..2] == ["linuxcnc", "install"] {
            continue;
        }
        crate::docs::runs("docs/linuxcnc.md", &args, q.path());
        ran += 1;
    }
    assert_eq!(ran, 4, "config, two runs and the rs274 plan");
    check_recording(&q.path().join("samples.csv"), &robot, &mut newton);
    let (h, rows) = read_csv(&q.path().join("faulty.csv"));
    let status = h.iter().position(|x| x == "status").unwrap();
    assert!(rows.iter().any(|r| r[status] == "isolated:q2"), "the page's fault is isolated");
    assert!(q.path().join("part.csv").exists());

    // a program LinuxCNC refuses: one line, a failure's exit code, no samples file
    std::fs::write(p.join("far.ngc"), "G21 G90\nG1 X1500 Y0 F600\nM2\n").unwrap();
    let out =
        parakin(&["linuxcnc", "run", "--config", "sim", "--program", "far.ngc", "--output", "x.csv"], p);
    fails(&out, &["far.ngc: LinuxCNC: "]);
    assert!(!p.join("x.csv").exists());
    // a configuration `run` cannot drive, and bad flags
    fails(
        &parakin(
            &["linuxcnc", "run", "--config", "nowhere", "--program", "part.ngc", "--output", "x.csv"],
            p,
        ),
        &["--config nowhere"],
    );
    fails(
        &parakin(
            &[
                "linuxcnc",
                "run",
                "--config",
                "sim",
                "--program",
                "part.ngc",
                "--output",
                "x.csv",
                "--fault",
                "5:0.1@1",
            ],
            p,
        ),
        &["--fault 5:0.1@1: give JOINT:STEP_RAD@T_S"],
    );
}

/// Each sample's distance to the other trajectory's polyline, the other's samples near it in
/// arc length (both follow the path in order): the largest [m].
fn path_distance(a: &[(f64, f64)], b: &[(f64, f64)]) -> f64 {
    let arc = |p: &[(f64, f64)]| {
        let mut s = vec![0.0];
        for w in p.windows(2) {
            s.push(s.last().unwrap() + (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1));
        }
        s
    };
    let (sa, sb) = (arc(a), arc(b));
    let mut worst: f64 = 0.0;
    let mut lo = 0;
    for (k, p) in a.iter().enumerate() {
        while lo + 1 < b.len() && sb[lo + 1] < sa[k] - 0.005 {
            lo += 1;
        }
        let mut best = f64::INFINITY;
        let mut j = lo;
        while j + 1 < b.len() && sb[j] <= sa[k] + 0.005 {
            let (q0, q1) = (b[j], b[j + 1]);
            let (dx, dy) = (q1.0 - q0.0, q1.1 - q0.1);
            let l2 = dx * dx + dy * dy;
            let t =
                if l2 > 0.0 { (((p.0 - q0.0) * dx + (p.1 - q0.1) * dy) / l2).clamp(0.0, 1.0) } else { 0.0 };
            best = best.min((p.0 - q0.0 - t * dx).hypot(p.1 - q0.1 - t * dy));
            j += 1;
        }
        if best.is_finite() {
            worst = worst.max(best);
        }
    }
    worst
}

/// `plan --interpreter rs274`: LinuxCNC's interpreter reads the corpus's programs that the
/// built-in reader reads too and gives the same moves (the same end, the path within the
/// blending tolerances), reads what the built-in reader refuses (O-word subroutines with
/// parameters and expressions, a canned cycle), and its refusals are one line naming the line.
#[test]
#[cfg_attr(
    no_linuxcnc,
    ignore = "LinuxCNC is not installed (apt-get install linuxcnc-uspace linuxcnc-uspace-dev)"
)]
fn linuxcncs_interpreter_reads_the_same_moves_and_the_whole_dialect() {
    let present = std::process::Command::new("/usr/bin/python3")
        .args(["-c", "import gcode, rs274.interpret"])
        .output()
        .is_ok_and(|o| o.status.success());
    require(present, "LinuxCNC's Python module gcode");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let corpus = root.join("crates/parakin/tests/gcode-corpus");
    let d = tmp();
    let p = d.path();
    let xy = |file: &str| {
        let (h, rows) = read_csv(&p.join(file));
        let (x, y) = (column(&h, &rows, "x"), column(&h, &rows, "y"));
        x.into_iter().zip(y).collect::<Vec<_>>()
    };
    for name in [
        "linuxcnc-arcspiral-r.ngc",
        "linuxcnc-steve-g91_1.ngc",
        "linuxcnc-skeleton.ngc",
        "sketchucam-arc-rword.gcode",
        "vectric-demo.gcode",
        "fusion360-grbl-hole-boring.nc",
        "gcodetools-longmill-line.nc",
        "pcb2gcode-back.ngc",
    ] {
        let program = corpus.join(name);
        let program = program.to_str().unwrap();
        let common =
            ["plan", "--robot", "paper", "--path", program, "--ts", "0.005", "--tolerance", "0.0001"];
        ok(&parakin(&[&common[..], &["--output", "b.csv"]].concat(), p));
        let out = parakin(&[&common[..], &["--output", "r.csv", "--interpreter", "rs274"]].concat(), p);
        ok(&out);
        assert!(String::from_utf8_lossy(&out.stderr).contains("LinuxCNC's interpreter read the program"));
        let (b, r) = (xy("b.csv"), xy("r.csv"));
        let (eb, er) = (b.last().unwrap(), r.last().unwrap());
        assert!(
            (eb.0 - er.0).abs() < 1e-9 && (eb.1 - er.1).abs() < 1e-9,
            "{name}: ends at {er:?} against {eb:?}"
        );
        let apart = path_distance(&r, &b).max(path_distance(&b, &r));
        eprintln!("{name}: the two readers' paths at most {:.3} um apart", apart * 1e6);
        // (the built-in reader blends within the program's own G64 P, at most 0.1 mm here; the
        // interpreter's moves within --tolerance)
        assert!(apart <= 2.5e-4, "{name}: the paths {apart} m apart");
    }
    // what only the interpreter reads: subroutines with parameters and expressions, a canned cycle
    std::fs::write(
        p.join("sub.ngc"),
        "G21 G90\n#1 = 10\no100 sub\n  G1 X[#1 * 2] Y[#2 + 1] F600\no100 endsub\nG0 X0 Y0\no100 call [5] [3]\nG1 X[#1] Y0\nM2\n",
    )
    .unwrap();
    for program in ["sub.ngc", corpus.join("err-pcb2gcode-drill-g81.ngc").to_str().unwrap()] {
        let common = ["plan", "--robot", "paper", "--path", program, "--ts", "0.005"];
        assert!(
            !parakin(&[&common[..], &["--output", "b.csv"]].concat(), p).status.success(),
            "{program}: the built-in reader refuses it"
        );
        ok(&parakin(&[&common[..], &["--output", "r.csv", "--interpreter", "rs274"]].concat(), p));
    }
    let r = xy("r.csv");
    assert!(r.len() > 10);
    ok(&parakin(
        &["plan", "--path", "sub.ngc", "--ts", "0.005", "--output", "s.csv", "--interpreter", "rs274"],
        p,
    ));
    let s = xy("s.csv");
    let end = s.last().unwrap();
    // o100 call [5] [3]: X = 10, Y = 4 mm (its own #1, #2), then X = #1 = 10 mm, Y 0: program zero at the home
    assert!((end.0 - 0.51).abs() < 1e-12 && (end.1 - 0.5).abs() < 1e-12, "{end:?}");
    assert!(
        s.iter().any(|q| (q.0 - 0.51).abs() < 1e-9 && (q.1 - 0.504).abs() < 1e-9),
        "the subroutine's move to (10, 4) mm"
    );
    // a tool chosen by a parameter, as LinuxCNC's own 3D_Chips.ngc does (`T#<t>M6`): the module
    // crashed on it (the words left out were the numbered ones only)
    std::fs::write(
        p.join("tool.ngc"),
        "G21 G90\n#<t> = 3\nT#<t>M6 G43 H#<t>\nG1 X5 Y0 F600\nT[#<t> + 1] M6\nG1 X10\nM2\n",
    )
    .unwrap();
    let out = parakin(
        &["plan", "--path", "tool.ngc", "--ts", "0.005", "--output", "t.csv", "--interpreter", "rs274"],
        p,
    );
    ok(&out);
    assert!(String::from_utf8_lossy(&out.stderr).contains("6 words of tool changes and tool length offsets"));
    assert!((xy("t.csv").last().unwrap().0 - 0.51).abs() < 1e-12);
    std::fs::write(p.join("bad.ngc"), "G21\nG1 X1 F100\nG1 X[1/0]\nM2\n").unwrap();
    fails(
        &parakin(
            &["plan", "--path", "bad.ngc", "--ts", "0.005", "--output", "x.csv", "--interpreter", "rs274"],
            p,
        ),
        &["bad.ngc: LinuxCNC's interpreter: line 3: Attempt to divide by zero"],
    );
}
