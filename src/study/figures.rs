//! Figures: per (model, set) recovery maps, per-model decision maps, and the summary bar chart.
//! Each is drawn once by backend-generic code and written as PNG and SVG.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::runner::{Combo, StudyResults};
use super::summary::{decision_map, Decision};
use super::theory::Band;
use crate::models::ModelKind;

/// A drawing failure, with the file it concerns.
#[derive(Debug, thiserror::Error)]
#[error("cannot draw {path}: {message}")]
pub struct FigureError {
    /// File being drawn.
    pub path: String,
    /// What went wrong.
    pub message: String,
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

const RECOVERED: RGBColor = RGBColor(60, 170, 80);
const FALLEN: RGBColor = RGBColor(240, 205, 60);

/// Something drawable on any plotters backend.
trait Chart {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static;
}

/// Writes 8-bit RGB pixels as a PNG file. (The `png` crate directly, not plotters' encoder:
/// that one brings a second version of the `image` crate into the build.)
fn write_png(path: &Path, (width, height): (u32, u32), rgb: &[u8]) -> DrawResult {
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut encoder = png::Encoder::new(file, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    Ok(())
}

/// Writes `<stem>.png` and `<stem>.svg` in `dir` with the same drawing.
fn both(dir: &Path, stem: &str, size: (u32, u32), fig: &impl Chart) -> Result<(), FigureError> {
    let png = dir.join(format!("{stem}.png"));
    let svg = dir.join(format!("{stem}.svg"));
    let fail = |p: &Path, e: Box<dyn std::error::Error>| FigureError {
        path: p.display().to_string(),
        message: e.to_string(),
    };
    let mut rgb = vec![0u8; 3 * size.0 as usize * size.1 as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        fig.draw(&root).map_err(|e| fail(&png, e))?;
        root.present().map_err(|e| fail(&png, e.into()))?;
    }
    write_png(&png, size, &rgb).map_err(|e| fail(&png, e))?;
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        fig.draw(&root).map_err(|e| fail(&svg, e))?;
        root.present().map_err(|e| fail(&svg, e.into()))?;
    }
    Ok(())
}

/// Points of the band edge `xi = level` across the map, within the velocity range.
fn edge(band: &Band, level: f64, x: (f64, f64), v: (f64, f64)) -> Vec<(f64, f64)> {
    (0..=200)
        .map(|i| x.0 + (x.1 - x.0) * i as f64 / 200.0)
        .map(|x0| (x0, band.omega * (level - x0)))
        .filter(|&(_, vel)| vel >= v.0 && vel <= v.1)
        .collect()
}

struct MapFrame {
    x: (f64, f64),
    v: (f64, f64),
    dx: f64,
    dv: f64,
}

impl MapFrame {
    fn new(res: &StudyResults) -> Self {
        let (gx, gv) = (res.grid.x0, res.grid.xd0);
        let (xs, vs) = (gx.points(), gv.points());
        let (x_last, v_last) = (
            xs.last().copied().unwrap_or(gx.min),
            vs.last().copied().unwrap_or(gv.min),
        );
        Self {
            x: (gx.min - 0.5 * gx.step, x_last + 0.5 * gx.step),
            v: (gv.min - 0.5 * gv.step, v_last + 0.5 * gv.step),
            dx: gx.step,
            dv: gv.step,
        }
    }
}

struct MapFigure<'a> {
    title: String,
    frame: &'a MapFrame,
    cells: Vec<(f64, f64, RGBColor)>,
    bands: Vec<(Band, &'static str)>,
    legend: Vec<(RGBColor, &'static str)>,
}

impl Chart for MapFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        draw_map(root, self)
    }
}

/// A tick label for people: as many decimals as the axis' tick spacing needs (about ten ticks
/// over `span`), so float noise such as `0.15000000000000002` never shows, and no `-0`.
fn tick_label(value: f64, span: f64) -> String {
    let step = (span.abs() / 10.0).max(f64::MIN_POSITIVE);
    // One decimal per decade below 1 of the step; a step of 0.05 needs two.
    let decimals = (-step.log10()).ceil().clamp(0.0, 6.0) as usize;
    let text = format!("{value:.decimals$}");
    match text.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => text,
    }
}

