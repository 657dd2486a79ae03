//! The binary as a user runs it: output, JSON and exit codes.

use std::process::{Command, Output};

use ltl_twin::ltl::{self, Dfa, TranslateOptions};
use ltl_twin::scene::TaskSpec;
use ltl_twin::task::{self, PlanOptions, Search};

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
    assert!(hoa.ends_with("--END--\n"), "{hoa}");
    let dfa = Dfa::translate(&ltl::parse_co_safe("F(a & X F b)").unwrap(), &TranslateOptions::default()).unwrap();
    assert_eq!(super::ltl::check_hoa(&hoa, &dfa), Ok(()), "{hoa}");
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
    // The library's plan of the same task, to compare against.
    let rig = super::control::Rig::paper();
    let scene = &rig.scene;
    let task = TaskSpec::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("specs/task1.toml")).unwrap();
    let bindings = scene.bind(&task).unwrap();
    let dfa = Dfa::translate(&task.formula, &TranslateOptions::default()).unwrap();
    let plan = task::plan(scene, &bindings, &dfa, &PlanOptions::with(Search::AStar)).unwrap();

    // Every key the README lists, with its type.
    assert_eq!(json["accepted"], true);
    assert!((json["cost"].as_f64().unwrap() - plan.cost).abs() < 1e-9, "{} vs {}", json["cost"], plan.cost);
    let steps = json["steps"].as_array().unwrap();
    assert_eq!(steps.len(), plan.actions.len());
    for (step, planned) in steps.iter().zip(&plan.actions) {
        assert_eq!(step["text"], planned.action.describe(scene), "{step}");
        let kind = step["kind"].as_str().unwrap();
        let keys: Vec<&str> = step.as_object().unwrap().keys().map(String::as_str).collect();
        let expected: &[&str] = match kind {
            "move" => &["kind", "text", "to"],
            "carry" => &["kind", "object", "text", "to"],
            "grasp" | "place" => &["kind", "object", "region", "text"],
            other => panic!("unknown step kind {other}"),
        };
        assert_eq!(keys, expected, "{step}");
        assert!(step.as_object().unwrap().values().all(|v| v.is_string()), "{step}");
    }
    // Final locations: the plan's last node, object by object.
    let finals = json["final_locations"].as_object().unwrap();
    let last = &plan.nodes.last().unwrap().node;
    assert_eq!(finals.len(), scene.objects().len());
    for o in scene.object_ids() {
        let expected = match last.object_location(o).region() {
            Some(r) => scene.region(r).name.clone(),
            None => "gripper".to_string(),
        };
        assert_eq!(finals[&scene.object(o).name], expected.as_str(), "{}", scene.object(o).name);
    }
    // The label trace and the DFA states, one per plan node.
    let trace = json["label_trace"].as_array().unwrap();
    let states = json["dfa_states"].as_array().unwrap();
    assert_eq!((trace.len(), states.len()), (plan.nodes.len(), plan.nodes.len()));
    assert!(trace.iter().all(|labels| labels.as_array().unwrap().iter().all(|l| l.is_string())));
    for (state, node) in states.iter().zip(&plan.nodes) {
        assert_eq!(state.as_u64(), Some(u64::from(node.dfa_state.0)));
    }
    // Search figures: the node counts are the library's own; sizes and times are numbers.
    let stats = &json["stats"];
    assert_eq!(stats["product_nodes_generated"].as_u64(), Some(plan.stats.product_nodes_generated as u64));
    assert_eq!(stats["product_nodes_settled"].as_u64(), Some(plan.stats.product_nodes_settled as u64));
    assert_eq!(stats["memory_bytes"].as_u64(), Some(plan.stats.memory_bytes as u64));
    for key in ["dfa_us", "search_us", "plan_us"] {
        assert!(stats[key].is_f64(), "{key}: {}", stats[key]);
    }
    assert_eq!((stats["dfa_states"].as_u64(), stats["dfa_edges"].as_u64()), (Some(3), Some(5)));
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

