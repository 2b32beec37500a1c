//! The C interface (issue 7): the checked-in header is what cbindgen makes of the source, and the
//! C example, compiled with the system C compiler, gives the Rust results to 1e-12.

use std::path::{Path, PathBuf};
use std::process::Command;

use parakin::Robot;
use parakin::direct::{DirectKinematics, Feedback, FeedbackOptions, Gain, Newton, NewtonOptions, Sample};
use parakin::kinematics::inverse_kinematics;
use parakin::model::samples::circle_motion;

fn crate_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn generated_header() -> String {
    let config = cbindgen::Config::from_file(crate_dir().join("cbindgen.toml")).unwrap();
    let mut out = Vec::new();
    cbindgen::Builder::new().with_crate(crate_dir()).with_config(config).generate().unwrap().write(&mut out);
    String::from_utf8(out).unwrap()
}

#[test]
fn header_is_current() {
    let path = crate_dir().join("include/parakin.h");
    let fresh = generated_header();
    if std::env::var("PARAKIN_BLESS").is_ok() {
        std::fs::write(&path, &fresh).unwrap();
    }
    let checked_in = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        checked_in == fresh,
        "include/parakin.h is stale: run `PARAKIN_BLESS=1 cargo test -p parakin-ffi header_is_current`"
    );
}

/// The folder holding this test binary's profile's libparakin_ffi.a (target/<profile>).
fn lib_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().and_then(Path::parent).unwrap().to_path_buf()
}

#[test]
fn c_example_matches_rust() {
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    if Command::new(&cc).arg("--version").output().is_err() {
        assert!(std::env::var("CI").is_err(), "no C compiler in CI");
        eprintln!("SKIPPED c_example_matches_rust: no C compiler ({cc})");
        return;
    }
    let dir = lib_dir();
    // Make sure the static library of this profile exists (cargo builds it with the crate, but
    // build it explicitly in case only the test target was built).
    let profile = dir.file_name().unwrap().to_string_lossy().into_owned();
    let mut build = Command::new(env!("CARGO"));
    build.args(["build", "-p", "parakin-ffi", "--lib"]);
    if profile == "release" {
        build.arg("--release");
    }
    assert!(build.status().unwrap().success());
    let lib = dir.join("libparakin_ffi.a");
    assert!(lib.exists(), "{}", lib.display());
    let exe = Path::new(env!("CARGO_TARGET_TMPDIR")).join("estimate");
    let out = Command::new(&cc)
        .arg(crate_dir().join("examples/estimate.c"))
        .arg("-I")
        .arg(crate_dir().join("include"))
        .arg(&lib)
        .args(["-lm", "-lpthread", "-ldl", "-o"])
        .arg(&exe)
        .output()
        .unwrap();
    assert!(out.status.success(), "cc: {}", String::from_utf8_lossy(&out.stderr));
    let run = Command::new(&exe).output().unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let text = String::from_utf8(run.stdout).unwrap();
    // The same in Rust.
    let robot = Robot::builtin("paper").unwrap();
    let mut fb = Feedback::new(
        robot.clone(),
        FeedbackOptions { ts: 0.002, gain: Gain::Uniform(10.0), ..Default::default() },
    )
    .unwrap();
    let x0 = circle_motion(&robot, 0.08, 2.0, 0.0).0;
    fb.reset(x0, &inverse_kinematics(&robot, &x0).unwrap().q1());
    let mut start = x0;
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 2001);
    let mut worst: f64 = 0.0;
    for (k, line) in lines.iter().enumerate() {
        let v: Vec<f64> = line.split_whitespace().map(|s| s.parse().unwrap()).collect();
        let t = k as f64 * 0.002;
        let x = circle_motion(&robot, 0.08, 2.0, t).0;
        let q = inverse_kinematics(&robot, &x).unwrap().q1();
        if k > 0 {
            assert!(fb.step(&Sample { q: &q, ..Default::default() }).is_ok());
        }
        let mut newton = Newton::new(robot.clone(), NewtonOptions::default());
        assert!(newton.solve(&q, &start).status.is_ok());
        start = newton.pose();
        for c in 0..3 {
            worst = worst.max((v[1 + c] - fb.pose()[c]).abs()).max((v[4 + c] - newton.pose()[c]).abs());
        }
    }
    eprintln!("C vs Rust: worst difference {worst:e}");
    assert!(worst <= 1e-12, "{worst}");
}

