//! PNG charts of the research tables: the success table as grouped bars with their 95 %
//! intervals, a sweep as lines of targets per strategy. Drawn pixel by pixel with a built-in
//! 5x7 font (no font files), written atomically.

use super::{Column, GroupRow, SweepRow};
use crate::formats::FileError;
use crate::formats::atomic::write_atomically;
use crate::planner::{Stage, Strategy};
use image::{Rgb, RgbImage};
use std::path::Path;

const BACKGROUND: Rgb<u8> = Rgb([255, 255, 255]);
const INK: Rgb<u8> = Rgb([30, 30, 30]);
const GRID: Rgb<u8> = Rgb([225, 225, 225]);
/// Stage colours as in the recordings (paths 1 blue, 2 green, 3 magenta), the whole pick grey.
const SERIES: [Rgb<u8>; 4] = [
    Rgb([40, 120, 255]),
    Rgb([40, 190, 90]),
    Rgb([230, 60, 210]),
    Rgb([90, 90, 90]),
];
/// Strategy line colours: none, single/straight, zigzag/drag shades per stage.
const STRATEGY_COLOURS: [[Rgb<u8>; 3]; 3] = [
    [
        Rgb([150, 170, 210]),
        Rgb([40, 120, 255]),
        Rgb([10, 40, 140]),
    ],
    [Rgb([40, 190, 90]), Rgb([10, 100, 40]), Rgb([0, 0, 0])],
    [Rgb([230, 160, 220]), Rgb([200, 30, 180]), Rgb([0, 0, 0])],
];

/// The 5x7 glyph of a character: 7 rows of 5 bits, most significant bit at the left.
fn glyph(c: char) -> [u8; 7] {
    match c.to_ascii_uppercase() {
        '0' => [14, 17, 19, 21, 25, 17, 14],
        '1' => [4, 12, 4, 4, 4, 4, 14],
        '2' => [14, 17, 1, 2, 4, 8, 31],
        '3' => [31, 2, 4, 2, 1, 17, 14],
        '4' => [2, 6, 10, 18, 31, 2, 2],
        '5' => [31, 16, 30, 1, 1, 17, 14],
        '6' => [6, 8, 16, 30, 17, 17, 14],
        '7' => [31, 1, 2, 4, 8, 8, 8],
        '8' => [14, 17, 17, 14, 17, 17, 14],
        '9' => [14, 17, 17, 15, 1, 2, 12],
        'A' => [14, 17, 17, 31, 17, 17, 17],
        'B' => [30, 17, 17, 30, 17, 17, 30],
        'C' => [14, 17, 16, 16, 16, 17, 14],
        'D' => [28, 18, 17, 17, 17, 18, 28],
        'E' => [31, 16, 16, 30, 16, 16, 31],
        'F' => [31, 16, 16, 30, 16, 16, 16],
        'G' => [14, 17, 16, 23, 17, 17, 15],
        'H' => [17, 17, 17, 31, 17, 17, 17],
        'I' => [14, 4, 4, 4, 4, 4, 14],
        'J' => [7, 2, 2, 2, 2, 18, 12],
        'K' => [17, 18, 20, 24, 20, 18, 17],
        'L' => [16, 16, 16, 16, 16, 16, 31],
        'M' => [17, 27, 21, 21, 17, 17, 17],
        'N' => [17, 17, 25, 21, 19, 17, 17],
        'O' => [14, 17, 17, 17, 17, 17, 14],
        'P' => [30, 17, 17, 30, 16, 16, 16],
        'Q' => [14, 17, 17, 17, 21, 18, 13],
        'R' => [30, 17, 17, 30, 20, 18, 17],
        'S' => [15, 16, 16, 14, 1, 1, 30],
        'T' => [31, 4, 4, 4, 4, 4, 4],
        'U' => [17, 17, 17, 17, 17, 17, 14],
        'V' => [17, 17, 17, 17, 17, 10, 4],
        'W' => [17, 17, 17, 21, 21, 21, 10],
        'X' => [17, 17, 10, 4, 10, 17, 17],
        'Y' => [17, 17, 17, 10, 4, 4, 4],
        'Z' => [31, 1, 2, 4, 8, 16, 31],
        '%' => [24, 25, 2, 4, 8, 19, 3],
        '.' => [0, 0, 0, 0, 0, 12, 12],
        ',' => [0, 0, 0, 0, 12, 4, 8],
        ':' => [0, 12, 12, 0, 12, 12, 0],
        '-' => [0, 0, 0, 31, 0, 0, 0],
        '_' => [0, 0, 0, 0, 0, 0, 31],
        '=' => [0, 0, 31, 0, 31, 0, 0],
        '/' => [1, 1, 2, 4, 8, 16, 16],
        '(' => [2, 4, 8, 8, 8, 4, 2],
        ')' => [8, 4, 2, 2, 2, 4, 8],
        '[' => [14, 8, 8, 8, 8, 8, 14],
        ']' => [14, 2, 2, 2, 2, 2, 14],
        '+' => [0, 4, 4, 31, 4, 4, 0],
        ' ' => [0; 7],
        _ => [31, 17, 17, 17, 17, 17, 31],
    }
}

