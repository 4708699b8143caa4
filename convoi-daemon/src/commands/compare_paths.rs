//! `convoi compare-paths`: Fréchet distance and lengths of two recorded paths.

use super::bounded_read;
use anyhow::{Context, Result, bail};
use convoi_core::metrics::{discrete_frechet, normalized_length, path_length, resample};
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
    /// Resample both paths every METRES along their length before the
    /// Fréchet distance (0.001 to 10 m). `convoi demo` and `convoi eval`
    /// use 0.05; without it the points are compared as given.
    #[arg(long, value_name = "METRES", value_parser = super::values::spacing_m)]
    pub resample: Option<f64>,
}

/// Largest coupling table the discrete Fréchet distance may fill
/// (points × points): about 6 s on the project's 2-core machine.
pub const MAX_FRECHET_PAIRS: u128 = 1_000_000_000;
/// Largest number of points a path may have after resampling.
pub const MAX_RESAMPLED_POINTS: f64 = 10_000_000.0;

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
    let (compared_reference, compared_candidate) = match args.resample {
        Some(spacing) => {
            for (path, points) in [(&args.reference, &reference), (&args.candidate, &candidate)] {
                let n = path_length(points) / spacing;
                if n > MAX_RESAMPLED_POINTS {
                    bail!(
                        "{} resampled every {spacing} m would have {n:.0} points: at most {MAX_RESAMPLED_POINTS:.0}; choose a larger --resample",
                        path.display()
                    );
                }
            }
            (resample(&reference, spacing), resample(&candidate, spacing))
        }
        None => (reference.clone(), candidate.clone()),
    };
    let pairs = compared_reference.len() as u128 * compared_candidate.len() as u128;
    if pairs > MAX_FRECHET_PAIRS {
        bail!(
            "{} × {} points is {pairs} pairs for the discrete Fréchet distance: at most {MAX_FRECHET_PAIRS} (about 6 s); thin the paths or compare them with --resample METRES",
            compared_reference.len(),
            compared_candidate.len()
        );
    }
    let frechet =
        discrete_frechet(&compared_reference, &compared_candidate).context("empty path")?;
    let sampling = match args.resample {
        Some(s) => format!("both resampled every {s} m"),
        None => "points as given".to_string(),
    };
    let goal = *reference.last().context("empty reference")?;
    let (lr, lc) = (path_length(&reference), path_length(&candidate));
    let nr = normalized_length(&reference, goal);
    let nc = normalized_length(&candidate, goal);
    if args.json {
        let v = serde_json::json!({
            "frechet": frechet,
            "frechet_sampling": sampling,
            "frechet_points": [compared_reference.len(), compared_candidate.len()],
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
        println!(
            "discrete Fréchet distance: {frechet:.3} m ({sampling}: {} × {} points)",
            compared_reference.len(),
            compared_candidate.len()
        );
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
