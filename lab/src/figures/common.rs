//! What every figure shares: the error, the palette, box statistics, and the export to PNG and
//! PDF.

use std::path::Path;

use plotters::prelude::*;

use arson_orchestrator::scoring::{mean_ci95, quantile};

/// A failure drawing a figure.
#[derive(Debug, thiserror::Error)]
#[error("drawing {path}: {message}")]
pub struct FigureError {
    /// The file.
    pub path: String,
    /// What failed.
    pub message: String,
}

/// One line of a figure: `(x, y, ci low, ci high)` points, in the figure's units.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    /// What it is (a policy, or a reference's name).
    pub label: String,
    /// Points in x order.
    pub points: Vec<(f64, f64, f64, f64)>,
    /// A reference (a bound, a theoretical value): drawn dashed, without error bars.
    pub reference: bool,
}

/// Lines one figure can tell apart by colour.
pub const COLOURS: usize = PALETTE.len();

pub(crate) const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
    RGBColor(214, 39, 40),
    RGBColor(188, 189, 34),
    RGBColor(127, 127, 127),
];

/// The UAVs' colours for up to eight: ColorBrewer's Dark2, orange first, none of them a light
/// blue (the belief's colour where it was searched).
const UAV_PALETTE: [RGBColor; 8] = [
    RGBColor(217, 95, 2),
    RGBColor(231, 41, 138),
    RGBColor(27, 158, 119),
    RGBColor(117, 112, 179),
    RGBColor(102, 166, 30),
    RGBColor(230, 171, 2),
    RGBColor(166, 118, 29),
    RGBColor(102, 102, 102),
];

/// The colour of UAV `uav` of `agents`, the same in every picture of a run (`arson plot-run`,
/// the replay page): ColorBrewer's Dark2 for up to eight UAVs, else hues spread round the wheel by
/// the golden ratio, dark enough to read on the belief's light colours.
pub fn uav_colour(uav: usize, agents: usize) -> RGBColor {
    if agents <= UAV_PALETTE.len() {
        return UAV_PALETTE[uav % UAV_PALETTE.len()];
    }
    let hue = (uav as f64 * 0.618_033_988_749_895) % 1.0;
    let light = (32 + (uav % 3) * 8) as f64 / 100.0;
    let (r, g, b) = HSLColor(hue, 0.85, light).to_backend_color().rgb;
    RGBColor(r, g, b)
}

/// The error maker for plotters' errors drawing the figure at `path`.
pub(crate) fn draw_err<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> FigureError + '_ {
    move |x| FigureError {
        path: path.display().to_string(),
        message: x.to_string(),
    }
}

/// The error maker of a figure written to `path`.
pub(crate) fn err(path: &Path) -> impl Fn(String) -> FigureError + '_ {
    move |message| FigureError {
        path: path.display().to_string(),
        message,
    }
}

/// Draws the legend of `chart` in its upper right corner, on a white ground of `opacity`.
pub(crate) fn legend<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    opacity: f64,
    path: &Path,
) -> Result<(), FigureError>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate,
{
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(opacity))
        .border_style(BLACK)
        .draw()
        .map_err(|x| err(path)(x.to_string()))
}

/// Box statistics: `(q1, median, q3, whisker low, whisker high, outliers)`.
pub fn box_stats(values: &[f64]) -> (f64, f64, f64, f64, f64, Vec<f64>) {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let (q1, med, q3) = (quantile(&v, 0.25), quantile(&v, 0.5), quantile(&v, 0.75));
    let iqr = q3 - q1;
    let (lo_fence, hi_fence) = (q1 - 1.5 * iqr, q3 + 1.5 * iqr);
    let inside: Vec<f64> = v
        .iter()
        .copied()
        .filter(|x| *x >= lo_fence && *x <= hi_fence)
        .collect();
    let w_lo = inside.first().copied().unwrap_or(q1);
    let w_hi = inside.last().copied().unwrap_or(q3);
    let outliers = v
        .into_iter()
        .filter(|x| *x < lo_fence || *x > hi_fence)
        .collect();
    (q1, med, q3, w_lo, w_hi, outliers)
}

