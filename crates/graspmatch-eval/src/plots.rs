//! The paper's Fig. 3 / Fig. 4 layout as PNG and SVG: graspable feature score against the
//! quality metric (good green, bad red, colliding at −1), and the share of bad and of good
//! grasps above each score threshold. Text is drawn with a bundled font (DejaVu Sans,
//! `assets/fonts`), so no system font library is needed.

use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::metrics::{Scored, above_threshold_curves};

static FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// Errors of plotting: the message of the drawing backend or the encoder.
#[derive(Debug, thiserror::Error)]
#[error("{path}: cannot draw the plot: {what}")]
pub struct PlotError {
    /// The file being written.
    pub path: std::path::PathBuf,
    /// What failed.
    pub what: String,
}

fn register_font() -> bool {
    static OK: OnceLock<bool> = OnceLock::new();
    *OK.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok()
    })
}

const GOOD: RGBColor = RGBColor(30, 150, 60);
const BAD: RGBColor = RGBColor(210, 40, 40);

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    s: &[Scored],
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let (top, rest) = root.split_vertically(40);
    top.titled(title, ("sans-serif", 22)).map_err(e)?;
    let panels = rest.split_evenly((1, 3));
    // (a) score against quality.
    let max_q = s
        .iter()
        .map(|x| x.quality)
        .fold(20.0f32, f32::max)
        .min(100.0) as f64;
    let mut c = ChartBuilder::on(&panels[0])
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .caption("score against grasp quality", ("sans-serif", 16))
        .build_cartesian_2d(-3.0..max_q + 2.0, -0.02..1.02)
        .map_err(e)?;
    c.configure_mesh()
        .x_desc("quality metric (energy; -1 colliding; <= 10 good)")
        .y_desc("graspable feature score")
        .label_style(("sans-serif", 12))
        .axis_desc_style(("sans-serif", 13))
        .draw()
        .map_err(e)?;
    for (good, color, name) in [(false, BAD, "bad"), (true, GOOD, "good")] {
        c.draw_series(
            s.iter()
                .filter(|x| x.good == good)
                .map(|x| Circle::new((x.quality as f64, x.score), 2, color.mix(0.6).filled())),
        )
        .map_err(e)?
        .label(name)
        .legend(move |(x, y)| Circle::new((x, y), 4, color.filled()));
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(e)?;
    // (b, c) the share above each threshold.
    let curves = above_threshold_curves(s);
    for (panel, good, color, what) in [
        (&panels[1], false, BAD, "bad"),
        (&panels[2], true, GOOD, "good"),
    ] {
        let mut c = ChartBuilder::on(panel)
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .caption(format!("{what} grasps above threshold"), ("sans-serif", 16))
            .build_cartesian_2d(0.0..1.0, 0.0..100.0)
            .map_err(e)?;
        c.configure_mesh()
            .x_desc("score threshold")
            .y_desc(format!("% of {what} grasps with score >= threshold"))
            .label_style(("sans-serif", 12))
            .axis_desc_style(("sans-serif", 13))
            .draw()
            .map_err(e)?;
        c.draw_series(LineSeries::new(
            curves
                .iter()
                .map(|&(t, b, g)| (t, 100.0 * if good { g } else { b })),
            color.stroke_width(2),
        ))
        .map_err(e)?;
    }
    root.present().map_err(e)
}

/// Writes the figure of `samples` with `title` to `stem.png` and `stem.svg`.
pub fn write_figure(stem: &Path, title: &str, samples: &[Scored]) -> Result<(), PlotError> {
    write_png_and_svg(
        stem,
        (1500, 500),
        |r| draw(r, title, samples),
        |r| draw(r, title, samples),
    )
}