fn draw_map<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &MapFigure) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (title, frame, cells, bands, legend) =
        (&fig.title, fig.frame, &fig.cells, &fig.bands, &fig.legend);
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(56)
        .build_cartesian_2d(frame.x.0..frame.x.1, frame.v.0..frame.v.1)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x0 (m)")
        .y_desc("xdot0 (m/s)")
        .x_label_formatter(&|x| tick_label(*x, frame.x.1 - frame.x.0))
        .y_label_formatter(&|v| tick_label(*v, frame.v.1 - frame.v.0))
        .draw()?;
    let (hx, hv) = (0.5 * frame.dx, 0.5 * frame.dv);
    chart.draw_series(
        cells
            .iter()
            .map(|&(x, v, c)| Rectangle::new([(x - hx, v - hv), (x + hx, v + hv)], c.filled())),
    )?;
    for &(band, label) in bands.iter() {
        let style = ShapeStyle {
            color: BLACK.to_rgba(),
            filled: false,
            stroke_width: 2,
        };
        for (k, level) in [band.lo, band.hi].into_iter().enumerate() {
            let pts = edge(&band, level, frame.x, frame.v);
            if pts.len() < 2 {
                continue;
            }
            let series = if band.exact {
                chart.draw_series(LineSeries::new(pts, style))?
            } else {
                chart.draw_series(DashedLineSeries::new(pts, 8, 5, style))?
            };
            if k == 0 {
                series
                    .label(label.to_string())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
            }
        }
    }
    for &(color, label) in legend.iter() {
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(frame.x.0, frame.v.0), (frame.x.0, frame.v.0)],
                color.filled(),
            )))?
            .label(label.to_string())
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 14, y + 6)], color.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .label_font(("sans-serif", 13))
        .draw()?;
    Ok(())
}

/// File stem of a (model, set) map.
pub fn map_stem(model: ModelKind, set: &str) -> String {
    format!("map_{}_{}", model.name(), set.replace('+', "-"))
}

fn combo_map(
    dir: &Path,
    res: &StudyResults,
    combo: &Combo,
    frame: &MapFrame,
) -> Result<(), FigureError> {
    let cells: Vec<(f64, f64, RGBColor)> = res
        .cases
        .iter()
        .filter(|r| r.case.model == combo.model && r.case.set == combo.set)
        .map(|r| {
            (
                r.case.x0,
                r.case.xd0,
                if r.result.recovered() {
                    RECOVERED
                } else {
                    FALLEN
                },
            )
        })
        .collect();
    let label = if combo.band.exact {
        "capture-point band (exact)"
    } else {
        "capture-point band (approx.)"
    };
    let fig = MapFigure {
        title: format!(
            "{} / {}: {} of {} recovered",
            combo.model, combo.set, combo.recovered, combo.total
        ),
        frame,
        cells,
        bands: vec![(combo.band, label)],
        legend: vec![(RECOVERED, "recovered"), (FALLEN, "fallen: step needed")],
    };
    both(
        dir,
        &map_stem(combo.model, &combo.set.to_string()),
        (720, 540),
        &fig,
    )
}

fn decision_color(d: Decision) -> RGBColor {
    match d {
        Decision::Ankle => RGBColor(30, 120, 50),
        Decision::Hip => RGBColor(140, 210, 120),
        Decision::Height => RGBColor(90, 175, 205),
        Decision::HipHeight => RGBColor(130, 140, 220),
        Decision::Step => FALLEN,
    }
}

fn model_decision_map(
    dir: &Path,
    res: &StudyResults,
    model: ModelKind,
    frame: &MapFrame,
) -> Result<bool, FigureError> {
    let Some(cells) = decision_map(res, model) else {
        return Ok(false);
    };
    let mut present: Vec<Decision> = cells.iter().map(|c| c.2).collect();
    present.sort();
    present.dedup();
    let legend: Vec<(RGBColor, &'static str)> = present
        .iter()
        .map(|&d| (decision_color(d), d.label()))
        .collect();
    let cells: Vec<(f64, f64, RGBColor)> = cells
        .into_iter()
        .map(|(x, v, d)| (x, v, decision_color(d)))
        .collect();
    let bands: Vec<(Band, &'static str)> = res
        .combos
        .iter()
        .filter(|c| c.model == model && c.set.ankle && !c.set.height)
        .map(|c| {
            (
                c.band,
                if c.set.hip {
                    "ankle+hip theory"
                } else {
                    "ankle theory"
                },
            )
        })
        .collect();
    let fig = MapFigure {
        title: format!("{model}: decision map (which strategies are needed)"),
        frame,
        cells,
        bands,
        legend,
    };
    both(dir, &format!("decision_{}", model.name()), (720, 540), &fig)?;
    Ok(true)
}

struct BarsFigure<'a>(&'a StudyResults);

/// One bar-chart panel: title, y label, y range, and the value a (model, set) contributes.
type Panel<'a> = (&'a str, &'a str, f64, Box<dyn Fn(&Combo) -> f64>);

impl Chart for BarsFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        draw_bars(root, self.0)
    }
}

