//! The binary as a user runs it: output, JSON and exit codes.

use std::process::{Command, Output};

fn ltl_twin(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ltl-twin"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the binary runs")
}

#[test]
fn dfa_stats_json_of_task_two_has_eight_states_and_twenty_edges() {
    let out = ltl_twin(&["dfa", "specs/task2.toml", "--format", "stats", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["states"], 8);
    assert_eq!(json["edges"], 20);
    assert_eq!(json["propositions"].as_array().unwrap().len(), 4);
    assert!(json["translate_us"].as_f64().unwrap() > 0.0);
}

#[test]
fn dfa_prints_hoa_for_a_formula_given_inline() {
    let out = ltl_twin(&["dfa", "--formula", "F(a & X F b)", "--format", "hoa"]);
    assert!(out.status.success());
    let hoa = String::from_utf8(out.stdout).unwrap();
    assert!(hoa.starts_with("HOA: v1\n") && hoa.ends_with("--END--\n"), "{hoa}");
}

#[test]
fn a_bad_formula_exits_2_with_a_caret_under_the_problem() {
    let out = ltl_twin(&["dfa", "--formula", "F a & G b"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("not co-safe"), "{err}");
    assert!(err.contains("  F a & G b\n        ^^^"), "{err}");
}

#[test]
fn a_missing_task_file_exits_2_naming_it() {
    let out = ltl_twin(&["dfa", "specs/no-such-task.toml"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("specs/no-such-task.toml"));
}