/// Draws a `w` × `h` figure twice, with `bitmap` to `stem.png` and with `svg` to
/// `stem.svg` (the same drawing code, instantiated for each backend), both atomically.
fn write_png_and_svg(
    stem: &Path,
    (w, h): (u32, u32),
    bitmap: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<(), String>,
    svg: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<(), String>,
) -> Result<(), PlotError> {
    let png = stem.with_extension("png");
    let err = |p: &Path, what: String| PlotError {
        path: p.to_path_buf(),
        what,
    };
    if !register_font() {
        return Err(err(&png, "the bundled font could not be loaded".into()));
    }
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        bitmap(&root).map_err(|m| err(&png, m))?;
    }
    let img = graspmatch_render::RgbImage::from_raw(w, h, buf)
        .ok_or_else(|| err(&png, "bad buffer".into()))?;
    graspmatch_render::write_png(&img, &png).map_err(|e| err(&png, e.to_string()))?;
    let svg_path = stem.with_extension("svg");
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, (w, h)).into_drawing_area();
        svg(&root).map_err(|m| err(&svg_path, m))?;
    }
    write_atomic_with(&svg_path, |tmp| {
        std::fs::write(tmp, text.as_bytes()).map_err(|e| e.to_string())
    })
}

/// A line chart of several named series `(x, y)` against the same axes, to `stem.png` and
/// `stem.svg` (the database-size and pruning experiments).
pub fn write_lines(
    stem: &Path,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    log_x: bool,
    series: &[(String, Vec<(f64, f64)>)],
) -> Result<(), PlotError> {
    let xs = series.iter().flat_map(|s| s.1.iter().map(|p| p.0));
    let ys = series.iter().flat_map(|s| s.1.iter().map(|p| p.1));
    let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    let (y0, y1) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
        (a.min(y), b.max(y))
    });
    if !(x0.is_finite() && y0.is_finite()) {
        return Err(PlotError {
            path: stem.with_extension("png"),
            what: "no data".into(),
        });
    }
    let tx = |x: f64| if log_x { x.max(1e-9).log10() } else { x };
    let (x0, x1) = (tx(x0), tx(x1).max(tx(x0) + 1e-9));
    let pad = 0.05 * (y1 - y0).max(1e-9);
    let colors = [
        RGBColor(40, 90, 200),
        RGBColor(210, 40, 40),
        RGBColor(30, 150, 60),
        RGBColor(130, 60, 160),
        // A fifth, so that a reliability plot's five curves (the diagonal and four scores)
        // are told apart.
        RGBColor(230, 140, 20),
    ];
    let bounds = (x0, x1, y0 - pad, y1 + pad);
    write_png_and_svg(
        stem,
        (800, 500),
        |r| lines(r, title, x_desc, y_desc, log_x, bounds, series, &colors),
        |r| lines(r, title, x_desc, y_desc, log_x, bounds, series, &colors),
    )
}

#[allow(clippy::too_many_arguments)]
fn lines<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    log_x: bool,
    (x0, x1, y0, y1): (f64, f64, f64, f64),
    series: &[(String, Vec<(f64, f64)>)],
    colors: &[RGBColor],
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let mut c = ChartBuilder::on(root)
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .caption(title, ("sans-serif", 20))
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    let fmt = move |x: &f64| {
        if log_x {
            format!("{:.0}", 10f64.powf(*x))
        } else {
            format!("{x:.2}")
        }
    };
    c.configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_label_formatter(&fmt)
        .label_style(("sans-serif", 12))
        .axis_desc_style(("sans-serif", 14))
        .draw()
        .map_err(e)?;
    for (i, (name, pts)) in series.iter().enumerate() {
        let color = colors[i % colors.len()];
        let tx = |x: f64| if log_x { x.max(1e-9).log10() } else { x };
        c.draw_series(LineSeries::new(
            pts.iter().map(|&(x, y)| (tx(x), y)),
            color.stroke_width(2),
        ))
        .map_err(e)?
        .label(name.clone())
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        c.draw_series(
            pts.iter()
                .map(|&(x, y)| Circle::new((tx(x), y), 3, color.filled())),
        )
        .map_err(e)?;
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(e)?;
    root.present().map_err(e)
}

