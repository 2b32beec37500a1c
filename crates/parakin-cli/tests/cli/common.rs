//! What every test of the command uses: launching the built binary, checking its outcome, temporary
//! folders, the test motion as a trajectory file, reading CSV and `.npy` outputs, measuring a
//! run's peak memory.

use std::path::Path;
use std::process::{Command, Output};

use parakin::Robot;
use parakin::model::samples::circle_motion;

pub fn parakin(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_parakin")).args(args).current_dir(dir).output().expect("the binary runs")
}

pub fn ok(out: &Output) -> String {
    assert!(out.status.success(), "failed: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout.clone()).unwrap()
}

/// A failing run: a failure's exit code (1, or 3 to 8 by the error's kind: README.md, "Exit
/// codes"; not 2, a usage error), exactly one line on stderr, which contains each of `needles`.
pub fn fails(out: &Output, needles: &[&str]) {
    assert!(
        matches!(out.status.code(), Some(1 | 3..=8)),
        "exit {:?}, stderr: {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.starts_with("parakin: error: "), "{err}");
    for n in needles {
        assert!(err.contains(n), "'{n}' not in: {err}");
    }
    assert!(!err.contains("panicked"));
}

pub fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

/// The main job's output folder (`parakin run --output <folder>`), run once for every test that
/// only reads it (the run takes seconds; the tests that read its plots, its report, its golden
/// files and its trajectory share it). A test that writes must write into a folder of its own.
pub fn main_job() -> &'static Path {
    static RUN: std::sync::OnceLock<tempfile::TempDir> = std::sync::OnceLock::new();
    RUN.get_or_init(|| {
        let d = tmp();
        ok(&parakin(&["run", "--output", "out"], d.path()));
        d
    })
    .path()
}

pub fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r.records().map(|x| x.unwrap().iter().map(String::from).collect()).collect();
    (h, rows)
}

/// Writes the test motion as a trajectory CSV.
pub fn write_trajectory(path: &Path, ts: f64, steps: usize) {
    let robot = Robot::builtin("paper").unwrap();
    let mut s = String::from("t,x,y,psi,vx,vy,omega,ax,ay,alpha\n");
    for k in 0..=steps {
        let t = k as f64 * ts;
        let (x, v, a) = circle_motion(&robot, 0.08, 2.0, t);
        let f: Vec<String> = x.iter().chain(v.iter()).chain(a.iter()).map(|c| c.to_string()).collect();
        s += &format!("{t},{}\n", f.join(","));
    }
    std::fs::write(path, s).unwrap();
}

/// The peak memory of one run \[KiB\]: the child's VmHWM, read from /proc while it runs (the
/// rusage of a finished child would also count the test process's memory, which a spawned child
/// inherits until it execs).
#[cfg(target_os = "linux")]
pub fn peak_kib(args: &[&str], dir: &Path) -> u64 {
    let mut child = Command::new(env!("CARGO_BIN_EXE_parakin"))
        .args(args)
        .current_dir(dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let status = format!("/proc/{}/status", child.id());
    let mut peak = 0;
    loop {
        let hwm = std::fs::read_to_string(&status).ok().and_then(|s| {
            s.lines().find_map(|l| {
                l.strip_prefix("VmHWM:").and_then(|v| v.trim().trim_end_matches(" kB").parse::<u64>().ok())
            })
        });
        peak = peak.max(hwm.unwrap_or(0));
        if let Some(done) = child.try_wait().unwrap() {
            assert!(done.success(), "{args:?} failed");
            return peak;
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
}

/// Reads an `.npy` record array (NumPy's format 1.0) as its column names and per row the fields
/// as text (floats in their shortest round-trip form, as the CSV writes them).
pub fn read_npy(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00", "magic and version");
    let len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    assert_eq!((10 + len) % 64, 0, "the data starts 64-byte aligned");
    let header = std::str::from_utf8(&bytes[10..10 + len]).unwrap();
    assert!(header.ends_with('\n') && header.contains("'fortran_order': False"), "{header}");
    let descr = &header[header.find("'descr': [").unwrap() + 10..header.find("], 'fortran_order'").unwrap()];
    let columns: Vec<(String, String)> = descr
        .split("), (")
        .map(|c| {
            let parts: Vec<&str> = c.trim_matches(|ch| ch == '(' || ch == ')').split(", ").collect();
            (parts[0].trim_matches('\'').to_string(), parts[1].trim_matches('\'').to_string())
        })
        .collect();
    let shape = &header[header.find("'shape': (").unwrap() + 10..];
    let rows: usize = shape[..shape.find(',').unwrap()].trim().parse().unwrap();
    let width = |t: &str| t.strip_prefix("|S").map_or(8, |n| n.parse::<usize>().unwrap());
    let record: usize = columns.iter().map(|c| width(&c.1)).sum();
    let data = &bytes[10 + len..];
    assert_eq!(data.len(), rows * record, "{rows} records of {record} bytes");
    let table = data
        .chunks(record)
        .map(|r| {
            let mut at = 0;
            columns
                .iter()
                .map(|(_, t)| {
                    let f = &r[at..at + width(t)];
                    at += width(t);
                    match t.as_str() {
                        "<f8" => {
                            let v = f64::from_le_bytes(f.try_into().unwrap());
                            if v.is_nan() { String::new() } else { format!("{v:?}") }
                        }
                        "<i8" => i64::from_le_bytes(f.try_into().unwrap()).to_string(),
                        _ => String::from_utf8(f.iter().copied().take_while(|b| *b != 0).collect()).unwrap(),
                    }
                })
                .collect()
        })
        .collect();
    (columns.into_iter().map(|c| c.0).collect(), table)
}
