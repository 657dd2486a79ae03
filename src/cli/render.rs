//! What the commands print alike: errors with their caret, progress on a terminal, batch summaries, paths to paste.

use std::io::IsTerminal;
use std::path::Path;

use ltl_twin::api;
use ltl_twin::batch::Summary;
use ltl_twin::task::SearchStats;

/// The error for a terminal: the message chain, and a caret under the part of a formula that is wrong.
pub fn describe_error(error: &anyhow::Error) -> String {
    let mut text = format!("error: {error:#}");
    if let Some((formula, span)) = error.downcast_ref::<api::Error>().and_then(api::Error::formula_span) {
        for line in ltl_twin::ltl::caret_lines(formula, span).lines() {
            text.push_str("\n  ");
            text.push_str(line);
        }
    }
    text
}

/// The spinner of a long search, on a terminal (made at the first progress call).
static SEARCH_PROGRESS: std::sync::OnceLock<indicatif::ProgressBar> = std::sync::OnceLock::new();

pub fn search_progress(stats: &SearchStats) {
    let bar = SEARCH_PROGRESS.get_or_init(|| {
        let bar = indicatif::ProgressBar::new_spinner();
        bar.enable_steady_tick(std::time::Duration::from_millis(200));
        bar
    });
    bar.set_message(format!(
        "searching the product: {} nodes generated, {} settled, {} MiB (budget --max-nodes)",
        stats.product_nodes_generated,
        stats.product_nodes_settled,
        stats.memory_bytes >> 20
    ));
}

/// Clears the search's spinner, if a search showed one.
pub fn search_done() {
    if let Some(bar) = SEARCH_PROGRESS.get() {
        bar.finish_and_clear();
    }
}

/// A progress bar of `len` items with `template`, on a terminal only.
pub fn progress_bar(len: usize, template: &str) -> Option<indicatif::ProgressBar> {
    std::io::stderr().is_terminal().then(|| {
        let bar = indicatif::ProgressBar::new(len as u64);
        bar.set_style(indicatif::ProgressStyle::with_template(template).expect("a valid template"));
        bar
    })
}

/// A batch's or a merge's summary, as text or as the JSON of `summary.json`.
pub fn print_summary(s: &Summary, out: &Path, json: bool) -> anyhow::Result<()> {
    if json {
        outln!("{}", serde_json::to_string(s)?);
        return Ok(());
    }
    let c = &s.config;
    let shard = if c.shard.count > 1 { format!(", shard {}/{}", c.shard.index, c.shard.count) } else { String::new() };
    let episodes = counted(s.episodes, "episode", "episodes");
    outln!("batch:     {} on {}, seed {}, {episodes}{shard}", c.task, c.scene, c.seed);
    match s.success_rate {
        Some(rate) => outln!(
            "success:   {}/{} = {:.1} % (95 % Wilson interval {:.1}–{:.1} %)",
            s.successes,
            s.episodes,
            rate * 100.0,
            s.success_rate_95[0] * 100.0,
            s.success_rate_95[1] * 100.0
        ),
        None => {
            let of = (counted(c.episodes, "episode", "episodes"), counted(c.shard.count, "shard", "shards"));
            outln!("success:   no episodes in this shard ({} over {})", of.0, of.1)
        }
    }
    for (kind, n) in &s.failures_by_kind {
        outln!("  failed:  {n} × {kind}");
    }
    let mm = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{:.1}", v * 1e3));
    outln!(
        "placement: distance from region centre p50 {} mm, p95 {} mm, max {} mm",
        mm(s.placement_error_m.p50),
        mm(s.placement_error_m.p95),
        mm(s.placement_error_m.max)
    );
    let clearance = s.min_clearance_m.map_or("–".to_string(), |c| format!("{:+.1} mm", c * 1e3));
    outln!("clearance: smallest {clearance}; {} in all", counted(s.replans, "replan", "replans"));
    outln!(
        "contacts:  deepest {} mm, largest knock {} mm, {} in all",
        mm(s.max_penetration_m),
        mm(s.max_knock_m),
        counted(s.unplanned_touches, "unplanned touch", "unplanned touches")
    );
    if let (Some(wall), Some(rate)) = (s.wall_time_s, s.episodes_per_minute) {
        let threads = s.threads.map_or(String::new(), |t| format!(" on {t} threads"));
        outln!(
            "time:      {:.1} s simulated in {wall:.1} s wall{threads}, {rate:.1} episodes per minute",
            s.sim_time_s
        );
    }
    outln!("output:    {}/episodes.jsonl, {}/summary.json", out.display(), out.display());
    Ok(())
}

/// `n` with its noun: `1 replan`, `2 replans`, `0 unplanned touches`.
pub fn counted(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// A duration in the unit that fits it: `57.3 µs`, `339.5 ms`, `2.41 s`.
pub fn duration(seconds: f64) -> String {
    match seconds {
        s if s < 1e-3 => format!("{:.1} µs", s * 1e6),
        s if s < 1.0 => format!("{:.1} ms", s * 1e3),
        s => format!("{s:.2} s"),
    }
}

/// `path` as a POSIX shell word, for a command the user may paste: as it is when every character is safe, else in
/// single quotes (a quote inside written `'\''`); a path that starts with `-` is prefixed with `./` so that it is no
/// option.
pub fn shell_quoted(path: &Path) -> String {
    let text = path.display().to_string();
    let text = if text.starts_with('-') { format!("./{text}") } else { text };
    let safe = |c: char| c.is_ascii_alphanumeric() || "_./-+,:@%".contains(c);
    if !text.is_empty() && text.chars().all(safe) {
        return text;
    }
    format!("'{}'", text.replace('\'', r"'\''"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_path_in_a_command_to_paste_is_quoted_only_when_the_shell_would_split_or_expand_it() {
        assert_eq!(shell_quoted(Path::new("recordings/task2.rrd")), "recordings/task2.rrd");
        assert_eq!(shell_quoted(Path::new("sp ace/o u t.rrd")), "'sp ace/o u t.rrd'");
        assert_eq!(shell_quoted(Path::new("it's $HOME.rrd")), r"'it'\''s $HOME.rrd'");
        assert_eq!(shell_quoted(Path::new("")), "''");
        assert_eq!(shell_quoted(Path::new("-x.rrd")), "./-x.rrd");
    }

    #[test]
    fn counts_take_the_plural_but_for_one_and_durations_the_unit_that_fits() {
        assert_eq!(counted(1, "replan", "replans"), "1 replan");
        assert_eq!((counted(0, "tick", "ticks"), counted(2, "tick", "ticks")), ("0 ticks".into(), "2 ticks".into()));
        assert_eq!(duration(339_498.9e-6), "339.5 ms");
        assert_eq!(duration(57.26e-6), "57.3 µs");
        assert_eq!(duration(2.414), "2.41 s");
        assert_eq!(duration(0.0), "0.0 µs");
    }
}