/// The binary with `args`, its standard output `stdout`.
fn ltl_twin_printing_to(args: &[&str], stdout: impl Into<std::process::Stdio>) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ltl-twin"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(stdout)
        .output()
        .expect("the binary runs")
}

#[test]
fn a_closed_standard_output_ends_the_command_quietly_with_141_and_a_full_one_with_2_and_a_message() {
    // A pipe whose reader is gone before the command writes (`ltl-twin dfa … | head -1` once head has exited).
    for args in [&["dfa", "specs/task2.toml", "--format", "dot"][..], &["plan", "specs/task1.toml"]] {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let out = ltl_twin_printing_to(args, writer);
        assert_eq!(out.status.code(), Some(141), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
        assert!(out.stderr.is_empty(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    }
    let full = std::path::Path::new("/dev/full");
    if full.exists() {
        let out = ltl_twin_printing_to(&["dfa", "specs/task2.toml"], std::fs::File::create(full).unwrap());
        assert_eq!(out.status.code(), Some(2));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.starts_with("ltl-twin: cannot write to standard output: No space left on device"), "{stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
}

#[test]
fn dfa_format_dot_draws_task_two_with_its_eight_states_and_json_embeds_the_text() {
    let out = ltl_twin(&["dfa", "specs/task2.toml", "--format", "dot"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let dot = String::from_utf8(out.stdout).unwrap();
    assert!(dot.starts_with("digraph ") && dot.trim_end().ends_with('}'), "{dot}");
    // States 0..7 are drawn (the rejecting sink left out), one accepting double circle.
    for s in 0..8 {
        assert!(dot.contains(&format!("\n  {s} [shape=")), "state {s}: {dot}");
    }
    assert!(!dot.contains("\n  8 [shape="), "{dot}");
    assert_eq!(dot.matches("doublecircle").count(), 1, "{dot}");
    for (format, key) in [("dot", "dot"), ("hoa", "hoa")] {
        let out = ltl_twin(&["dfa", "specs/task2.toml", "--format", format, "--json"]);
        let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let plain = ltl_twin(&["dfa", "specs/task2.toml", "--format", format]);
        assert_eq!(json[key].as_str().unwrap(), String::from_utf8(plain.stdout).unwrap(), "--json embeds the {format}");
        assert_eq!((json["states"].as_u64(), json["edges"].as_u64()), (Some(8), Some(20)));
    }
}

#[test]
fn plan_full_abstraction_counts_the_papers_40_656_reachable_nodes() {
    let out = ltl_twin(&["plan", "specs/task2.toml", "--full-abstraction"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("abstraction: 40656 reachable nodes"), "{text}");
}

#[test]
fn run_prints_its_report_and_with_no_record_writes_no_file() {
    let dir = std::env::temp_dir().join(format!("ltl-twin-cli-{}-norecord", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // From an empty folder: the built-in task, scene and URDF; nothing written.
    let out = Command::new(env!("CARGO_BIN_EXE_ltl-twin"))
        .args(["run", "--no-record"])
        .current_dir(&dir)
        .output()
        .expect("the binary runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0, "--no-record wrote something");
    let text = String::from_utf8(out.stdout).unwrap();
    for line in
        ["task:      task2 (", "plan:      15 actions", "  15. place meat at heat", "time:      ", "control:   "]
    {
        assert!(text.contains(line), "{line:?} in {text}");
    }
    assert!(text.contains("contacts:  deepest ") && text.contains(" 0 unplanned touches"), "{text}");
    assert!(text.contains("  meat   heat ") && text.contains("  book   book "), "{text}");
    assert!(text.contains("success:   every action finished and the monitor accepts"), "{text}");
    assert!(!text.contains("recording:"), "{text}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_action_that_times_out_fails_the_run_with_exit_1_and_its_kind() {
    // Open loop, with the salad moved back to the waiting area as Task 1's fifth action starts: the seventh
    // carries the book to wait, where the salad now lies, and its descent never gets there in the action's 40 s.
    // (A salad pushed into the open fingers did this before; such a nudge is skipped now.)
    let args = ["run", "specs/task1.toml", "--move", "salad@5:wait", "--no-replan"];
    let out = ltl_twin(&[&args[..], &["--no-record", "--json"]].concat());
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["success"], false);
    assert_eq!(report["failure"]["kind"], "timed_out", "{}", report["failure"]);
    assert_eq!(report["failure"]["action"], 7);
    let text = report["failure"]["text"].as_str().unwrap();
    assert!(text.contains("(carry book to wait) timed out in its descend phase"), "{}", report["failure"]);
    assert_eq!(report["actions"][6]["outcome"], "timed_out");
}

#[test]
fn a_scene_copied_out_of_the_repository_is_refused_by_plan_with_what_to_write_and_runs_with_the_built_in_urdf() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("ltl-twin-cli-{}-copied-scene", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = std::fs::read_to_string(root.join("scenes/assistive_table.toml")).unwrap();
    std::fs::write(dir.join("scene.toml"), &scene).unwrap();
    let task = root.join("specs/task1.toml");
    let in_dir = |args: &[&str]| Command::new(env!("CARGO_BIN_EXE_ltl-twin")).args(args).current_dir(&dir).output();
    let plan = ["plan", task.to_str().unwrap(), "--scene", "scene.toml"];
    // `../assets/jaco/jaco.urdf` from the copy's folder is nowhere: `plan` says so, where it looked and what to write.
    let refused = in_dir(&plan).unwrap();
    let err = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(2), "{err}");
    let folder = std::fs::canonicalize(&dir).unwrap();
    for part in [
        "scene.toml: `robot.urdf = \"../assets/jaco/jaco.urdf\"`: no such file",
        &format!("read from the scene file's folder ({})", folder.display()),
        "not from the current folder",
        "`urdf = \"builtin:jaco\"`",
    ] {
        assert!(err.contains(part), "{part:?} in {err}");
    }
    // With the URDF built into the binary, the copy plans and runs from any folder.
    let builtin = scene.replace("urdf = \"../assets/jaco/jaco.urdf\"", "urdf = \"builtin:jaco\"");
    assert_ne!(builtin, scene);
    std::fs::write(dir.join("scene.toml"), builtin).unwrap();
    let planned = in_dir(&plan).unwrap();
    assert!(planned.status.success(), "{}", String::from_utf8_lossy(&planned.stderr));
    let ran = in_dir(&["run", task.to_str().unwrap(), "--scene", "scene.toml", "--no-record", "--json"]).unwrap();
    assert!(ran.status.success(), "{}", String::from_utf8_lossy(&ran.stderr));
    let report: serde_json::Value = serde_json::from_slice(&ran.stdout).unwrap();
    assert_eq!(report["success"], true);
    // A path relative to the scene file's folder works too: the repository's JACO, named from the copy.
    let relative = pathdiff(&root.join("assets/jaco/jaco.urdf"), &folder);
    let by_path = scene.replace("../assets/jaco/jaco.urdf", &relative);
    std::fs::write(dir.join("scene.toml"), by_path).unwrap();
    let planned = Command::new(env!("CARGO_BIN_EXE_ltl-twin")).args(&plan[..3]).arg(dir.join("scene.toml")).output();
    let planned = planned.unwrap();
    assert!(planned.status.success(), "{relative}: {}", String::from_utf8_lossy(&planned.stderr));
    // The Panda's scene with its built-in URDF: `plan` loads the robot and checks its gripper, as `run` does.
    let panda = std::fs::read_to_string(root.join("scenes/assistive_table_panda.toml")).unwrap();
    let panda_builtin = panda.replace("urdf = \"../assets/panda/panda.urdf\"", "urdf = \"builtin:panda\"");
    assert_ne!(panda_builtin, panda);
    std::fs::write(dir.join("scene.toml"), panda_builtin).unwrap();
    let planned = in_dir(&plan).unwrap();
    assert!(planned.status.success(), "builtin:panda: {}", String::from_utf8_lossy(&planned.stderr));
    std::fs::remove_dir_all(&dir).ok();
}

/// `target` written relative to the folder `from` (both absolute): `../../…/assets/jaco/jaco.urdf`.
fn pathdiff(target: &std::path::Path, from: &std::path::Path) -> String {
    let target = std::fs::canonicalize(target).unwrap();
    let (t, f): (Vec<_>, Vec<_>) = (target.components().collect(), from.components().collect());
    let common = t.iter().zip(&f).take_while(|(a, b)| a == b).count();
    let mut parts: Vec<String> = vec!["..".to_string(); f.len() - common];
    parts.extend(t[common..].iter().map(|c| c.as_os_str().to_string_lossy().into_owned()));
    parts.join("/")
}

/// The README's paragraph (between blank lines, however its lines wrap) that holds `marker`, from the marker on:
/// the names it writes in backticks.
fn readme_keys(marker: &str) -> std::collections::BTreeSet<String> {
    let readme = std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let paragraphs: Vec<String> =
        readme.split("\n\n").map(|p| p.split_whitespace().collect::<Vec<_>>().join(" ")).collect();
    let paragraph = paragraphs.iter().find_map(|p| p.find(marker).map(|at| &p[at..]));
    let paragraph = paragraph.unwrap_or_else(|| panic!("the README has no paragraph with `{marker}`"));
    paragraph.split('`').skip(1).step_by(2).map(str::to_owned).collect()
}

/// Every key of a JSON value, at every level, but the keys of the maps whose keys are data (object names).
fn json_keys(value: &serde_json::Value, data_maps: &[&str], keys: &mut std::collections::BTreeSet<String>) {
    match value {
        serde_json::Value::Object(map) => {
            for (key, inner) in map {
                keys.insert(key.clone());
                match inner {
                    serde_json::Value::Object(named) if data_maps.contains(&key.as_str()) => {
                        named.values().for_each(|v| json_keys(v, data_maps, keys))
                    }
                    _ => json_keys(inner, data_maps, keys),
                }
            }
        }
        serde_json::Value::Array(items) => items.iter().for_each(|v| json_keys(v, data_maps, keys)),
        _ => {}
    }
}

#[test]
fn every_key_of_plan_json_and_run_json_is_in_the_readme() {
    let json = |args: &[&str]| -> serde_json::Value {
        let out = ltl_twin(args);
        assert!(matches!(out.status.code(), Some(0 | 1 | 3)), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let data_maps = ["final_locations", "final_objects", "objects"];
    let mut plan_keys = std::collections::BTreeSet::new();
    json_keys(&json(&["plan", "specs/task1.toml", "--json"]), &data_maps, &mut plan_keys);
    // A run with a replan, an interference, a golden and a seed; and one that fails (a failure's own fields).
    let mut run_keys = std::collections::BTreeSet::new();
    for args in [
        &["run", "specs/task2.toml", "--move", "salad@4:cool", "--seed", "3", "--expect", "tests/golden/task2.json"][..],
        &["run", "specs/task1.toml", "--move", "salad@2:cool", "--no-replan"],
    ] {
        let report = json(&[args, &["--no-record", "--json"]].concat());
        json_keys(&report, &data_maps, &mut run_keys);
    }
    for key in ["replans", "action_costs", "skipped", "golden", "distance_m", "randomization", "untouched", "outcome"] {
        assert!(run_keys.contains(key), "the runs print `{key}`: {run_keys:?}");
    }
    for (command, marker, keys) in [
        ("plan --json", "`plan --json` prints one object", &plan_keys),
        ("run --json", "`run --json` prints the report", &run_keys),
    ] {
        let documented = readme_keys(marker);
        let missing: Vec<&String> = keys.iter().filter(|k| !documented.contains(*k)).collect();
        assert!(missing.is_empty(), "keys `{command}` prints that its README paragraph does not list: {missing:?}");
        assert!(keys.len() >= 25, "{command}: {keys:?}");
    }
}
