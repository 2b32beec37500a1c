//! The readers that take a file name (`parakin::files`): what each refuses, typed, and the one
//! message that the command line and the Python package print.

use parakin::GcodeError;
use std::path::Path;

use parakin::files::{self, FileError, Overrides, table::TableError};
use parakin::trajectory::Limits;
use parakin::{Pose, Robot};

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

#[test]
fn a_robot_is_a_built_in_name_or_a_file() {
    assert_eq!(files::load_robot("paper").unwrap().n_legs(), 4);
    let e = files::load_robot("no-such-robot").unwrap_err();
    assert!(matches!(&e, FileError::UnknownRobot { spec } if spec == "no-such-robot"), "{e:?}");
    assert!(e.to_string().contains("neither a built-in robot (paper, paper3"), "{e}");
    let d = tmp();
    let bad = d.path().join("bad.toml");
    std::fs::write(&bad, "[[leg]]\nbase = [0.0, 0.0]\n").unwrap();
    let e = files::load_robot(bad.to_str().unwrap()).unwrap_err();
    assert!(matches!(&e, FileError::Robot { .. }) && e.library_error().is_some(), "{e:?}");
    assert!(files::message(&e).starts_with(&format!("{}: ", bad.display())), "{e}");
    // a folder exists but cannot be read as a file: the reason from the system, once
    let e = files::load_robot(d.path().to_str().unwrap()).unwrap_err();
    assert!(matches!(&e, FileError::Read { what: "robot file ", .. }), "{e:?}");
    let m = files::message(&e);
    assert!(m.starts_with("cannot read robot file ") && m.matches("(os error").count() == 1, "{m}");
}

#[test]
fn a_placement_of_a_path_in_the_robots_frame_is_refused_with_the_front_ends_names() {
    let d = tmp();
    let home = Pose::new(0.5, 0.5, 0.0);
    let origin = Some(parakin::nalgebra::Vector2::new(0.5, 0.5));
    let e = files::read_path("demo", home, origin, 1.0, Limits::default(), &mut |_| {}).unwrap_err();
    let FileError::Placement(p) = &e else { panic!("{e:?}") };
    assert!(!p.looks_like_gcode);
    assert_eq!(
        p.describe("ORIGIN", "SCALE"),
        "ORIGIN and SCALE place G-code programs; demo is the built-in demo path, already in the robot's frame (move its points instead)"
    );
    // a program under another name is told to be renamed
    let cnc = d.path().join("part.cnc");
    std::fs::write(&cnc, "G0 X1 Y1\n").unwrap();
    let e =
        files::read_path(cnc.to_str().unwrap(), home, None, 2.0, Limits::default(), &mut |_| {}).unwrap_err();
    assert!(matches!(&e, FileError::Placement(p) if p.looks_like_gcode), "{e:?}");
    assert!(e.to_string().starts_with("origin and scale place G-code programs, read by their names"), "{e}");
}

#[test]
fn a_programs_refusals_are_file_line_why_and_its_warnings_notes() {
    let d = tmp();
    let home = Pose::new(0.5, 0.5, 0.0);
    let bad = d.path().join("bad.ngc");
    std::fs::write(&bad, "G21 G90\nG81 X1 Y1 Z-1 R1\nG1 X1 F100\nG83 X2\n").unwrap();
    let name = bad.to_str().unwrap();
    let e = files::read_path(name, home, None, 1.0, Limits::default(), &mut |_| {}).unwrap_err();
    let FileError::Program { error, .. } = &e else { panic!("{e:?}") };
    assert!(
        matches!(error, parakin::Error::Gcode(GcodeError::Program { refused, more: 0 }) if refused.len() == 2),
        "{error:?}"
    );
    let lines: Vec<String> = e.to_string().lines().map(str::to_string).collect();
    assert_eq!(lines.len(), 2, "{lines:?}");
    assert!(
        lines[0].starts_with(&format!("{name}:2: `G81`"))
            && lines[1].starts_with(&format!("{name}:4: `G83`")),
        "{lines:?}"
    );
    let good = d.path().join("good.ngc");
    std::fs::write(&good, "G21 G90\nS1000 M3\nG1 X1 F100\nM5\n").unwrap();
    let mut notes = Vec::new();
    let path =
        files::read_path(good.to_str().unwrap(), home, None, 1.0, Limits::default(), &mut |w| notes.push(w))
            .unwrap();
    assert!(!path.segments.is_empty());
    assert!(
        notes.iter().all(|n| n.starts_with(&format!("{}: ", good.display()))) && notes.len() >= 2,
        "{notes:?}"
    );
}

