//! `mow-train report --out DIR RUN...`: PNG figures and a markdown table from run folders.
//!
//! - `curves.png`: each objective's learning curve (its episode metric per update) per run;
//! - `w_<run>.png`: the final W as an annotated heatmap with objective names (runs with W);
//! - `w_entries_<run>.png`: W's entries over training;
//! - `delta_r.png`: Delta_r over training (PPO_MW / PPO_CCS runs);
//! - `radar.png`: the evaluated objectives per run, each axis scaled from the worst to the best run;
//! - `table.md`: mean +- std of every objective's episode metric per run (deterministic policy
//!   through `mow-policy`, like the paper's Tables I and II).
//!
//! Text is drawn with the embedded DejaVu Sans font, so no system fonts are needed.

//!
//! Besides the figures: [`pareto`] (Pareto dominance, exact hypervolume, expected utility) and
//! [`summary`] (the experiment matrix judged with them: `mow-train summary`).

pub mod benchmark;
pub mod interval;
pub mod pareto;
pub mod pick;
pub mod summary;
pub mod tensorboard;

use std::path::{Path, PathBuf};

use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::env::Robot;
use crate::env::rollout::RolloutSummary;

#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("{0}")]
    Input(String),
    #[error("drawing {path}: {message}")]
    Draw { path: PathBuf, message: String },
}

/// One run folder, read.
pub struct RunData {
    pub name: String,
    pub algo: String,
    /// The method this run counts for in the per-method table and the radar chart (by default
    /// its algorithm; `METHOD=DIR` on the command line names it).
    pub method: String,
    pub env: Robot,
    pub metrics: Vec<serde_json::Value>,
    pub eval: RolloutSummary,
}

const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
    });
}

/// A figure is drawn by the plotting crate straight into its path; a symbolic link planted there
/// is removed first, so the figure replaces the link and never writes through it.
fn unlink_if_link(path: &Path) -> Result<(), ReportError> {
    if std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink()) {
        std::fs::remove_file(path).map_err(|e| draw_err(path, e))?;
    }
    Ok(())
}

fn draw_err(path: &Path, e: impl std::fmt::Display) -> ReportError {
    ReportError::Draw { path: path.to_path_buf(), message: e.to_string() }
}

/// Reads a run folder: its metrics, and an evaluation of its last checkpoint.
pub fn load_run(dir: &Path, episodes: usize, seed: u64, threads: usize) -> Result<RunData, ReportError> {
    let state = crate::run::load_checkpoint(dir).map_err(|e| ReportError::Input(e.to_string()))?;
    let text = crate::text::read_text(&dir.join(crate::run::METRICS), crate::text::MAX_STATE_BYTES)
        .map_err(|e| ReportError::Input(format!("{}: {e}", dir.display())))?;
    let metrics = text.lines().filter(|l| !l.trim().is_empty()).filter_map(|l| serde_json::from_str(l).ok()).collect();
    let blob = state.snapshot().export(env!("CARGO_PKG_VERSION")).map_err(|e| ReportError::Input(e.to_string()))?;
    let eval = crate::deploy::eval::eval_blob(&blob, episodes, seed, threads)
        .map_err(|e| ReportError::Input(e.to_string()))?;
    let name = dir.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_else(|| "run".into());
    Ok(RunData {
        name,
        method: state.config.algo.name().into(),
        algo: state.config.algo.name().into(),
        env: state.config.kind().map_err(|e| ReportError::Input(e.to_string()))?,
        metrics,
        eval,
    })
}

/// The objectives of `robot` by label and long name from its robot file, one line for a table's
/// foot: `Objectives: Vel = x velocity + healthy (float32) [m/s]; ...`.
pub fn objective_legend(robot: Robot) -> String {
    let parts: Vec<String> = robot.objectives().iter().map(|o| format!("{} = {}", o.label, o.description)).collect();
    format!("Objectives: {}.", parts.join("; "))
}

fn series(run: &RunData, f: impl Fn(&serde_json::Value) -> Option<f64>) -> Vec<(f64, f64)> {
    run.metrics.iter().filter_map(|m| Some((m["global_step"].as_f64()?, f(m)?))).collect()
}

fn bounds(pts: &[(f64, f64)]) -> (f64, f64, f64, f64) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !x0.is_finite() {
        return (0.0, 1.0, 0.0, 1.0);
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    if y1 <= y0 {
        y1 = y0 + 1.0;
    }
    let pad = 0.05 * (y1 - y0);
    (x0, x1, y0 - pad, y1 + pad)
}

