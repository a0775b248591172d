//! The `clutch-sim` command line: parameter printing, the Fig. 6 open-loop run (docs/MODEL.md §3,
//! the model-validation profile: the clutch opens under full current and re-clamps at zero
//! current), and the error contract for bad inputs (exit code 2, one line on stderr).

use env_core::params::Format;
use env_core::Params;
use std::path::PathBuf;
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

/// The open-loop CSV header, docs/MODEL.md symbols (25 columns).
const COLUMNS: [&str; 25] = [
    "t",
    "i_c",
    "f_m",
    "x_v",
    "v_v",
    "q_1",
    "p_1",
    "q_2",
    "p_2",
    "x_c1",
    "v_c1",
    "f_b",
    "x_c2",
    "v_c2",
    "n_c",
    "mu",
    "T_c",
    "omega_e",
    "omega_c2",
    "omega_g",
    "omega_w",
    "theta_cg",
    "theta_gw",
    "temp_surface",
    "temp_body",
];

fn clutch_sim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_clutch-sim"))
        .args(args)
        .output()
        .expect("clutch-sim runs")
}

/// A temp file path unique to this process and call, removed on drop.
struct TempPath(PathBuf);

impl TempPath {
    fn new(name: &str) -> Self {
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        Self(
            std::env::temp_dir().join(format!("clutch-sim-test-{}-{n}-{name}", std::process::id())),
        )
    }

    fn with_text(name: &str, text: &str) -> Self {
        let p = Self::new(name);
        std::fs::write(&p.0, text).unwrap();
        p
    }

    fn as_str(&self) -> &str {
        self.0.to_str().expect("temp path is UTF-8")
    }
}

impl Drop for TempPath {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8(bytes.to_vec()).expect("UTF-8 output")
}

#[test]
fn params_print_parseable_toml_and_json() {
    for (flag, format) in [("toml", Format::Toml), ("json", Format::Json)] {
        let out = clutch_sim(&["params", "--format", flag]);
        assert!(out.status.success(), "{flag}: {}", text(&out.stderr));
        let printed = text(&out.stdout);
        let parsed = Params::from_str_as(&printed, format)
            .unwrap_or_else(|e| panic!("{flag} output does not parse: {e}"));
        assert_eq!(parsed, Params::default(), "{flag}: not the defaults");
    }
    // TOML is the default format.
    let out = clutch_sim(&["params"]);
    assert!(out.status.success());
    Params::from_str_as(&text(&out.stdout), Format::Toml).unwrap();
}

#[test]
fn open_loop_fig6_opens_and_reclamps() {
    let csv = TempPath::new("fig6.csv");
    let out = clutch_sim(&["open-loop", "--out", csv.as_str()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let body = std::fs::read_to_string(&csv.0).unwrap();
    let mut lines = body.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header, COLUMNS, "CSV header");
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap_or_else(|_| panic!("bad number {v:?}")))
                .collect()
        })
        .collect();
    assert!(rows.iter().all(|r| r.len() == COLUMNS.len()));
    // fig6 lasts 1.4 s at the default 1 ms period: 1401 rows with the initial state.
    assert_eq!(rows.len(), 1401);
    let col = |name: &str| COLUMNS.iter().position(|c| *c == name).unwrap();
    let (i_c, x_c2, n_c, t) = (col("i_c"), col("x_c2"), col("n_c"), col("t"));
    let clamped = rows[0][n_c];
    println!("initial clamp load {clamped:.1} N");
    assert!(
        (4.5e3..5.0e3).contains(&clamped),
        "initial clamp {clamped} N"
    );
    let opened = rows
        .iter()
        .find(|r| r[n_c] == 0.0 && r[x_c2] > 0.7e-3 && r[i_c] >= 1.4);
    assert!(
        opened.is_some(),
        "the clutch never opened (n_c = 0, x_c2 > 0.7 mm) under i_c ≥ 1.4 A"
    );
    println!("opened at t = {:.3} s", opened.unwrap()[t]);
    // The profile holds 0 A over its last 0.4 s: the last 100 rows are re-clamped.
    for r in &rows[rows.len() - 100..] {
        assert_eq!(r[i_c], 0.0, "t = {}: current not zero", r[t]);
        assert!(
            (r[n_c] - clamped).abs() < 0.01 * clamped,
            "t = {}: n_c = {} N, full clamp {clamped} N",
            r[t],
            r[n_c]
        );
    }
}

/// Runs a failing command: exit code 2 and exactly one non-empty line on stderr that mentions
/// every `needle`.
fn assert_fails(args: &[&str], needles: &[&str]) {
    let out = clutch_sim(args);
    let err = text(&out.stderr);
    println!("{args:?} → {:?}: {err:?}", out.status.code());
    assert_eq!(
        out.status.code(),
        Some(2),
        "{args:?}: exit status, stderr {err:?}"
    );
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{args:?}: stderr must be one line: {err:?}");
    assert!(!lines[0].trim().is_empty(), "{args:?}: empty message");
    for n in needles {
        assert!(
            lines[0].contains(n),
            "{args:?}: {err:?} does not name {n:?}"
        );
    }
}

#[test]
fn missing_profile_file_is_reported() {
    let missing = TempPath::new("does-not-exist.csv");
    let out = TempPath::new("unused.csv");
    assert_fails(
        &[
            "open-loop",
            "--profile",
            missing.as_str(),
            "--out",
            out.as_str(),
        ],
        &[missing.as_str()],
    );
}