#[test]
fn a_scenario_reads_every_file_it_names_and_says_which_one_failed() {
    let d = tmp();
    let text = "robot = \"paper\"\nts = 0.002\nduration = 0.1\npath = \"missing.toml\"\n[controller]\nkind = \"pd\"\nkp = 100.0\nkd = 10.0\n";
    let e = files::load_scenario(text, "s.toml", d.path(), Overrides::default(), &mut |_| {}).unwrap_err();
    // named with the scenario and its key (issue 33), the reader's error inside
    let FileError::Named { scenario, key, value, error } = &e else { panic!("{e:?}") };
    assert_eq!((scenario.as_str(), *key, value.as_str()), ("s.toml", "path", "missing.toml"));
    assert!(
        matches!(&**error, FileError::Read { what: "", file, .. } if file.ends_with("missing.toml")),
        "{e:?}"
    );
    let said = files::message(&e);
    assert!(
        said.starts_with("s.toml: path = \"missing.toml\": cannot read ") && said.contains("(os error 2)"),
        "{said}"
    );
    // an open-loop controller's torque table: its own errors, with the file and the line
    let torques = d.path().join("u.csv");
    std::fs::write(&torques, "t,u1,u2,u3\n0,0,0,0\n").unwrap();
    let text = "robot = \"paper\"\nts = 0.002\nduration = 0.1\n[controller]\nkind = \"open-loop\"\ntorques = \"u.csv\"\n";
    let e = files::load_scenario(text, "s.toml", d.path(), Overrides::default(), &mut |_| {}).unwrap_err();
    assert!(
        matches!(&e, FileError::Table(TableError::MissingColumn { column, .. }) if column == "u4"),
        "{e:?}"
    );
    assert!(e.to_string().ends_with("missing column 'u4' (the robot has 4 drives)"), "{e}");
    // a scenario that is not valid: its name in front
    let e =
        files::load_scenario("ts = -1\n", "s.toml", d.path(), Overrides::default(), &mut |_| {}).unwrap_err();
    assert!(matches!(&e, FileError::Scenario { place, .. } if place == "s.toml"), "{e:?}");
    assert!(
        files::resolve(Path::new("/x"), "paper") == "paper"
            && files::resolve(Path::new("/x"), "a.csv") == "/x/a.csv"
    );
    let _ = Robot::builtin("paper");
}

/// The table writer's rows read back through the table reader (CSV) and as NumPy's format
/// (`.npy`: the header's shape is the rows written); a fill that fails leaves no file and the
/// earlier output as it was; a folder is refused as an output, typed.
#[test]
fn tables_are_written_whole_or_not_at_all() {
    use parakin::files::atomic::WriteError;
    use parakin::files::table::{CsvRows, Kind, write_table};
    let d = tmp();
    let columns = vec![
        ("t".to_string(), Kind::F64),
        ("x".to_string(), Kind::F64),
        ("status".to_string(), Kind::Text(8)),
    ];
    let rows: Vec<[f64; 2]> = (0..5).map(|k| [k as f64 * 0.002, (k as f64).sin() / 3.0]).collect();
    let write = |path: &Path, fail: bool| {
        write_table(path, |out| -> Result<u64, Box<dyn std::error::Error>> {
            let mut line = out.header(&columns)?;
            for r in &rows {
                line.num(r[0]).num(r[1]).text("ok").end(out.writer())?;
            }
            if fail {
                return Err("the fill failed".into());
            }
            Ok(rows.len() as u64)
        })
    };
    let csv = d.path().join("t.csv");
    write(&csv, false).unwrap();
    let mut reader = CsvRows::open(&csv).unwrap();
    let c = reader.columns(&["t".to_string(), "x".to_string()]).unwrap();
    let mut back = Vec::new();
    while reader.next_row().unwrap() {
        back.push([reader.number(&c[0]).unwrap(), reader.number(&c[1]).unwrap()]);
    }
    assert_eq!(back, rows, "every number reads back exactly");
    let before = std::fs::read(&csv).unwrap();
    assert!(write(&csv, true).is_err());
    assert_eq!(std::fs::read(&csv).unwrap(), before, "a failed write keeps the earlier output");
    let leftovers: Vec<_> = std::fs::read_dir(d.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(leftovers.len(), 1, "no temporary file is left: {leftovers:?}");
    let npy = d.path().join("t.npy");
    write(&npy, false).unwrap();
    let bytes = std::fs::read(&npy).unwrap();
    let header = String::from_utf8_lossy(&bytes[10..128]);
    assert!(header.contains("'shape': (5"), "{header}");
    assert_eq!((bytes.len() - bytes.iter().position(|&b| b == b'\n').unwrap() - 1) % (8 + 8 + 8), 0);
    let e = write(d.path(), false).unwrap_err();
    let e = e.downcast_ref::<WriteError>().expect("a WriteError");
    assert!(matches!(e, WriteError::Directory { .. }), "{e}");
}