/// Env steps as a tick label: 5000 -> "5k", 1500000 -> "1.5M" (not "5000.0").
fn steps_label(v: f64) -> String {
    let a = v.abs();
    let (x, unit) = if a >= 1e6 {
        (v / 1e6, "M")
    } else if a >= 1e3 {
        (v / 1e3, "k")
    } else {
        (v, "")
    };
    let text = format!("{x:.1}");
    format!("{}{unit}", text.strip_suffix(".0").unwrap_or(&text))
}

/// The colour of line `i` of `n`: the palette when it suffices, else `n` hues spread evenly
/// around the colour wheel (alternating two lightnesses), so that no two lines share one.
fn line_color(i: usize, n: usize) -> RGBColor {
    if n <= COLORS.len() {
        return COLORS[i];
    }
    let h = i as f64 / n as f64;
    let l = if i.is_multiple_of(2) { 0.38 } else { 0.55 };
    hsl_to_rgb(h, 0.75, l)
}

fn hsl_to_rgb(h: f64, s: f64, l: f64) -> RGBColor {
    let c = (1.0 - (2.0 * l - 1.0).abs()) * s;
    let hp = h * 6.0;
    let x = c * (1.0 - (hp % 2.0 - 1.0).abs());
    let (r, g, b) = match hp as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = l - c / 2.0;
    let to = |v: f64| ((v + m).clamp(0.0, 1.0) * 255.0).round() as u8;
    RGBColor(to(r), to(g), to(b))
}

fn line_chart(path: &Path, title: &str, lines: &[(String, Vec<(f64, f64)>)], y_label: &str) -> Result<(), ReportError> {
    let all: Vec<(f64, f64)> = lines.iter().flat_map(|(_, p)| p.iter().copied()).collect();
    let (x0, x1, y0, y1) = bounds(&all);
    unlink_if_link(path)?;
    let root = BitMapBackend::new(path, (900, 540)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| draw_err(path, e))?;
    chart
        .configure_mesh()
        .x_desc("env steps")
        .y_desc(y_label)
        .x_label_formatter(&|v| steps_label(*v))
        .draw()
        .map_err(|e| draw_err(path, e))?;
    for (i, (label, pts)) in lines.iter().enumerate() {
        let c = line_color(i, lines.len());
        // Past the palette, every other line is dashed, so no two lines look alike.
        let dashed = lines.len() > COLORS.len() && i % 2 == 1;
        let style = c.stroke_width(2);
        let series = if dashed {
            chart.draw_series(DashedLineSeries::new(pts.iter().copied(), 8, 5, style))
        } else {
            chart.draw_series(LineSeries::new(pts.iter().copied(), style))
        };
        series.map_err(|e| draw_err(path, e))?.label(label.clone()).legend(move |(x, y)| {
            if dashed {
                PathElement::new(vec![(x, y), (x + 8, y)], style)
            } else {
                PathElement::new(vec![(x, y), (x + 20, y)], style)
            }
        });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| draw_err(path, e))?;
    root.present().map_err(|e| draw_err(path, e))
}

/// W's colour for an entry `v` in [0, 1]: white at 0, full blue at 1.
fn w_fill(v: f64) -> RGBColor {
    let shade = (255.0 * (1.0 - v.clamp(0.0, 1.0))) as u8;
    RGBColor(shade, shade, 255)
}

