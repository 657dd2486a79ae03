//! deploy/slurm-batch.sh outside Slurm (its array variables set by hand): how it finds the binary. CI runs it
//! under a real one-node Slurm too (deploy/slurm-ci.sh).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A folder of the test's own, removed with what is in it when the test ends.
struct Scratch(PathBuf);

impl Scratch {
    fn new(name: &str) -> Scratch {
        let dir = std::env::temp_dir().join(format!("ltl-twin-deploy-{name}-{}", std::process::id()));
        std::fs::remove_dir_all(&dir).ok();
        std::fs::create_dir_all(&dir).unwrap();
        Scratch(dir)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        std::fs::remove_dir_all(&self.0).ok();
    }
}

/// Shard 0 of a one-task array, one episode of the pen task, submitted from `folder`, with no ltl-twin on PATH.
fn slurm_batch(folder: &Path, ltl_twin: Option<&str>) -> Output {
    let mut command = Command::new("bash");
    command
        .arg(root().join("deploy/slurm-batch.sh"))
        .current_dir(folder)
        .env("PATH", "/usr/bin:/bin")
        .env_remove("LTL_TWIN")
        .env_remove("SHARDS")
        .env_remove("EXTRA_ARGS")
        .env("SLURM_ARRAY_TASK_ID", "0")
        .env("SLURM_ARRAY_TASK_MIN", "0")
        .env("SLURM_ARRAY_TASK_MAX", "0")
        .env("SLURM_ARRAY_TASK_COUNT", "1")
        .env("SLURM_CPUS_PER_TASK", "1")
        .env("TASK", root().join("tests/data/tasks/pen_to_person.toml"))
        .env("EPISODES", "1")
        .env("RUNS", "runs");
    if let Some(binary) = ltl_twin {
        command.env("LTL_TWIN", binary);
    }
    command.output().unwrap()
}

#[test]
fn the_slurm_script_with_no_binary_to_find_says_how_to_install_one_and_runs_nothing() {
    let folder = Scratch::new("none");
    let out = slurm_batch(&folder.0, None);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("no ltl-twin binary: none on PATH and no target/release/ltl-twin in"), "{stderr}");
    assert!(stderr.contains("cargo install --path . --locked") && stderr.contains("LTL_TWIN="), "{stderr}");
    assert!(!folder.0.join("runs").exists());
}

#[test]
fn the_slurm_script_runs_the_checkouts_target_release_binary_when_none_is_on_path() {
    let folder = Scratch::new("built");
    std::fs::create_dir_all(folder.0.join("target/release")).unwrap();
    std::os::unix::fs::symlink(env!("CARGO_BIN_EXE_ltl-twin"), folder.0.join("target/release/ltl-twin")).unwrap();
    let out = slurm_batch(&folder.0, None);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let summary = std::fs::read_to_string(folder.0.join("runs/pen_to_person-shard-0/summary.json")).unwrap();
    let summary: serde_json::Value = serde_json::from_str(&summary).unwrap();
    assert_eq!(summary["episodes"], 1, "{summary}");
}

#[test]
fn the_slurm_script_refuses_an_ltl_twin_variable_that_names_no_executable() {
    let folder = Scratch::new("named");
    let out = slurm_batch(&folder.0, Some("bin/ltl-twin"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("LTL_TWIN=bin/ltl-twin is not an executable"), "{stderr}");
}
