//! Files and streams: pipes, FIFOs, links and carriage returns read and written as files, the
//! streamed `ik` and `fk` against the whole-file versions, `.npy` output, memory flat in the length.

use std::path::Path;
use std::process::Command;

use crate::common::{fails, main_job, ok, parakin, peak_kib, read_csv, read_npy, tmp, write_trajectory};
use crate::golden::fingerprint;

/// `ik` and `fk --desired` read a pipe as they read the file: the header and the rows arrive in
/// pieces, a pause between them (the reader must not open a pipe twice: a second open would take
/// the rows that the first read ahead); a file whose lines end in carriage returns alone reads as
/// the same file with LF line ends.
#[test]
fn pipes_and_carriage_returns_read_as_files() {
    use std::io::Write as _;
    let d = tmp();
    ok(&parakin(&["plan", "--path", "demo", "--ts", "0.002", "--output", "traj.csv"], d.path()));
    ok(&parakin(&["ik", "--robot", "paper", "--input", "traj.csv", "--output", "file.csv"], d.path()));
    let text = std::fs::read(d.path().join("traj.csv")).unwrap();
    let header_end = text.iter().position(|&b| b == b'\n').unwrap() + 1;
    let piped = |args: &[&str]| {
        let mut child = Command::new(env!("CARGO_BIN_EXE_parakin"))
            .args(args)
            .current_dir(d.path())
            .stdin(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let mut stdin = child.stdin.take().unwrap();
        stdin.write_all(&text[..header_end]).unwrap();
        stdin.flush().unwrap();
        std::thread::sleep(std::time::Duration::from_millis(300));
        for chunk in text[header_end..].chunks(5000) {
            stdin.write_all(chunk).unwrap();
        }
        drop(stdin);
        let out = child.wait_with_output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    };
    piped(&["ik", "--robot", "paper", "--input", "/dev/stdin", "--output", "pipe.csv"]);
    let file = std::fs::read(d.path().join("file.csv")).unwrap();
    assert_eq!(std::fs::read(d.path().join("pipe.csv")).unwrap(), file);
    let ff = |desired: &'static str, output: &'static str| {
        ["fk", "--robot", "paper", "--input", "file.csv", "--desired", desired]
            .into_iter()
            .chain(["--method", "feedforward", "--ts", "0.002", "--output", output])
            .collect::<Vec<_>>()
    };
    ok(&parakin(&ff("traj.csv", "ff_file.csv"), d.path()));
    piped(&ff("/dev/stdin", "ff_pipe.csv"));
    assert_eq!(
        std::fs::read(d.path().join("ff_pipe.csv")).unwrap(),
        std::fs::read(d.path().join("ff_file.csv")).unwrap()
    );
    // carriage returns alone: no line feed in the whole file
    let cr: Vec<u8> = text.iter().map(|&b| if b == b'\n' { b'\r' } else { b }).collect();
    std::fs::write(d.path().join("cr.csv"), cr).unwrap();
    ok(&parakin(&["ik", "--robot", "paper", "--input", "cr.csv", "--output", "cr_out.csv"], d.path()));
    assert_eq!(std::fs::read(d.path().join("cr_out.csv")).unwrap(), file);
    // ... and such a file is streamed, not gathered whole as one long "line" (by `fk`'s pass
    // over `t`, or by the reader of the run): CR-only files of 40 and 60 MB in a bounded peak
    let to_cr = |name: &str, cr_name: &str| {
        let bytes = std::fs::read(d.path().join(name)).unwrap();
        let cr: Vec<u8> = bytes.iter().map(|&b| if b == b'\n' { b'\r' } else { b }).collect();
        std::fs::write(d.path().join(cr_name), &cr).unwrap();
        cr.len() >> 20
    };
    write_trajectory(&d.path().join("big.csv"), 0.0001, 200_000);
    ok(&parakin(&["ik", "--robot", "paper", "--input", "big.csv", "--output", "big_joints.csv"], d.path()));
    for (command, input, cr_input) in
        [("ik", "big.csv", "big_cr.csv"), ("fk", "big_joints.csv", "big_joints_cr.csv")]
    {
        let mb = to_cr(input, cr_input);
        let mut args = vec![command, "--robot", "paper", "--input", cr_input, "--output", "big_out.csv"];
        if command == "fk" {
            args.extend(["--method", "feedback"]);
        }
        let peak = peak_kib(&args, d.path());
        assert!(mb >= 30 && peak < 24 * 1024, "{command} on a CR-only file of {mb} MB: peak {peak} KiB");
    }
}

/// Issue 14: `ik` and `fk` stream, and their outputs are byte for byte what the whole-file
/// versions wrote. The golden fingerprints were taken with the last whole-file build (commit
/// aad9edc, through PARAKIN_GOLDEN_BIN) on the main job's files: a trajectory with velocities and
/// accelerations, its joints, the same joints with gaps (for `gap:N`) and a one-row file; every
/// method, feedforward with `--desired`.
#[test]
fn streaming_ik_and_fk_write_what_the_whole_file_versions_wrote() {
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/stream-fingerprints.txt");
    let bin = std::env::var_os("PARAKIN_GOLDEN_BIN")
        .map_or_else(|| env!("CARGO_BIN_EXE_parakin").into(), std::path::PathBuf::from);
    let run = |args: &[&str], dir: &Path| Command::new(&bin).args(args).current_dir(dir).output().unwrap();
    let d = tmp();
    let p = d.path();
    // the inputs come from the binary under test's `run` (the main job's test files)
    std::fs::copy(main_job().join("out/rt/trajectory.csv"), p.join("traj.csv")).unwrap();
    ok(&run(&["ik", "--robot", "paper", "--input", "traj.csv", "--output", "joints.csv"], p));
    let (h, rows) = read_csv(&p.join("joints.csv"));
    let gappy: Vec<String> = rows
        .iter()
        .enumerate()
        .filter(|(k, _)| k % 97 != 5 && k % 211 != 7)
        .map(|(_, r)| r.join(","))
        .collect();
    std::fs::write(p.join("gaps.csv"), h.join(",") + "\n" + &gappy.join("\n") + "\n").unwrap();
    std::fs::write(p.join("one.csv"), h.join(",") + "\n" + &rows[0].join(",") + "\n").unwrap();
    let mut files = vec!["joints.csv".to_string()];
    for input in ["joints.csv", "gaps.csv", "one.csv"] {
        for m in ["newton", "newton-x", "newton-fdi", "feedforward", "feedback"] {
            if input == "one.csv" && matches!(m, "newton-fdi" | "feedforward" | "feedback") {
                continue; // they need Ts, which one row does not give
            }
            let out = format!("{m}-{input}");
            let mut args = vec!["fk", "--robot", "paper", "--method", m, "--input", input, "--output", &out];
            if m == "feedforward" {
                args.extend(["--desired", "traj.csv"]);
                if input == "gaps.csv" {
                    continue; // the desired file has no gaps: its times do not match
                }
            }
            ok(&run(&args, p));
            files.push(out);
        }
    }
    let now: String = files
        .iter()
        .map(|f| {
            let bytes = std::fs::read(p.join(f)).unwrap();
            format!("{f} {} {:016x}\n", bytes.len(), fingerprint(&bytes))
        })
        .collect();
    if std::env::var_os("PARAKIN_BLESS").is_some() {
        std::fs::write(&golden, &now).unwrap();
        return;
    }
    assert_eq!(
        now,
        std::fs::read_to_string(&golden).unwrap(),
        "the streamed outputs differ from the whole-file ones"
    );
}

/// The data rows of a CSV file, counted without holding it.
fn count_rows(path: &Path) -> usize {
    use std::io::BufRead;
    std::io::BufReader::new(std::fs::File::open(path).unwrap()).lines().count() - 1
}

/// `plan` (with and without a robot), `ik` and `fk` (every method) run in memory flat in the length: ten times
/// the rows, the same peak within a few MiB, and under 64 MiB. The whole-file versions grew
/// about 1.4 KiB a row (1.3 GB for 0.77 million rows), which this bound fails at 10^5 rows.
#[cfg(target_os = "linux")]
#[test]
fn long_files_run_in_flat_memory() {
    let d = tmp();
    let p = d.path();
    let mut peaks = Vec::new();
    for (name, ts) in [("short", "0.000105"), ("long", "0.0000105")] {
        let traj = format!("{name}-traj.csv");
        let joints = format!("{name}-joints.csv");
        let mut peak = vec![peak_kib(&["plan", "--path", "demo", "--ts", ts, "--output", &traj], p)];
        // with a robot every sample is checked against it (reach, conditioning, drive limits):
        // still sample by sample, in the same memory
        let checked = format!("{name}-checked.csv");
        peak.push(peak_kib(
            &["plan", "--robot", "paper", "--path", "demo", "--ts", ts, "--output", &checked],
            p,
        ));
        std::fs::remove_file(p.join(&checked)).unwrap();
        peak.push(peak_kib(&["ik", "--robot", "paper", "--input", &traj, "--output", &joints], p));
        for m in ["newton", "newton-fdi", "feedback"] {
            let out = format!("{name}-{m}.csv");
            peak.push(peak_kib(
                &["fk", "--robot", "paper", "--method", m, "--input", &joints, "--output", &out],
                p,
            ));
        }
        peak.push(peak_kib(
            &[
                "fk",
                "--robot",
                "paper",
                "--method",
                "feedforward",
                "--input",
                &joints,
                "--desired",
                &traj,
                "--output",
                "ff.csv",
            ],
            p,
        ));
        let rows = count_rows(&p.join(&joints));
        peaks.push((rows, peak));
    }
    eprintln!(
        "rows and peak KiB (plan, plan --robot, ik, fk newton, newton-fdi, feedback, feedforward): {peaks:?}"
    );
    let (short, long) = (&peaks[0], &peaks[1]);
    assert!(long.0 >= 9 * short.0 && long.0 > 700_000, "{} and {} rows", short.0, long.0);
    for (a, b) in short.1.iter().zip(&long.1) {
        assert!(*b < 64 * 1024, "peak {b} KiB over {} rows: {peaks:?}", long.0);
        // (growth within the batches in flight: `fk` keeps up to about 13 MiB of them whatever
        // the length, and how many are in flight depends on the threads' timing on a loaded
        // machine: 4.6 MiB was seen once under the whole test suite; a peak that grew with the
        // rows would be ten times the short file's)
        assert!(
            b.saturating_sub(*a) < 8 * 1024,
            "the peak grew from {a} to {b} KiB with the length: {peaks:?}"
        );
    }
}

/// Issue 14: `--output x.npy` writes the same columns as the CSV, as a NumPy record array
/// (`numpy.load`, then `pandas.DataFrame`): every float bit for bit, blanks as NaN, the status
/// and motion words as bytes, the integers as integers.
#[test]
fn npy_output_holds_what_the_csv_holds() {
    let d = tmp();
    let p = d.path();
    ok(&parakin(&["plan", "--path", "demo", "--ts", "0.01", "--output", "traj.csv"], p));
    ok(&parakin(&["plan", "--path", "demo", "--ts", "0.01", "--output", "traj.npy"], p));
    ok(&parakin(&["ik", "--robot", "paper", "--input", "traj.csv", "--output", "joints.csv"], p));
    ok(&parakin(&["ik", "--robot", "paper", "--input", "traj.csv", "--output", "joints.npy"], p));
    // a fault, so that the status column says more than `ok` and the rates have blanks
    let (h, mut rows) = read_csv(&p.join("joints.csv"));
    rows[40][1] = "NaN".into();
    let text = h.join(",") + "\n" + &rows.iter().map(|r| r.join(",")).collect::<Vec<_>>().join("\n") + "\n";
    std::fs::write(p.join("faulty.csv"), text).unwrap();
    for m in ["newton", "feedback"] {
        for ext in ["csv", "npy"] {
            let out = format!("{m}.{ext}");
            ok(&parakin(
                &["fk", "--robot", "paper", "--method", m, "--input", "faulty.csv", "--output", &out],
                p,
            ));
        }
    }
    for name in ["traj", "joints", "newton", "feedback"] {
        let csv = read_csv(&p.join(format!("{name}.csv")));
        let npy = read_npy(&p.join(format!("{name}.npy")));
        assert_eq!(npy.0, csv.0, "{name}: the columns");
        assert_eq!(npy.1.len(), csv.1.len(), "{name}: the rows");
        for (k, (a, b)) in npy.1.iter().zip(&csv.1).enumerate() {
            assert_eq!(a, b, "{name} row {k}");
        }
    }
    let (_, newton) = read_csv(&p.join("newton.csv"));
    assert!(newton.iter().any(|r| r.iter().any(|f| f == "nonfinite:q1")), "the fault is in the file");
    assert!(
        std::fs::metadata(p.join("joints.npy")).unwrap().len()
            < std::fs::metadata(p.join("joints.csv")).unwrap().len()
    );
}

/// Issue 14: a simulation's memory does not grow with its length: 2.5 s and 10 s of the demo at
/// 0.01 ms (250k and 10^6 periods). Heavy (about a minute): it runs where PARAKIN_LONG_TESTS is
/// set. The whole-run version needed 1.84 GB for 10^6 periods.
#[cfg(target_os = "linux")]
#[test]
fn long_simulations_run_in_flat_memory() {
    if std::env::var_os("PARAKIN_LONG_TESTS").is_none() {
        eprintln!("skipped: set PARAKIN_LONG_TESTS=1 to run the 10^6-period simulation");
        return;
    }
    let d = tmp();
    let p = d.path();
    let mut peaks = Vec::new();
    for duration in ["2.5", "10.0"] {
        let sc = format!(
            "robot = \"paper\"\nduration = {duration}\nts = 0.00001\npath = \"demo\"\n[controller]\nkind = \"pd\"\n[[estimator]]\nmethod = \"newton\"\n[[estimator]]\nmethod = \"feedback\"\n[sensor]\ncounts = 65536\n"
        );
        std::fs::write(p.join("long.toml"), sc).unwrap();
        peaks.push(peak_kib(&["simulate", "long.toml", "--output", "out"], p));
    }
    eprintln!("simulate peaks at 250k and 10^6 periods: {peaks:?} KiB");
    assert!(peaks[1] < 128 * 1024, "{peaks:?}");
    assert!(peaks[1].saturating_sub(peaks[0]) < 32 * 1024, "{peaks:?}");
}

/// `fk` reads its input's `t` column before the run (for the period): a file with carriage
/// returns alone as line ends reads as the same file, and a pipe is refused with its reason
/// rather than read wrong or waited on (a review of the streaming `fk` found both); with `--ts`
/// no pass comes first, and a pipe reads as the file.
#[test]
fn fk_reads_cr_files_and_refuses_pipes() {
    let d = tmp();
    let p = d.path();
    write_trajectory(&p.join("traj.csv"), 0.002, 300);
    ok(&parakin(&["ik", "--robot", "paper", "--input", "traj.csv", "--output", "joints.csv"], p));
    let text = std::fs::read_to_string(p.join("joints.csv")).unwrap();
    std::fs::write(p.join("cr.csv"), text.replace('\n', "\r")).unwrap();
    for input in ["joints.csv", "cr.csv"] {
        let out = format!("poses-{input}");
        ok(&parakin(
            &["fk", "--robot", "paper", "--method", "feedback", "--input", input, "--output", &out],
            p,
        ));
    }
    assert_eq!(
        std::fs::read(p.join("poses-joints.csv")).unwrap(),
        std::fs::read(p.join("poses-cr.csv")).unwrap()
    );
    if Command::new("mkfifo").arg(p.join("pipe")).status().is_ok_and(|s| s.success()) {
        let out = parakin(
            &["fk", "--robot", "paper", "--method", "feedback", "--input", "pipe", "--output", "x.csv"],
            p,
        );
        fails(&out, &["pipe: not a regular file", "--ts saves that pass", "write it to a file first"]);
        // with --ts, a method that needs the period reads the pipe once, as it reads the file
        let file = p.join("joints.csv");
        let writer = std::thread::spawn({
            let fifo = p.join("pipe");
            move || std::fs::write(fifo, std::fs::read(file).unwrap()).unwrap()
        });
        let args = |input: &'static str, output: &'static str| {
            [
                "fk", "--robot", "paper", "--method", "feedback", "--ts", "0.002", "--input", input,
                "--output", output,
            ]
        };
        ok(&parakin(&args("pipe", "piped.csv"), p));
        writer.join().unwrap();
        ok(&parakin(&args("joints.csv", "filed.csv"), p));
        assert_eq!(std::fs::read(p.join("piped.csv")).unwrap(), std::fs::read(p.join("filed.csv")).unwrap());
    }
}

/// An output path that is a symbolic link is written through (the link stays, its target gets
/// the contents), a dangling link creates its target, a link to an output folder keeps the link,
/// and a FIFO is written into, not replaced by a regular file (as `/dev/stdout` or `/dev/null`
/// would be: a stranger's trial replaced the machine's `/dev/stdout`).
#[cfg(unix)]
#[test]
fn outputs_write_through_links_and_into_fifos() {
    use std::os::unix::fs::symlink;
    let d = tmp();
    let p = d.path();
    write_trajectory(&p.join("traj.csv"), 0.002, 50);
    std::fs::write(p.join("real.csv"), "original\n").unwrap();
    symlink("real.csv", p.join("link.csv")).unwrap();
    symlink("new.csv", p.join("dangling.csv")).unwrap();
    for out in ["link.csv", "dangling.csv"] {
        ok(&parakin(&["ik", "--robot", "paper", "--input", "traj.csv", "--output", out], p));
        assert!(std::fs::symlink_metadata(p.join(out)).unwrap().file_type().is_symlink(), "{out}");
    }
    let direct = std::fs::read_to_string(p.join("real.csv")).unwrap();
    assert!(direct.starts_with("t,q1,q2,q3,q4"), "{direct}");
    assert_eq!(std::fs::read_to_string(p.join("new.csv")).unwrap(), direct);
    // a FIFO, with a reader on the other end
    let fifo = p.join("pipe");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read_to_string(fifo).unwrap())
    };
    ok(&parakin(&["ik", "--robot", "paper", "--input", "traj.csv", "--output", "pipe"], p));
    assert_eq!(reader.join().unwrap(), direct);
    assert!(!std::fs::symlink_metadata(&fifo).unwrap().file_type().is_file(), "still a FIFO");
    // a PNG through a link, and the main job's folder through a link
    symlink("map.png", p.join("map-link.png")).unwrap();
    ok(&parakin(&["workspace", "--robot", "paper", "--output", "map-link.png", "--resolution", "20"], p));
    assert!(std::fs::read(p.join("map.png")).unwrap().starts_with(b"\x89PNG"));
    std::fs::create_dir(p.join("folder")).unwrap();
    symlink("folder", p.join("out-link")).unwrap();
    let scenario = "robot = \"paper\"\nduration = 0.02\nts = 0.002\npath = \"demo\"\n[controller]\nkind = \"ideal\"\n[[estimator]]\nmethod = \"newton\"\n";
    std::fs::write(p.join("s.toml"), scenario).unwrap();
    ok(&parakin(&["simulate", "s.toml", "--output", "out-link"], p));
    assert!(std::fs::symlink_metadata(p.join("out-link")).unwrap().file_type().is_symlink());
    assert!(p.join("folder/summary.json").exists());
    let left: Vec<_> = std::fs::read_dir(p)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("parakin-tmp") || n.contains("parakin-old"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}