fn heatmap(path: &Path, title: &str, names: &[&str], w: &[Vec<f64>]) -> Result<(), ReportError> {
    let n = names.len();
    unlink_if_link(path)?;
    let root = BitMapBackend::new(path, (740, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
    let (root, bar_area) = root.split_horizontally(640);
    // The colour bar: the scale of every cell, 0 (white) to 1 (blue).
    let mut bar = ChartBuilder::on(&bar_area)
        .margin_top(52)
        .margin_bottom(56)
        .margin_right(10)
        .y_label_area_size(40)
        .build_cartesian_2d(0.0..1.0, 0.0..1.0)
        .map_err(|e| draw_err(path, e))?;
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(6)
        .y_label_style(("sans-serif", 15))
        .y_label_formatter(&|v| format!("{v:.1}"))
        .draw()
        .map_err(|e| draw_err(path, e))?;
    bar.draw_series((0..100).map(|k| {
        let (a, b) = (k as f64 / 100.0, (k + 1) as f64 / 100.0);
        Rectangle::new([(0.0, a), (1.0, b)], w_fill(a).filled())
    }))
    .map_err(|e| draw_err(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(16)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..n as f64, 0.0..n as f64)
        .map_err(|e| draw_err(path, e))?;
    let label = |v: &f64| -> String {
        let i = v.floor() as usize;
        if (*v - i as f64 - 0.5).abs() < 1e-9 && i < n { names[i].to_string() } else { String::new() }
    };
    let label_y = |v: &f64| -> String {
        let i = v.floor() as usize;
        if (*v - i as f64 - 0.5).abs() < 1e-9 && i < n { names[n - 1 - i].to_string() } else { String::new() }
    };
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(2 * n + 1)
        .y_labels(2 * n + 1)
        .x_label_formatter(&label)
        .y_label_formatter(&label_y)
        .x_desc("objective j (column)")
        .y_desc("row i: objective i's marginal weight")
        .draw()
        .map_err(|e| draw_err(path, e))?;
    for (i, row) in w.iter().enumerate() {
        for (j, &v) in row.iter().enumerate() {
            let y = (n - 1 - i) as f64;
            let fill = w_fill(v);
            chart
                .draw_series(std::iter::once(Rectangle::new([(j as f64, y), (j as f64 + 1.0, y + 1.0)], fill.filled())))
                .map_err(|e| draw_err(path, e))?;
            let text_color = if v > 0.55 { WHITE } else { BLACK };
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("{v:.2}"),
                    (j as f64 + 0.32, y + 0.58),
                    ("sans-serif", 18).into_font().color(&text_color),
                )))
                .map_err(|e| draw_err(path, e))?;
        }
    }
    root.present().map_err(|e| draw_err(path, e))
}

/// A value for a label: 4 significant digits, no exponent for everyday magnitudes.
fn short_value(v: f64) -> String {
    let a = v.abs();
    if a >= 1000.0 || a == 0.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.3}")
    }
}

fn radar(path: &Path, names: &[&str], runs: &[(String, Vec<f64>)]) -> Result<(), ReportError> {
    let k = names.len();
    unlink_if_link(path)?;
    let root = BitMapBackend::new(path, (700, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            if runs.len() > 1 {
                "evaluated objectives (each axis: worst run at the centre, best at the rim)"
            } else {
                "evaluated objectives of one run (nothing to scale against: the values are printed)"
            },
            ("sans-serif", 16),
        )
        .margin(30)
        .build_cartesian_2d(-1.35..1.35, -1.35..1.35)
        .map_err(|e| draw_err(path, e))?;
    let (lo, hi): (Vec<f64>, Vec<f64>) = (0..k)
        .map(|j| {
            let vals = runs.iter().map(|(_, v)| v[j]);
            (vals.clone().fold(f64::INFINITY, f64::min), vals.fold(f64::NEG_INFINITY, f64::max))
        })
        .unzip();
    let at = |j: usize, r: f64| {
        let a = std::f64::consts::FRAC_PI_2 - 2.0 * std::f64::consts::PI * j as f64 / k as f64;
        (r * a.cos(), r * a.sin())
    };
    for ring in [0.25, 0.5, 0.75, 1.0] {
        let pts: Vec<(f64, f64)> = (0..=k).map(|j| at(j % k, ring)).collect();
        chart
            .draw_series(std::iter::once(PathElement::new(pts, RGBColor(200, 200, 200))))
            .map_err(|e| draw_err(path, e))?;
    }
    for (j, name) in names.iter().enumerate() {
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(0.0, 0.0), at(j, 1.0)], RGBColor(200, 200, 200))))
            .map_err(|e| draw_err(path, e))?;
        let (x, y) = at(j, 1.15);
        let text = match runs {
            [(_, v)] => format!("{name} {}", short_value(v[j])),
            _ => name.to_string(),
        };
        chart
            .draw_series(std::iter::once(Text::new(text, (x - 0.08, y + 0.03), ("sans-serif", 18))))
            .map_err(|e| draw_err(path, e))?;
    }
    for (i, (label, v)) in runs.iter().enumerate() {
        let c = COLORS[i % COLORS.len()];
        // An axis on which every run is equal (one run: every axis) sits at mid radius.
        let r = |j: usize| if hi[j] > lo[j] { 0.1 + 0.9 * (v[j] - lo[j]) / (hi[j] - lo[j]) } else { 0.55 };
        let pts: Vec<(f64, f64)> = (0..=k).map(|j| at(j % k, r(j % k))).collect();
        chart
            .draw_series(std::iter::once(PathElement::new(pts, c.stroke_width(3))))
            .map_err(|e| draw_err(path, e))?
            .label(label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(3)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| draw_err(path, e))?;
    root.present().map_err(|e| draw_err(path, e))
}

