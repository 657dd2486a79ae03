//! `ltl-twin run` (and the bare `ltl-twin`): one episode in the physics twin, recorded, with its report.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Result;
use ltl_twin::api::{self, InterferenceInput, Problem, RunOptions, RunReport};
use ltl_twin::episode::{self, Outcome, Replanning};

use super::args::{Budgets, SearchArg, search_progress, whole};
use super::render::{counted, duration, progress_bar, search_done, shell_quoted};
use super::{EXIT_EPISODE_FAILED, EXIT_GOLDEN_MISMATCH, Signals};

#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// The task file (TOML). Default: the paper's Task 2.
    task: Option<PathBuf>,
    /// The scene file; by default the one the task file names.
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Where to write the recording. Default: recordings/<task>.rrd.
    #[arg(long, conflicts_with = "no_record")]
    out: Option<PathBuf>,
    /// Do not record.
    #[arg(long)]
    no_record: bool,
    /// Open the recording in the Rerun viewer (`rerun` on PATH) once it is written.
    #[arg(long, conflicts_with = "no_record")]
    view: bool,
    /// The search algorithm for planning.
    #[arg(long, value_enum, default_value_t = SearchArg::Astar)]
    search: SearchArg,
    #[command(flatten)]
    budgets: Budgets,
    /// Print the episode report as one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Slide an object as an action starts, to watch the run react: OBJECT@ACTION:DX,DY,DZ (metres), e.g.
    /// `salad@5:0.03,0,0`. Actions count from 1 over every action the run starts. May be repeated.
    #[arg(long, value_name = "OBJECT@ACTION:DX,DY,DZ")]
    nudge: Vec<String>,
    /// A person sets OBJECT down at the centre of REGION as action ACTION starts, e.g. `salad@4:cool`. May be
    /// repeated.
    #[arg(long = "move", value_name = "OBJECT@ACTION:REGION")]
    moves: Vec<String>,
    /// The held cuboid slips from the gripper during action ACTION (a carry): halfway, or once FRACTION (between 0
    /// and 1) of the carry's way is covered, e.g. `3@0.25`. May be repeated.
    #[arg(long = "drop", value_name = "ACTION[@FRACTION]")]
    drops: Vec<String>,
    /// Run the first plan open loop: no replanning when the world leaves it (for comparison).
    #[arg(long, conflicts_with = "max_replans")]
    no_replan: bool,
    /// At most this many replans per episode.
    #[arg(long, default_value_t = 8, value_name = "N", value_parser = whole::<usize>)]
    max_replans: usize,
    /// A cuboid no action moved that moves farther than this fails the run as `knocked` (m).
    #[arg(long, default_value_t = 0.01, value_name = "M")]
    knock_limit: f64,
    /// Write the final placement of every object to FILE (the golden format of tests/golden/).
    #[arg(long, value_name = "FILE")]
    write_golden: Option<PathBuf>,
    /// Compare the final placements with the golden FILE; exit 3 if any object is elsewhere.
    #[arg(long, value_name = "FILE")]
    expect: Option<PathBuf>,
    /// How far (m) an object may lie from its golden position under --expect.
    #[arg(long, default_value_t = 0.005, value_name = "METRES", requires = "expect")]
    tolerance: f64,
    /// Replay the episode of seed S of a batch (`batch --seed B` gives episode i the seed B + i): the start, masses,
    /// frictions and people's moves drawn from the scene's `[randomize]`.
    #[arg(long, value_name = "S", value_parser = whole::<u64>)]
    seed: Option<u64>,
}

