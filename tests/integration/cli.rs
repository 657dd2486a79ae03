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

#[test]
fn plan_json_of_task_one_has_the_fields_users_script_against() {
    let out = ltl_twin(&["plan", "specs/task1.toml", "--search", "astar", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["accepted"], true);
    assert!(json["cost"].as_f64().unwrap() > 0.0);
    let steps = json["steps"].as_array().unwrap();
    assert_eq!(steps[0]["text"].as_str().unwrap().split(' ').next(), Some("move"));
    let finals = json["final_locations"].as_object().unwrap();
    assert_eq!(finals.len(), 4);
    assert!(finals.values().all(|v| v.is_string()));
    for key in ["product_nodes_generated", "product_nodes_settled", "plan_us"] {
        assert!(json["stats"][key].as_f64().unwrap() > 0.0, "{key}");
    }
}

#[test]
fn an_unsatisfiable_task_exits_2_saying_how_much_was_explored() {
    let dir = std::env::temp_dir().join(format!("ltl-twin-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let task = dir.join("unsat.toml");
    std::fs::write(
        &task,
        "formula = \"F(a & b)\"\n[propositions]\na = { object = \"meat\", label = \"heat\" }\n\
         b = { object = \"salad\", label = \"heat\" }\n",
    )
    .unwrap();
    let out = ltl_twin(&["plan", task.to_str().unwrap(), "--scene", "scenes/assistive_table.toml"]);
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("no plan: ") && err.contains("explored"), "{err}");
}

#[test]
fn a_task_without_a_scene_is_refused_with_a_hint() {
    let out = ltl_twin(&["plan", "tests/data/no_scene_task.toml"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--scene"));
}