/// Renders every figure and the table into `out`; returns the files written.
pub fn render(out: &Path, runs: &[RunData]) -> Result<Vec<PathBuf>, ReportError> {
    register_font();
    let first = runs.first().ok_or_else(|| ReportError::Input("no runs given".into()))?;
    if runs.iter().any(|r| r.env != first.env) {
        return Err(ReportError::Input("all runs of one report must be on the same env".into()));
    }
    std::fs::create_dir_all(out).map_err(|e| ReportError::Input(format!("{}: {e}", out.display())))?;
    let kind = first.env;
    let objectives = kind.objectives();
    let names: Vec<&str> = objectives.iter().map(|o| o.label).collect();
    let mut written = Vec::new();

    // Learning curves: one figure per objective, stacked in one image would need subplots;
    // one PNG per objective keeps each readable.
    for o in objectives {
        let path = out.join(format!("curve_{}.png", o.name));
        let lines: Vec<(String, Vec<(f64, f64)>)> = runs
            .iter()
            .map(|r| (format!("{} ({})", r.name, r.algo), series(r, |m| m["objectives"][o.name].as_f64())))
            .collect();
        // The long name from the robot file when it fits the title (table.md's foot has them all).
        let named =
            if o.description.len() <= 40 { format!("{}: {}", o.label, o.description) } else { o.label.to_string() };
        let title = format!(
            "{named} ({:?}) of the training episodes (stochastic policy) per update, {}",
            o.metric,
            kind.gym_id()
        );
        line_chart(&path, &title, &lines, o.label)?;
        written.push(path);
    }
    // ppo-pref: the learning curve per preference, one figure per run and objective, a line
    // per cell of the simplex (the episodes whose preference weighs objective i most).
    for r in runs {
        if !r.metrics.iter().any(|m| m["pref_cells"].is_object()) {
            continue;
        }
        for o in objectives {
            let lines: Vec<(String, Vec<(f64, f64)>)> = objectives
                .iter()
                .map(|c| {
                    let pts = series(r, |m| m["pref_cells"][c.name]["objectives"][o.name].as_f64());
                    (format!("w_{} largest", c.label), pts)
                })
                .collect();
            let path = out.join(format!("pref_cells_{}_{}.png", r.name, o.name));
            let title =
                format!("{} of the training episodes per preference cell (stochastic policy), {}", o.label, r.name);
            line_chart(&path, &title, &lines, o.label)?;
            written.push(path);
        }
    }
    let mut dr_lines = Vec::new();
    for r in runs {
        let Some(last) = r.metrics.last() else { continue };
        let Some(w) = last["w"].as_array() else { continue };
        let w: Vec<Vec<f64>> = w
            .iter()
            .map(|row| row.as_array().map(|x| x.iter().filter_map(|v| v.as_f64()).collect()).unwrap_or_default())
            .collect();
        let path = out.join(format!("w_{}.png", r.name));
        heatmap(&path, &format!("W after {} updates ({})", r.metrics.len(), r.algo), &names, &w)?;
        written.push(path);
        let n = names.len();
        let mut lines = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let pts = series(r, |m| m["w"][i][j].as_f64());
                if pts.iter().any(|p| p.1 > 1e-6) {
                    lines.push((format!("w[{},{}]", names[i], names[j]), pts));
                }
            }
        }
        let path = out.join(format!("w_entries_{}.png", r.name));
        line_chart(&path, &format!("W's non-zero entries over training, {}", r.name), &lines, "w_ij")?;
        written.push(path);
        let dr = series(r, |m| m["delta_r"].as_f64());
        if !dr.is_empty() {
            dr_lines.push((r.name.clone(), dr));
        }
    }
    if !dr_lines.is_empty() {
        let path = out.join("delta_r.png");
        line_chart(&path, "Delta_r (maximal relative improvement) over training", &dr_lines, "Delta_r")?;
        written.push(path);
    }
    // Methods in order of first appearance; each pools the evaluation episodes of its runs.
    let mut methods: Vec<(String, Vec<&RunData>)> = Vec::new();
    for r in runs {
        match methods.iter_mut().find(|(m, _)| *m == r.method) {
            Some((_, rs)) => rs.push(r),
            None => methods.push((r.method.clone(), vec![r])),
        }
    }
    let pooled: Vec<(String, usize, crate::env::rollout::RolloutSummary)> = methods
        .iter()
        .map(|(m, rs)| {
            let episodes = rs.iter().flat_map(|r| r.eval.episodes.iter().cloned()).collect();
            let summary = crate::env::rollout::RolloutSummary { env: kind, episodes, env_steps: 0, seconds: 0.0 };
            (m.clone(), rs.len(), summary)
        })
        .collect();
    let evals: Vec<(String, Vec<f64>)> = pooled
        .iter()
        .map(|(m, _, s)| (m.clone(), s.objectives().into_iter().map(|(_, ms)| ms.mean).collect()))
        .collect();
    {
        let path = out.join("radar.png");
        radar(&path, &names, &evals)?;
        written.push(path);
    }
    let mut md = format!(
        "# {} : evaluated objectives per run\n\nDeterministic policy through mow-policy, {} episodes per run.\n\n| run | algorithm |",
        kind.gym_id(),
        first.eval.episodes.len()
    );
    for o in objectives {
        md += &format!(" {} ({:?}) |", o.label, o.metric);
    }
    md += "\n|---|---|";
    md += &"---|".repeat(objectives.len());
    md += "\n";
    for r in runs {
        md += &format!("| {} | {} |", r.name, r.algo);
        for (_, ms) in r.eval.objectives() {
            md += &format!(" {:.3} +- {:.3} |", ms.mean, ms.std);
        }
        md += "\n";
    }
    md += "\nPer method (the episodes of all its runs pooled; as the paper's Tables I and II):\n\n| method | runs | episodes |";
    for o in objectives {
        md += &format!(" {} ({:?}) |", o.label, o.metric);
    }
    md += "\n|---|---|---|";
    md += &"---|".repeat(objectives.len());
    md += "\n";
    for (m, n_runs, summary) in &pooled {
        md += &format!("| {m} | {n_runs} | {} |", summary.episodes.len());
        for (_, ms) in summary.objectives() {
            md += &format!(" {:.3} +- {:.3} |", ms.mean, ms.std);
        }
        md += "\n";
    }
    md += &format!("\n{}\n", objective_legend(kind));
    let path = out.join("table.md");
    crate::run::write_atomically(&path, md.as_bytes()).map_err(|e| ReportError::Input(e.to_string()))?;
    written.push(path);
    Ok(written)
}

