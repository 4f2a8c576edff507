//! `facegen plot`: figures of a model, as PNG and SVG (plotters).
//!
//! - `displacement`: per training sequence, the frame-to-frame displacement
//!   `|m_t - m_{t-1}|` (Euclidean norm over all 3V coordinates of the facial motion, data units)
//!   and the cumulative displacement `q_t` (Eq. 3, Fig. 1), over time in seconds.
//! - `timing`: the timing curves `u(\tau)` (phase over normalized time) the model keeps per cell.
//! - `style_vectors`, `expression_vectors`: the rows of the motion decomposition's style and
//!   expression factors as grouped bars, one bar per person / expression type for each component
//!   (Fig. 4).
//!
//! Text is laid out with a font file registered at run time: `FACEGEN_FONT`, or
//! `DejaVuSans.ttf` where Debian's `fonts-dejavu-core` puts it.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use facegen_core::estimate::observe;
use facegen_core::{Mix, Model, Synthesis};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use crate::cli::PlotArgs;

/// Where Debian's `fonts-dejavu-core` installs `DejaVuSans.ttf`.
const DEFAULT_FONT: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
const FONT: &str = "sans-serif";

pub fn run(args: &PlotArgs) -> Result<()> {
    let model = super::load_model(&args.model)?;
    register_font()?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let sequences = displacement_data(&model, args.data.as_deref())?;
    let source = if args.data.is_some() {
        "data, head motion removed"
    } else {
        "model reconstruction"
    };
    write_figure(
        &args.out,
        "displacement",
        (1600, 650),
        &displacement_panels(&sequences, source),
    )?;
    write_figure(&args.out, "timing", (900, 650), &[timing_panel(&model)])?;
    let motion = model.motion_decomposition();
    let style = factor_panel(
        "Style vectors (rows of S)",
        &motion.style,
        motion.ranks[0],
        model.persons(),
    );
    write_figure(&args.out, "style_vectors", (900, 650), &[style])?;
    let expression = factor_panel(
        "Expression vectors (rows of E)",
        &motion.expression,
        motion.ranks[1],
        model.expressions(),
    );
    write_figure(&args.out, "expression_vectors", (900, 650), &[expression])?;
    println!(
        "wrote displacement, timing, style_vectors and expression_vectors (.png and .svg) to {}",
        args.out.display()
    );
    Ok(())
}

/// Fig. 1: frame-to-frame and cumulative displacement over time.
fn displacement_panels(sequences: &[Displacement], source: &str) -> [Panel; 2] {
    [
        Panel {
            title: format!("Frame-to-frame displacement ({source})"),
            x: "time (s)".into(),
            y: "|m_t - m_(t-1)| (data units)".into(),
            series: sequences
                .iter()
                .map(|s| s.with_points(s.steps.clone()))
                .collect(),
            bars: false,
            legend: SeriesLabelPosition::UpperRight,
        },
        Panel {
            title: "Cumulative displacement q_t (Eq. 3)".into(),
            x: "time (s)".into(),
            y: "q_t (data units)".into(),
            series: sequences
                .iter()
                .map(|s| s.with_points(s.cumulative.clone()))
                .collect(),
            bars: false,
            legend: SeriesLabelPosition::UpperLeft,
        },
    ]
}

/// The timing curve `u(tau)` of every cell.
fn timing_panel(model: &Model) -> Panel {
    Panel {
        title: "Timing curves u(tau)".into(),
        x: "normalized time tau".into(),
        y: "phase u".into(),
        series: cells(model)
            .map(|(p, e)| {
                let curve = model.timing(p, e);
                let points = (0..=200)
                    .map(|i| f64::from(i) / 200.0)
                    .map(|t| (t, curve.phase_at(t)))
                    .collect();
                Series::cell(model, p, e, points)
            })
            .collect(),
        bars: false,
        legend: SeriesLabelPosition::LowerRight,
    }
}

/// Fig. 4: the rows of a factor matrix (`rank` columns), one bar group per component.
fn factor_panel(title: &str, factor: &[f64], rank: usize, names: &[String]) -> Panel {
    Panel {
        title: title.into(),
        x: "component".into(),
        y: "value".into(),
        series: factor
            .chunks_exact(rank)
            .zip(names)
            .enumerate()
            .map(|(i, (row, name))| Series {
                label: name.clone(),
                color: color(i),
                dash: 0,
                points: row
                    .iter()
                    .enumerate()
                    .map(|(c, &v)| ((c + 1) as f64, v))
                    .collect(),
            })
            .collect(),
        bars: true,
        legend: SeriesLabelPosition::UpperRight,
    }
}

fn cells(model: &Model) -> impl Iterator<Item = (usize, usize)> + '_ {
    (0..model.persons().len())
        .flat_map(move |p| (0..model.expressions().len()).map(move |e| (p, e)))
}

