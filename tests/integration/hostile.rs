//! Hostile inputs (tests/data/hostile/cases.toml): each exits as the contract says, naming the place, within its
//! budget, never a panic or an abort, leaving nothing half-written.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[derive(serde::Deserialize)]
struct Cases {
    case: Vec<Case>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    name: String,
    args: Vec<String>,
    #[serde(default)]
    formula: Option<Repeat>,
    #[serde(default)]
    task: Option<String>,
    #[serde(default)]
    scene_edit: Vec<[String; 2]>,
    #[serde(default)]
    urdf_edit: Vec<[String; 2]>,
    #[serde(default)]
    setup: Option<String>,
    exit: i32,
    message: String,
    #[serde(default)]
    absent: Vec<String>,
}

#[derive(serde::Deserialize)]
struct Repeat {
    open: String,
    middle: String,
    close: String,
    times: usize,
}

fn edited(path: &Path, edits: &[[String; 2]], what: &str) -> String {
    let mut text = std::fs::read_to_string(path).unwrap();
    for [from, to] in edits {
        assert!(text.contains(from.as_str()), "{what}: `{from}` is not in {}", path.display());
        text = text.replacen(from.as_str(), to, 1);
    }
    text
}

#[test]
fn every_hostile_input_of_the_corpus_gets_its_exit_code_and_names_the_place() {
    let text = std::fs::read_to_string(root().join("tests/data/hostile/cases.toml")).unwrap();
    let cases: Cases = toml::from_str(&text).unwrap();
    assert!(cases.case.len() >= 30);
    for (n, case) in cases.case.iter().enumerate() {
        let dir = std::env::temp_dir().join(format!("ltl-twin-hostile-{}-{n}", std::process::id()));
        std::fs::remove_dir_all(&dir).ok();
        std::fs::create_dir_all(&dir).unwrap();
        let formula =
            case.formula.as_ref().map(|r| format!("{}{}{}", r.open.repeat(r.times), r.middle, r.close.repeat(r.times)));
        let urdf = root().join("assets/jaco/jaco.urdf");
        let urdf = if case.urdf_edit.is_empty() {
            urdf
        } else {
            let path = dir.join("jaco.urdf");
            std::fs::write(&path, edited(&urdf, &case.urdf_edit, &case.name)).unwrap();
            path
        };
        let scene = edited(&root().join("scenes/assistive_table.toml"), &case.scene_edit, &case.name)
            .replace("urdf = \"../assets/jaco/jaco.urdf\"", &format!("urdf = {:?}", urdf.display().to_string()));
        std::fs::write(dir.join("scene.toml"), scene).unwrap();
        if let Some(task) = &case.task {
            std::fs::write(dir.join("task.toml"), task.replace("{formula}", formula.as_deref().unwrap_or(""))).unwrap();
        }
        match case.setup.as_deref() {
            Some("fifo") => {
                let made = std::process::Command::new("mkfifo").arg(dir.join("out.rrd")).status().unwrap();
                assert!(made.success());
            }
            Some("symlink") => std::os::unix::fs::symlink(dir.join("target.rrd"), dir.join("out.rrd")).unwrap(),
            Some(other) => panic!("{}: unknown setup {other}", case.name),
            None => {}
        }
        let fill = |s: &str| {
            s.replace("{scene}", dir.join("scene.toml").to_str().unwrap())
                .replace("{task}", dir.join("task.toml").to_str().unwrap())
                .replace("{dir}", dir.to_str().unwrap())
                .replace("{formula}", formula.as_deref().unwrap_or(""))
        };
        let args: Vec<String> = case.args.iter().map(|a| fill(a)).collect();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_ltl-twin"))
            .args(&args)
            .current_dir(root())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(case.exit), "{}: {stderr}", case.name);
        assert!(stderr.contains(&case.message), "{}: the message names `{}`: {stderr}", case.name, case.message);
        assert!(!stderr.contains("panicked"), "{}: {stderr}", case.name);
        for path in &case.absent {
            assert!(!Path::new(&fill(path)).exists(), "{}: {} is left behind", case.name, fill(path));
        }
        assert_eq!(crate::partial_files(&dir), Vec::<PathBuf>::new(), "{}: partial files left behind", case.name);
        std::fs::remove_dir_all(&dir).ok();
    }
}

// ---------------------------------------------------------------------------------------------------------------
// Generated hostile input: never a panic, always a clean error or a valid result. CI runs the default count;
// `LTL_TWIN_HOSTILE_CASES=100000 cargo test --release --test integration hostile` runs more.

use proptest::prelude::*;

fn cases() -> u32 {
    std::env::var("LTL_TWIN_HOSTILE_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(1000)
}

/// The paper scene's text with its `k`-th number (counted over the file) replaced by `value`.
fn with_number(text: &str, k: usize, value: &str) -> String {
    let bytes = text.as_bytes();
    let mut seen = 0;
    let mut i = 0;
    while i < bytes.len() {
        let starts = (bytes[i].is_ascii_digit()
            || (bytes[i] == b'-' && bytes.get(i + 1).is_some_and(u8::is_ascii_digit)))
            && (i == 0 || !(bytes[i - 1].is_ascii_alphanumeric() || bytes[i - 1] == b'_' || bytes[i - 1] == b'#'));
        if starts {
            let mut j = i + 1;
            while j < bytes.len() && (bytes[j].is_ascii_digit() || bytes[j] == b'.' || bytes[j] == b'e') {
                j += 1;
            }
            if seen == k {
                return format!("{}{value}{}", &text[..i], &text[j..]);
            }
            seen += 1;
            i = j;
        } else {
            i += 1;
        }
    }
    text.to_string()
}

fn hostile_number() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("0".to_string()),
        Just("-1".to_string()),
        Just("1e308".to_string()),
        Just("-1e-300".to_string()),
        any::<f64>().prop_map(|v| format!("{v:?}")),
        (-10.0..10.0f64).prop_map(|v| format!("{v:?}")),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases()))]

    #[test]
    fn the_formula_parser_never_panics_on_arbitrary_text(text in "\\PC{0,120}") {
        let _ = ltl_twin::ltl::parse_co_safe(&text);
    }

    #[test]
    fn the_formula_parser_never_panics_on_operator_soup(text in "[abcFGXUWRM()!&|<>=~^01\" -]{0,400}") {
        if let Ok(formula) = ltl_twin::ltl::parse_co_safe(&text) {
            // A formula that parses also prints and re-parses to itself.
            let again = ltl_twin::ltl::parse(&formula.formula().to_string()).unwrap();
            prop_assert_eq!(&again, formula.formula());
        }
    }

    #[test]
    fn any_number_of_the_paper_scene_changed_loads_cleanly_or_is_refused_naming_the_file(
        k in 0..120usize,
        value in hostile_number(),
    ) {
        let path = root().join("scenes/assistive_table.toml");
        let text = with_number(&std::fs::read_to_string(&path).unwrap(), k, &value);
        match ltl_twin::scene::Scene::parse(&text, &path) {
            Ok(scene) => {
                // Whatever loads is finite where the planner computes.
                prop_assert!(scene.table.top_height.is_finite() && scene.planner.transit.iter().all(|v| v.is_finite()));
                prop_assert!(scene.regions().iter().all(|r| r.centre.iter().chain(&r.size).all(|v| v.is_finite())));
            }
            Err(e) => prop_assert!(e.to_string().contains("assistive_table.toml"), "{e}"),
        }
    }
}
