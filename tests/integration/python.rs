//! The Python package (`python/`) as a user meets it: `pip install ./python`
//! into a fresh virtual environment (`target/python-env`), then its pytest
//! suite (`python/tests`: images bit-equal to this binary's PFMs, explain,
//! setters, errors, the GIL, Ctrl-C, pickling, plots, the notebooks and the
//! widget in Chromium), with `ILLUME_BIN` pointing at the binary under test.

use std::path::PathBuf;
use std::process::Command;

/// The test suite's own Python packages (beside the package's own numpy).
const REQUIREMENTS: &str = "python/requirements-test.txt";

fn venv() -> PathBuf {
    super::repo().join("target/python-env")
}

fn run(cmd: &mut Command, what: &str) -> Result<String, String> {
    let out = cmd
        .output()
        .map_err(|e| format!("{what}: cannot start: {e}"))?;
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    if out.status.success() {
        Ok(text)
    } else {
        Err(format!("{what} failed ({}):\n{text}", out.status))
    }
}

/// The environment's python, made and filled on first use; `Err` says why not.
fn python_env() -> Result<PathBuf, String> {
    let repo = super::repo();
    let python = venv().join("bin/python");
    if !python.exists() {
        let system = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
        run(
            Command::new(&system).args(["-m", "venv"]).arg(venv()),
            "python3 -m venv target/python-env",
        )?;
    }
    let pip = |args: &[&str]| {
        let mut cmd = Command::new(&python);
        cmd.args(["-m", "pip", "install", "-q", "--disable-pip-version-check"])
            .args(args)
            .current_dir(&repo);
        run(&mut cmd, &format!("pip install {}", args.join(" ")))
    };
    pip(&["-r", REQUIREMENTS])?;
    // What the README tells a user to run: builds the extension with maturin
    // (in the workspace's target/, reusing the core this test run built).
    pip(&["./python"])?;
    Ok(python)
}

fn pip_available() -> bool {
    let system = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    Command::new(system)
        .args(["-c", "import venv, ensurepip"])
        .output()
        .is_ok_and(|o| o.status.success())
}

#[test]
fn python_package_passes_its_tests() {
    if !pip_available() {
        super::skip(
            "the Python package's tests",
            "python3 with venv and pip is missing",
        );
        return;
    }
    let python = match python_env() {
        Ok(p) => p,
        Err(why) => {
            // No registry (an offline machine) is a skip outside CI; in CI a failure.
            super::skip("the Python package's tests", &why);
            return;
        }
    };
    let repo = super::repo();
    let out = Command::new(&python)
        .args([
            "-m",
            "pytest",
            "-q",
            "-rs",
            "-p",
            "no:cacheprovider",
            "python/tests",
        ])
        .current_dir(&repo)
        .env("ILLUME_BIN", env!("CARGO_BIN_EXE_illume"))
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .output()
        .expect("the environment's python runs");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "pytest python/tests failed:\n{text}");
    // Outside CI a skipped Python test (no Chromium, say) is shown and counted here too.
    for line in text.lines().filter(|l| l.starts_with("SKIPPED")) {
        super::skip_where_machine_lacks("a Python test", line);
    }
    let summary = text.lines().last().unwrap_or("");
    assert!(summary.contains("passed"), "{text}");
}
