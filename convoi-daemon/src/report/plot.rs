//! Top-down trajectory plots with plotters, drawn without system fonts (an
//! embedded DejaVu Sans subset) so they work on a headless robot computer.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};
use std::path::Path;
use std::sync::Once;

type PlotResult = Result<(), Box<dyn std::error::Error + Send + Sync>>;

/// Draws with `draw` on a `w`×`h` RGB buffer and writes it to `out` as PNG,
/// with the `image` crate convoi encodes every other PNG with (plotters'
/// own encoder would build a second, older version of it).
fn to_png(
    out: &Path,
    (w, h): (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> PlotResult,
) -> PlotResult {
    let mut buf = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        draw(&root)?;
        root.present()?;
    }
    image::RgbImage::from_raw(w, h, buf)
        .ok_or("the plot buffer does not match its size")?
        .save(out)?;
    Ok(())
}

static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans-ascii.ttf");

fn ensure_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded font is known good; if registering failed, text would
        // be missing from the plot but the lines still drawn.
        let _ = register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// One line on the plot.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Colour (RGB).
    pub color: (u8, u8, u8),
    /// Points, metres (world frame).
    pub points: Vec<(f64, f64)>,
    /// Dashed (for routes) or solid (for driven trajectories).
    pub dashed: bool,
}

/// A filled region under the lines (terrain, obstacles).
#[derive(Debug, Clone)]
pub struct Region {
    /// Polygon, metres.
    pub polygon: Vec<(f64, f64)>,
    /// Fill colour (RGB).
    pub color: (u8, u8, u8),
}

/// Writes a PNG of `series` over `regions`, axes in metres with equal scale.
pub fn plot_trajectories(
    out: &Path,
    title: &str,
    regions: &[Region],
    series: &[Series],
    marks: &[((f64, f64), &str)],
) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    ensure_font();
    let all = series
        .iter()
        .flat_map(|s| s.points.iter())
        .chain(regions.iter().flat_map(|r| r.polygon.iter()))
        .chain(marks.iter().map(|(p, _)| p));
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in all {
        if x.is_finite() && y.is_finite() {
            (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
        }
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (-1.0, 1.0, -1.0, 1.0);
    }
    // Equal scale: pad the shorter side.
    let (w_px, h_px) = (1200u32, 900u32);
    let pad = 0.5;
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let span =
        ((x1 - x0 + 2.0 * pad) / w_px as f64).max((y1 - y0 + 2.0 * pad) / (h_px as f64 - 120.0));
    let (hx, hy) = (span * w_px as f64 / 2.0, span * (h_px as f64 - 120.0) / 2.0);

    to_png(out, (w_px, h_px), |root| {
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 26))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d((cx - hx)..(cx + hx), (cy - hy)..(cy + hy))?;
        chart
            .configure_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .label_style(("sans-serif", 15))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        for r in regions {
            let c = RGBColor(r.color.0, r.color.1, r.color.2);
            chart.draw_series(std::iter::once(Polygon::new(r.polygon.clone(), c.filled())))?;
        }
        for s in series {
            let c = RGBColor(s.color.0, s.color.1, s.color.2);
            // Walker tracks (unlabelled or labelled as such) are thinner than the runs.
            let style = c.stroke_width(
                if s.dashed && s.label != "reference route (careful human)" {
                    2
                } else {
                    3
                },
            );
            let drawn = if s.dashed {
                chart.draw_series(DashedLineSeries::new(
                    s.points.iter().copied(),
                    10,
                    6,
                    style,
                ))?
            } else {
                chart.draw_series(LineSeries::new(s.points.iter().copied(), style))?
            };
            // A series without a label (the second walker's track) gets no legend row.
            if !s.label.is_empty() {
                drawn.label(s.label.as_str()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(3))
                });
            }
        }
        for &((x, y), label) in marks {
            chart.draw_series(std::iter::once(Circle::new((x, y), 6, BLACK.filled())))?;
            chart.draw_series(std::iter::once(Text::new(
                label.to_string(),
                (x, y),
                ("sans-serif", 18),
            )))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 17))
            .draw()?;
        Ok(())
    })
}

/// One line of [`plot_over_time`]: its legend label, colour (RGB) and
/// points (minutes, value).
pub type TimeSeries<'a> = (&'a str, (u8, u8, u8), Vec<(f64, f64)>);

/// Writes a PNG line chart of `series` (label, colour, points) against time,
/// with axis labels (for the soak's memory and lateness over time).
pub fn plot_over_time(
    out: &Path,
    title: &str,
    y_label: &str,
    series: &[TimeSeries<'_>],
) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    ensure_font();
    let points = || series.iter().flat_map(|s| s.2.iter());
    let x1 = points().map(|p| p.0).fold(1.0, f64::max);
    let y1 = points().map(|p| p.1).fold(1.0, f64::max) * 1.1;
    to_png(out, (1000, 500), |root| {
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..x1, 0.0..y1)?;
        chart
            .configure_mesh()
            .x_desc("minutes")
            .y_desc(y_label)
            .draw()?;
        for (label, (r, g, b), pts) in series {
            let color = RGBColor(*r, *g, *b);
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))?
                .label(*label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_a_png_with_the_lines() {
        let dir = std::env::temp_dir().join(format!("convoi-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("t.png");
        let series = vec![
            Series {
                label: "CoNVOI".into(),
                color: (0, 160, 0),
                points: vec![(0.0, 0.0), (5.0, 1.0), (10.0, 1.0)],
                dashed: false,
            },
            Series {
                label: "reference route".into(),
                color: (200, 0, 0),
                points: vec![(0.0, 0.0), (10.0, 1.2)],
                dashed: true,
            },
        ];
        let regions = vec![Region {
            polygon: vec![(0.0, -2.0), (10.0, -2.0), (10.0, 2.0), (0.0, 2.0)],
            color: (230, 230, 210),
        }];
        plot_trajectories(&out, "test", &regions, &series, &[((10.0, 1.0), "goal")]).unwrap();
        let img = image::open(&out).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (1200, 900));
        // Some pixels carry the green trajectory colour.
        assert!(img.pixels().any(|p| p.0 == [0, 160, 0]));
        std::fs::remove_dir_all(&dir).ok();
    }
}
