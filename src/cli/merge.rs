//! `ltl-twin batch merge`: the shards of a batch combined into what one unsharded run writes.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use ltl_twin::api;

use super::render::print_summary;
use super::{Signals, batch_exit_code};

#[derive(clap::Args, Debug)]
pub struct MergeArgs {
    /// The shards' output directories.
    #[arg(required = true, value_name = "DIR")]
    dirs: Vec<PathBuf>,
    /// Where to write the merged episodes.jsonl and summary.json.
    #[arg(long, required = true, value_name = "DIR")]
    out: PathBuf,
    /// Print the summary as JSON instead of text.
    #[arg(long)]
    json: bool,
}

pub fn merge(args: &MergeArgs, signals: &Signals) -> Result<ExitCode> {
    let merge = api::merge(&args.dirs)?;
    // The shards' recordings of this batch's failed episodes come along.
    signals.arm();
    let Some(written) = merge.write(&args.out, &|| signals.stopped())? else {
        eprintln!("interrupted: nothing written to {}; what was there is as it was", args.out.display());
        return Ok(signals.exit_code());
    };
    print_summary(merge.summary(), &args.out, args.json)?;
    for r in written.recordings.iter().filter(|_| !args.json) {
        outln!("recorded:  {} (copied from its shard)", r.display());
    }
    // A shard interrupted while it recorded its failures lacks some recordings: say which, rather than nothing.
    if !written.unrecorded.is_empty() {
        let indices: Vec<String> = written.unrecorded.iter().map(usize::to_string).collect();
        eprintln!(
            "warning: the shards hold no recording of failed episodes {} (a shard interrupted while it recorded them?)",
            indices.join(", ")
        );
    }
    Ok(batch_exit_code(merge.summary()))
}