/// `root` under a title band of `title` in sans-serif of `size` points; a title of nothing but
/// spaces takes no band (`--title ""`: the figure keeps the room).
pub(crate) fn title_band<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    size: u32,
) -> Result<DrawingArea<DB, plotters::coord::Shift>, DrawingAreaErrorKind<DB::ErrorType>> {
    if title.trim().is_empty() {
        Ok(root)
    } else {
        root.titled(title, ("sans-serif", size))
    }
}

/// The system's fonts, loaded once, with `sans-serif` mapped to the first sans family found.
fn font_db() -> std::sync::Arc<resvg::usvg::fontdb::Database> {
    static DB: std::sync::OnceLock<std::sync::Arc<resvg::usvg::fontdb::Database>> =
        std::sync::OnceLock::new();
    DB.get_or_init(|| {
        let mut db = resvg::usvg::fontdb::Database::new();
        db.load_system_fonts();
        if let Ok(extra) = std::env::var("ARSON_FONT") {
            let _ = db.load_font_file(extra);
        }
        let sans = db
            .faces()
            .flat_map(|f| f.families.iter().map(|(name, _)| name.clone()))
            .find(|name| name.contains("Sans") && !name.contains("Mono"));
        if let Some(name) = sans {
            db.set_sans_serif_family(name);
        } else {
            tracing::warn!(
                "no sans-serif font found: PNG figures will have no text (set ARSON_FONT to a .ttf)"
            );
        }
        std::sync::Arc::new(db)
    })
    .clone()
}

/// Renders the SVG figure `svg` to the PNG `png`, at twice its size.
pub fn svg_to_png(svg: &Path, png: &Path) -> Result<(), FigureError> {
    let e = err(png);
    let tree = svg_tree(svg, png)?;
    let pixmap = rasterize(&tree, 2.0).map_err(&e)?;
    pixmap.save_png(png).map_err(|x| e(x.to_string()))
}

/// `tree` drawn on white at `scale` times its size.
fn rasterize(tree: &resvg::usvg::Tree, scale: f32) -> Result<resvg::tiny_skia::Pixmap, String> {
    let size = tree.size().to_int_size();
    let (w, h) = (
        (size.width() as f32 * scale) as u32,
        (size.height() as f32 * scale) as u32,
    );
    let mut pixmap =
        resvg::tiny_skia::Pixmap::new(w, h).ok_or_else(|| format!("cannot allocate {w}x{h}"))?;
    pixmap.fill(resvg::tiny_skia::Color::WHITE);
    resvg::render(
        tree,
        resvg::tiny_skia::Transform::from_scale(scale, scale),
        &mut pixmap.as_mut(),
    );
    Ok(pixmap)
}

/// The SVG figure `text` as pixels at its own size: `(width, height, RGB bytes row by row)`
/// (what an environment's `render()` returns).
pub fn svg_to_rgb(text: &str) -> Result<(u32, u32, Vec<u8>), FigureError> {
    let e = err(Path::new("the rendered picture"));
    let options = resvg::usvg::Options {
        fontdb: font_db(),
        ..resvg::usvg::Options::default()
    };
    let tree = resvg::usvg::Tree::from_str(text, &options).map_err(|x| e(x.to_string()))?;
    let pixmap = rasterize(&tree, 1.0).map_err(&e)?;
    // Drawn on white: every pixel is opaque, so the premultiplied colour is the colour.
    let rgb = pixmap
        .data()
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    Ok((pixmap.width(), pixmap.height(), rgb))
}

/// A file format for figures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// SVG, as drawn.
    Svg,
    /// PNG, rendered at twice the SVG's size.
    Png,
    /// PDF (vector, text embedded): what journals take.
    Pdf,
}

impl Format {
    /// The format named `svg`, `png` or `pdf`.
    pub fn parse(text: &str) -> Option<Self> {
        match text {
            "svg" => Some(Self::Svg),
            "png" => Some(Self::Png),
            "pdf" => Some(Self::Pdf),
            _ => None,
        }
    }

    /// The formats' names, for messages.
    pub const ALLOWED: &'static str = "svg, png or pdf";

    /// Its file extension.
    pub fn extension(self) -> &'static str {
        match self {
            Self::Svg => "svg",
            Self::Png => "png",
            Self::Pdf => "pdf",
        }
    }
}

