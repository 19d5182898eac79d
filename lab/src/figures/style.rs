//! How a figure is set for print: its size, its text size and where its legend goes
//! ([`FigureStyle`], `arson plot --size`, `--font-size`, `--legend`), and the marker shapes that
//! tell series apart without colour ([`Marker`]), so a figure still reads in greyscale.

/// Where a line figure's legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LegendPlace {
    /// Under the panels, as many entries a row as the width holds: costs height, not width.
    Below,
    /// Beside the panels, one entry a row.
    Right,
    /// No legend (the caption says what the lines are).
    None,
}

impl LegendPlace {
    /// The choices' names, for messages.
    pub const ALLOWED: &'static str = "below, right or none";

    /// The choice named `text`.
    pub fn parse(text: &str) -> Option<Self> {
        match text {
            "below" => Some(Self::Below),
            "right" => Some(Self::Right),
            "none" => Some(Self::None),
            _ => None,
        }
    }
}

/// How a figure is set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FigureStyle {
    /// The whole figure's width and height in pixels (`None`: from its panels).
    pub size_px: Option<(u32, u32)>,
    /// The size of its tick labels and legend, pixels; the title, captions and axis
    /// descriptions are scaled from it.
    pub font_px: u32,
    /// Where a line figure's legend goes.
    pub legend: LegendPlace,
}

/// Smallest and largest `--font-size`.
pub const FONT_PX: std::ops::RangeInclusive<u32> = 6..=48;
/// Smallest and largest side of `--size`, pixels.
pub const SIDE_PX: std::ops::RangeInclusive<u32> = 200..=8000;

impl Default for FigureStyle {
    fn default() -> Self {
        Self {
            size_px: None,
            font_px: 13,
            legend: LegendPlace::Below,
        }
    }
}

impl FigureStyle {
    /// The title's size.
    pub fn title_px(&self) -> u32 {
        self.font_px * 22 / 13
    }

    /// A panel caption's size.
    pub fn caption_px(&self) -> u32 {
        self.font_px * 16 / 13
    }

    /// An axis description's size.
    pub fn axis_px(&self) -> u32 {
        self.font_px * 14 / 13
    }

    /// Room for one line of text of the tick labels' size, pixels.
    pub fn line_px(&self) -> u32 {
        self.font_px * 20 / 13
    }

    /// The width a label of `chars` characters takes, pixels (a sans-serif average).
    pub fn text_px(&self, chars: usize) -> u32 {
        (chars as u32 * self.font_px * 7).div_ceil(13)
    }
}

/// Parses `--size WxH` (pixels).
pub fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let bad = || {
        format!(
            "{text:?} is not a size: WxH in pixels, each from {} to {}, e.g. 1200x800",
            SIDE_PX.start(),
            SIDE_PX.end()
        )
    };
    let (w, h) = text.split_once(['x', 'X']).ok_or_else(bad)?;
    let w: u32 = w.trim().parse().map_err(|_| bad())?;
    let h: u32 = h.trim().parse().map_err(|_| bad())?;
    if SIDE_PX.contains(&w) && SIDE_PX.contains(&h) {
        Ok((w, h))
    } else {
        Err(bad())
    }
}

/// Parses `--font-size PX`.
pub fn parse_font_px(text: &str) -> Result<u32, String> {
    text.trim()
        .parse::<u32>()
        .ok()
        .filter(|px| FONT_PX.contains(px))
        .ok_or_else(|| {
            format!(
                "{text:?} is not a font size: whole pixels from {} to {}",
                FONT_PX.start(),
                FONT_PX.end()
            )
        })
}

/// A marker shape: series `k` of a figure gets shape `k` (and its colour), so that lines can be
/// told apart in greyscale too.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    /// A filled disc.
    Disc,
    /// A filled square.
    Square,
    /// A filled triangle.
    Triangle,
    /// A diagonal cross.
    Cross,
    /// A filled diamond.
    Diamond,
    /// A ring.
    Ring,
    /// An empty square.
    Box,
}

