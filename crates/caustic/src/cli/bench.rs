//! `caustic bench`: the fixed benchmark suite, as a table or JSON, optionally against a
//! baseline run.

use caustic_core::{Diagnostic, Result};
use caustic_lab::bench::{self, BenchReport, Size};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `caustic bench`.
#[derive(Args)]
pub struct BenchArgs {
    /// Print JSON (for machines) instead of the table.
    #[arg(long)]
    json: bool,
    /// An earlier `--json` run: print each figure's ratio to it (> 1 is better).
    #[arg(long)]
    baseline: Option<PathBuf>,
    /// Threads for the integrator figures (default: every core). BVH figures use one.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=4096))]
    threads: Option<u32>,
    /// A tiny version of the suite (same figures, meaningless values), to check the setup.
    #[arg(long)]
    quick: bool,
}

/// Runs the suite and prints it.
pub fn run(args: &BenchArgs) -> Result<()> {
    let baseline: Option<BenchReport> = match &args.baseline {
        Some(path) => {
            let text = std::fs::read_to_string(path).map_err(|e| {
                Diagnostic::whole_file(path, format!("cannot read the baseline: {e}"))
            })?;
            Some(serde_json::from_str(&text).map_err(|e| {
                let mut d = Diagnostic::whole_file(path, format!("not a caustic bench JSON: {e}"));
                d.line = e.line();
                d.column = e.column();
                d
            })?)
        }
        None => None,
    };
    let threads = args
        .threads
        .map(|t| t as usize)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let size = if args.quick { Size::Quick } else { Size::Full };
    let report = bench::run(size, threads)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report).expect("the report serialises")
        );
    } else {
        print!("{}", bench::table(&report, baseline.as_ref()));
    }
    Ok(())
}