/// A canvas with text, lines and rectangles.
struct Canvas {
    image: RgbImage,
}

impl Canvas {
    fn new(width: u32, height: u32) -> Canvas {
        Canvas {
            image: RgbImage::from_pixel(width, height, BACKGROUND),
        }
    }

    fn put(&mut self, x: i64, y: i64, colour: Rgb<u8>) {
        if x >= 0 && y >= 0 && (x as u32) < self.image.width() && (y as u32) < self.image.height() {
            self.image.put_pixel(x as u32, y as u32, colour);
        }
    }

    fn rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, colour: Rgb<u8>) {
        for y in y0.min(y1)..y0.max(y1) {
            for x in x0.min(x1)..x0.max(x1) {
                self.put(x, y, colour);
            }
        }
    }

    fn line(&mut self, from: (i64, i64), to: (i64, i64), colour: Rgb<u8>, width: i64) {
        let steps = (to.0 - from.0).abs().max((to.1 - from.1).abs()).max(1);
        for step in 0..=steps {
            let x = from.0 + (to.0 - from.0) * step / steps;
            let y = from.1 + (to.1 - from.1) * step / steps;
            self.rect(
                x - width / 2,
                y - width / 2,
                x + width - width / 2,
                y + width - width / 2,
                colour,
            );
        }
    }

    /// Text at scale 2 (10x14 pixel glyphs, 12 pixels apart); returns its width.
    fn text(&mut self, x: i64, y: i64, text: &str, colour: Rgb<u8>) -> i64 {
        let scale = 2;
        for (index, c) in text.chars().enumerate() {
            let rows = glyph(c);
            let left = x + index as i64 * 6 * scale;
            for (row, bits) in rows.iter().enumerate() {
                for column in 0..5 {
                    if bits & (16 >> column) != 0 {
                        self.rect(
                            left + column * scale,
                            y + row as i64 * scale,
                            left + (column + 1) * scale,
                            y + (row as i64 + 1) * scale,
                            colour,
                        );
                    }
                }
            }
        }
        text_width(text)
    }

    fn save(self, path: &Path) -> Result<(), FileError> {
        let mut png = std::io::Cursor::new(Vec::new());
        self.image
            .write_to(&mut png, image::ImageFormat::Png)
            .map_err(|e| FileError::new(path, format!("cannot encode the PNG: {e}")))?;
        write_atomically(path, png.get_ref())
    }
}

fn text_width(text: &str) -> i64 {
    text.chars().count() as i64 * 12
}

const LEFT: i64 = 80;
const TOP: i64 = 70;
const PLOT_HEIGHT: i64 = 360;

/// The y axis from 0 to `top` with `ticks` labelled lines.
fn axis(canvas: &mut Canvas, right: i64, top: f64, ticks: u32, label: impl Fn(f64) -> String) {
    for tick in 0..=ticks {
        let value = top * f64::from(tick) / f64::from(ticks);
        let y =
            TOP + PLOT_HEIGHT - (PLOT_HEIGHT as f64 * f64::from(tick) / f64::from(ticks)) as i64;
        canvas.line((LEFT, y), (right, y), GRID, 1);
        let text = label(value);
        canvas.text(LEFT - 8 - text_width(&text), y - 7, &text, INK);
    }
    canvas.line((LEFT, TOP), (LEFT, TOP + PLOT_HEIGHT), INK, 2);
    canvas.line(
        (LEFT, TOP + PLOT_HEIGHT),
        (right, TOP + PLOT_HEIGHT),
        INK,
        2,
    );
}

/// The success table: per group, four bars (stages 1-3 and the whole pick) of the success
/// rate, each with its 95 % interval as a whisker and its attempts under it.
pub fn write_report_png(path: &Path, rows: &[GroupRow]) -> Result<(), FileError> {
    // Wide enough for a 4-digit attempt count under each bar.
    let bar = 56;
    let group_width = 4 * bar + 60;
    let legend: i64 = Column::ALL
        .iter()
        .map(|c| 40 + text_width(c.key()))
        .sum::<i64>()
        + text_width("(under the bars: attempts)");
    let width = (LEFT + 40 + group_width * rows.len().max(1) as i64).max(LEFT + legend + 20);
    let height = TOP + PLOT_HEIGHT + 120;
    let mut canvas = Canvas::new(width as u32, height as u32);
    canvas.text(LEFT, 16, "success rate per stage, 95% wilson interval", INK);
    let right = width - 20;
    axis(&mut canvas, right, 1.0, 5, |v| format!("{:.0}%", v * 100.0));
    let y_of = |rate: f64| TOP + PLOT_HEIGHT - (rate * PLOT_HEIGHT as f64).round() as i64;
    for (index, row) in rows.iter().enumerate() {
        let left = LEFT + 30 + index as i64 * group_width;
        for (stage, tally) in row.stages.iter().enumerate() {
            let x = left + stage as i64 * bar;
            if let Some(rate) = tally.rate() {
                canvas.rect(
                    x + 3,
                    y_of(rate),
                    x + bar - 3,
                    TOP + PLOT_HEIGHT,
                    SERIES[stage],
                );
            }
            if let Some([low, high]) = tally.ci95() {
                let middle = x + bar / 2;
                canvas.line((middle, y_of(low)), (middle, y_of(high)), INK, 2);
                canvas.line((middle - 6, y_of(low)), (middle + 6, y_of(low)), INK, 2);
                canvas.line((middle - 6, y_of(high)), (middle + 6, y_of(high)), INK, 2);
            }
            let count = tally.attempts.to_string();
            canvas.text(
                x + bar / 2 - text_width(&count) / 2,
                TOP + PLOT_HEIGHT + 10,
                &count,
                INK,
            );
        }
        let tag: String = row.tag.chars().take(((4 * bar) / 12) as usize).collect();
        canvas.text(left, TOP + PLOT_HEIGHT + 36, &tag, INK);
    }
    let mut x = LEFT;
    for (index, column) in Column::ALL.iter().enumerate() {
        canvas.rect(x, height - 34, x + 14, height - 20, SERIES[index]);
        x += 20 + canvas.text(x + 20, height - 34, column.key(), INK) + 20;
    }
    canvas.text(x, height - 34, "(under the bars: attempts)", INK);
    canvas.save(path)
}

