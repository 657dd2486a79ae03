//! Both paper tasks end to end through the physics.

use std::path::PathBuf;

use ltl_twin::episode::{self, EpisodeOptions, EpisodeReport, NoObserver};
use ltl_twin::ltl::{Dfa, TranslateOptions};
use ltl_twin::scene::{Scene, TaskSpec};
use ltl_twin::task::{self, PlanOptions, Search};

use super::control::Rig;

pub fn run_task(file: &str, options: impl FnOnce(&mut EpisodeOptions)) -> EpisodeReport {
    let rig = Rig::paper();
    let task = TaskSpec::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(file)).unwrap();
    let scene: &Scene = &rig.scene;
    let bindings = scene.bind(&task).unwrap();
    let dfa = Dfa::translate(&task.formula, &TranslateOptions::default()).unwrap();
    let plan = task::plan(scene, &bindings, &dfa, &PlanOptions { search: Search::AStar }).unwrap();
    let mut opts = EpisodeOptions::for_scene(scene);
    options(&mut opts);
    episode::run(scene, &rig.model, &rig.arm, &bindings, &dfa, &plan, &opts, &mut NoObserver).unwrap()
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Final object placements of a run, compared with (or, with `LTL_TWIN_UPDATE_GOLDENS=1`, written to)
/// `tests/golden/<name>.json`.
fn check_golden(name: &str, report: &EpisodeReport) {
    let path = root().join(format!("tests/golden/{name}.json"));
    let placements: serde_json::Map<String, serde_json::Value> = report
        .final_objects
        .iter()
        .map(|o| (o.name.clone(), serde_json::json!({ "region": o.region, "position": o.position })))
        .collect();
    if std::env::var_os("LTL_TWIN_UPDATE_GOLDENS").is_some() {
        let text = serde_json::to_string_pretty(&serde_json::json!({ "final_objects": placements })).unwrap();
        std::fs::write(&path, text + "\n").unwrap();
        return;
    }
    let golden: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    for o in &report.final_objects {
        let g = &golden["final_objects"][&o.name];
        assert_eq!(g["region"].as_str(), o.region.as_deref(), "{name}: {} rests in its golden region", o.name);
        let expected: Vec<f64> = g["position"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        let error = (0..3).map(|i| (o.position[i] - expected[i]).powi(2)).sum::<f64>().sqrt();
        assert!(error < 0.005, "{name}: {} is {:.1} mm from its golden position", o.name, error * 1e3);
    }
}

/// Where the plan leaves each object, by name.
fn planned_regions(file: &str) -> Vec<(String, String)> {
    let rig = Rig::paper();
    let task = TaskSpec::load(&root().join(file)).unwrap();
    let bindings = rig.scene.bind(&task).unwrap();
    let dfa = Dfa::translate(&task.formula, &TranslateOptions::default()).unwrap();
    let plan = task::plan(&rig.scene, &bindings, &dfa, &PlanOptions { search: Search::AStar }).unwrap();
    rig.scene
        .object_ids()
        .map(|o| {
            let region = plan.final_locations()[o.index()].region().expect("plans end with objects in regions");
            (rig.scene.object(o).name.clone(), rig.scene.region(region).name.clone())
        })
        .collect()
}

#[test]
fn both_paper_tasks_succeed_through_the_physics_and_match_their_goldens() {
    for (name, file) in [("task1", "specs/task1.toml"), ("task2", "specs/task2.toml")] {
        let report = run_task(file, |_| {});
        assert!(report.success && report.accepted, "{name}: {:?}", report.failure);
        assert!(report.actions.iter().all(|a| a.completed));
        for (object, region) in planned_regions(file) {
            let o = report.final_objects.iter().find(|o| o.name == object).unwrap();
            assert_eq!(o.region.as_deref(), Some(region.as_str()), "{name}: {object} rests where the plan put it");
        }
        assert!(report.min_constraint_distance_m >= -0.001, "{name}: {}", report.min_constraint_distance_m);
        assert_eq!(report.qp.infeasible + report.qp.failed, 0);
        check_golden(name, &report);
    }
}

#[test]
fn the_same_run_twice_in_one_process_ends_in_identical_poses() {
    let first = run_task("specs/task1.toml", |_| {});
    let second = run_task("specs/task1.toml", |_| {});
    let poses = |r: &EpisodeReport| r.final_objects.iter().map(|o| (o.position, o.yaw)).collect::<Vec<_>>();
    assert_eq!(poses(&first), poses(&second));
    assert_eq!(first.sim_time_s, second.sim_time_s);
}

#[test]
fn a_cuboid_nudged_inside_its_region_before_its_grasp_is_followed_and_the_run_succeeds() {
    let rig = Rig::paper();
    let salad = rig.scene.find_object("salad").unwrap();
    // Task 2's fifth action moves to the waiting area for the salad; the salad slides 3 cm just before.
    let report = run_task("specs/task2.toml", |o| {
        o.disturbances.push(episode::Disturbance { before_action: 4, object: salad, delta: [0.03, 0.0, 0.0] })
    });
    assert!(report.success, "{:?}", report.failure);
}

fn ltl_twin(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_ltl-twin")).args(args).current_dir(root()).output().unwrap()
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ltl-twin-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `rerun rrd verify` (from tests/requirements.txt; run as `python3 -m rerun`, whatever the PATH) accepts the file.
fn rerun_verifies(path: &std::path::Path) {
    let out = std::process::Command::new("python3")
        .args(["-m", "rerun", "rrd", "verify"])
        .arg(path)
        .output()
        .expect("rerun is installed (tests/requirements.txt)");
    assert!(out.status.success(), "rerun rrd verify: {}", String::from_utf8_lossy(&out.stderr));
}

/// The last logged object positions, read by Rerun's own reader.
fn recorded_positions(path: &std::path::Path) -> serde_json::Value {
    let out = std::process::Command::new("python3").arg(root().join("tests/read_rrd.py")).arg(path).output().unwrap();
    assert!(out.status.success(), "read_rrd.py: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn the_recording_reads_back_in_rerun_with_the_reported_final_positions() {
    let dir = temp_dir("record");
    let out = dir.join("task2.rrd");
    let run = ltl_twin(&["run", "specs/task2.toml", "--out", out.to_str().unwrap(), "--json"]);
    assert_eq!(run.status.code(), Some(0), "{}", String::from_utf8_lossy(&run.stderr));
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(report["success"], true);
    assert!(!dir.join("task2.rrd.partial").exists(), "no partial file is left behind");
    rerun_verifies(&out);
    let recorded = recorded_positions(&out);
    for (name, object) in report["final_objects"].as_object().unwrap() {
        let reported: Vec<f64> = object["position"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        let logged: Vec<f64> = recorded[name].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        for i in 0..3 {
            assert!((reported[i] - logged[i]).abs() < 1e-5, "{name}: {reported:?} vs {logged:?}");
        }
    }
    for key in ["accepted", "min_constraint_distance_m", "sim_time_s", "wall_time_s", "real_time_factor", "recording"] {
        assert!(!report[key].is_null(), "{key}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_grasp_made_impossible_fails_the_run_with_exit_1_and_a_readable_recording() {
    let dir = temp_dir("fail");
    let out = dir.join("failed.rrd");
    // The salad is pushed 5 cm away just as the hand closes on it.
    let run =
        ltl_twin(&["run", "specs/task2.toml", "--nudge", "salad@6:0.05,0,0", "--out", out.to_str().unwrap(), "--json"]);
    assert_eq!(run.status.code(), Some(1), "{}", String::from_utf8_lossy(&run.stderr));
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(report["success"], false);
    assert!(report["failure"].as_str().unwrap().contains("grasp failed"), "{}", report["failure"]);
    rerun_verifies(&out);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_unwritable_recording_path_is_refused_before_the_run() {
    let run = ltl_twin(&["run", "specs/task1.toml", "--out", "/proc/no-such-dir/x.rrd"]);
    assert_eq!(run.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&run.stderr).contains("cannot write the recording"));
    assert!(run.stdout.is_empty(), "nothing ran");
}