impl RunArgs {
    /// The run's options for `problem` (the recording's default path comes from the task's name).
    fn options(&self, problem: &Problem, signals: &Signals) -> RunOptions {
        let record = (!self.no_record).then(|| self.out.clone().unwrap_or_else(|| api::default_recording(problem)));
        let interference = (self.nudge.iter().cloned().map(InterferenceInput::Nudge))
            .chain(self.moves.iter().cloned().map(InterferenceInput::Move))
            .chain(self.drops.iter().cloned().map(InterferenceInput::Drop))
            .collect();
        RunOptions {
            search: self.search.into(),
            budgets: self.budgets.api(),
            search_progress: search_progress(),
            record,
            interference,
            replanning: if self.no_replan { Replanning::Off } else { Replanning::On { limit: self.max_replans } },
            knock_limit: self.knock_limit,
            write_golden: self.write_golden.clone(),
            expect: self.expect.clone(),
            tolerance: self.tolerance,
            seed: self.seed,
            stop: Some(signals.flag()),
            clock: Instant::now,
        }
    }
}

pub fn run(args: &RunArgs, signals: &Signals) -> Result<ExitCode> {
    let problem = match &args.task {
        Some(task) => Problem::load(task, args.scene.as_deref())?,
        None => Problem::paper_default(args.scene.as_deref())?,
    };
    let prepared = api::prepare_run(&problem, args.options(&problem, signals));
    search_done();
    let prepared = prepared?;
    signals.arm();
    let actions = prepared.plan.actions.len();
    let mut progress = Progress { bar: progress_bar(actions, PROGRESS), actions };
    let outcome = prepared.execute(&mut progress)?;
    if let Some(bar) = &progress.bar {
        bar.finish_and_clear();
    }
    let report = &outcome.report;
    if let Some(r) = report.recording.as_deref().filter(|_| args.view) {
        open_viewer(r);
    }
    if outcome.golden_not_written
        && let Some(path) = &args.write_golden
    {
        eprintln!("--write-golden: not written to {}: the episode failed", path.display());
    }
    let code = match (report.episode.success, report.golden_ok()) {
        _ if signals.stopped() => signals.exit_code(),
        (false, _) => ExitCode::from(EXIT_EPISODE_FAILED),
        (true, false) => ExitCode::from(EXIT_GOLDEN_MISMATCH),
        (true, true) => ExitCode::SUCCESS,
    };
    if let Some(checks) = report.golden.as_ref().filter(|_| !report.golden_ok()) {
        eprint!("{}", golden_table(checks, args.tolerance));
    }
    if args.json {
        outln!("{}", report.to_json()?);
    } else {
        print_report(&problem, report, args.expect.as_deref(), args.tolerance);
    }
    outcome.unwritten.map_or(Ok(code), |e| Err(e.into()))
}

const PROGRESS: &str = "{bar:30} {pos}/{len} actions  {msg}";

/// The progress bar of a run, on a terminal.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    /// The actions done so far and those of the current plan.
    actions: usize,
}

impl episode::Observer for Progress {
    fn on_tick(&mut self, frame: &episode::Frame) {
        if let Some(p) = &self.bar
            && self.actions > 0
        {
            p.set_message(format!("action {}/{}, sim {:.1} s", frame.action, self.actions, frame.time));
        }
    }

    fn on_event(&mut self, _time: f64, event: &episode::Event) {
        match (&self.bar, event) {
            (Some(p), episode::Event::ActionFinished { .. }) => p.inc(1),
            // A new plan: the actions done so far and the new plan's.
            (Some(p), episode::Event::Replanned(r)) => {
                self.actions = r.after_action + r.plan.len();
                p.set_length(self.actions as u64);
            }
            _ => {}
        }
    }
}

