//! What every command's `--help` says after its options, in one shape: what the command does where
//! one line does not say it, `Examples:` (each line written to run from the repository's root,
//! after the README's tour has made its files), and `More:` (the page that explains it). A test
//! (below) holds every command to this shape and parses every example.

/// `parakin run`.
pub const RUN_HELP: &str = "\
It plans the paper's Fig. 7 path and runs both of the paper's cases: the simulation case (Ts =
0.02 s, the estimators on the ideal trajectory) and the real-time case (Ts = 0.002 s, a PD
controller on a slightly miscalibrated plant with 2^16-count encoders), Newton, feedforward and
feedback side by side; then the real-time case again with its model self-calibrated from drive
angles alone. It writes sim/, rt/, rt-calibrated/ and calibration/ into the output folder and
prints each estimator's errors.

Examples:
  parakin run
  parakin run --output out

More: README.md";

/// `parakin robot show`.
pub const ROBOT_SHOW_HELP: &str = "\
Examples:
  parakin robot show paper > paper.toml
  parakin robot show examples/miscalibrated.toml

More: docs/formats.md#robot-file";

/// `parakin robot export`.
pub const ROBOT_EXPORT_HELP: &str = "\
The MuJoCo model (--format mjcf): per leg the bodies legI_proximal (hinge qI, the drive angle, with
the rotor inertia as armature and the friction as damping) and legI_distal (hinge legI_elbow), the
body `platform` (slides x, y and hinge psi: its frame at E, turned by psi), one equality constraint
legI_closure per leg closing its loop, the motors drive1..driveN (torque in N m, limited to
torque_limit) and the keyframe `home` (assembled at rest at the home pose). Contacts are off.

Examples:
  parakin robot export --format mjcf paper > paper.xml
  python -c \"import mujoco; m = mujoco.MjModel.from_xml_path('paper.xml'); print(m.nu)\"

More: docs/python.md";

/// `parakin ik`.
pub const IK_HELP: &str = "\
Examples:
  parakin ik --robot paper --input examples/poses.csv --output joints.csv
  parakin ik --robot examples/miscalibrated.toml --input traj.csv --output joints.npy

More: docs/formats.md";

/// `parakin fk`: the methods from the library's registry, then the examples.
#[must_use]
pub fn fk_help() -> String {
    let width = parakin::direct::Method::ALL.iter().map(|m| m.name().len()).max().unwrap_or(0);
    let methods: String = parakin::direct::Method::ALL
        .iter()
        .map(|m| format!("  {:width$}  {}\n", m.name(), m.description()))
        .collect();
    format!(
        "Methods (--method):\n{methods}
Examples:
  parakin fk --robot paper --input joints.csv --output est.csv --method newton
  parakin fk --robot paper --input joints.csv --output est.csv --method feedback --gain 10
  parakin fk --robot paper --input joints.csv --output est.csv --method feedforward --desired examples/poses.csv
  parakin fk --robot paper --input joints.csv --output est.csv --method newton-fdi --counts 65536

More: docs/formats.md (the status column)"
    )
}

/// `parakin plan`.
pub const PLAN_HELP: &str = "\
Examples:
  parakin plan --robot paper --path examples/paths/square.toml --ts 0.002 --output traj.csv
  parakin plan --robot paper --path demo --ts 0.002 --output traj.csv
  parakin plan --robot paper --path examples/part.ngc --ts 0.002 --output part.csv --origin 0.5,0.5 --tolerance 0.0001
  parakin plan --robot examples/robots/light-drives.toml --dynamics --path examples/paths/fast-circle.toml --ts 0.002 --output held.csv

More: docs/planning.md, docs/gcode.md";

/// `parakin simulate`.
pub const SIMULATE_HELP: &str = "\
Examples:
  parakin simulate examples/scenario.toml --output out
  parakin simulate --scenario examples/backlash.toml --output backlash

More: docs/scenario.md";

/// `parakin workspace`.
pub const WORKSPACE_HELP: &str = "\
Examples:
  parakin workspace --robot paper --output map.svg
  parakin workspace --robot paper --path examples/part.ngc --output map.png --resolution 1000

More: docs/gcode.md (a program on the map)";

/// `parakin rt`.
pub const RT_HELP: &str = "\
Examples:
  parakin rt examples/scenario.toml --period 0.002 --duration 2
  parakin rt --scenario examples/scenario.toml --priority 80 --cpu 1 --spin 95 --json

More: docs/scenario.md";

/// `parakin bench`.
pub const BENCH_HELP: &str = "\
Examples:
  parakin bench
  parakin bench --json --scale 0.2
  cargo run --release --features peers -- bench

More: BENCHMARKS.md";

/// `parakin calibrate`.
pub const CALIBRATE_HELP: &str = "\
The redundant drive makes every sample's drive angles over-determine the pose; the calibration finds
the geometry that makes them consistent. It identifies each leg's base, platform, proximal, distal
and encoder_offset, keeping at their values in the nominal robot what drive angles cannot see: leg
1's base point, the direction from it to leg 2's base, leg 1's platform point, the direction from
it to leg 2's platform point and leg 1's proximal length. Poses computed with the calibrated robot
are therefore in the frame and scale those nominal values define.