/// The C controllers are the library's `control` layer: the same torques, bit for bit, as
/// `Pd` and `ComputedTorque` with `Saturation`, over a motion; bad gains are refused.
#[test]
#[allow(unsafe_code)]
fn c_controllers_are_the_librarys() {
    use parakin::control::{ComputedTorque, Control, ControlInput, Desired, Pd, Saturation};
    use parakin::dynamics::Distribution;
    use parakin_ffi::*;
    let robot = std::sync::Arc::new(Robot::builtin("paper").unwrap());
    let n = robot.n_legs();
    let mut handle: *mut ParakinRobot = std::ptr::null_mut();
    let (mut pd_c, mut ct_c): (*mut ParakinController, *mut ParakinController) =
        (std::ptr::null_mut(), std::ptr::null_mut());
    // the optimal split too: the same torques through C as in Rust
    let mut opt_c: *mut ParakinController = std::ptr::null_mut();
    // and the backlash-free one
    let mut bf_c: *mut ParakinController = std::ptr::null_mut();
    let mut bad: *mut ParakinController = std::ptr::null_mut();
    // SAFETY: valid NUL-terminated name and out-pointers; every handle is freed below.
    unsafe {
        assert_eq!(parakin_robot_builtin(c"paper".as_ptr(), &mut handle), ParakinStatus::Ok);
        assert_eq!(parakin_pd_create(handle, 150.0, 6.0, &mut pd_c), ParakinStatus::Ok);
        assert_eq!(parakin_computed_torque_create(handle, 400.0, 40.0, 0.5, &mut ct_c), ParakinStatus::Ok);
        assert_eq!(parakin_pd_create(handle, -1.0, 6.0, &mut bad), ParakinStatus::InvalidArgument);
        assert!(bad.is_null());
        assert_eq!(
            parakin_computed_torque_optimal_create(handle, 400.0, 40.0, &mut opt_c),
            ParakinStatus::Ok
        );
        assert_eq!(
            parakin_computed_torque_optimal_create(handle, 400.0, -1.0, &mut bad),
            ParakinStatus::InvalidArgument
        );
        assert!(bad.is_null());
        assert_eq!(
            parakin_computed_torque_backlash_free_create(handle, 400.0, 40.0, 0.5, &mut bf_c),
            ParakinStatus::Ok
        );
        assert_eq!(
            parakin_computed_torque_backlash_free_create(handle, 400.0, 40.0, -0.5, &mut bad),
            ParakinStatus::InvalidArgument
        );
        assert!(bad.is_null());
        parakin_controller_reset(bf_c);
        parakin_controller_reset(pd_c);
        parakin_controller_reset(ct_c);
        parakin_controller_reset(opt_c);
    }
    let mut pd = Pd::new(robot.clone(), 150.0, 6.0);
    let mut ct = ComputedTorque::new(robot.clone(), 400.0, 40.0, Distribution::Preloaded(0.5));
    let mut opt = ComputedTorque::new(robot.clone(), 400.0, 40.0, Distribution::Optimal);
    let mut bf = ComputedTorque::new(robot.clone(), 400.0, 40.0, Distribution::BacklashFree(0.5));
    let (mut sat_pd, mut sat_ct, mut sat_opt, mut sat_bf) =
        (Saturation::new(&robot), Saturation::new(&robot), Saturation::new(&robot), Saturation::new(&robot));
    pd.reset();
    ct.reset();
    opt.reset();
    bf.reset();
    let ts = 0.002;
    let (mut u_rust, mut u_c) = (vec![0.0; n], vec![0.0; n]);
    let mut saturated_c = 0u64;
    for k in 1..500 {
        let (x, v, a) = circle_motion(&robot, 0.08, 2.0, k as f64 * ts);
        // a measurement a little behind the desired motion, so the controllers work
        let (xm, vm, _) = circle_motion(&robot, 0.08, 2.0, (k as f64 - 3.0) * ts);
        let q = inverse_kinematics(&robot, &xm).unwrap().q1();
        let j = parakin::kinematics::jacobian(&robot, &xm).unwrap();
        let dq: Vec<f64> = (0..n).map(|i| (0..3).map(|c| j[(i, c)] * vm[c]).sum()).collect();
        let input = ControlInput {
            desired: Desired { pose: x, velocity: v, acceleration: a },
            q: &q,
            dq: &dq,
            estimate: xm,
        };
        for (rust, sat, c) in [
            (&mut pd as &mut dyn Control, &mut sat_pd, pd_c),
            (&mut ct, &mut sat_ct, ct_c),
            (&mut opt, &mut sat_opt, opt_c),
            (&mut bf, &mut sat_bf, bf_c),
        ] {
            rust.step(&input, &mut u_rust).unwrap();
            sat.apply(&mut u_rust);
            let mut s = 0u32;
            // SAFETY: valid handle and arrays of the robot's length.
            let code = unsafe {
                parakin_controller_step(
                    c,
                    q.as_ptr(),
                    dq.as_ptr(),
                    x.as_ptr(),
                    v.as_ptr(),
                    a.as_ptr(),
                    xm.as_ptr(),
                    u_c.as_mut_ptr(),
                    &mut s,
                )
            };
            assert_eq!(code, ParakinStatus::Ok);
            saturated_c += u64::from(s);
            assert_eq!(u_c, u_rust, "sample {k}");
        }
        // the backlash-free torques (the last ones): the paper robot's signs, at least 0.5 N m
        assert!(
            u_c.iter().zip([1.0, -1.0, 1.0, -1.0]).all(|(u, s)| u * s >= 0.5 * (1.0 - 1e-9)),
            "sample {k}: {u_c:?}"
        );
    }
    assert!(u_rust.iter().any(|u| u.abs() > 1e-6), "the controllers produced torques");
    let saturated_rust: u64 =
        sat_pd.counts().iter().chain(sat_ct.counts()).chain(sat_opt.counts()).chain(sat_bf.counts()).sum();
    assert_eq!(saturated_c, saturated_rust);
    // SAFETY: the handles came from the constructors above.
    unsafe {
        parakin_controller_free(pd_c);
        parakin_controller_free(ct_c);
        parakin_controller_free(opt_c);
        parakin_controller_free(bf_c);
        parakin_robot_free(handle);
    }
}