/// A 2-D projection of objective vectors: one marker per point, a colour per group (a method),
/// its points labelled `group` in the legend; `front` (if any) is drawn as a line through the
/// given points in order.
pub fn scatter(
    path: &Path,
    title: &str,
    (x_label, y_label): (&str, &str),
    groups: &[(String, Vec<(f64, f64)>)],
    front: &[(f64, f64)],
) -> Result<(), ReportError> {
    register_font();
    let all: Vec<(f64, f64)> = groups.iter().flat_map(|(_, p)| p.iter().copied()).collect();
    let (mut x0, mut x1, y0, y1) = bounds(&all);
    let pad = 0.05 * (x1 - x0);
    (x0, x1) = (x0 - pad, x1 + pad);
    unlink_if_link(path)?;
    let root = BitMapBackend::new(path, (900, 640)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| draw_err(path, e))?;
    chart.configure_mesh().x_desc(x_label).y_desc(y_label).draw().map_err(|e| draw_err(path, e))?;
    if front.len() > 1 {
        chart
            .draw_series(LineSeries::new(front.iter().copied(), BLACK.mix(0.4).stroke_width(1)))
            .map_err(|e| draw_err(path, e))?;
    }
    for (i, (label, pts)) in groups.iter().enumerate() {
        let c = COLORS[i % COLORS.len()];
        let shape = i / COLORS.len();
        let series: Vec<DynElement<'static, BitMapBackend, (f64, f64)>> = pts
            .iter()
            .map(|&p| match shape {
                0 => Circle::new(p, 5, c.filled()).into_dyn(),
                1 => TriangleMarker::new(p, 6, c.filled()).into_dyn(),
                _ => Cross::new(p, 5, c.stroke_width(2)).into_dyn(),
            })
            .collect();
        // The legend shows each group's own marker (colour and shape).
        chart.draw_series(series).map_err(|e| draw_err(path, e))?.label(label.clone()).legend(
            move |(x, y)| -> DynElement<'static, BitMapBackend, (i32, i32)> {
                match shape {
                    0 => Circle::new((x + 10, y), 5, c.filled()).into_dyn(),
                    1 => TriangleMarker::new((x + 10, y), 6, c.filled()).into_dyn(),
                    _ => Cross::new((x + 10, y), 5, c.stroke_width(2)).into_dyn(),
                }
            },
        );
    }
    // The legend goes into the corner of the plot that holds the fewest points (ties: upper
    // right), so that it hides as little of the data as it can.
    let in_corner = |right: bool, upper: bool| {
        all.iter()
            .filter(|&&(x, y)| {
                let fx = (x - x0) / (x1 - x0).max(f64::MIN_POSITIVE);
                let fy = (y - y0) / (y1 - y0).max(f64::MIN_POSITIVE);
                (if right { fx >= 0.55 } else { fx <= 0.45 }) && (if upper { fy >= 0.5 } else { fy <= 0.5 })
            })
            .count()
    };
    let corners = [
        (in_corner(true, true), SeriesLabelPosition::UpperRight),
        (in_corner(false, true), SeriesLabelPosition::UpperLeft),
        (in_corner(false, false), SeriesLabelPosition::LowerLeft),
        (in_corner(true, false), SeriesLabelPosition::LowerRight),
    ];
    let position = corners.into_iter().fold(None, |best: Option<(usize, SeriesLabelPosition)>, c| match best {
        Some(b) if b.0 <= c.0 => Some(b),
        _ => Some(c),
    });
    chart
        .configure_series_labels()
        .position(position.map_or(SeriesLabelPosition::UpperRight, |p| p.1))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(|e| draw_err(path, e))?;
    root.present().map_err(|e| draw_err(path, e))
}

