//! Charts of the research tables, drawn with plotters in the bundled DejaVu Sans: the success
//! table as grouped bars with their 95 % Wilson intervals and attempts, a sweep as lines of
//! targets per strategy. Each is written as PNG or SVG (chosen by the file's extension's
//! caller), atomically.

use super::{Column, GroupRow, SweepRow};
use crate::formats::atomic::write_atomically;
use crate::formats::{FileError, FileErrorKind};
use crate::planner::{Stage, Strategy};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// The font every chart's text is set in (DejaVu Sans, see assets/fonts/LICENSE-DejaVu.txt).
const FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
const FONT: &str = "sans-serif";

const INK: RGBColor = RGBColor(30, 30, 30);
/// Stage colours as in the recordings (paths 1 blue, 2 green, 3 magenta), the whole pick grey.
pub const SERIES: [RGBColor; 4] = [
    RGBColor(40, 120, 255),
    RGBColor(40, 190, 90),
    RGBColor(230, 60, 210),
    RGBColor(90, 90, 90),
];
/// Strategy line colours: none, single/straight, zigzag/drag shades per stage.
const STRATEGY_COLOURS: [[RGBColor; 3]; 3] = [
    [
        RGBColor(150, 170, 210),
        RGBColor(40, 120, 255),
        RGBColor(10, 40, 140),
    ],
    [
        RGBColor(40, 190, 90),
        RGBColor(10, 100, 40),
        RGBColor(0, 0, 0),
    ],
    [
        RGBColor(230, 160, 220),
        RGBColor(200, 30, 180),
        RGBColor(0, 0, 0),
    ],
];

/// How a chart is written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChartFormat {
    Png,
    Svg,
}

fn register_font() {
    // Registering the same bytes again is harmless; a font that will not parse leaves text
    // out of the chart, which the tests would see.
    let _ = plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES);
}

type Drawn<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// Why a chart cannot be drawn.
#[derive(Debug, thiserror::Error)]
pub enum ChartError {
    /// The drawing backend refused (a font, the canvas).
    #[error("{0}")]
    Draw(Box<dyn std::error::Error + Send + Sync>),
    /// The PNG encoder refused.
    #[error("{0}")]
    Encode(#[from] image::ImageError),
    /// The canvas holds the wrong number of pixels.
    #[error("the canvas has the wrong size")]
    CanvasSize,
}

impl ChartError {
    fn draw(error: impl std::error::Error + Send + Sync + 'static) -> ChartError {
        ChartError::Draw(Box::new(error))
    }
}

/// Draws with `draw` on a `width` x `height` canvas and writes it to `path` as `format`.
fn write_chart(
    path: &Path,
    format: ChartFormat,
    (width, height): (u32, u32),
    draw: impl for<'a> Fn(&DrawingArea<BitMapBackend<'a>, Shift>) -> Drawn<BitMapBackend<'a>>,
    draw_svg: impl for<'a> Fn(&DrawingArea<SVGBackend<'a>, Shift>) -> Drawn<SVGBackend<'a>>,
) -> Result<(), FileError> {
    register_font();
    let failed = |error: ChartError| {
        FileError::caused_by(
            path,
            FileErrorKind::Unusable,
            "cannot draw the chart",
            error,
        )
    };
    let bytes = match format {
        ChartFormat::Png => {
            let mut pixels = vec![0u8; width as usize * height as usize * 3];
            {
                let root =
                    BitMapBackend::with_buffer(&mut pixels, (width, height)).into_drawing_area();
                draw(&root).map_err(|e| failed(ChartError::draw(e)))?;
                root.present().map_err(|e| failed(ChartError::draw(e)))?;
            }
            let image = image::RgbImage::from_raw(width, height, pixels)
                .ok_or_else(|| failed(ChartError::CanvasSize))?;
            let mut png = Vec::new();
            image
                .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
                .map_err(|e| failed(ChartError::Encode(e)))?;
            png
        }
        ChartFormat::Svg => {
            let mut svg = String::new();
            {
                let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
                draw_svg(&root).map_err(|e| failed(ChartError::draw(e)))?;
                root.present().map_err(|e| failed(ChartError::draw(e)))?;
            }
            svg.into_bytes()
        }
    };
    write_atomically(path, &bytes)
}

/// The success table: per group, four bars (stages 1-3 and the whole pick) of the success
/// rate, each with its 95 % interval as a whisker and its attempts under it.
pub fn write_report_chart(
    path: &Path,
    format: ChartFormat,
    rows: &[GroupRow],
) -> Result<(), FileError> {
    let width = (300 + 300 * rows.len().max(1) as u32).clamp(760, 6000);
    write_chart(
        path,
        format,
        (width, 520),
        |root| draw_report(root, rows),
        |root| draw_report(root, rows),
    )
}

/// How a legend entry is marked: a filled square (a bar) or a line.
#[derive(Clone, Copy)]
enum Mark {
    Square,
    Line,
}