/// The text report of a run (`expect`: the golden it was compared with).
fn print_report(problem: &Problem, report: &RunReport, expect: Option<&Path>, tolerance: f64) {
    let (task, episode) = (&problem.task, &report.episode);
    outln!("task:      {} ({})", task.name, task.formula_text);
    let actions = counted(report.plan_length, "action", "actions");
    outln!("plan:      {actions}, planned in {}", duration(report.planning_time_s));
    if let Some(seed) = report.seed {
        outln!("seed:      {seed}, as a batch's episode of that seed (its start drawn from the scene's [randomize])");
    }
    for i in &episode.interferences {
        match &i.skipped {
            None => outln!("interfered: action {} at {:.1} s: {}", i.action, i.time_s, i.text),
            Some(why) => outln!("skipped:   action {}: {} ({why})", i.action, i.text),
        }
    }
    let mut replans = episode.replans.iter().peekable();
    while let Some(r) = replans.next_if(|r| r.after_action == 0) {
        print_replan(r);
    }
    for (i, a) in episode.actions.iter().enumerate() {
        let mark = match (a.outcome, a.retried) {
            (Outcome::Finished, false) => "ok".to_string(),
            (Outcome::Finished, true) => "ok (grasp retried)".to_string(),
            (outcome, true) => format!("{} (grasp retried)", outcome.name()),
            (outcome, false) => outcome.name(),
        };
        outln!("  {:>2}. {:<32} {:>6.2} s  {mark}", i + 1, a.text, a.duration_s);
        while let Some(r) = replans.next_if(|r| r.after_action == i + 1) {
            print_replan(r);
        }
    }
    print_figures(report);
    if let (Some(checks), Some(path)) = (&report.golden, expect) {
        let off = checks.iter().filter(|c| !c.ok).count();
        let mm = tolerance * 1e3;
        match off {
            0 => outln!("golden:    every object within {mm:.1} mm of its place in {}", path.display()),
            n => outln!(
                "golden:    {} of {} off their place in {} by more than {mm:.1} mm (the table is on stderr)",
                n,
                counted(checks.len(), "object", "objects"),
                path.display()
            ),
        }
    }
    let replans = counted(episode.replans.len(), "replan", "replans");
    match &episode.failure {
        // Exit 3: the task was done, but not where the golden says.
        None if !report.golden_ok() => {
            outln!(
                "DIFFERS:   the task is done (the monitor accepts), but the placements differ from the golden: exit 3"
            )
        }
        None if episode.replans.is_empty() => outln!("success:   every action finished and the monitor accepts"),
        None => outln!("success:   the monitor accepts, after {replans}"),
        Some(why) => outln!("FAILED:    {why} ({})", why.kind()),
    }
}

/// Time, control, contacts, final placements and the recording.
fn print_figures(report: &RunReport) {
    let episode = &report.episode;
    outln!(
        "time:      {:.1} s simulated in {:.2} s wall, {:.0}x real time",
        episode.sim_time_s,
        report.wall_time_s,
        report.real_time_factor()
    );
    outln!(
        "control:   {}, {}, min clearance {:+.1} mm, {:.0} µs mean QP",
        counted(episode.qp.ticks, "tick", "ticks"),
        counted(episode.qp.infeasible + episode.qp.failed, "QP failure", "QP failures"),
        episode.min_constraint_distance_m * 1e3,
        episode.qp.mean_solver_time_us
    );
    let c = &episode.contacts;
    outln!(
        "contacts:  deepest {:.1} mm, {}, largest knock {:.1} mm{}, grasp slip {:.1} mm",
        c.max_penetration_m * 1e3,
        counted(c.unplanned_touches, "unplanned touch", "unplanned touches"),
        c.max_knock_m * 1e3,
        // Named from the settling noise on (`episode::contacts::KNOCK_NOISE_M`, 0.5 mm).
        c.knocked_object.as_ref().map_or(String::new(), |o| format!(" ({o})")),
        c.max_grasp_slip_m * 1e3
    );
    for o in &episode.final_objects {
        let p = o.position;
        let region = o.region.as_deref().unwrap_or(if o.held { "gripper" } else { "no region" });
        outln!("  {:<6} {region:<11} at ({:.3}, {:.3}, {:.3})", o.name, p[0], p[1], p[2]);
    }
    if let Some(r) = &report.recording {
        outln!(
            "recording: {} ({:.1} KiB); view it with `rerun {}`",
            r.display(),
            report.recording_bytes.unwrap_or(0) as f64 / 1024.0,
            shell_quoted(r)
        );
    }
}