/// One row of [`interval_rows`]: a method's estimate with its interval; `prominent` rows (the
/// paper's methods) are drawn in colour, the others in grey.
pub struct IntervalRow {
    pub label: String,
    pub estimate: f64,
    pub low: f64,
    pub high: f64,
    pub prominent: bool,
}

/// A PNG with one row per method: its estimate as a dot and its interval as a bar (e.g. the
/// per-seed HV's IQM and 95% interval), so that overlapping intervals are seen at a glance.
pub fn interval_rows(path: &Path, title: &str, x_label: &str, rows: &[IntervalRow]) -> Result<(), ReportError> {
    register_font();
    let xs: Vec<f64> = rows.iter().flat_map(|r| [r.low, r.high, r.estimate]).filter(|x| x.is_finite()).collect();
    let (mut x0, mut x1) = xs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
    if !(x0.is_finite() && x1.is_finite()) {
        (x0, x1) = (0.0, 1.0);
    }
    let pad = 0.05 * (x1 - x0).max(1e-9);
    let n = rows.len().max(1) as f64;
    unlink_if_link(path)?;
    let root = BitMapBackend::new(path, (900, (120 + 28 * rows.len()) as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
    let labels: Vec<String> = rows.iter().map(|r| r.label.clone()).collect();
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(190)
        .build_cartesian_2d((x0 - pad)..(x1 + pad), -0.5..(n - 0.5))
        .map_err(|e| draw_err(path, e))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_labels(rows.len().max(1))
        .y_label_formatter(&|y| {
            let i = y.round();
            if (y - i).abs() < 1e-6 && i >= 0.0 {
                labels.get(i as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .draw()
        .map_err(|e| draw_err(path, e))?;
    let grey = RGBColor(160, 160, 160);
    for (i, r) in rows.iter().enumerate() {
        let y = i as f64;
        let c = if r.prominent { COLORS[i % COLORS.len()] } else { grey };
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(r.low, y), (r.high, y)], c.stroke_width(3))))
            .map_err(|e| draw_err(path, e))?;
        chart
            .draw_series(std::iter::once(Circle::new((r.estimate, y), 5, c.filled())))
            .map_err(|e| draw_err(path, e))?;
    }
    root.present().map_err(|e| draw_err(path, e))
}

/// How [`interval_scatter`] draws a point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PointKind {
    /// One of the paper's methods: in colour, with its intervals as bars, in the legend.
    Method,
    /// A member of the linear front: a hollow black square, no bars.
    Front,
    /// Any other method (a probe): a small grey dot.
    Probe,
}

/// One point of [`interval_scatter`]: the estimates and intervals on the two axes.
pub struct IntervalPoint {
    pub label: String,
    pub x: (f64, f64, f64),
    pub y: (f64, f64, f64),
    pub kind: PointKind,
}

/// A 2-D projection of method estimates (e.g. IQMs) with their 95% intervals as a cross of
/// bars: the paper's methods in colour, the linear front's members as hollow squares (not
/// joined: a 5-D front's projection is no curve), the probes in grey.
pub fn interval_scatter(
    path: &Path,
    title: &str,
    (x_label, y_label): (&str, &str),
    points: &[IntervalPoint],
) -> Result<(), ReportError> {
    register_font();
    let all: Vec<(f64, f64)> = points.iter().flat_map(|p| [(p.x.1, p.y.1), (p.x.2, p.y.2), (p.x.0, p.y.0)]).collect();
    let (mut x0, mut x1, y0, y1) = bounds(&all);
    let pad = 0.05 * (x1 - x0);
    (x0, x1) = (x0 - pad, x1 + pad);
    unlink_if_link(path)?;
    let root = BitMapBackend::new(path, (900, 640)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| draw_err(path, e))?;
    chart.configure_mesh().x_desc(x_label).y_desc(y_label).draw().map_err(|e| draw_err(path, e))?;
    let grey = RGBColor(170, 170, 170);
    for p in points.iter().filter(|p| p.kind == PointKind::Probe) {
        chart
            .draw_series(std::iter::once(Circle::new((p.x.0, p.y.0), 3, grey.filled())))
            .map_err(|e| draw_err(path, e))?;
    }
    let front: Vec<(f64, f64)> = points.iter().filter(|p| p.kind == PointKind::Front).map(|p| (p.x.0, p.y.0)).collect();
    if !front.is_empty() {
        chart
            .draw_series(front.iter().map(|&(x, y)| {
                let (dx, dy) = (0.006 * (x1 - x0), 0.008 * (y1 - y0));
                Rectangle::new([(x - dx, y - dy), (x + dx, y + dy)], BLACK.stroke_width(2))
            }))
            .map_err(|e| draw_err(path, e))?
            .label("linear front (means)")
            .legend(|(x, y)| Rectangle::new([(x + 5, y - 5), (x + 15, y + 5)], BLACK.stroke_width(2)));
    }
    for (i, p) in points.iter().filter(|p| p.kind == PointKind::Method).enumerate() {
        let c = COLORS[i % COLORS.len()];
        let bars = vec![
            PathElement::new(vec![(p.x.1, p.y.0), (p.x.2, p.y.0)], c.stroke_width(2)),
            PathElement::new(vec![(p.x.0, p.y.1), (p.x.0, p.y.2)], c.stroke_width(2)),
        ];
        chart.draw_series(bars).map_err(|e| draw_err(path, e))?;
        chart
            .draw_series(std::iter::once(Circle::new((p.x.0, p.y.0), 6, c.filled())))
            .map_err(|e| draw_err(path, e))?
            .label(p.label.clone())
            .legend(move |(x, y)| Circle::new((x + 10, y), 5, c.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.3))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| draw_err(path, e))?;
    root.present().map_err(|e| draw_err(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_ticks_read_as_steps_and_lines_get_distinct_colours() {
        assert_eq!(steps_label(5000.0), "5k");
        assert_eq!(steps_label(0.0), "0");
        assert_eq!(steps_label(1_500_000.0), "1.5M");
        assert_eq!(steps_label(49_152.0), "49.2k");
        for n in [3, 8, 12, 25] {
            let colours: Vec<RGBColor> = (0..n).map(|i| line_color(i, n)).collect();
            for a in 0..n {
                for b in 0..a {
                    assert_ne!(colours[a], colours[b], "{n} lines: {a} and {b}");
                }
            }
        }
        assert_eq!(short_value(943.66), "943.7");
        assert_eq!(short_value(-0.1234), "-0.123");
        assert_eq!(short_value(157_612.4), "157612");
    }
}