/// The legend in an area of its own beside the plot: a mark and a name a line.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(String, RGBColor, Mark)],
) -> Drawn<DB> {
    let style = (FONT, 14).into_font().color(&INK);
    for (line, (name, colour, mark)) in entries.iter().enumerate() {
        let y = 60 + 24 * line as i32;
        match mark {
            Mark::Square => {
                area.draw(&Rectangle::new([(8, y - 6), (20, y + 6)], colour.filled()))?
            }
            Mark::Line => {
                area.draw(&PathElement::new([(4, y), (24, y)], colour.stroke_width(3)))?
            }
        }
        area.draw(&Text::new(name.clone(), (30, y - 8), style.clone()))?;
    }
    Ok(())
}

fn draw_report<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, rows: &[GroupRow]) -> Drawn<DB> {
    root.fill(&WHITE)?;
    let (width, _) = root.dim_in_pixel();
    let (plot, legend) = root.split_horizontally(width.saturating_sub(140));
    let legend_entries: Vec<(String, RGBColor, Mark)> = Column::ALL
        .iter()
        .zip(SERIES)
        .map(|(column, colour)| (column.key().to_owned(), colour, Mark::Square))
        .collect();
    draw_legend(&legend, &legend_entries)?;
    let root = &plot;
    let groups = rows.len().max(1) as f64;
    let mut chart = ChartBuilder::on(root)
        .caption(
            "Success rate per stage, with its 95 % Wilson interval",
            (FONT, 22).into_font().color(&INK),
        )
        .margin(16)
        .x_label_area_size(64)
        .y_label_area_size(70)
        .build_cartesian_2d(0f64..groups, 0f64..1.05)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .disable_x_axis()
        .x_labels(0)
        .y_labels(6)
        .y_desc("success rate")
        .y_label_formatter(&|rate| format!("{:.0} %", rate * 100.0))
        .label_style((FONT, 15).into_font().color(&INK))
        .axis_desc_style((FONT, 16).into_font().color(&INK))
        .draw()?;
    let bar = 0.8 / 4.0;
    let small = (FONT, 13).into_font().color(&INK);
    let centred = small.clone().pos(plotters::style::text_anchor::Pos::new(
        plotters::style::text_anchor::HPos::Center,
        plotters::style::text_anchor::VPos::Top,
    ));
    for (stage, colour) in SERIES.iter().copied().enumerate() {
        chart.draw_series(rows.iter().enumerate().filter_map(|(group, row)| {
            let rate = row.stages[stage].rate()?;
            let left = group as f64 + 0.1 + stage as f64 * bar;
            Some(Rectangle::new(
                [(left + 0.01, 0.0), (left + bar - 0.01, rate)],
                colour.filled(),
            ))
        }))?;
        for (group, row) in rows.iter().enumerate() {
            let middle = group as f64 + 0.1 + (stage as f64 + 0.5) * bar;
            if let Some([low, high]) = row.stages[stage].ci95() {
                chart.draw_series([
                    PathElement::new([(middle, low), (middle, high)], INK.stroke_width(2)),
                    PathElement::new(
                        [(middle - bar / 5.0, low), (middle + bar / 5.0, low)],
                        INK.stroke_width(2),
                    ),
                    PathElement::new(
                        [(middle - bar / 5.0, high), (middle + bar / 5.0, high)],
                        INK.stroke_width(2),
                    ),
                ])?;
            }
            // Under the axis, on the whole canvas: the attempts under each bar.
            let (x, y) = chart.backend_coord(&(middle, 0.0));
            root.draw(&Text::new(
                row.stages[stage].attempts.to_string(),
                (x, y + 6),
                centred.clone(),
            ))?;
        }
    }
    let tag_style = (FONT, 15).into_font().color(&INK);
    for (group, row) in rows.iter().enumerate() {
        let (x, y) = chart.backend_coord(&(group as f64 + 0.1, 0.0));
        root.draw(&Text::new(row.tag.clone(), (x, y + 28), tag_style.clone()))?;
    }
    let (x, y) = chart.backend_coord(&(0.0, 0.0));
    root.draw(&Text::new(
        "under the bars: attempts",
        (x, y + 48),
        small.clone(),
    ))?;
    Ok(())
}

/// A sweep: per stage and strategy, the number of targets at each value of the parameter.
pub fn write_sweep_chart(
    path: &Path,
    format: ChartFormat,
    key: &str,
    rows: &[SweepRow],
) -> Result<(), FileError> {
    write_chart(
        path,
        format,
        (1000, 560),
        |root| draw_sweep(root, key, rows),
        |root| draw_sweep(root, key, rows),
    )
}