A motion that does not identify the geometry (too small, the platform not turning) is refused with
the combination of parameters it leaves undetermined. --suggest-path writes a path file that
excites every identifiable parameter within the workspace; plan it, run the robot along it, log the
drive angles and calibrate from the log. The report (--report) is described in docs/calibration.md.

Examples:
  parakin calibrate --robot paper --suggest-path --output excite.toml
  parakin calibrate --robot paper --input joints.csv --output calibrated.toml --report report.json
  parakin fk --robot calibrated.toml --input joints.csv --output poses.csv --method newton

More: docs/calibration.md";

/// `parakin linuxcnc install`.
pub const LINUXCNC_INSTALL_HELP: &str = "\
Examples:
  parakin linuxcnc install
  parakin linuxcnc install --modules /tmp/modules

More: docs/linuxcnc.md";

/// `parakin linuxcnc config`.
pub const LINUXCNC_CONFIG_HELP: &str = "\
Examples:
  parakin linuxcnc config --robot paper --sim --output sim --drive-speed 6 --drive-accel 60
  parakin linuxcnc config --robot examples/miscalibrated.toml --output machine

More: docs/linuxcnc.md";

/// `parakin linuxcnc run`.
pub const LINUXCNC_RUN_HELP: &str = "\
Examples:
  parakin linuxcnc run --config sim --program examples/part.ngc --output samples.csv
  parakin linuxcnc run --config sim --program examples/part.ngc --output faulty.csv --fault 2:0.05@1.0

More: docs/linuxcnc.md";

#[cfg(test)]
mod tests {
    use clap::{CommandFactory, Parser};

    use crate::cli::Cli;

    /// Every command that does something (the groups `robot` and `linuxcnc` only list theirs),
    /// with the words that name it.
    fn leaves(cmd: &clap::Command, path: &[String], out: &mut Vec<(Vec<String>, clap::Command)>) {
        let subs: Vec<_> = cmd.get_subcommands().filter(|c| c.get_name() != "help").collect();
        if subs.is_empty() {
            out.push((path.to_vec(), cmd.clone()));
        }
        for sub in subs {
            let mut p = path.to_vec();
            p.push(sub.get_name().to_string());
            leaves(sub, &p, out);
        }
    }

    /// One help format for all (issue 33): every command's `--help` is its `-h` (no command
    /// switches to clap's long layout, which put fk's, plan's and robot export's options on lines
    /// of their own), each option's help stays on its line, and after the options come what the
    /// command does where one line does not say it, `Examples:` and `More:` with the page that
    /// explains it (a file of the repository). Every example of the command parses as that
    /// command.
    #[test]
    fn every_command_has_one_help_format_and_its_examples_parse() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let mut all = Vec::new();
        leaves(&Cli::command(), &[], &mut all);
        assert!(all.len() >= 14, "{} commands", all.len());
        for (path, cmd) in all {
            let name = path.join(" ");
            // what `--help` and `-h` print
            let shown = |flag: &str| {
                let words: Vec<&str> =
                    std::iter::once("parakin").chain(path.iter().map(String::as_str)).chain([flag]).collect();
                Cli::try_parse_from(words).map(|_| ()).unwrap_err().render().to_string()
            };
            let (short, long) = (shown("-h"), shown("--help"));
            assert_eq!(short, long, "parakin {name}: --help is not -h");
            assert!(
                !short.lines().any(|l| l.starts_with("          ") && !l.trim().is_empty()),
                "parakin {name}: an option's help on a line of its own:\n{short}"
            );
            let after = cmd.get_after_help().map(ToString::to_string).unwrap_or_default();
            let (body, more) =
                after.rsplit_once("\n\nMore: ").unwrap_or_else(|| panic!("parakin {name}: no More:"));
            for page in more.split(", ").map(|p| p.split([' ', '#']).next().unwrap_or("")) {
                assert!(root.join(page).is_file(), "parakin {name}: More: {page} is not a file");
            }
            let examples =
                body.split("Examples:\n").nth(1).unwrap_or_else(|| panic!("parakin {name}: no Examples:"));
            let mut own = 0;
            for line in examples.lines() {
                let line = line.trim();
                let Some(rest) = line.strip_prefix("parakin ") else { continue };
                // the words before a shell redirection
                let words: Vec<&str> = std::iter::once("parakin")
                    .chain(rest.split_whitespace().take_while(|w| *w != ">"))
                    .collect();
                let parsed = Cli::try_parse_from(&words);
                assert!(parsed.is_ok(), "parakin {name}: `{line}` does not parse: {}", parsed.unwrap_err());
                own +=
                    usize::from(words[1..].starts_with(&path.iter().map(String::as_str).collect::<Vec<_>>()));
            }
            assert!(own >= 1, "parakin {name}: no example of the command itself");
        }
    }
}