fn draw_bars<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, res: &StudyResults) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let models: Vec<ModelKind> = {
        let mut m: Vec<ModelKind> = res.combos.iter().map(|c| c.model).collect();
        m.dedup();
        m
    };
    let panels = root.split_evenly((1, 2));
    let total = res.combos.first().map_or(1, |c| c.total) as f64;
    let best = |m: ModelKind| {
        res.combos
            .iter()
            .filter(|c| c.model == m)
            .max_by_key(|c| (c.recovered, c.set.hip, c.set.height))
    };
    let ankle = |m: ModelKind| {
        res.combos
            .iter()
            .find(|c| c.model == m && c.set == crate::strategy::StrategySet::ANKLE)
    };
    let n = models.len() as f64;
    let specs: [Panel; 2] = [
        (
            "Recovered grid points",
            "recovered runs",
            total * 1.15,
            Box::new(|c: &Combo| c.recovered as f64),
        ),
        (
            "Max. recoverable velocity at x0 = 0",
            "xdot0 (m/s)",
            res.combos
                .iter()
                .filter_map(|c| c.bisection.estimate())
                .fold(0.1, f64::max)
                * 1.35,
            Box::new(|c: &Combo| c.bisection.estimate().unwrap_or(0.0)),
        ),
    ];
    for (panel, (title, ylabel, ymax, value)) in panels.iter().zip(specs.iter()) {
        let mut chart = ChartBuilder::on(panel)
            .caption(*title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(56)
            .build_cartesian_2d(-0.5..(n - 0.5), 0.0..*ymax)?;
        let names: Vec<String> = models
            .iter()
            .map(|m| m.display_name().to_string())
            .collect();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(models.len().max(1))
            .x_label_formatter(&|x| {
                let i = x.round();
                if (x - i).abs() < 1e-6 && i >= 0.0 {
                    names.get(i as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .y_desc(*ylabel)
            .y_label_formatter(&|y| tick_label(*y, *ymax))
            .draw()?;
        for (i, &m) in models.iter().enumerate() {
            let x = i as f64;
            if let Some(c) = ankle(m) {
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(x - 0.38, 0.0), (x, value(c))],
                    RGBColor(30, 120, 50).filled(),
                )))?;
            }
            if let Some(c) = best(m) {
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(x, 0.0), (x + 0.38, value(c))],
                    RGBColor(140, 210, 120).filled(),
                )))?;
            }
        }
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(0.0, 0.0), (0.0, 0.0)],
                RGBColor(30, 120, 50).filled(),
            )))?
            .label("ankle only")
            .legend(|(x, y)| {
                Rectangle::new(
                    [(x, y - 6), (x + 14, y + 6)],
                    RGBColor(30, 120, 50).filled(),
                )
            });
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(0.0, 0.0), (0.0, 0.0)],
                RGBColor(140, 210, 120).filled(),
            )))?
            .label("all strategies of the model")
            .legend(|(x, y)| {
                Rectangle::new(
                    [(x, y - 6), (x + 14, y + 6)],
                    RGBColor(140, 210, 120).filled(),
                )
            });
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .label_font(("sans-serif", 13))
            .draw()?;
    }
    Ok(())
}

/// Writes every figure into `dir`; returns the stems written.
pub fn write_all(dir: &Path, res: &StudyResults) -> Result<Vec<String>, FigureError> {
    let frame = MapFrame::new(res);
    let mut stems = Vec::new();
    for combo in &res.combos {
        combo_map(dir, res, combo, &frame)?;
        stems.push(map_stem(combo.model, &combo.set.to_string()));
    }
    let mut models: Vec<ModelKind> = res.combos.iter().map(|c| c.model).collect();
    models.dedup();
    for m in models {
        if model_decision_map(dir, res, m, &frame)? {
            stems.push(format!("decision_{}", m.name()));
        }
    }
    both(dir, "summary", (1100, 460), &BarsFigure(res))?;
    stems.push("summary".into());
    Ok(stems)
}

#[cfg(test)]
mod tests {
    use super::tick_label;

    #[test]
    fn tick_labels_read_as_people_write_them() {
        // The summary chart's axis once printed `0.15000000000000002`, the maps `-0.0`.
        assert_eq!(tick_label(0.15000000000000002, 0.6), "0.15");
        assert_eq!(tick_label(-0.0, 0.44), "0.00");
        assert_eq!(tick_label(-1e-17, 1.1), "0.0");
        assert_eq!(tick_label(-0.2, 0.44), "-0.20");
        assert_eq!(tick_label(150.0, 265.65), "150");
    }
}