fn draw_sweep<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    key: &str,
    rows: &[SweepRow],
) -> Drawn<DB> {
    root.fill(&WHITE)?;
    let (width, _) = root.dim_in_pixel();
    let (plot, legend) = root.split_horizontally(width.saturating_sub(190));
    let mut legend_entries: Vec<(String, RGBColor, Mark)> = Vec::new();
    let root = &plot;
    let most = rows
        .iter()
        .flat_map(|r| r.strategies.iter().flatten().map(|&(_, n)| n))
        .max()
        .unwrap_or(1)
        .max(1) as f64;
    let last = rows.len().saturating_sub(1) as f64;
    let mut chart = ChartBuilder::on(root)
        .caption(
            format!("Targets per strategy as {key} is swept"),
            (FONT, 22).into_font().color(&INK),
        )
        .margin(16)
        .x_label_area_size(52)
        .y_label_area_size(64)
        .build_cartesian_2d(-0.3f64..last + 0.3, 0f64..most * 1.08)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(rows.len().clamp(2, 24))
        .x_label_formatter(&|x| {
            let index = x.round();
            match rows.get(index as usize) {
                Some(row) if (x - index).abs() < 1e-6 && index >= 0.0 => row.value.clone(),
                _ => String::new(),
            }
        })
        .x_desc(key)
        .y_desc("targets")
        .y_label_formatter(&|count| format!("{count:.0}"))
        .label_style((FONT, 15).into_font().color(&INK))
        .axis_desc_style((FONT, 16).into_font().color(&INK))
        .draw()?;
    for stage in Stage::ALL {
        let index = stage.index();
        for (strategy_index, strategy) in Strategy::options(stage).iter().enumerate() {
            let colour = STRATEGY_COLOURS[index][strategy_index];
            let points: Vec<(f64, f64)> = rows
                .iter()
                .enumerate()
                .map(|(at, row)| {
                    let count = row.strategies[index]
                        .get(strategy_index)
                        .map_or(0, |&(_, n)| n);
                    (at as f64, count as f64)
                })
                .collect();
            chart.draw_series(LineSeries::new(points.clone(), colour.stroke_width(3)))?;
            legend_entries.push((
                format!("stage {}: {}", index + 1, strategy.as_str()),
                colour,
                Mark::Line,
            ));
            chart.draw_series(
                points
                    .iter()
                    .map(|&point| Circle::new(point, 4, colour.filled())),
            )?;
        }
    }
    draw_legend(&legend, &legend_entries)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::research::Tally;
    use crate::test_scratch::Scratch;

    fn rows() -> Vec<GroupRow> {
        let tally = |attempts, successes| Tally {
            attempts,
            successes,
        };
        vec![GroupRow {
            tag: "murano".to_owned(),
            stages: [tally(10, 9), tally(10, 5), tally(4, 1), tally(10, 2)],
            without_obstacles: 0,
        }]
    }

    /// A scratch folder for one chart, and the chart's path in it.
    fn scratch(name: &str) -> (Scratch, std::path::PathBuf) {
        let folder = Scratch::new(&format!("chart-{name}"));
        let path = folder.join(name);
        (folder, path)
    }

    #[test]
    fn a_report_chart_has_a_bar_per_stage_in_its_colour_and_real_text() {
        let (_folder, path) = scratch("report.png");
        write_report_chart(&path, ChartFormat::Png, &rows()).expect("written");
        let image = image::open(&path).expect("a PNG").to_rgb8();
        let count = |colour: RGBColor| {
            image
                .pixels()
                .filter(|p| p.0 == [colour.0, colour.1, colour.2])
                .count()
        };
        // Bar areas follow the rates: 90 % > 50 % > 25 % > 20 % (the legend's swatches
        // are the same size for every stage).
        let areas: Vec<usize> = SERIES.iter().map(|&c| count(c)).collect();
        assert!(
            areas[0] > areas[1] && areas[1] > areas[2] && areas[2] > areas[3],
            "{areas:?}"
        );
        // Anti-aliased text leaves grey shades, which a 1-bit font never does.
        let greys = image
            .pixels()
            .filter(|p| {
                let [r, g, b] = p.0;
                r == g && g == b && r > 40 && r < 220
            })
            .count();
        assert!(greys > 200, "text is drawn with a real font: {greys}");
    }

    #[test]
    fn an_svg_chart_holds_its_bars_text_and_legend() {
        let (_folder, path) = scratch("report.svg");
        write_report_chart(&path, ChartFormat::Svg, &rows()).expect("written");
        let svg = std::fs::read_to_string(&path).expect("written");
        assert!(svg.starts_with("<svg"), "{}", &svg[..svg.len().min(80)]);
        assert!(svg.trim_end().ends_with("</svg>"));
        for text in [
            "Success rate per stage",
            "murano",
            "horizontal",
            "whole",
            "20 %",
        ] {
            assert!(svg.contains(text), "{text} in the SVG");
        }
        // Four bars in the stage colours.
        for colour in SERIES {
            let fill = format!("#{:02X}{:02X}{:02X}", colour.0, colour.1, colour.2);
            assert!(svg.contains(&fill), "{fill}");
        }
    }
}