/// Writes the figure drawn at `svg` in each of `formats` beside it (same stem), removing the SVG
/// when it is not one of them; returns the files written, in the order of `formats`.
pub fn export(svg: &Path, formats: &[Format]) -> Result<Vec<std::path::PathBuf>, FigureError> {
    let mut written = Vec::new();
    for &f in formats {
        let out = svg.with_extension(f.extension());
        match f {
            Format::Svg => {}
            Format::Png => svg_to_png(svg, &out)?,
            Format::Pdf => svg_to_pdf(svg, &out)?,
        }
        written.push(out);
    }
    if !formats.contains(&Format::Svg) {
        std::fs::remove_file(svg).map_err(|x| err(svg)(x.to_string()))?;
    }
    Ok(written)
}

fn svg_tree(svg: &Path, out: &Path) -> Result<resvg::usvg::Tree, FigureError> {
    let e = err(out);
    let text = std::fs::read_to_string(svg).map_err(|x| e(x.to_string()))?;
    let options = resvg::usvg::Options {
        fontdb: font_db(),
        ..resvg::usvg::Options::default()
    };
    resvg::usvg::Tree::from_str(&text, &options).map_err(|x| e(x.to_string()))
}

/// Converts the SVG figure `svg` to the PDF `pdf` (vector; fonts embedded).
pub fn svg_to_pdf(svg: &Path, pdf: &Path) -> Result<(), FigureError> {
    let e = err(pdf);
    let tree = svg_tree(svg, pdf)?;
    let bytes = svg2pdf::to_pdf(
        &tree,
        svg2pdf::ConversionOptions::default(),
        svg2pdf::PageOptions::default(),
    )
    .map_err(|x| e(x.to_string()))?;
    std::fs::write(pdf, bytes).map_err(|x| e(x.to_string()))
}

/// `(mean, ci low, ci high)` of non-negative `values` (the low end clipped at 0; the mean itself
/// for the bounds with fewer than 2).
pub fn mean_with_ci(values: &[f64]) -> (f64, f64, f64) {
    let (m, ci) = mean_ci95(values);
    let [lo, hi] = ci.unwrap_or([m, m]);
    // Every statistic drawn (times, counts, gaps) is at least 0: so is its interval.
    (m, lo.max(0.0), hi)
}

/// The areas of a map figure: the whole (to present), the map, the legend column on its right.
pub(crate) type MapAreas<'a> = (
    DrawingArea<SVGBackend<'a>, plotters::coord::Shift>,
    DrawingArea<SVGBackend<'a>, plotters::coord::Shift>,
    DrawingArea<SVGBackend<'a>, plotters::coord::Shift>,
);

/// Label room and margins of a map figure, pixels.
pub(crate) const MAP_Y_LABEL_W: u32 = 60;
pub(crate) const MAP_X_LABEL_H: u32 = 40;
pub(crate) const MAP_MARGIN: u32 = 12;

/// Lays out a map figure at `path`: one scale for x and y over `extent` (x_lo, x_hi, y_lo, y_hi)
/// fitting `max_w x max_h` pixels, a white ground, two centred title lines, and a legend column
/// `legend_w` wide.
pub(crate) fn map_frame<'a>(
    path: &'a Path,
    extent: (f64, f64, f64, f64),
    (max_w, max_h): (f64, f64),
    titles: (&str, &str),
    legend_w: u32,
) -> Result<MapAreas<'a>, FigureError> {
    let e = draw_err(path);
    let (x_lo, x_hi, y_lo, y_hi) = extent;
    // One scale for x and y: a map, not a chart.
    let scale = (max_w / (x_hi - x_lo)).min(max_h / (y_hi - y_lo));
    let (map_w, map_h) = (
        ((x_hi - x_lo) * scale).round() as u32,
        ((y_hi - y_lo) * scale).round() as u32,
    );
    let title_h = 58;
    let size = (
        map_w + MAP_Y_LABEL_W + 2 * MAP_MARGIN + legend_w,
        (map_h + MAP_X_LABEL_H + 2 * MAP_MARGIN + title_h).max(360),
    );
    let root = SVGBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let centre_x = (size.0 / 2) as i32;
    let style = |px: u32| {
        ("sans-serif", px)
            .into_font()
            .color(&BLACK)
            .pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Center,
                plotters::style::text_anchor::VPos::Top,
            ))
    };
    root.draw(&Text::new(titles.0, (centre_x, 8), style(17)))
        .map_err(&e)?;
    root.draw(&Text::new(titles.1, (centre_x, 32), style(13)))
        .map_err(&e)?;
    let body = root.margin(title_h, 0, 0, 0);
    let (map, legend) = body.split_horizontally(size.0 - legend_w);
    Ok((root, map, legend))
}

