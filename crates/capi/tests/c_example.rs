//! The C side of the ABI: `examples/c/demo.c` compiled with the system C
//! compiler against the built library (static and shared) and run; the
//! header compiled as C99 and C++; the C compiler's struct layout compared
//! with Rust's; a C++ program linked against the library.
//!
//! `cargo test` builds only the library's `rlib`, so the first test to need
//! `libomnimpc.a` / `libomnimpc.so` runs `cargo build -p omnimpc-capi --lib`
//! with this run's profile, target and target directory (found from the test
//! binary's own path, `target/[<triple>/]<profile>/deps/<test>-<hash>`) and
//! checks the artefacts are newer than this crate's sources. The compiler is `$CC` (default `cc`) and `$CXX`
//! (default `c++`; the C++ checks are skipped, with a note, if it is missing).

use std::collections::BTreeMap;
use std::mem::{align_of, offset_of, size_of};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use omnimpc::{OmnimpcCommands, OmnimpcDiagnostics, OmnimpcMode, OmnimpcSensors, OmnimpcStatus};

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn include_dir() -> PathBuf {
    workspace().join("include")
}

fn out_dir() -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("omnimpc-capi-c");
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `target/<profile>` (or `target/<triple>/<profile>`), from this test's own path.
fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent()
        .and_then(Path::parent)
        .expect("the test runs from target/<profile>/deps")
        .to_path_buf()
}

/// Build the library's `cdylib` and `staticlib` with the profile and target of
/// this test run. `cargo test` builds only the `rlib` that the Rust tests link,
/// so the C artefacts are built here, by the same cargo, into the same target
/// directory (cargo has released its build lock while the tests run; the
/// dependencies are already built, so this is an incremental build).
fn build_c_artefacts() -> Result<(), String> {
    let dir = profile_dir();
    let profile = dir.file_name().unwrap().to_str().unwrap().to_string();
    let parent = dir.parent().unwrap();
    // `<target>/<triple>/<profile>`: the parent is a target triple (two
    // dashes or more; cargo may put a CACHEDIR.TAG in it too).
    let name = parent.file_name().and_then(|n| n.to_str()).unwrap_or("");
    let is_triple = name.matches('-').count() >= 2
        && parent
            .parent()
            .is_some_and(|p| p.join("CACHEDIR.TAG").exists());
    let (target_dir, triple) = if !is_triple {
        (parent.to_path_buf(), None)
    } else {
        let root = parent.parent().unwrap().to_path_buf();
        (
            root,
            Some(parent.file_name().unwrap().to_str().unwrap().to_string()),
        )
    };
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_string());
    let mut cmd = Command::new(cargo);
    cmd.args([
        "build",
        "--quiet",
        "-p",
        "omnimpc-capi",
        "--lib",
        "--profile",
    ])
    .arg(if profile == "debug" {
        "dev"
    } else {
        profile.as_str()
    })
    .arg("--target-dir")
    .arg(&target_dir)
    .current_dir(workspace());
    if let Some(t) = triple {
        cmd.args(["--target", &t]);
    }
    let out = cmd
        .output()
        .map_err(|e| format!("cannot run {cmd:?}: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "{cmd:?} failed:\n{}",
            String::from_utf8_lossy(&out.stderr)
        ))
    }
}

/// The built library `name` (`libomnimpc.a` or `libomnimpc.so`), fresh.
fn library(name: &str) -> PathBuf {
    static BUILT: OnceLock<Result<(), String>> = OnceLock::new();
    if let Err(e) = BUILT.get_or_init(build_c_artefacts) {
        panic!("{e}");
    }
    let path = profile_dir().join(name);
    assert!(path.exists(), "{} was not built", path.display());
    let built = std::fs::metadata(&path).unwrap().modified().unwrap();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    for entry in std::fs::read_dir(src).unwrap() {
        let entry = entry.unwrap();
        let changed = entry.metadata().unwrap().modified().unwrap();
        assert!(
            changed <= built,
            "{} is older than {}: a stale library",
            path.display(),
            entry.path().display()
        );
    }
    path
}

fn tool(var: &str, default: &str) -> String {
    std::env::var(var)
        .ok()
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| default.to_string())
}