/// `newton-fdi` through the C interface: a jump on one drive is isolated, reported with its own
/// code, and the estimate from the other drives is written.
#[test]
#[allow(unsafe_code)]
fn c_fault_isolation_has_its_own_code() {
    use parakin_ffi::*;
    let robot = Robot::builtin("paper").unwrap();
    let mut handle: *mut ParakinRobot = std::ptr::null_mut();
    let mut est: *mut ParakinEstimator = std::ptr::null_mut();
    let x = robot.home();
    let mut q = inverse_kinematics(&robot, &x).unwrap().q1();
    let mut pose = [0.0; 3];
    // SAFETY: valid strings, handles and arrays of the robot's length; the handles are freed.
    unsafe {
        assert_eq!(parakin_robot_builtin(c"paper".as_ptr(), &mut handle), ParakinStatus::Ok);
        assert_eq!(
            parakin_estimator_create(handle, c"newton-fdi".as_ptr(), 0.002, &mut est),
            ParakinStatus::Ok
        );
        parakin_estimator_reset(est, x.as_ptr(), q.as_ptr());
        let step = |q: &[f64], pose: &mut [f64; 3]| {
            parakin_estimator_step(est, q.as_ptr(), std::ptr::null(), std::ptr::null(), pose.as_mut_ptr())
        };
        assert_eq!(step(&q, &mut pose), ParakinStatus::Ok);
        q[0] += 0.2;
        assert_eq!(step(&q, &mut pose), ParakinStatus::Isolated);
        let msg = std::ffi::CStr::from_ptr(parakin_last_error()).to_string_lossy().into_owned();
        assert!(msg.contains("isolated:q1"), "{msg}");
        assert!((parakin::Pose::from(pose) - x).norm() < 1e-9, "{pose:?}");
        parakin_estimator_free(est);
        parakin_robot_free(handle);
    }
}