fn write_atomic_with(
    path: &Path,
    f: impl FnOnce(&Path) -> Result<(), String>,
) -> Result<(), PlotError> {
    // The backends pick the format from the extension: the temporary file keeps it.
    let ext = path
        .extension()
        .map_or_else(String::new, |e| format!(".{}", e.to_string_lossy()));
    graspmatch_atomic::write_with(path, |tmp| {
        let with_ext = tmp.with_file_name(format!(
            "{}{ext}",
            tmp.file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
        ));
        let r = f(&with_ext)
            .map_err(std::io::Error::other)
            .and_then(|()| std::fs::rename(&with_ext, tmp));
        if r.is_err() {
            let _ = std::fs::remove_file(&with_ext);
        }
        r
    })
    .map_err(|e| PlotError {
        path: path.to_path_buf(),
        what: e.to_string(),
    })
}

fn labels_draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    pairs: &[crate::labels::LabelPair],
    agreement: &crate::labels::Agreement,
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let (top, rest) = root.split_vertically(40);
    top.titled(title, ("sans-serif", 22)).map_err(e)?;
    let panels = rest.split_evenly((1, 2));
    let mut c = ChartBuilder::on(&panels[0])
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .caption("physics against the quality metric", ("sans-serif", 16))
        .build_cartesian_2d(0.0..101.0, -0.06..1.06)
        .map_err(e)?;
    c.configure_mesh()
        .x_desc("quality metric (energy; <= 10 good)")
        .y_desc("share of physics trials held")
        .label_style(("sans-serif", 12))
        .axis_desc_style(("sans-serif", 13))
        .draw()
        .map_err(e)?;
    // Shares take few values (k of n trials): a small deterministic jitter shows the density.
    let jitter = |i: usize| ((i.wrapping_mul(2_654_435_761) % 1000) as f64 / 1000.0 - 0.5) * 0.08;
    for (good, color, name) in [(false, BAD, "metric: bad"), (true, GOOD, "metric: good")] {
        c.draw_series(
            pairs
                .iter()
                .enumerate()
                .filter(|(_, p)| p.quality >= 0.0 && p.metric_good() == good)
                .map(|(i, p)| {
                    Circle::new(
                        (p.quality as f64, p.success as f64 + jitter(i)),
                        2,
                        color.mix(0.5).filled(),
                    )
                }),
        )
        .map_err(e)?
        .label(name)
        .legend(move |(x, y)| Circle::new((x, y), 4, color.filled()));
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(e)?;

    let mut c = ChartBuilder::on(&panels[1])
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .caption("grasps held per quality bin", ("sans-serif", 16))
        .build_cartesian_2d(0.0..100.0, 0.0..100.0)
        .map_err(e)?;
    c.configure_mesh()
        .x_desc("quality metric (energy)")
        .y_desc("% of grasps held (> half the trials)")
        .label_style(("sans-serif", 12))
        .axis_desc_style(("sans-serif", 13))
        .draw()
        .map_err(e)?;
    c.draw_series(agreement.bins.iter().filter(|b| b.count > 0).map(|b| {
        let color = if b.hi <= 10.0 { GOOD } else { BAD };
        Rectangle::new(
            [
                (b.lo as f64 + 0.5, 0.0),
                (b.hi as f64 - 0.5, 100.0 * b.held_share),
            ],
            color.mix(0.7).filled(),
        )
    }))
    .map_err(e)?;
    c.draw_series(agreement.bins.iter().filter(|b| b.count > 0).map(|b| {
        Text::new(
            format!("n={}", b.count),
            (
                0.5 * (b.lo + b.hi) as f64 - 3.0,
                (100.0 * b.held_share + 4.0).min(96.0),
            ),
            ("sans-serif", 11),
        )
    }))
    .map_err(e)?;
    root.present().map_err(e)
}

/// The label-agreement figure of `pairs` (physics share held against the quality metric,
/// and the share held per quality bin) to `stem.png` and `stem.svg`.
pub fn write_label_figure(
    stem: &Path,
    title: &str,
    pairs: &[crate::labels::LabelPair],
    agreement: &crate::labels::Agreement,
) -> Result<(), PlotError> {
    write_png_and_svg(
        stem,
        (1200, 500),
        |r| labels_draw(r, title, pairs, agreement),
        |r| labels_draw(r, title, pairs, agreement),
    )
}