/// A sweep: per stage and strategy, the number of targets at each value of the parameter.
pub fn write_sweep_png(path: &Path, key: &str, rows: &[SweepRow]) -> Result<(), FileError> {
    let width = 900;
    let height = TOP + PLOT_HEIGHT + 130;
    let mut canvas = Canvas::new(width as u32, height as u32);
    canvas.text(LEFT, 16, "targets per strategy over the sweep", INK);
    let most = rows
        .iter()
        .flat_map(|r| r.strategies.iter().flatten().map(|&(_, n)| n))
        .max()
        .unwrap_or(1)
        .max(1) as f64;
    let right = width - 30;
    axis(&mut canvas, right, most, 4, |v| format!("{v:.0}"));
    let span = (rows.len().max(2) - 1) as f64;
    let x_of = |index: usize| LEFT + 20 + ((right - LEFT - 40) as f64 * index as f64 / span) as i64;
    let y_of = |count: u64| TOP + PLOT_HEIGHT - (count as f64 / most * PLOT_HEIGHT as f64) as i64;
    for (index, row) in rows.iter().enumerate() {
        canvas.text(
            x_of(index) - text_width(&row.value) / 2,
            TOP + PLOT_HEIGHT + 10,
            &row.value,
            INK,
        );
    }
    canvas.text(right - text_width(key), TOP + PLOT_HEIGHT + 32, key, INK);
    let mut legend_x = LEFT;
    let mut legend_y = height - 70;
    for stage in Stage::ALL.map(Stage::index) {
        let names = Strategy::options(Stage::ALL[stage]);
        for (strategy, name) in names.iter().enumerate() {
            let colour = STRATEGY_COLOURS[stage][strategy];
            let points: Vec<(i64, i64)> = rows
                .iter()
                .enumerate()
                .map(|(index, row)| {
                    let count = row.strategies[stage].get(strategy).map_or(0, |&(_, n)| n);
                    (x_of(index), y_of(count))
                })
                .collect();
            for pair in points.windows(2) {
                canvas.line(pair[0], pair[1], colour, 3);
            }
            for &(x, y) in &points {
                canvas.rect(x - 4, y - 4, x + 4, y + 4, colour);
            }
            let label = format!("{}:{name}", stage + 1);
            if legend_x + 40 + text_width(&label) > right {
                legend_x = LEFT;
                legend_y += 24;
            }
            canvas.rect(legend_x, legend_y, legend_x + 14, legend_y + 14, colour);
            legend_x += 20 + canvas.text(legend_x + 20, legend_y, &label, INK) + 20;
        }
    }
    canvas.save(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::research::Tally;

    #[test]
    fn a_report_chart_has_a_bar_per_stage_in_its_colour() {
        let folder = std::env::temp_dir().join(format!("pushdrag-chart-{}", std::process::id()));
        std::fs::create_dir_all(&folder).expect("folder");
        let path = folder.join("report.png");
        let rows = vec![GroupRow {
            tag: "murano".to_owned(),
            stages: [
                Tally {
                    attempts: 10,
                    successes: 9,
                },
                Tally {
                    attempts: 10,
                    successes: 5,
                },
                Tally {
                    attempts: 4,
                    successes: 1,
                },
                Tally {
                    attempts: 10,
                    successes: 2,
                },
            ],
            without_obstacles: 0,
        }];
        write_report_png(&path, &rows).expect("written");
        let image = image::open(&path).expect("a PNG").to_rgb8();
        let count = |colour: Rgb<u8>| image.pixels().filter(|p| **p == colour).count();
        // Bar areas follow the rates: 90 % > 50 % > 25 % > 20 %.
        let areas: Vec<usize> = SERIES.iter().map(|&c| count(c)).collect();
        assert!(
            areas[0] > areas[1] && areas[1] > areas[2] && areas[2] > areas[3],
            "{areas:?}"
        );
    }
}