impl Marker {
    const ALL: [Marker; 7] = [
        Marker::Disc,
        Marker::Square,
        Marker::Triangle,
        Marker::Cross,
        Marker::Diamond,
        Marker::Ring,
        Marker::Box,
    ];

    /// The shape of series `k`.
    pub fn of_series(k: usize) -> Self {
        Self::ALL[k % Self::ALL.len()]
    }

    /// The shape of reference line `k`: hollow shapes, unlike any series' first ones.
    pub fn of_reference(k: usize) -> Self {
        [Marker::Ring, Marker::Box, Marker::Cross, Marker::Triangle][k % 4]
    }
}

/// Runs `$body` with `$make` bound to a maker of `$marker`'s shape centred on (0, 0), `$r`
/// pixels in radius, in `$style`'s colour (placed with `EmptyElement::at(p) + $make()`): each
/// shape is its own type, so each arm is its own call.
#[macro_export]
#[doc(hidden)]
macro_rules! with_marker_shape {
    ($marker:expr, $r:expr, $style:expr, |$make:ident| $body:expr) => {{
        use plotters::element::{Circle, Cross, Polygon, Rectangle, TriangleMarker};
        use $crate::figures::style::Marker;
        let r: i32 = $r;
        let style: plotters::style::ShapeStyle = $style;
        let line = plotters::style::ShapeStyle {
            filled: false,
            stroke_width: 2,
            ..style
        };
        let fill = plotters::style::ShapeStyle {
            filled: true,
            ..style
        };
        match $marker {
            Marker::Disc => {
                let $make = move || Circle::new((0, 0), r, fill);
                $body
            }
            Marker::Square => {
                let $make = move || Rectangle::new([(-r, -r), (r, r)], fill);
                $body
            }
            Marker::Triangle => {
                let $make = move || TriangleMarker::new((0, 0), r + 1, fill);
                $body
            }
            Marker::Cross => {
                let $make = move || Cross::new((0, 0), r, line);
                $body
            }
            Marker::Diamond => {
                let d = r + 1;
                let $make = move || Polygon::new(vec![(0, -d), (d, 0), (0, d), (-d, 0)], fill);
                $body
            }
            Marker::Ring => {
                let $make = move || Circle::new((0, 0), r, line);
                $body
            }
            Marker::Box => {
                let $make = move || Rectangle::new([(-r, -r), (r, r)], line);
                $body
            }
        }
    }};
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_and_fonts_are_read_and_bad_ones_refused_with_what_is_allowed() {
        assert_eq!(parse_size("1200x800"), Ok((1200, 800)));
        assert_eq!(parse_size("640X480"), Ok((640, 480)));
        for bad in ["1200", "0x800", "1200x90000", "wide", "12.5x800"] {
            let e = parse_size(bad).err().unwrap_or_default();
            assert!(
                e.contains("WxH in pixels, each from 200 to 8000"),
                "{bad}: {e}"
            );
        }
        assert_eq!(parse_font_px("16"), Ok(16));
        assert!(
            parse_font_px("2")
                .err()
                .unwrap_or_default()
                .contains("from 6 to 48")
        );
        assert_eq!(LegendPlace::parse("below"), Some(LegendPlace::Below));
        assert_eq!(LegendPlace::parse("left"), None);
    }

    #[test]
    fn series_and_references_have_shapes_of_their_own() {
        let series: Vec<Marker> = (0..7).map(Marker::of_series).collect();
        for (i, a) in series.iter().enumerate() {
            assert!(!series[i + 1..].contains(a), "{series:?}");
        }
        assert_ne!(Marker::of_reference(0), Marker::of_reference(1));
        // The first references are hollow: never the filled shape of one of the first series.
        assert!(!series[..3].contains(&Marker::of_reference(0)));
        assert!(!series[..3].contains(&Marker::of_reference(1)));
    }
}