/// `parakin_inverse_dynamics` gives, for a trajectory's samples, the torques `plan --dynamics`
/// writes (tau1..tauN: the optimal split, or backlash-free with the path's torque_min); a
/// distribution code out of range and a negative torque_min are refused.
#[test]
#[allow(unsafe_code)]
fn c_inverse_dynamics_gives_the_plans_torques() {
    use parakin::trajectory::{PathSpec, Plan, PlanOptions, PlanTorques};
    use parakin_ffi::*;
    let text =
        Robot::builtin("paper").unwrap().to_toml().replace("torque_limit = 15.0", "torque_limit = 1.5");
    let robot = std::sync::Arc::new(Robot::from_toml_str(&text).unwrap());
    let path = PathSpec::from_toml_str(
        "start = [0.5, 0.5, 0.0]\n[limits]\nspeed = 3.0\naccel = 200.0\ntolerance = 0.001\n[[segment]]\nkind = \"line\"\nto = [0.6, 0.5]\n[[segment]]\nkind = \"arc\"\ncenter = [0.5, 0.5]\nto = [0.4, 0.5]\n",
    )
    .unwrap();
    let file = std::env::temp_dir().join(format!("parakin-c-inverse-dynamics-{}.toml", std::process::id()));
    std::fs::write(&file, robot.to_toml()).unwrap();
    let name = std::ffi::CString::new(file.to_str().unwrap()).unwrap();
    let mut handle: *mut ParakinRobot = std::ptr::null_mut();
    // SAFETY: a valid NUL-terminated path and out-pointer.
    assert_eq!(unsafe { parakin_robot_from_file(name.as_ptr(), &mut handle) }, ParakinStatus::Ok);
    std::fs::remove_file(&file).unwrap();
    for (torque_min, code) in [(0.0, ParakinDistribution::Optimal), (0.3, ParakinDistribution::BacklashFree)]
    {
        let mut p = path.clone();
        p.limits.torque_min = torque_min;
        let plan = Plan::with_options(
            &p,
            PlanOptions { robot: Some(robot.clone()), torques: true, ..PlanOptions::of(&p, 0.002) },
        )
        .unwrap();
        let mut torques = PlanTorques::new(robot.clone(), torque_min);
        let mut u = [0.0; 4];
        for s in plan.samples() {
            let (x, v, a) = (s.pose, s.velocity, s.acceleration);
            // SAFETY: a valid handle, 3 doubles each, 4 writable.
            let status = unsafe {
                parakin_inverse_dynamics(
                    handle,
                    x.as_ptr(),
                    v.as_ptr(),
                    a.as_ptr(),
                    code as i32,
                    torque_min,
                    u.as_mut_ptr(),
                )
            };
            assert_eq!(status, ParakinStatus::Ok);
            assert_eq!(&u[..], torques.at(&s).unwrap(), "t = {}", s.t);
        }
    }
    let (x, v, a) = ([0.5, 0.5, 0.0], [0.0; 3], [0.0; 3]);
    let mut u = [0.0; 4];
    // SAFETY: as above; then the handle is freed.
    unsafe {
        assert_eq!(
            parakin_inverse_dynamics(handle, x.as_ptr(), v.as_ptr(), a.as_ptr(), 7, 0.0, u.as_mut_ptr()),
            ParakinStatus::InvalidArgument
        );
        assert_eq!(
            parakin_inverse_dynamics(handle, x.as_ptr(), v.as_ptr(), a.as_ptr(), 3, -1.0, u.as_mut_ptr()),
            ParakinStatus::InvalidArgument
        );
        parakin_robot_free(handle);
    }
}
