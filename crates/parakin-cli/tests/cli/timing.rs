//! The commands that time: `parakin bench` and the real-time loop `parakin rt`.

use crate::common::{fails, ok, parakin, tmp};

#[test]
fn bench_json_has_the_spec_shape() {
    let d = tmp();
    let out = ok(&parakin(&["bench", "--json", "--scale", "0.001"], d.path()));
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    let list = v["benchmarks"].as_array().unwrap();
    for name in ["ik", "jacobian", "feedback_step", "feedforward_step", "newton_warm", "newton_home"]
        .into_iter()
        .chain(cfg!(feature = "peers").then_some("newton_warm_lm_peer"))
    {
        let b = list.iter().find(|b| b["name"] == name).unwrap_or_else(|| panic!("{name}"));
        assert!(b["median_ns"].as_f64().unwrap() > 0.0);
        assert!(b["worst_ns"].as_f64().unwrap() >= b["median_ns"].as_f64().unwrap(), "{b}");
        assert!(b["iterations"].as_u64().unwrap() > 0);
    }
    // the peers only where the binary was built with them (`--features peers`)
    let has_peer = list.iter().any(|b| b["name"].as_str().is_some_and(|n| n.ends_with("_peer")));
    assert_eq!(has_peer, cfg!(feature = "peers"));
}

#[test]
fn rt_loop_reports_latency_and_computation() {
    let d = tmp();
    let p = d.path();
    std::fs::write(p.join("s.toml"), "robot = \"paper\"\nduration = 0.4\nts = 0.002\npath = \"demo\"\nsubsteps = 2\n[controller]\nkind = \"pd\"\n[[estimator]]\nmethod = \"feedback\"\ngain = 10.0\n").unwrap();
    let out = ok(&parakin(&["rt", "s.toml", "--json"], p));
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    let rt = &v["rt"];
    assert_eq!(rt["periods"], 201);
    assert_eq!(rt["period_s"], 0.002);
    for h in ["wakeup_latency", "computation", "plant"] {
        let counts = rt[h]["counts"].as_array().unwrap();
        assert_eq!(counts.iter().map(|c| c.as_u64().unwrap()).sum::<u64>(), 201, "{h}: every period counted");
        assert_eq!(counts.len(), rt[h]["edges_ns"].as_array().unwrap().len() + 1);
        for k in ["median_ns", "mean_ns", "p999_ns", "worst_ns"] {
            assert!(rt[h][k].as_f64().unwrap() >= 0.0, "{h}.{k}");
        }
    }
    // The computation (measurement, estimator, controller) stays below the period: checked on the
    // median. (Of 201 periods the 99.9th percentile is the largest one, which one preemption of a
    // shared machine moves: under a concurrent build it once took more than a period.)
    assert!(rt["computation"]["median_ns"].as_f64().unwrap() < 2e6, "{rt}");
    assert!(rt["computation_misses"].as_u64().is_some() && rt["overruns"].as_u64().is_some());
    assert!(v["summary"]["estimators"][0]["name"] == "feedback");
    // The human form and a refused option.
    let text = ok(&parakin(&["rt", "s.toml", "--duration", "0.05", "--spin", "50"], p));
    assert!(text.contains("OS wake-up latency") && text.contains("computation misses"));
    // rt and simulate count one run alike: 25 periods of Ts, 26 control steps (k = 0 to 25)
    let said = "25 periods of 0.002 s";
    let steps = "(26 control steps, k = 0 to 25)";
    assert!(text.contains(said) && text.contains(steps), "{text}");
    let short =
        std::fs::read_to_string(p.join("s.toml")).unwrap().replace("duration = 0.4", "duration = 0.05");
    std::fs::write(p.join("short.toml"), short).unwrap();
    let sim = ok(&parakin(&["simulate", "short.toml", "--output", "sim"], p));
    assert!(sim.contains(said) && sim.contains(steps), "{sim}");
    fails(&parakin(&["rt", "s.toml", "--period", "0"], p), &["--period must be at least"]);
}