fn print_replan(r: &episode::Replan) {
    let timing = r.planning_ms.map_or(String::new(), |ms| format!(" in {ms:.2} ms"));
    outln!(
        "      replanned ({}) at {:.1} s{timing}: remaining cost {:.3} → {:.3}",
        r.cause.name(),
        r.time_s,
        r.old_remaining_cost,
        r.new_cost
    );
    for d in &r.differences {
        outln!("        {d}");
    }
}

/// The per-object table of a golden comparison, for stderr.
fn golden_table(checks: &[episode::PlacementCheck], tolerance: f64) -> String {
    let mut out = format!("placements differ from the golden (tolerance {:.1} mm):\n", tolerance * 1e3);
    out.push_str(&format!("  {:<8} {:<24} {:<24} {:>10}\n", "object", "expected", "got", "distance"));
    let at = |region: &Option<String>, p: Option<[f64; 3]>| match p {
        Some(p) => format!("{} ({:.3}, {:.3})", region.as_deref().unwrap_or("no region"), p[0], p[1]),
        None => "missing".to_string(),
    };
    for c in checks {
        let got_region = c.got_region.clone().flatten();
        if c.expected[0].is_nan() {
            let got = at(&got_region, c.got);
            out.push_str(&format!("  {:<8} {:<24} {:<24} {:>10}  <- not in the golden\n", c.object, "–", got, "–"));
            continue;
        }
        let mark = if c.ok { "" } else { "  <- differs" };
        out.push_str(&format!(
            "  {:<8} {:<24} {:<24} {:>7.1} mm{mark}\n",
            c.object,
            at(&c.expected_region, Some(c.expected)),
            at(&got_region, c.got),
            c.distance_m * 1e3
        ));
    }
    out
}

/// Opens `recording` in the Rerun viewer if one is on PATH (without waiting for it to close, but telling a viewer
/// that exits at once with an error), or says how to get one.
fn open_viewer(recording: &Path) {
    let Some(viewer) = viewer_on_path() else {
        eprintln!(
            "--view: no `rerun` viewer on PATH; install it with `pip install rerun-sdk==0.36.3`, then `rerun {}`",
            shell_quoted(recording)
        );
        return;
    };
    let started = std::process::Command::new(viewer)
        .arg(recording)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn();
    let mut child = match started {
        Ok(child) => child,
        Err(e) => return eprintln!("--view: could not start `rerun`: {e}"),
    };
    // A viewer that cannot open a window (no display) exits at once: wait a moment to tell that apart.
    let deadline = std::time::Instant::now() + std::time::Duration::from_millis(1500);
    let status = loop {
        match child.try_wait() {
            Ok(None) if std::time::Instant::now() < deadline => {
                std::thread::sleep(std::time::Duration::from_millis(50))
            }
            Ok(status) => break status,
            Err(_) => break None,
        }
    };
    match status {
        Some(status) if !status.success() => eprintln!(
            "--view: the Rerun viewer exited at once ({status}); run `rerun {}` to see why (is there a display?)",
            shell_quoted(recording)
        ),
        _ => eprintln!("--view: opened {} in the Rerun viewer", recording.display()),
    }
}

/// The first `rerun` on PATH that can run, as the shell would pick it (a file without execute permission is passed
/// over).
fn viewer_on_path() -> Option<PathBuf> {
    let executable = |path: &Path| {
        let Ok(meta) = std::fs::metadata(path) else { return false };
        #[cfg(unix)]
        let runs = std::os::unix::fs::PermissionsExt::mode(&meta.permissions()) & 0o111 != 0;
        #[cfg(not(unix))]
        let runs = true;
        meta.is_file() && runs
    };
    // An empty entry is the current folder; `./rerun` keeps `Command` from searching PATH again for a bare name.
    let here = |d: PathBuf| if d.as_os_str().is_empty() { PathBuf::from(".") } else { d };
    std::env::var_os("PATH")
        .and_then(|paths| std::env::split_paths(&paths).map(|d| here(d).join("rerun")).find(|p| executable(p)))
}
