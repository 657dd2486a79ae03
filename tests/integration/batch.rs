//! Monte Carlo batches: determinism across threads and shards, randomisation bounds, merge, and placement goldens
//! for users (`run --write-golden`, `--expect`).

use std::path::{Path, PathBuf};

use ltl_twin::batch::{self, BatchConfig, EpisodeLine, Shard};
use ltl_twin::episode::{EpisodeOptions, Setup};
use ltl_twin::ltl::{Dfa, TranslateOptions};
use ltl_twin::scene::{RandomizeParams, Scene, TaskBindings, TaskSpec};
use ltl_twin::task::{self, Plan, PlanOptions, Search};

use super::control::Rig;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

struct Problem {
    rig: Rig,
    bindings: TaskBindings,
    dfa: Dfa,
    plan: Plan,
}

fn problem(file: &str) -> Problem {
    let rig = Rig::paper();
    let task = TaskSpec::load(&root().join(file)).unwrap();
    let bindings = rig.scene.bind(&task).unwrap();
    let dfa = Dfa::translate(&task.formula, &TranslateOptions::default()).unwrap();
    let plan = task::plan(&rig.scene, &bindings, &dfa, &PlanOptions::with(Search::Dijkstra)).unwrap();
    Problem { rig, bindings, dfa, plan }
}

impl Problem {
    fn setup(&self) -> Setup<'_> {
        Setup {
            scene: &self.rig.scene,
            model: &self.rig.model,
            arm: &self.rig.arm,
            bindings: &self.bindings,
            dfa: &self.dfa,
        }
    }

    fn config(&self, episodes: usize, shard: Shard, randomize: RandomizeParams) -> BatchConfig {
        BatchConfig {
            task: "t".into(),
            scene: self.rig.scene.name.clone(),
            task_digest: "t".into(),
            scene_digest: "s".into(),
            urdf_digest: "u".into(),
            seed: 11,
            episodes,
            shard,
            randomize,
            max_replans: Some(8),
            knock_limit: 0.01,
            search: Search::Dijkstra,
        }
    }

    fn run(&self, config: &BatchConfig, threads: usize) -> Vec<EpisodeLine> {
        let base = EpisodeOptions::for_scene(&self.rig.scene);
        batch::run(&self.setup(), &self.plan, &base, config, Some(threads), &|_| {}).unwrap()
    }
}

/// The models a batch shares across its worker threads must stay shareable: this fails to build otherwise.
#[test]
fn the_shared_models_and_the_options_are_send_and_sync() {
    fn shared<T: Send + Sync>() {}
    shared::<Scene>();
    shared::<ltl_twin::robot::RobotModel>();
    shared::<ltl_twin::robot::Arm>();
    shared::<Dfa>();
    shared::<TaskBindings>();
    shared::<Plan>();
    shared::<Setup<'static>>();
    shared::<EpisodeOptions>();
}

