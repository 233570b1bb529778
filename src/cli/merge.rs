//! `keratoplan merge`: the parts a sharded sweep wrote, in any order, joined into the table the whole sweep
//! writes.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use keratoplan_core::study::table::{merge, read_part};

/// Join the parts of a sharded sweep (`sweep --shard K/N`) into one table.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The parts, in any order.
    #[arg(required = true)]
    parts: Vec<PathBuf>,
    /// The merged table.
    #[arg(long)]
    csv: PathBuf,
}

pub fn run(args: MergeArgs) -> Result<()> {
    let mut parts = vec![];
    for path in &args.parts {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {name}"))?;
        parts.push((name.clone(), read_part(&name, &text).map_err(anyhow::Error::msg)?));
    }
    let table = merge(&parts).map_err(anyhow::Error::msg)?;
    std::fs::write(&args.csv, table.to_csv(None).map_err(anyhow::Error::msg)?)
        .with_context(|| format!("writing {}", args.csv.display()))?;
    eprintln!("wrote {} ({} cases from {} parts)", args.csv.display(), table.rows.len(), parts.len());
    Ok(())
}