/// Registers the font plotters lays text out with (PNG and SVG alike).
fn register_font() -> Result<()> {
    let path =
        std::env::var_os("FACEGEN_FONT").map_or_else(|| PathBuf::from(DEFAULT_FONT), PathBuf::from);
    let bytes = std::fs::read(&path).map_err(|e| {
        anyhow!(
            "figures need a TrueType font for their text; cannot read {}: {e} (on Debian: apt-get install \
             fonts-dejavu-core, or set FACEGEN_FONT to a .ttf file)",
            path.display()
        )
    })?;
    // plotters keeps fonts for the life of the process.
    let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
    plotters::style::register_font(FONT, FontStyle::Normal, bytes).map_err(|_| {
        anyhow!(
            "{} is not a usable TrueType / OpenType font",
            path.display()
        )
    })
}

/// One sequence's displacement curves.
struct Displacement {
    label: String,
    color: RGBColor,
    dash: usize,
    steps: Vec<(f64, f64)>,
    cumulative: Vec<(f64, f64)>,
}

impl Displacement {
    fn with_points(&self, points: Vec<(f64, f64)>) -> Series {
        Series {
            label: self.label.clone(),
            color: self.color,
            dash: self.dash,
            points,
        }
    }
}

/// Frame-to-frame and cumulative displacement of every cell: of the model's reconstruction, or
/// of the real sequences in `data` observed through the model's training stages.
fn displacement_data(model: &Model, data: Option<&Path>) -> Result<Vec<Displacement>> {
    let curves = |label: String, p: usize, e: usize, motion: &[f32], frames: usize| {
        // Each cell's own rate: a 60 fps take's frames are half as far apart in time.
        let fps = f64::from(model.cell_fps(p, e));
        let n = motion.len() / frames;
        let mut steps = Vec::with_capacity(frames);
        let mut cumulative = vec![(0.0, 0.0)];
        let mut q = 0.0;
        for t in 1..frames {
            let d: f64 = motion[(t - 1) * n..t * n]
                .iter()
                .zip(&motion[t * n..(t + 1) * n])
                .map(|(a, b)| f64::from(b - a).powi(2))
                .sum::<f64>()
                .sqrt();
            q += d;
            steps.push((t as f64 / fps, d));
            cumulative.push((t as f64 / fps, q));
        }
        Displacement {
            label,
            color: color(p),
            dash: e % 3,
            steps,
            cumulative,
        }
    };
    let label = |p: usize, e: usize| format!("{} / {}", model.persons()[p], model.expressions()[e]);
    let mut out = Vec::new();
    match data {
        None => {
            for (p, e) in cells(model) {
                let frames = model.frame_count(p, e);
                let synth = model
                    .synthesize(&Synthesis {
                        from: Mix::cell(model, p, e),
                        to: None,
                        frames,
                        timing: None,
                        head_motion: false,
                    })
                    .context("synthesis failed")?;
                out.push(curves(label(p, e), p, e, &synth.positions, frames));
            }
        }
        Some(dir) => {
            let dataset = super::read_dataset(dir)?;
            for (p, person) in model.persons().iter().enumerate() {
                let found: Vec<(usize, &facegen_core::Sequence)> = model
                    .expressions()
                    .iter()
                    .enumerate()
                    .filter_map(|(e, name)| dataset.sequence(person, name).map(|s| (e, s)))
                    .collect();
                if found.is_empty() {
                    eprintln!(
                        "{}: no sequences of {person}, left out of the displacement figure",
                        dir.display()
                    );
                    continue;
                }
                let refs: Vec<&facegen_core::Sequence> = found.iter().map(|(_, s)| *s).collect();
                let observed = observe(model, &refs).with_context(|| {
                    format!("cannot process {person}'s sequences in {}", dir.display())
                })?;
                for ((e, _), o) in found.iter().zip(&observed.sequences) {
                    out.push(curves(label(p, *e), p, *e, &o.motion, o.frames));
                }
            }
            if out.is_empty() {
                bail!(
                    "{}: none of the model's persons and expressions are in this dataset",
                    dir.display()
                );
            }
        }
    }
    Ok(out)
}

/// A line: colour per person (or type), dash pattern per expression type.
struct Series {
    label: String,
    color: RGBColor,
    /// 0 solid, 1 dashed, 2 dotted.
    dash: usize,
    points: Vec<(f64, f64)>,
}

impl Series {
    fn cell(model: &Model, p: usize, e: usize, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: format!("{} / {}", model.persons()[p], model.expressions()[e]),
            color: color(p),
            dash: e % 3,
            points,
        }
    }
}

struct Panel {
    title: String,
    x: String,
    y: String,
    series: Vec<Series>,
    /// Grouped bars over integer x (one group per component) instead of lines.
    bars: bool,
    legend: SeriesLabelPosition,
}

fn color(i: usize) -> RGBColor {
    const COLORS: [RGBColor; 8] = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(255, 127, 14),
        RGBColor(23, 190, 207),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
    ];
    COLORS[i % COLORS.len()]
}

