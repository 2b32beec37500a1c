//! Says to the test build which outside tools this machine lacks, so that the tests that need
//! them are *ignored* with the reason (`cargo test` prints `ignored, Chromium is not installed
//! ...`), not passed as `ok` after a line on a stderr that a passing test's output hides. Where
//! CI requires a tool (PARAKIN_REQUIRE_BROWSER, PARAKIN_REQUIRE_LINUXCNC) its tests are never
//! ignored, so that its absence fails them. Nothing of this reaches the binary.

use std::path::Path;

fn main() {
    println!("cargo::rustc-check-cfg=cfg(no_chromium)");
    println!("cargo::rustc-check-cfg=cfg(no_linuxcnc)");
    println!("cargo::rustc-check-cfg=cfg(no_script)");
    for var in ["CHROMIUM", "PARAKIN_REQUIRE_BROWSER", "PARAKIN_REQUIRE_LINUXCNC"] {
        println!("cargo::rerun-if-env-changed={var}");
    }
    // (installing or removing a tool changes these folders: the script runs again)
    for dir in ["/usr/bin", "/usr/share/linuxcnc"] {
        if Path::new(dir).is_dir() {
            println!("cargo::rerun-if-changed={dir}");
        }
    }
    let chromium = std::env::var_os("CHROMIUM").is_some()
        || ["/usr/bin/chromium", "/usr/bin/chromium-browser", "/usr/bin/google-chrome"]
            .iter()
            .any(|p| Path::new(p).exists());
    if !chromium && std::env::var_os("PARAKIN_REQUIRE_BROWSER").is_none() {
        println!("cargo::rustc-cfg=no_chromium");
    }
    // util-linux's `script`, a terminal for the progress bar's test
    if !Path::new("/usr/bin/script").exists() {
        println!("cargo::rustc-cfg=no_script");
    }
    let linuxcnc =
        Path::new("/usr/share/linuxcnc/Makefile.modinc").exists() && Path::new("/usr/bin/linuxcnc").exists();
    if !linuxcnc && std::env::var_os("PARAKIN_REQUIRE_LINUXCNC").is_none() {
        println!("cargo::rustc-cfg=no_linuxcnc");
    }
}