/// The chart of a map figure: x and y in metres.
pub(crate) type MapChart<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// The chart of a map figure over `extent` (x and y from, to), with the map's margins and
/// label room.
pub(crate) fn map_chart<'a, 'b>(
    area: &'a DrawingArea<SVGBackend<'b>, plotters::coord::Shift>,
    (x_lo, x_hi, y_lo, y_hi): (f64, f64, f64, f64),
) -> Result<MapChart<'a, 'b>, DrawingAreaErrorKind<std::io::Error>> {
    ChartBuilder::on(area)
        .margin(MAP_MARGIN)
        .x_label_area_size(MAP_X_LABEL_H)
        .y_label_area_size(MAP_Y_LABEL_W)
        .build_cartesian_2d(x_lo..x_hi, y_lo..y_hi)
}

/// Every UAV's path on a map figure, a colour each, and the depot (the first path's start) as
/// a black dot.
pub(crate) fn draw_paths_and_depot(
    chart: &mut MapChart<'_, '_>,
    paths: &[Vec<[f64; 2]>],
) -> Result<(), DrawingAreaErrorKind<std::io::Error>> {
    for (u, p) in paths.iter().enumerate() {
        chart.draw_series(LineSeries::new(
            p.iter().map(|q| (q[0], q[1])),
            PALETTE[u % COLOURS].stroke_width(2),
        ))?;
    }
    if let Some(depot) = paths.first().and_then(|p| p.first()) {
        chart.draw_series(std::iter::once(Circle::new(
            (depot[0], depot[1]),
            6,
            BLACK.filled(),
        )))?;
    }
    Ok(())
}

/// Most UAVs a map's legend names one by one.
pub(crate) const MAX_LEGEND_UAVS: usize = 12;

/// The legend of a map of UAV paths: one row per UAV, its colour and `label(u)` (the first
/// [`MAX_LEGEND_UAVS`], then how many more), then after `gap` pixels the depot. Returns the
/// y of the next row, 22 pixels on.
pub(crate) fn draw_uav_legend(
    legend_area: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    uavs: usize,
    label: impl Fn(usize) -> String,
    gap: i32,
) -> Result<i32, DrawingAreaErrorKind<std::io::Error>> {
    let font = ("sans-serif", 13).into_font().color(&BLACK);
    let mut y = MAP_MARGIN as i32 + 14;
    for u in 0..uavs.min(MAX_LEGEND_UAVS) {
        legend_area.draw(&PathElement::new(
            vec![(10, y), (36, y)],
            PALETTE[u % COLOURS].stroke_width(2),
        ))?;
        legend_area.draw(&Text::new(label(u), (44, y - 7), font.clone()))?;
        y += 22;
    }
    if uavs > MAX_LEGEND_UAVS {
        legend_area.draw(&Text::new(
            format!("and {} more UAVs", uavs - MAX_LEGEND_UAVS),
            (44, y - 7),
            font.clone(),
        ))?;
        y += 22;
    }
    y += gap;
    legend_area.draw(&Circle::new((23, y), 6, BLACK.filled()))?;
    legend_area.draw(&Text::new("depot (start and end)", (44, y - 7), font))?;
    Ok(y + 22)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_statistics_follow_the_thesis_rule() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 100.0];
        let (q1, med, q3, lo, hi, out) = box_stats(&v);
        assert_eq!((q1, med, q3), (3.0, 5.0, 7.0));
        assert_eq!((lo, hi), (1.0, 8.0));
        assert_eq!(out, vec![100.0]);
    }
}
