//! Integration tests, in one binary so that the dependency tree is linked once.

mod batch;
mod cli;
mod control;
#[cfg(unix)]
mod deploy;
mod episode;
mod hostile;
mod ltl;
mod panda;
mod planner;
mod robot;
mod sim;
mod strategies;
mod verify;

/// The partial files (`<name>.<pid>-<n>.partial`) anywhere under `dir`: an output written whole leaves none.
pub fn partial_files(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut found = Vec::new();
    let mut folders = vec![dir.to_path_buf()];
    while let Some(folder) = folders.pop() {
        for entry in std::fs::read_dir(&folder).into_iter().flatten().flatten() {
            let path = entry.path();
            if entry.file_type().is_ok_and(|t| t.is_dir()) {
                folders.push(path);
            } else if path.to_string_lossy().ends_with(".partial") {
                found.push(path);
            }
        }
    }
    found
}

/// The Python interpreter that the recording tests run Rerun's reader with (tests/read_rrd.py, `rerun rrd verify`;
/// the packages of tests/requirements.txt installed in it), and why that one.
pub struct Python {
    pub path: std::path::PathBuf,
    pub why: &'static str,
}

/// `LTL_TWIN_PYTHON` when set and not empty; else the checkout's `.venv/bin/python` (the venv the README's test
/// command makes), when it exists; else `python3` from PATH.
pub fn python_from(variable: Option<std::ffi::OsString>, checkout: &std::path::Path) -> Python {
    if let Some(path) = variable.filter(|p| !p.is_empty()) {
        return Python { path: path.into(), why: "from LTL_TWIN_PYTHON" };
    }
    let venv = checkout.join(".venv/bin/python");
    if venv.exists() {
        return Python { path: venv, why: "the checkout's venv, .venv" };
    }
    Python { path: "python3".into(), why: "from PATH: LTL_TWIN_PYTHON is not set and the checkout has no .venv" }
}

/// The interpreter of this checkout (see `python_from`).
pub fn python() -> Python {
    python_from(std::env::var_os("LTL_TWIN_PYTHON"), std::path::Path::new(env!("CARGO_MANIFEST_DIR")))
}

const PYTHON_PACKAGES: &str = "make the venv the tests look for, in the checkout: `python3 -m venv .venv && \
                               .venv/bin/pip install -r tests/requirements.txt` (the README's test command does), \
                               or set LTL_TWIN_PYTHON to an interpreter that has the packages of tests/requirements.txt";

/// Runs `python` with `args`. The error names the interpreter tried and why it was chosen, and says how to get
/// the packages, when it does not start or lacks a module; any other outcome is the caller's to judge.
pub fn run_python<S: AsRef<std::ffi::OsStr>>(python: &Python, args: &[S]) -> Result<std::process::Output, String> {
    let shown = python.path.display();
    let out = std::process::Command::new(&python.path)
        .args(args)
        .output()
        .map_err(|e| format!("cannot start the Python `{shown}` ({}): {e}; {PYTHON_PACKAGES}", python.why))?;
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success()
        && let Some(line) = stderr.lines().find(|l| l.contains("No module named"))
    {
        let line = line.trim();
        return Err(format!(
            "the Python `{shown}` ({}) lacks a package of tests/requirements.txt ({line}); {PYTHON_PACKAGES}",
            python.why
        ));
    }
    Ok(out)
}

#[test]
fn a_python_without_a_test_package_is_named_with_tests_requirements_txt_and_the_venv() {
    let python = python();
    let missing = run_python(&python, &["-c", "import ltl_twin_no_such_module"]).unwrap_err();
    assert!(missing.contains(&format!("`{}`", python.path.display())), "{missing}");
    assert!(missing.contains("No module named 'ltl_twin_no_such_module'"), "{missing}");
    assert!(missing.contains("tests/requirements.txt") && missing.contains("python3 -m venv .venv"), "{missing}");
    assert!(missing.contains("LTL_TWIN_PYTHON"), "{missing}");
}

#[test]
fn an_interpreter_that_does_not_start_is_named_with_where_it_came_from() {
    let python = python_from(Some("no/such/python".into()), std::path::Path::new(env!("CARGO_MANIFEST_DIR")));
    let error = run_python(&python, &["-c", "pass"]).unwrap_err();
    assert!(error.starts_with("cannot start the Python `no/such/python` (from LTL_TWIN_PYTHON)"), "{error}");
    assert!(error.contains("tests/requirements.txt"), "{error}");
}

#[test]
fn the_tests_take_ltl_twin_python_then_the_checkouts_venv_then_python3() {
    let checkout = std::env::temp_dir().join(format!("ltl-twin-python-choice-{}", std::process::id()));
    std::fs::create_dir_all(checkout.join(".venv/bin")).unwrap();
    let without = python_from(None, &checkout);
    std::fs::write(checkout.join(".venv/bin/python"), "").unwrap();
    let venv = python_from(Some("".into()), &checkout);
    let variable = python_from(Some("/opt/py/bin/python3".into()), &checkout);
    std::fs::remove_dir_all(&checkout).unwrap();
    assert_eq!(without.path, std::path::PathBuf::from("python3"));
    assert!(without.why.contains("no .venv"), "{}", without.why);
    assert_eq!(venv.path, checkout.join(".venv/bin/python"));
    assert_eq!(variable.path, std::path::PathBuf::from("/opt/py/bin/python3"));
}