#[test]
fn the_same_seed_gives_the_same_episodes_with_one_or_two_threads_and_across_merged_shards() {
    let p = problem("specs/task1.toml");
    let randomize = RandomizeParams { interference_rate: 0.05, ..RandomizeParams::default() };
    let whole = p.config(4, Shard::ALL, randomize.clone());
    let one = p.run(&whole, 1);
    let two = p.run(&whole, 2);
    let dir = std::env::temp_dir().join(format!("ltl-twin-shards-{}", std::process::id()));
    let mut dirs = Vec::new();
    for k in 0..2 {
        let config = p.config(4, Shard::new(k, 2).unwrap(), randomize.clone());
        let lines = p.run(&config, 1);
        assert!(lines.iter().all(|l| l.index % 2 == k), "shard {k} runs its own episodes");
        let out = dir.join(format!("shard{k}"));
        batch::write(&out, &lines, &batch::summarize(&config, &lines, Some(1.0), Some(1))).unwrap();
        dirs.push(out);
    }
    let batch::Merged { lines: merged, summary, .. } = batch::merge(&dirs).unwrap();
    let timeless = |lines: &[EpisodeLine]| {
        lines.iter().map(|l| EpisodeLine { wall_time_s: None, ..l.clone() }).collect::<Vec<_>>()
    };
    assert_eq!(one.len(), 4);
    assert_eq!(timeless(&one), timeless(&two), "1 and 2 threads");
    assert_eq!(timeless(&one), timeless(&merged), "unsharded and merged shards");
    let unsharded = batch::summarize(&whole, &one, None, None);
    assert_eq!(batch::Summary { wall_time_s: None, episodes_per_minute: None, ..summary }, unsharded);
    // The draws differ from episode to episode, and a person did interfere somewhere.
    assert_ne!(one[0].randomization, one[1].randomization);
    assert!(one.iter().map(|l| l.interferences).sum::<usize>() > 0, "{one:?}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn randomised_starts_keep_every_cuboid_wholly_inside_its_start_region() {
    let p = problem("specs/task2.toml");
    let scene = &p.rig.scene;
    let wide = RandomizeParams { start_offset: 0.05, start_yaw: 0.8, ..RandomizeParams::default() };
    let mut moved = 0;
    for seed in 0..500 {
        let draw = batch::draw(scene, &p.plan, &wide, seed);
        for o in scene.objects() {
            let d = draw.objects[&o.name];
            let r = scene.region(o.start);
            let (c, s) = (d.yaw.cos(), d.yaw.sin());
            // Every corner of the turned, shifted footprint lies inside the region.
            for (sx, sy) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
                let (x, y) = (sx * o.size[0] / 2.0, sy * o.size[1] / 2.0);
                let corner = [d.offset[0] + c * x - s * y, d.offset[1] + s * x + c * y];
                assert!(
                    corner[0].abs() <= r.size[0] / 2.0 + 1e-12 && corner[1].abs() <= r.size[1] / 2.0 + 1e-12,
                    "seed {seed}: {} sticks out of {} at {d:?}",
                    o.name,
                    r.name
                );
            }
            assert!(d.offset.iter().all(|v| v.abs() <= wide.start_offset) && d.yaw.abs() <= wide.start_yaw);
            assert!((0.8..=1.2).contains(&d.mass_scale) && (0.8..=1.2).contains(&d.friction_scale));
            moved += usize::from(d.offset != [0.0, 0.0]);
        }
    }
    assert!(moved > 1500, "most starts are offset: {moved}");
}

fn ltl_twin(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_ltl-twin")).args(args).current_dir(root()).output().unwrap()
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ltl-twin-batch-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    dir
}

#[test]
fn randomised_batches_of_both_paper_tasks_succeed_in_every_episode() {
    for task in ["specs/task1.toml", "specs/task2.toml"] {
        let out = temp("paper");
        let run =
            ltl_twin(&["batch", task, "--episodes", "16", "--seed", "3", "--out", out.to_str().unwrap(), "--json"]);
        assert_eq!(
            run.status.code(),
            Some(0),
            "{task}: {}{}",
            String::from_utf8_lossy(&run.stdout),
            String::from_utf8_lossy(&run.stderr)
        );
        let summary: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
        assert_eq!(summary["episodes"], 16);
        assert_eq!(summary["successes"], 16, "{task}: {summary}");
        let interval = summary["success_rate_95"].as_array().unwrap();
        assert!(interval[0].as_f64().unwrap() > 0.79 && interval[1] == 1.0, "{summary}");
        assert!(summary["placement_error_m"]["max"].as_f64().unwrap() < 0.05, "{summary}");
        let lines = std::fs::read_to_string(out.join("episodes.jsonl")).unwrap();
        assert_eq!(lines.lines().count(), 16);
        // Every episode succeeded: nothing is left in the gripper.
        for line in lines.lines() {
            let line: serde_json::Value = serde_json::from_str(line).unwrap();
            let objects = line["final_objects"].as_object().unwrap();
            assert!(objects.values().all(|o| o["held"] == false && o["region"].is_string()), "{line}");
        }
        let written: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
        assert_eq!(written["successes"], 16);
        std::fs::remove_dir_all(&out).ok();
    }
}

