//! `parakin ik`: inverse kinematics of a trajectory file.

use std::path::PathBuf;

use parakin::Robot;
use parakin::kinematics::inverse_kinematics;
use parakin::model::samples::circle_motion;

use crate::common::{fails, ok, parakin, read_csv, tmp, write_trajectory};

#[test]
fn ik_writes_joints_with_velocities_and_accelerations() {
    let d = tmp();
    write_trajectory(&d.path().join("traj.csv"), 0.01, 300);
    ok(&parakin(&["ik", "--robot", "paper", "--input", "traj.csv", "--output", "joints.csv"], d.path()));
    let (h, rows) = read_csv(&d.path().join("joints.csv"));
    assert_eq!(h.join(","), "t,q1,q2,q3,q4,dq1,dq2,dq3,dq4,ddq1,ddq2,ddq3,ddq4");
    assert_eq!(rows.len(), 301);
    let robot = Robot::builtin("paper").unwrap();
    let num = |s: &str| s.parse::<f64>().unwrap();
    for (k, row) in rows.iter().enumerate() {
        let x = circle_motion(&robot, 0.08, 2.0, k as f64 * 0.01).0;
        let q = inverse_kinematics(&robot, &x).unwrap().q1();
        for i in 0..4 {
            // Unwrapped, so equal modulo 2 pi; continuous along the file.
            assert!(parakin::wrap_angle(num(&row[1 + i]) - q[i]).abs() < 1e-13);
            if k > 0 {
                assert!((num(&row[1 + i]) - num(&rows[k - 1][1 + i])).abs() < 0.5);
            }
        }
        // dq against central differences of q.
        if k > 0 && k < 300 {
            for i in 0..4 {
                let fd = (num(&rows[k + 1][1 + i]) - num(&rows[k - 1][1 + i])) / 0.02;
                assert!((num(&row[5 + i]) - fd).abs() < 1e-3 * (1.0 + fd.abs()), "row {k}");
                let fdd = (num(&rows[k + 1][5 + i]) - num(&rows[k - 1][5 + i])) / 0.02;
                assert!((num(&row[9 + i]) - fdd).abs() < 1e-2 * (1.0 + fdd.abs()), "row {k}");
            }
        }
    }
    // Poses only: q columns only.
    std::fs::write(d.path().join("p.csv"), "t,x,y,psi\n0,0.5,0.5,0\n0.1,0.52,0.5,0.1\n").unwrap();
    ok(&parakin(&["ik", "--robot", "paper3", "--input", "p.csv", "--output", "q.csv"], d.path()));
    assert_eq!(read_csv(&d.path().join("q.csv")).0.join(","), "t,q1,q2,q3");
}

#[test]
fn ik_bad_inputs_leave_no_output() {
    let d = tmp();
    let p = d.path();
    let cases: Vec<(&str, &str, Vec<&str>)> = vec![
        (
            "unreach.csv",
            "t,x,y,psi\n0,0.5,0.5,0\n0.1,1.2,0.5,0\n",
            vec!["unreach.csv line 3 (t = 0.1)", "leg 1 cannot reach", "0.270470 m beyond"],
        ),
        ("text.csv", "t,x,y,psi\n0,0.5,abc,0\n", vec!["text.csv line 2, column 'y': 'abc' is not a number"]),
        ("nan.csv", "t,x,y,psi\n0,0.5,NaN,0\n", vec!["nan.csv line 2, column 'y'", "not a finite number"]),
        ("cols.csv", "t,x,y\n0,0.5,0.5\n", vec!["cols.csv: missing column 'psi'"]),
        ("ragged.csv", "t,x,y,psi\n0,0.5,0.5\n", vec!["ragged.csv: line 2: 3 fields where the header has 4"]),
        (
            "time.csv",
            "t,x,y,psi\n0,0.5,0.5,0\n0,0.5,0.5,0\n",
            vec!["time.csv line 3: t = 0 does not increase"],
        ),
        (
            "partial.csv",
            "t,x,y,psi,vx,vy\n0,0.5,0.5,0,0,0\n",
            vec!["has some of the columns vx,vy,omega but not 'omega'"],
        ),
        ("empty.csv", "t,x,y,psi\n", vec!["empty.csv: no data rows"]),
        ("nothing.csv", "", vec!["nothing.csv: empty: no header row"]),
        ("blank.csv", "\n\r\n\n", vec!["blank.csv: empty: no header row"]),
        // the line in the file, whatever the line ends and blank lines before it
        ("crlf.csv", "t,x,y,psi\r\n\r\n0,0.5,0.5,0\r\n0.1,0.5,q,0\r\n", vec!["crlf.csv line 4, column 'y'"]),
        ("cr.csv", "t,x,y,psi\r0,0.5,0.5,0\r\r0.1,0.5,q,0\r", vec!["cr.csv line 4, column 'y'"]),
        ("quoted.csv", "t,x,y,psi\n\"0\",0.5,0.5,0\n\n0.1,0.5,q,0\n", vec!["quoted.csv line 4, column 'y'"]),
    ];
    for (name, text, needles) in cases {
        std::fs::write(p.join(name), text).unwrap();
        fails(&parakin(&["ik", "--robot", "paper", "--input", name, "--output", "out.csv"], p), &needles);
        assert!(!p.join("out.csv").exists(), "{name}: no output file");
    }
    fails(
        &parakin(&["ik", "--robot", "paper", "--input", "none.csv", "--output", "out.csv"], p),
        &["cannot read none.csv"],
    );
    // An existing output survives a failing run; no temporary file is left behind.
    std::fs::write(p.join("out.csv"), "precious").unwrap();
    fails(
        &parakin(&["ik", "--robot", "paper", "--input", "unreach.csv", "--output", "out.csv"], p),
        &["leg 1"],
    );
    assert_eq!(std::fs::read_to_string(p.join("out.csv")).unwrap(), "precious");
    let leftovers: Vec<PathBuf> = std::fs::read_dir(p)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|f| f.to_string_lossy().contains("parakin-tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}
