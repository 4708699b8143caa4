//! `convoi mark`: the marked image for one camera frame and scan, for a person
//! tuning a camera or the marking parameters.

use super::bounded_read;
use super::config_file;
use anyhow::{Context, Result};
use convoi_core::grid::GridBuilder;
use convoi_core::marking::{DropReason, LabelStyle, MarkingParams, mark};
use convoi_core::scan::{LaserScan, quote_non_finite_json};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `convoi mark`.
#[derive(Debug, clap::Args)]
pub struct MarkArgs {
    /// Platform TOML (camera, grid, marking).
    #[arg(long)]
    pub config: PathBuf,
    /// Camera image (PNG or JPEG), rectified.
    #[arg(long)]
    pub image: PathBuf,
    /// LaserScan as JSON with the sensor_msgs/LaserScan field names.
    #[arg(long)]
    pub scan: PathBuf,
    /// Where to write the marked PNG; the marker table goes beside it as .json.
    #[arg(long)]
    pub out: PathBuf,
    /// Context whose marker rows to use (default: the platform's).
    #[arg(long)]
    pub context: Option<String>,
    /// The "no MMVM" ablation: number every candidate, obstacles included.
    #[arg(long)]
    pub no_mmvm: bool,
}

/// Runs the command; errors are printed by the caller.
pub fn run(args: &MarkArgs) -> Result<ExitCode> {
    // Neither output (the PNG, the table beside it) may overwrite an input.
    let table_path = args.out.with_extension("json");
    for (output, what) in [
        (&args.out, "--out"),
        (&table_path, "the marker table (--out as .json)"),
    ] {
        for (input, name) in [
            (&args.image, "--image"),
            (&args.scan, "--scan"),
            (&args.config, "--config"),
        ] {
            if super::same_file(output, input) {
                anyhow::bail!(
                    "{what} {} would overwrite {name} {}: choose another --out",
                    output.display(),
                    input.display()
                );
            }
        }
    }
    let cfg = config_file::load(&args.config)?;
    let platform = &cfg.platform;
    let image = bounded_read::read_image(&args.image)?;
    let (w, h) = image.dimensions();

    // The homography is calibrated for the configured image size; a resized
    // image (same aspect ratio) gets it scaled, anything else is an error.
    let cam = &platform.camera;
    let homography = cam
        .homography()
        .context("[camera] gives no usable ground homography")?
        .for_image_size((cam.width, cam.height), (w, h))
        .with_context(|| {
            format!(
                "{} ({w}×{h}, [camera] {}×{})",
                args.image.display(),
                cam.width,
                cam.height
            )
        })?;

    let text = bounded_read::read_text(&args.scan, bounded_read::SCAN_JSON_BYTES, "scan JSON")?;
    let scan = scan_from_json(&text).with_context(|| {
        format!(
            "{} is not a LaserScan in JSON (fields angle_min, angle_increment, range_min, range_max, ranges)",
            args.scan.display()
        )
    })?;
    let mut builder = GridBuilder::new(platform.grid_options());
    let mut map = builder.new_map();
    let stats = builder
        .build(&scan, &mut map)
        .with_context(|| format!("scan {} is unusable", args.scan.display()))?;

    let rows = match &args.context {
        Some(name) => {
            let ctx = cfg.catalogue.get(name).with_context(|| {
                let names: Vec<_> = cfg
                    .catalogue
                    .context
                    .iter()
                    .map(|c| c.name.as_str())
                    .collect();
                format!(
                    "no context \"{name}\" in {} (it has: {})",
                    cfg.catalogue_path.display(),
                    names.join(", ")
                )
            })?;
            ctx.rows.unwrap_or_else(|| platform.marker_rows())
        }
        None => platform.marker_rows(),
    };
    let params = MarkingParams {
        rows,
        columns: platform.marking.columns,
        row_spacing: platform.marking.row_spacing,
        column_spacing: platform.marking.column_spacing,
        mmvm: !args.no_mmvm,
    };
    let marked = mark(&image, &map, &homography, &params, &LabelStyle::default());
    marked
        .image
        .save(&args.out)
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    let json =
        serde_json::to_string_pretty(&marked.table).context("cannot serialise the marker table")?;
    std::fs::write(&table_path, json)
        .with_context(|| format!("cannot write {}", table_path.display()))?;

    println!(
        "scan: {} hits, {} no return, {} invalid, {} missing (invalid and missing beams are unknown space, not free); grid {}×{} at {} m",
        stats.hits,
        stats.no_return,
        stats.invalid,
        stats.missing,
        platform.grid.size,
        platform.grid.size,
        platform.grid.resolution
    );
    println!(
        "{} markers on {}{}",
        marked.table.len(),
        args.out.display(),
        if params.mmvm {
            ""
        } else {
            " (no MMVM: obstacles not checked)"
        }
    );
    for m in &marked.table.markers {
        println!(
            "  {:>2}: row {} column {}  ground ({:.2}, {:.2}) m  pixel ({:.0}, {:.0}){}",
            m.number,
            m.row,
            m.column,
            m.point.0,
            m.point.1,
            m.pixel.0,
            m.pixel.1,
            if m.beyond_grid {
                "  beyond the grid"
            } else {
                ""
            }
        );
    }
    for d in &marked.table.dropped {
        let why = match d.reason {
            DropReason::Blocked { cell } => format!("blocked by an obstacle at cell {cell:?}"),
            DropReason::Unseen => {
                "not seen by the scan (behind a return, an invalid beam or out of its view)".into()
            }
            DropReason::BehindCamera => "behind the camera".into(),
            DropReason::Rejected { number } => {
                format!(
                    "left out of a re-ask: marker {number} failed the answer check or its patch is unpaved"
                )
            }
            DropReason::OutsideImage { pixel } => {
                format!("outside the image at ({:.0}, {:.0})", pixel.0, pixel.1)
            }
            DropReason::Overlap {
                with_row,
                with_column,
            } => {
                format!("label would overlap row {with_row} column {with_column}")
            }
        };
        println!(
            "  --: row {} column {}  ground ({:.2}, {:.2}) m  {why}",
            d.row, d.column, d.point.0, d.point.1
        );
    }
    println!("marker table: {}", table_path.display());
    Ok(ExitCode::SUCCESS)
}

/// A LaserScan from `mark --scan`'s JSON (Python's NaN and Infinity allowed).
/// A file may leave `angle_max` out: it is then the angle of the last beam of
/// `ranges`. One that gives it must give one that matches `ranges`, as a ROS
/// message must ([`LaserScan::check_beam_count`]).
pub fn scan_from_json(text: &str) -> Result<LaserScan, serde_json::Error> {
    let value: serde_json::Value = serde_json::from_str(&quote_non_finite_json(text))?;
    let given = value.get("angle_max").is_some();
    let mut scan: LaserScan = serde_json::from_value(value)?;
    if !given {
        scan.fill_angle_max();
    }
    Ok(scan)
}