fn shard(out: &Path, k: usize, seed: &str) {
    let shard = format!("{k}/2");
    let run = ltl_twin(&[
        "batch",
        "specs/task1.toml",
        "--episodes",
        "2",
        "--seed",
        seed,
        "--shard",
        &shard,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(run.status.code(), Some(0), "{}", String::from_utf8_lossy(&run.stderr));
}

#[test]
fn merge_joins_shards_and_refuses_overlapping_or_mismatched_ones() {
    let dir = temp("merge");
    let (a, b, c) = (dir.join("a"), dir.join("b"), dir.join("c"));
    shard(&a, 0, "5");
    shard(&b, 1, "5");
    shard(&c, 1, "6");
    let merged = dir.join("merged");
    let ok = ltl_twin(&["batch", "merge", a.to_str().unwrap(), b.to_str().unwrap(), "--out", merged.to_str().unwrap()]);
    assert_eq!(ok.status.code(), Some(0), "{}", String::from_utf8_lossy(&ok.stderr));
    assert_eq!(std::fs::read_to_string(merged.join("episodes.jsonl")).unwrap().lines().count(), 2);
    let overlap =
        ltl_twin(&["batch", "merge", a.to_str().unwrap(), a.to_str().unwrap(), "--out", merged.to_str().unwrap()]);
    assert_eq!(overlap.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&overlap.stderr).contains("overlap"),
        "{}",
        String::from_utf8_lossy(&overlap.stderr)
    );
    let mismatch =
        ltl_twin(&["batch", "merge", a.to_str().unwrap(), c.to_str().unwrap(), "--out", merged.to_str().unwrap()]);
    assert_eq!(mismatch.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&mismatch.stderr).contains("seed"),
        "{}",
        String::from_utf8_lossy(&mismatch.stderr)
    );
    let incomplete = ltl_twin(&["batch", "merge", a.to_str().unwrap(), "--out", merged.to_str().unwrap()]);
    assert_eq!(incomplete.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&incomplete.stderr).contains("incomplete"));
    let into_input =
        ltl_twin(&["batch", "merge", a.to_str().unwrap(), b.to_str().unwrap(), "--out", a.to_str().unwrap()]);
    assert_eq!(into_input.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&into_input.stderr).contains("one of the shards"));
    // A shard with no episodes (more shards than episodes) merges too.
    let (d, e) = (dir.join("d"), dir.join("e"));
    for (out, k) in [(&d, "0/2"), (&e, "1/2")] {
        let run =
            ltl_twin(&["batch", "specs/task1.toml", "--episodes", "1", "--shard", k, "--out", out.to_str().unwrap()]);
        assert_eq!(run.status.code(), Some(0), "{}", String::from_utf8_lossy(&run.stderr));
    }
    // The empty one has no success rate (it said 0 %), and says why.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(e.join("summary.json")).unwrap()).unwrap();
    assert_eq!((summary["episodes"].as_u64(), summary["success_rate"].is_null()), (Some(0), true), "{summary}");
    let text =
        ltl_twin(&["batch", "specs/task1.toml", "--episodes", "1", "--shard", "1/2", "--out", e.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&text.stdout);
    assert!(stdout.contains("success:   no episodes in this shard (1 episode over 2 shards)"), "{stdout}");
    let empty =
        ltl_twin(&["batch", "merge", d.to_str().unwrap(), e.to_str().unwrap(), "--out", merged.to_str().unwrap()]);
    assert_eq!(empty.status.code(), Some(0), "{}", String::from_utf8_lossy(&empty.stderr));
    // A copy of shard b with its summary edited: what no real shard of this batch holds is refused.
    let edited = |name: &str, from: &str, to: &str| {
        let copy = dir.join(name);
        std::fs::create_dir_all(&copy).unwrap();
        std::fs::copy(b.join("episodes.jsonl"), copy.join("episodes.jsonl")).unwrap();
        let summary = std::fs::read_to_string(b.join("summary.json")).unwrap();
        assert!(summary.contains(from), "{from} in {summary}");
        std::fs::write(copy.join("summary.json"), summary.replacen(from, to, 1)).unwrap();
        ltl_twin(&["batch", "merge", a.to_str().unwrap(), copy.to_str().unwrap(), "--out", merged.to_str().unwrap()])
    };
    let task_digest = |summary: &Path| {
        let value: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(summary).unwrap()).unwrap();
        value["config"]["task_digest"].as_str().unwrap().to_string()
    };
    let digest = task_digest(&b.join("summary.json"));
    for (name, from, to, named) in [
        ("zero-shards", "\"count\": 2", "\"count\": 0", "`config.shard`"),
        ("other-knock", "\"knock_limit\": 0.01", "\"knock_limit\": 0.5", "knock limit"),
        ("edited-task", digest.as_str(), "0123456789abcdef", "a task file of digest"),
        ("old-format", "\"task_digest\"", "\"some_digest\"", "written by an earlier ltl-twin"),
        ("negative-knock", "\"knock_limit\": 0.01", "\"knock_limit\": -1.0", "`config.knock_limit` -1"),
        // The differing parameter is named, not the whole randomisation printed as a struct.
        ("other-offset", "\"start_offset\": 0.", "\"start_offset\": 0.0", "has randomize.start_offset "),
    ] {
        let refused = edited(name, from, to);
        let stderr = String::from_utf8_lossy(&refused.stderr);
        assert_eq!(refused.status.code(), Some(2), "{name}: {stderr}");
        assert!(stderr.contains(named), "{name}: the message names {named}: {stderr}");
    }
    // A special file for a shard's lines is refused, not read (a FIFO would block for ever).
    let fifo = dir.join("fifo");
    std::fs::create_dir_all(&fifo).unwrap();
    std::fs::copy(b.join("summary.json"), fifo.join("summary.json")).unwrap();
    assert!(std::process::Command::new("mkfifo").arg(fifo.join("episodes.jsonl")).status().unwrap().success());
    let special =
        ltl_twin(&["batch", "merge", a.to_str().unwrap(), fifo.to_str().unwrap(), "--out", merged.to_str().unwrap()]);
    assert_eq!(special.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&special.stderr).contains("not a regular file"));
    // An earlier batch's recordings in the merge's folder do not pass for this one's.
    std::fs::write(merged.join("failed/episode-1.rrd"), "an earlier batch's recording").unwrap();
    let again =
        ltl_twin(&["batch", "merge", a.to_str().unwrap(), b.to_str().unwrap(), "--out", merged.to_str().unwrap()]);
    assert_eq!(again.status.code(), Some(0), "{}", String::from_utf8_lossy(&again.stderr));
    assert!(!merged.join("failed/episode-1.rrd").exists(), "the earlier recording is removed");
    assert_eq!(task_digest(&merged.join("summary.json")), digest, "the merge keeps the shards' digests");
    assert!(crate::partial_files(&dir).is_empty());
    // A line that does not belong to its shard is refused.
    let lines = a.join("episodes.jsonl");
    let text = std::fs::read_to_string(&lines).unwrap().replace("\"index\":0", "\"index\":1");
    std::fs::write(&lines, text).unwrap();
    let foreign =
        ltl_twin(&["batch", "merge", a.to_str().unwrap(), b.to_str().unwrap(), "--out", merged.to_str().unwrap()]);
    assert_eq!(foreign.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&foreign.stderr).contains("does not belong"),
        "{}",
        String::from_utf8_lossy(&foreign.stderr)
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn expect_passes_on_its_own_golden_and_fails_with_exit_3_on_one_moved_two_centimetres() {
    let dir = temp("golden");
    std::fs::create_dir_all(&dir).unwrap();
    let golden = dir.join("t1.json");
    let g = golden.to_str().unwrap();
    let write = ltl_twin(&["run", "specs/task1.toml", "--no-record", "--write-golden", g]);
    assert_eq!(write.status.code(), Some(0), "{}", String::from_utf8_lossy(&write.stderr));
    let same = ltl_twin(&["run", "specs/task1.toml", "--no-record", "--expect", g]);
    assert_eq!(same.status.code(), Some(0), "{}", String::from_utf8_lossy(&same.stderr));
    let said = String::from_utf8_lossy(&same.stdout);
    assert!(said.contains(&format!("golden:    every object within 5.0 mm of its place in {g}\n")), "{said}");
    let mut value: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&golden).unwrap()).unwrap();
    let x = value["final_objects"]["meat"]["position"][0].as_f64().unwrap();
    value["final_objects"]["meat"]["position"][0] = (x + 0.02).into();
    std::fs::write(&golden, value.to_string()).unwrap();
    let moved = ltl_twin(&["run", "specs/task1.toml", "--no-record", "--expect", g]);
    assert_eq!(moved.status.code(), Some(3));
    // Exit 3 is a task done but placed elsewhere: stdout says that, not "success".
    let said = String::from_utf8_lossy(&moved.stdout);
    assert!(!said.contains("success"), "{said}");
    assert!(said.contains(&format!("golden:    1 of 4 objects off their place in {g} by more than 5.0 mm")), "{said}");
    assert!(said.contains("DIFFERS:   the task is done (the monitor accepts), but the placements differ"), "{said}");
    let table = String::from_utf8_lossy(&moved.stderr);
    let meat = table.lines().find(|l| l.trim_start().starts_with("meat")).unwrap_or_default();
    assert!(meat.contains("20.0 mm") && meat.contains("differs"), "{table}");
    assert!(!table.lines().any(|l| l.trim_start().starts_with("salad") && l.contains("differs")), "{table}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_batch_refused_for_its_plan_leaves_an_earlier_batchs_recordings_in_its_folder() {
    let out = temp("refused-batch");
    std::fs::create_dir_all(out.join("failed")).unwrap();
    std::fs::write(out.join("failed/episode-3.rrd"), "an earlier batch's recording").unwrap();
    // A merge killed outright leaves its staging folder; whatever next locks the folder removes it.
    std::fs::create_dir_all(out.join(".merging")).unwrap();
    std::fs::write(out.join(".merging/episode-1.rrd"), "a killed merge's copy").unwrap();
    let args = ["batch", "specs/task2.toml", "--episodes", "2", "--max-nodes", "10", "--out", out.to_str().unwrap()];
    let refused = ltl_twin(&args);
    assert_eq!(refused.status.code(), Some(2), "{}", String::from_utf8_lossy(&refused.stderr));
    assert!(out.join("failed/episode-3.rrd").exists(), "the earlier recording was removed");
    assert!(!out.join(".merging").exists(), "the killed merge's staging folder is left");
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn a_batch_whose_output_would_replace_its_own_task_file_is_refused_before_it_runs() {
    let out = temp("own-input");
    std::fs::create_dir_all(out.join("failed")).unwrap();
    let task = std::fs::read_to_string(root().join("specs/task1.toml")).unwrap();
    let scene = format!("scene = {:?}", root().join("scenes/assistive_table.toml").display().to_string());
    let task = task.replace("scene = \"../scenes/assistive_table.toml\"", &scene);
    for (name, message) in [("summary.json", "that is the task file"), ("failed/task.rrd", "is in its failed/ folder")]
    {
        std::fs::write(out.join(name), &task).unwrap();
        let refused =
            ltl_twin(&["batch", out.join(name).to_str().unwrap(), "--episodes", "1", "--out", out.to_str().unwrap()]);
        let stderr = String::from_utf8_lossy(&refused.stderr);
        assert_eq!(refused.status.code(), Some(2), "{name}: {stderr}");
        assert!(stderr.contains(message), "{name}: {stderr}");
        assert_eq!(std::fs::read_to_string(out.join(name)).unwrap(), task, "{name} is left as it was");
    }
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn a_folder_another_batch_is_writing_or_whose_failed_folder_links_elsewhere_is_refused() {
    let out = temp("locked");
    std::fs::create_dir_all(out.join("failed")).unwrap();
    let args = ["batch", "specs/task1.toml", "--episodes", "1", "--out", out.to_str().unwrap()];
    // This test holds the lock a running batch holds.
    let folder = std::fs::File::open(&out).unwrap();
    folder.try_lock().unwrap();
    let busy = ltl_twin(&args);
    assert_eq!(busy.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&busy.stderr).contains("another batch or merge is writing this folder"));
    drop(folder);
    // A failed/ linked into another folder (a shard's, say) would have that folder's recordings replaced.
    let elsewhere = temp("locked-elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    std::fs::write(elsewhere.join("episode-0.rrd"), "a shard's recording").unwrap();
    std::fs::remove_dir(out.join("failed")).unwrap();
    std::os::unix::fs::symlink(&elsewhere, out.join("failed")).unwrap();
    let linked = ltl_twin(&args);
    assert_eq!(linked.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&linked.stderr).contains("is a symbolic link"));
    assert!(elsewhere.join("episode-0.rrd").exists());
    std::fs::remove_dir_all(&out).ok();
    std::fs::remove_dir_all(&elsewhere).ok();
}

#[test]
fn run_seed_replays_the_batch_episode_of_that_seed_and_is_refused_on_a_scene_without_randomize() {
    let dir = temp("seed");
    std::fs::create_dir_all(&dir).unwrap();
    // People move cuboids now and then, so that the replay covers the drawn moves as well as the starts.
    let text = std::fs::read_to_string(root().join("scenes/assistive_table.toml")).unwrap();
    let people = text
        .replace("interference_rate = 0.0 ", "interference_rate = 0.15")
        .replace("urdf = \"../assets/jaco/jaco.urdf\"", "urdf = \"builtin:jaco\"");
    assert!(people.contains("interference_rate = 0.15") && people.contains("builtin:jaco"));
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, &people).unwrap();
    let (scene_arg, out) = (scene.to_str().unwrap(), dir.join("out"));
    let args = ["batch", "specs/task1.toml", "--scene", scene_arg, "--episodes", "3", "--seed", "40", "--out"];
    let ran = ltl_twin(&[&args[..], &[out.to_str().unwrap(), "--json"]].concat());
    assert!(matches!(ran.status.code(), Some(0 | 1)), "{}", String::from_utf8_lossy(&ran.stderr));
    let episodes = std::fs::read_to_string(out.join("episodes.jsonl")).unwrap();
    let lines: Vec<serde_json::Value> = episodes.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 3);
    assert!(lines.iter().any(|l| l["interferences"].as_u64() > Some(0)), "no person moved anything: {episodes}");
    for line in &lines {
        let seed = line["seed"].to_string();
        let run =
            ltl_twin(&["run", "specs/task1.toml", "--scene", scene_arg, "--seed", &seed, "--no-record", "--json"]);
        assert!(matches!(run.status.code(), Some(0 | 1)), "{}", String::from_utf8_lossy(&run.stderr));
        let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
        assert_eq!(report["seed"], line["seed"]);
        assert_eq!(report["randomization"], line["randomization"], "seed {seed}");
        assert_eq!(report["success"], line["success"], "seed {seed}");
        assert_eq!(report["failure"]["kind"], line["failure_kind"], "seed {seed}");
        assert_eq!(report["replans"].as_array().unwrap().len() as u64, line["replans"].as_u64().unwrap());
        let happened = report["interferences"].as_array().unwrap().iter().filter(|i| i["skipped"].is_null()).count();
        assert_eq!(happened as u64, line["interferences"].as_u64().unwrap(), "seed {seed}");
        // The same placements, to the last bit.
        assert_eq!(report["final_objects"], line["final_objects"], "seed {seed}");
    }
    // Without a [randomize] table there is nothing to replay.
    let start = people.find("[randomize]").unwrap();
    std::fs::write(&scene, &people[..start]).unwrap();
    let refused = ltl_twin(&["run", "specs/task1.toml", "--scene", scene_arg, "--seed", "1", "--no-record"]);
    let err = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(2), "{err}");
    assert!(err.contains(&format!("--seed: {scene_arg} has no `[randomize]` table")), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}
