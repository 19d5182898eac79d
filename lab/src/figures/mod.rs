//! Figures, drawn as SVG with plotters and exported to PNG (resvg) and PDF (svg2pdf): boxplots
//! of search time like the thesis's Fig 4-5 to 4-9 ([`boxplot`]), lines of a statistic against a
//! numeric axis with 95% confidence intervals, in small multiples when there are many
//! ([`lines`]), the picture of one traced run ([`run`]), of a coverage plan ([`coverage`]) and of one over a
//! real area ([`area`]).
//! [`axis`] makes the choices a reader expects from the data: time units, integer and log axes.
//!
//! Boxes span the quartiles (linear interpolation, as in `summary.csv`), the line is the median,
//! whiskers reach the most extreme runs within 1.5 IQR of the box, and runs beyond are outliers
//! (red plus signs), as in the thesis.

pub mod area;
pub mod axis;
pub mod boxplot;
pub mod common;
pub mod coverage;
pub mod lines;
pub mod run;
pub mod style;

pub use area::{AreaPicture, area_picture};
pub use boxplot::{Panel, boxplots, log_possible};
pub use common::{
    COLOURS, FigureError, Format, Line, box_stats, export, mean_with_ci, svg_to_pdf, svg_to_png,
};
pub use coverage::coverage_picture;
pub use lines::{Facet, LineFigure, line_figure};
pub use run::{RunPicture, run_picture};
pub use style::{FigureStyle, LegendPlace, Marker};
