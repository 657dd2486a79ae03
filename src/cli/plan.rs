//! `ltl-twin plan`: the shortest plan of a task on a scene, verified.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Result;
use ltl_twin::api::{self, PlanRequest, Problem};

use super::args::{Budgets, SearchArg, search_progress};
use super::render::{counted, duration, search_done};

#[derive(clap::Args, Debug)]
pub struct PlanArgs {
    /// The task file (TOML).
    task: PathBuf,
    /// The scene file; by default the one the task file names.
    #[arg(long)]
    scene: Option<PathBuf>,
    /// The search algorithm.
    #[arg(long, value_enum, default_value_t = SearchArg::Astar)]
    search: SearchArg,
    #[command(flatten)]
    budgets: Budgets,
    /// Also count every node of the reachable abstraction (a full breadth-first search).
    #[arg(long)]
    full_abstraction: bool,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

pub fn plan(args: &PlanArgs) -> Result<ExitCode> {
    let problem = Problem::load(&args.task, args.scene.as_deref())?;
    let request = PlanRequest {
        search: args.search.into(),
        budgets: args.budgets.api(),
        full_abstraction: args.full_abstraction,
        progress: search_progress(),
        clock: Instant::now,
    };
    let planned = api::plan(&problem, &request);
    search_done();
    let report = planned?.report(&problem);
    if args.json {
        outln!("{}", serde_json::to_string(&report)?);
        return Ok(ExitCode::SUCCESS);
    }
    let (task, scene) = (&problem.task, &problem.scene);
    outln!("task:   {} ({})", task.name, task.formula_text);
    if let Some(sentence) = &task.sentence {
        outln!("        \"{sentence}\"");
    }
    let (regions, objects) = (scene.regions().len(), scene.objects().len());
    let sizes = (counted(regions, "region", "regions"), counted(objects, "object", "objects"));
    outln!("scene:  {} ({}, {})", scene.name, sizes.0, sizes.1);
    let actions = counted(report.steps.len(), "action", "actions");
    outln!("plan:   {actions} over {} abstraction nodes, cost {:.3}", report.nodes, report.cost);
    for (i, step) in report.steps.iter().enumerate() {
        outln!("  {:>2}. {}", i + 1, step.text());
    }
    let finals: Vec<String> = report.final_locations.iter().map(|(o, l)| format!("{o} → {l}")).collect();
    outln!("final:  {}", finals.join(", "));
    let stats = &report.stats;
    outln!(
        "dfa:    {}, {}, {}",
        counted(stats.dfa_states, "state", "states"),
        counted(stats.dfa_edges, "edge", "edges"),
        duration(stats.dfa_us / 1e6)
    );
    outln!(
        "search: {}, {} product nodes generated, {} settled, {}, {:.1} MiB",
        report.search.name(),
        stats.product_nodes_generated,
        stats.product_nodes_settled,
        duration(stats.search_us / 1e6),
        stats.memory_bytes as f64 / (1 << 20) as f64
    );
    if let Some(n) = stats.abstraction_nodes {
        outln!("abstraction: {n} reachable nodes");
    }
    outln!("verified: every step obeys the abstraction and the label trace satisfies the formula");
    Ok(ExitCode::SUCCESS)
}