fn run(cmd: &mut Command) -> Output {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"));
    assert!(
        out.status.success(),
        "{cmd:?} failed ({}):\nstdout:\n{}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Compile and link the C file `source` against the static library.
/// `compiler` with `-std=<std>` and every warning an error.
fn strict(compiler: &str, std: &str) -> Command {
    let mut command = Command::new(compiler);
    command
        .arg(format!("-std={std}"))
        .args(["-Wall", "-Wextra", "-pedantic", "-Werror"]);
    command
}

/// Compile `source` with `compiler` (strict flags, standard `std`) and link
/// it against the static library as `exe_name`.
fn build_static(compiler: &str, source: &Path, std: &str, exe_name: &str) -> PathBuf {
    let exe = out_dir().join(exe_name);
    run(strict(compiler, std)
        .arg("-I")
        .arg(include_dir())
        .arg(source)
        .arg(library("libomnimpc.a"))
        .args(["-lpthread", "-ldl", "-lm", "-o"])
        .arg(&exe));
    exe
}

fn build_c_static(source: &Path, std: &str, exe_name: &str) -> PathBuf {
    build_static(&tool("CC", "cc"), source, std, exe_name)
}

fn check_demo_output(stdout: &str) {
    assert!(
        stdout.contains("omnimpc demo: 1000 cycles of 10 ms, every status OMNIMPC_STATUS_OK, every command finite"),
        "{stdout}"
    );
    // The demo tracks 0.2 m/s forward: after 10 s the commanded twist is there.
    let twist_line = stdout
        .lines()
        .find(|l| l.starts_with("commanded twist: vx "))
        .expect(stdout);
    let vx: f64 = twist_line["commanded twist: vx ".len()..]
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!((vx - 0.2).abs() < 0.02, "commanded vx {vx}: {stdout}");
    let mode_line = stdout
        .lines()
        .find(|l| l.starts_with("mode "))
        .expect(stdout);
    assert!(
        mode_line.starts_with(&format!(
            "mode {}, fault 0, fallback 0,",
            OmnimpcMode::Balanced as i32
        )),
        "{mode_line}"
    );
    let bad = stdout
        .lines()
        .find(|l| l.starts_with("bad frame: "))
        .expect(stdout);
    assert!(
        bad.starts_with("bad frame: OMNIMPC_STATUS_SENSOR_REJECTED ("),
        "{bad}"
    );
    assert!(bad.contains("imu_gyroscope_rad_s[2] (GyroscopeZ)"), "{bad}");
    assert!(bad.ends_with("commands finite"), "{bad}");
    let glitch = stdout
        .lines()
        .find(|l| l.starts_with("clock glitch: "))
        .expect(stdout);
    assert_eq!(
        glitch,
        "clock glitch: OMNIMPC_STATUS_FRAME_REJECTED, then OMNIMPC_STATUS_OK; after reset: OMNIMPC_STATUS_OK",
    );
    assert!(stdout.starts_with("omnimpc "), "{stdout}");
}

#[test]
fn the_c_demo_builds_against_the_static_library_and_runs() {
    let exe = build_c_static(&workspace().join("examples/c/demo.c"), "c99", "demo-static");
    let out = run(&mut Command::new(&exe));
    check_demo_output(&String::from_utf8_lossy(&out.stdout));
}

#[test]
fn the_c_demo_builds_against_the_shared_library_and_runs() {
    let so = library("libomnimpc.so");
    let lib_dir = so.parent().unwrap();
    let exe = out_dir().join("demo-shared");
    run(strict(&tool("CC", "cc"), "c99")
        .arg("-I")
        .arg(include_dir())
        .arg(workspace().join("examples/c/demo.c"))
        .arg("-L")
        .arg(lib_dir)
        .args(["-lomnimpc", "-lm", "-o"])
        .arg(&exe));
    let out = run(Command::new(&exe).env("LD_LIBRARY_PATH", lib_dir));
    check_demo_output(&String::from_utf8_lossy(&out.stdout));
}

#[test]
fn the_header_compiles_as_c99_and_as_cpp() {
    let header = include_dir().join("omnimpc.h");
    run(strict(&tool("CC", "cc"), "c99")
        .args(["-fsyntax-only", "-x", "c"])
        .arg(&header));
    let cxx = tool("CXX", "c++");
    match Command::new(&cxx).arg("--version").output() {
        Ok(_) => {
            run(strict(&cxx, "c++11")
                .args(["-fsyntax-only", "-x", "c++"])
                .arg(&header));
        }
        Err(e) => {
            eprintln!("note: no C++ compiler `{cxx}` ({e}); the C++ check of the header is skipped")
        }
    }
}

/// Build the C++ program `source` against the static library as `name` and
/// run it; `None` (with a note) when there is no C++ compiler.
fn build_and_run_cpp(source: &Path, name: &str) -> Option<String> {
    let cxx = tool("CXX", "c++");
    if let Err(e) = Command::new(&cxx).arg("--version").output() {
        eprintln!("note: no C++ compiler `{cxx}` ({e}); {name} is skipped");
        return None;
    }
    let exe = build_static(&cxx, source, "c++11", name);
    let out = run(&mut Command::new(&exe));
    Some(String::from_utf8_lossy(&out.stdout).into_owned())
}

#[test]
fn a_cpp_program_links_against_the_library() {
    let source = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/c/hook.cpp");
    if let Some(stdout) = build_and_run_cpp(&source, "hook-cpp") {
        assert_eq!(stdout, "c++ hook: 100 cycles OK\n");
    }
}

#[test]
fn the_dcm_module_example_builds_as_cpp_and_runs_on_a_jittered_cycle() {
    let source = workspace().join("examples/c/dcm_module.cpp");
    if let Some(stdout) = build_and_run_cpp(&source, "dcm-module") {
        // 800 cycles of 11-13 ms (9.4 s) at 0.2 m/s: no warning, nominal, tracking.
        assert_eq!(
            stdout,
            "dcm module: 800 jittered cycles, 0 warnings, fallback 0, vx 0.20 m/s\n"
        );
    }
}

#[test]
fn the_c_layout_of_every_struct_matches_rust() {
    let exe = build_c_static(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/c/layout.c"),
        "c11",
        "layout",
    );
    let out = run(&mut Command::new(&exe));
    let c: BTreeMap<String, usize> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| {
            let (k, v) = l.rsplit_once(' ').unwrap();
            (k.to_string(), v.parse().unwrap())
        })
        .collect();
    let mut rust = BTreeMap::new();
    macro_rules! layout {
        ($t:ident: $($f:ident),*) => {
            rust.insert(format!("sizeof {}", stringify!($t)), size_of::<$t>());
            rust.insert(format!("alignof {}", stringify!($t)), align_of::<$t>());
            $(rust.insert(format!("offsetof {}.{}", stringify!($t), stringify!($f)), offset_of!($t, $f));)*
        };
    }
    layout!(OmnimpcSensors: timestamp_ns, wheel_speeds_rad_s, leg_joint_positions_rad, imu_accelerometer_m_s2,
        imu_gyroscope_rad_s);
    layout!(OmnimpcCommands: timestamp_ns, wheel_speed_targets_rad_s, leg_joint_targets_rad);
    layout!(OmnimpcDiagnostics: timestamp_ns, tilt_angle_rad, slope_rad, slope_heading_rad, cop_x_m, cop_y_m,
        min_planned_cop_margin_m, max_slack, qp_time_us, base_velocity_x_m_s, base_velocity_y_m_s, yaw_rad,
        commanded_vx_m_s, commanded_vy_m_s, commanded_wz_rad_s, wheel_scale, qp_iterations, fallback_cycles, mode,
        fault, fallback, tilt_lifted_wheel, frame_time, rejected_frames, sensor_rejected, leg_ik_failed,
        recovery_decision);
    rust.insert("sizeof OmnimpcStatus".into(), size_of::<OmnimpcStatus>());
    rust.insert("sizeof OmnimpcMode".into(), size_of::<OmnimpcMode>());
    assert_eq!(c, rust);
}

/// `tests/c/trajectory.c`: the previewed reference from C, its refusals
/// with their status codes and texts, and steps with it.
#[test]
fn a_c_program_sets_a_trajectory() {
    let source = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/c/trajectory.c");
    let exe = build_c_static(&source, "c99", "trajectory-static");
    let stdout = String::from_utf8_lossy(&run(&mut Command::new(&exe)).stdout).into_owned();
    let lines: BTreeMap<&str, &str> = stdout.lines().filter_map(|l| l.split_once(' ')).collect();
    for (name, status) in [
        ("valid", "OMNIMPC_STATUS_OK"),
        ("short", "OMNIMPC_STATUS_OK"),
        ("positions", "OMNIMPC_STATUS_OK"),
        ("too_long", "OMNIMPC_STATUS_INVALID_ARGUMENT"),
        ("empty", "OMNIMPC_STATUS_INVALID_ARGUMENT"),
        ("null", "OMNIMPC_STATUS_NULL_POINTER"),
        ("one_position", "OMNIMPC_STATUS_NULL_POINTER"),
        ("nan", "OMNIMPC_STATUS_INVALID_ARGUMENT"),
        ("steps", "finite"),
    ] {
        assert_eq!(lines.get(name), Some(&status), "{name}: {stdout}");
    }
    assert!(
        lines["too_long_error"].contains("trajectory of 17 samples: give 1 to 16"),
        "{stdout}"
    );
    assert!(
        lines["nan_error"].contains("trajectory sample 5 wz_rad_s = NaN"),
        "{stdout}"
    );
}
