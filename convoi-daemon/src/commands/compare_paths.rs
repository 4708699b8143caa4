//! `convoi compare-paths`: Fréchet distance and lengths of two recorded paths.

use anyhow::{Context, Result, bail};
use convoi_core::metrics::{discrete_frechet, normalized_length, path_length};
use convoi_daemon::bounded_read;
use std::path::Path;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `convoi compare-paths`.
#[derive(Debug, clap::Args)]
pub struct ComparePathsArgs {
    /// The reference path (e.g. a teleoperated drive), CSV with header `x,y`, metres.
    #[arg(long)]
    pub reference: PathBuf,
    /// The path to compare, same format.
    #[arg(long)]
    pub candidate: PathBuf,
    /// Print one JSON object (keys: frechet, reference_length, candidate_length, normalized_length, …).
    #[arg(long)]
    pub json: bool,
}

/// Reads a CSV of `x,y` rows (a header line `x,y` first), metres.
pub fn read_xy_csv(path: &Path) -> Result<Vec<(f64, f64)>> {
    let text = bounded_read::read_text(path, bounded_read::PATH_CSV_BYTES, "path CSV")?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else {
        bail!(
            "{} is empty: expected a header `x,y` and rows of metres",
            path.display()
        );
    };
    let cols: Vec<_> = header
        .split(',')
        .map(|c| c.trim().to_ascii_lowercase())
        .collect();
    let (Some(ix), Some(iy)) = (
        cols.iter().position(|c| c == "x"),
        cols.iter().position(|c| c == "y"),
    ) else {
        bail!(
            "{}: the header `{header}` has no `x` and `y` columns",
            path.display()
        );
    };
    let mut points = Vec::new();
    for (n, line) in lines {
        let fields: Vec<_> = line.split(',').map(str::trim).collect();
        let get = |i: usize, name: &str| -> Result<f64> {
            let f = fields
                .get(i)
                .with_context(|| format!("{} line {}: no `{name}` value", path.display(), n + 1))?;
            let v: f64 = f.parse().with_context(|| {
                format!(
                    "{} line {}: `{name}` = `{f}` is not a number",
                    path.display(),
                    n + 1
                )
            })?;
            if !v.is_finite() {
                bail!(
                    "{} line {}: `{name}` = {v} is not finite",
                    path.display(),
                    n + 1
                );
            }
            Ok(v)
        };
        points.push((get(ix, "x")?, get(iy, "y")?));
    }
    if points.is_empty() {
        bail!("{} has a header but no points", path.display());
    }
    Ok(points)
}

/// Runs the command.
pub fn run(args: &ComparePathsArgs) -> Result<ExitCode> {
    let reference = read_xy_csv(&args.reference)?;
    let candidate = read_xy_csv(&args.candidate)?;
    let frechet = discrete_frechet(&reference, &candidate).context("empty path")?;
    let goal = *reference.last().context("empty reference")?;
    let (lr, lc) = (path_length(&reference), path_length(&candidate));
    let nr = normalized_length(&reference, goal);
    let nc = normalized_length(&candidate, goal);
    if args.json {
        let v = serde_json::json!({
            "frechet": frechet,
            "reference_length": lr,
            "candidate_length": lc,
            "reference_normalized_length": nr,
            "normalized_length": nc,
            "reference_points": reference.len(),
            "candidate_points": candidate.len(),
        });
        println!("{v}");
    } else {
        let show = |x: Option<f64>| {
            x.map_or("n/a (starts at the goal)".to_string(), |v| {
                format!("{v:.3}")
            })
        };
        println!("discrete Fréchet distance: {frechet:.3} m");
        println!(
            "reference length:  {lr:.3} m ({} points), normalised {}",
            reference.len(),
            show(nr)
        );
        println!(
            "candidate length:  {lc:.3} m ({} points), normalised {}",
            candidate.len(),
            show(nc)
        );
        println!(
            "(normalised = length / straight-line distance from its start to the reference's last point)"
        );
    }
    Ok(ExitCode::SUCCESS)
}