#[test]
fn malformed_profile_csv_is_reported() {
    let bad = TempPath::with_text("bad.csv", "t,i_c\n0,0\n0.1,abc\n");
    let out = TempPath::new("unused.csv");
    assert_fails(
        &[
            "open-loop",
            "--profile",
            bad.as_str(),
            "--out",
            out.as_str(),
        ],
        &[bad.as_str(), "line 3"],
    );
}

#[test]
fn negative_mass_in_params_file_is_reported() {
    let params = TempPath::with_text("params.toml", "[driveline]\nvehicle_mass = -1300.0\n");
    let out = TempPath::new("unused.csv");
    assert_fails(
        &[
            "open-loop",
            "--params",
            params.as_str(),
            "--out",
            out.as_str(),
        ],
        &["driveline.vehicle_mass", "-1300"],
    );
}

#[test]
fn unknown_flag_is_reported() {
    assert_fails(&["open-loop", "--bogus"], &["--bogus"]);
    assert_fails(&["params", "--format", "yaml"], &["yaml"]);
}

#[test]
fn out_of_range_durations_and_profiles_are_named_errors_before_any_output() {
    let out = TempPath::new("unused.csv");
    for (duration, needles) in [
        ("-1", vec!["duration", "-1", ">= 0"]),
        ("1e20", vec!["duration", "more than the 100000000"]),
        ("inf", vec!["duration", "inf"]),
    ] {
        let args = ["open-loop", "--duration", duration, "--out", out.as_str()];
        assert_fails(&args, &needles);
        assert!(!out.0.exists(), "{duration}: no output file");
    }
    assert_fails(
        &["open-loop", "--period", "-0.001", "--out", out.as_str()],
        &["control_period", "-0.001"],
    );
    // The last sample time is the default duration: too long, refused before any output.
    let far = TempPath::with_text("far.csv", "t,i_c\n0,0\n1e300,1\n");
    assert_fails(
        &[
            "open-loop",
            "--profile",
            far.as_str(),
            "--out",
            out.as_str(),
        ],
        &["duration", "control periods", "more than the 100000000"],
    );
    assert!(!out.0.exists(), "no output file");
    let back = TempPath::with_text("back.csv", "t,i_c\n0,0\n0.2,1\n0.1,1\n");
    assert_fails(
        &[
            "open-loop",
            "--profile",
            back.as_str(),
            "--out",
            out.as_str(),
        ],
        &[back.as_str(), "sample 2", "previous time"],
    );
}

#[test]
fn input_files_with_a_utf8_byte_order_mark_are_read() {
    let plain = TempPath::new("plain.csv");
    let profile = TempPath::with_text("bom.csv", "\u{feff}t,i_c\n0,0\n0.05,1.5\n0.1,0\n");
    let toml = TempPath::with_text("bom.toml", "\u{feff}[scenario]\nengine_torque = 80.0\n");
    let json = TempPath::with_text(
        "bom.json",
        "\u{feff}{\"scenario\": {\"engine_torque\": 80.0}}",
    );
    let mut outputs = Vec::new();
    for params in [&toml, &json] {
        let out = clutch_sim(&[
            "open-loop",
            "--profile",
            profile.as_str(),
            "--params",
            params.as_str(),
            "--out",
            plain.as_str(),
        ]);
        assert!(out.status.success(), "{}", text(&out.stderr));
        outputs.push(std::fs::read_to_string(&plain.0).unwrap());
    }
    assert_eq!(outputs[0], outputs[1]);
    assert_eq!(
        outputs[0].lines().count(),
        102,
        "header, initial state, 100 periods"
    );
}

/// Peak resident memory \[bytes\] of a running process (`VmHWM`), if it still runs.
fn peak_rss(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let kib: u64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))?
        .split_whitespace()
        .next()?
        .parse()
        .ok()?;
    Some(kib * 1024)
}

#[test]
fn a_long_open_loop_run_streams_in_bounded_memory() {
    // 2·10⁵ profile rows, 2·10⁵ CSV rows (75 MB of text): stored whole, the profile, the
    // states and the text would take over 100 MiB.
    let rows = 200_000;
    let mut csv = String::with_capacity(rows * 24);
    csv.push_str("t,i_c\n");
    for k in 0..rows {
        let t = k as f64 * 1e-3;
        csv.push_str(&format!("{t},{}\n", 1.5 * (0.5 + 0.5 * (t * 7.0).sin())));
    }
    let profile = TempPath::with_text("long.csv", &csv);
    drop(csv);
    // The CSV goes to a pipe that this test drains: the child cannot finish before its last
    // rows are read, so its high-water mark is sampled while it runs, however fast it is.
    let mut child = Command::new(env!("CARGO_BIN_EXE_clutch-sim"))
        .args([
            "open-loop",
            "--profile",
            profile.as_str(),
            "--out",
            "/dev/stdout",
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut csv_out = child.stdout.take().unwrap();
    let (mut peak, mut bytes, mut chunk) = (0, 0usize, vec![0u8; 1 << 20]);
    loop {
        let n = std::io::Read::read(&mut csv_out, &mut chunk).unwrap();
        if n == 0 {
            break;
        }
        bytes += n;
        peak = peak.max(peak_rss(child.id()).unwrap_or(0));
    }
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(bytes > 50 << 20, "{bytes} bytes of CSV");
    println!("open-loop of {rows} rows: peak RSS {} MiB", peak >> 20);
    assert!(peak > 0, "sampled while running");
    assert!(peak < 32 << 20, "peak RSS {peak} bytes");
}