/// `dir/name.png` and `dir/name.svg`, each written to a temporary file and renamed into place.
fn write_figure(dir: &Path, name: &str, size: (u32, u32), panels: &[Panel]) -> Result<()> {
    let png = dir.join(format!("{name}.png"));
    let partial = dir.join(format!(".{name}.partial.png"));
    let drawn = (|| -> Result<()> {
        let root = BitMapBackend::new(&partial, size).into_drawing_area();
        draw(&root, panels)?;
        root.present().map_err(|e| anyhow!("{e}"))
    })();
    if let Err(e) =
        drawn.and_then(|()| std::fs::rename(&partial, &png).map_err(anyhow::Error::from))
    {
        let _ = std::fs::remove_file(&partial);
        return Err(e.context(format!("cannot write {}", png.display())));
    }
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        draw(&root, panels)?;
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    let path = dir.join(format!("{name}.svg"));
    facegen_core::fs::write_atomically(&path, |w| w.write_all(svg.as_bytes()))
        .with_context(|| format!("cannot write {}", path.display()))
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, panels: &[Panel]) -> Result<()> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing failed: {e}");
    root.fill(&WHITE).map_err(err)?;
    for (area, panel) in root.split_evenly((1, panels.len())).iter().zip(panels) {
        let (x0, x1, y0, y1) = bounds(panel);
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, (FONT, 22))
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(72)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        let decimals = label_decimals(y1 - y0);
        let y_format = move |v: &f64| {
            let text = format!("{v:.decimals$}");
            if text.trim_start_matches(['-', '0', '.']).is_empty() {
                format!("{:.decimals$}", 0.0)
            } else {
                text
            }
        };
        let x_format = |v: &f64| {
            if panel.bars {
                format!("{v:.0}")
            } else {
                format!("{v:.1}")
            }
        };
        let mut mesh = chart.configure_mesh();
        mesh.x_desc(panel.x.as_str())
            .y_desc(panel.y.as_str())
            .y_label_formatter(&y_format)
            .x_label_formatter(&x_format)
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 17))
            .light_line_style(RGBColor(235, 235, 235));
        if panel.bars {
            // One tick per component.
            mesh.x_labels(((x1 - x0).round() as usize).max(1))
                .disable_x_mesh();
        }
        mesh.draw().map_err(err)?;
        let groups = panel.series.len().max(1) as f64;
        for (k, s) in panel.series.iter().enumerate() {
            let style = s.color.stroke_width(2);
            let color = s.color;
            let dash = s.dash;
            let bars = panel.bars;
            let legend = move |(x, y): (i32, i32)| -> DynElement<'static, DB, (i32, i32)> {
                match (bars, dash) {
                    (true, _) => {
                        Rectangle::new([(x, y - 6), (x + 16, y + 6)], color.filled()).into_dyn()
                    }
                    (false, 0) => {
                        PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(2))
                            .into_dyn()
                    }
                    (false, 1) => DashedPathElement::new(
                        vec![(x, y), (x + 24, y)],
                        6,
                        4,
                        color.stroke_width(2),
                    )
                    .into_dyn(),
                    (false, _) => DashedPathElement::new(
                        vec![(x, y), (x + 24, y)],
                        2,
                        3,
                        color.stroke_width(2),
                    )
                    .into_dyn(),
                }
            };
            let points = s.points.iter().copied();
            let drawn = if panel.bars {
                // Bar k of each group: a slice of [x - 0.4, x + 0.4].
                let width = 0.8 / groups;
                let left = move |x: f64| x - 0.4 + k as f64 * width;
                chart.draw_series(points.map(|(x, y)| {
                    Rectangle::new([(left(x), 0.0), (left(x) + 0.9 * width, y)], color.filled())
                }))
            } else {
                match s.dash {
                    0 => chart.draw_series(LineSeries::new(points, style)),
                    1 => chart.draw_series(DashedLineSeries::new(points, 8, 5, style)),
                    _ => chart.draw_series(DashedLineSeries::new(points, 2, 4, style)),
                }
            }
            .map_err(err)?;
            drawn.label(s.label.as_str()).legend(legend);
        }
        chart
            .configure_series_labels()
            .position(panel.legend.clone())
            .label_font((FONT, 14))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

/// Data range of a panel with a little margin.
fn bounds(panel: &Panel) -> (f64, f64, f64, f64) {
    let pts = || panel.series.iter().flat_map(|s| s.points.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in pts() {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0 > x1 {
        return (0.0, 1.0, 0.0, 1.0);
    }
    let pad = |a: f64, b: f64, f: f64| {
        let span = (b - a).abs().max(1e-9);
        (a - f * span, b + f * span)
    };
    if panel.bars {
        // Integer groups with room for the legend above the bars, and the zero line in view.
        let (y0, y1) = (y0.min(0.0), y1.max(0.0));
        let span = (y1 - y0).max(1e-9);
        return (x0 - 0.5, x1 + 0.5, y0 - 0.05 * span, y1 + 0.45 * span);
    }
    let (x0, x1) = (x0, x1.max(x0 + 1e-9));
    let (y0, y1) = pad(y0, y1, 0.08);
    (x0, x1, y0, y1)
}

/// Decimals that tell tick labels over a span apart.
fn label_decimals(span: f64) -> usize {
    let magnitude = span.abs().max(1e-12).log10().floor();
    (1.0 - magnitude).clamp(0.0, 6.0) as usize
}
