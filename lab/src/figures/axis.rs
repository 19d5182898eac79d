//! Axis choices a reader expects, made from the data: a time unit that gives readable numbers,
//! integer ticks for counts, a log axis when values span more than two decades, and tick labels
//! without trailing zeros.

/// The unit search times are drawn in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeUnit {
    /// Seconds.
    Seconds,
    /// Minutes.
    Minutes,
    /// Hours.
    Hours,
}

impl TimeUnit {
    /// The unit for times up to `max_s` seconds: seconds below 2 min, minutes below 2 h, else
    /// hours (so the largest tick reads between 2 and about 120).
    pub fn for_max_s(max_s: f64) -> Self {
        if max_s < 120.0 {
            Self::Seconds
        } else if max_s < 2.0 * 3600.0 {
            Self::Minutes
        } else {
            Self::Hours
        }
    }

    /// Seconds in one unit.
    pub fn seconds(self) -> f64 {
        match self {
            Self::Seconds => 1.0,
            Self::Minutes => 60.0,
            Self::Hours => 3600.0,
        }
    }

    /// Its symbol: `s`, `min` or `h`.
    pub fn symbol(self) -> &'static str {
        match self {
            Self::Seconds => "s",
            Self::Minutes => "min",
            Self::Hours => "h",
        }
    }

    /// The unit named `s`, `min` or `h`.
    pub fn parse(text: &str) -> Option<Self> {
        match text {
            "s" => Some(Self::Seconds),
            "min" => Some(Self::Minutes),
            "h" => Some(Self::Hours),
            _ => None,
        }
    }

    /// The units' names, for messages.
    pub const ALLOWED: &'static str = "s, min or h";
}

/// How a numeric axis is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisScale {
    /// Logarithmic.
    pub log: bool,
    /// Every value is a whole number (a count): ticks on whole numbers only.
    pub integer: bool,
    /// The smallest value.
    pub min: f64,
    /// The largest value.
    pub max: f64,
}

impl AxisScale {
    /// The scale of `values`: log when `log` says so, or, left to the data (`None`), when every
    /// value is positive and the largest is more than 100 times the smallest.
    pub fn of(values: impl IntoIterator<Item = f64>, log: Option<bool>) -> Self {
        let (mut min, mut max, mut integer) = (f64::INFINITY, f64::NEG_INFINITY, true);
        for v in values.into_iter().filter(|v| v.is_finite()) {
            min = min.min(v);
            max = max.max(v);
            integer &= v.fract() == 0.0;
        }
        if min > max {
            (min, max) = (0.0, 1.0);
        }
        let positive = min > 0.0;
        let log = positive && log.unwrap_or(max / min > 100.0);
        Self {
            log,
            integer,
            min,
            max,
        }
    }

    /// The drawn range: the values with 5% room either side (in log space for a log axis).
    pub fn padded(&self) -> (f64, f64) {
        if self.log {
            let (lo, hi) = (
                self.min.log10(),
                self.max.log10().max(self.min.log10() + 1e-9),
            );
            let pad = (hi - lo) * 0.05;
            (10f64.powf(lo - pad), 10f64.powf(hi + pad))
        } else {
            let span = (self.max - self.min).max(if self.integer { 1.0 } else { 1e-9 });
            let pad = span * 0.05;
            (self.min - pad, self.max + pad)
        }
    }

    /// How many labels to ask for: one per whole number for a count axis of up to 20, else 10.
    pub fn labels(&self) -> usize {
        if self.integer && !self.log && self.max - self.min <= 20.0 {
            (self.max - self.min) as usize + 1
        } else {
            10
        }
    }

    /// The label of tick `v`: empty for a fraction on a count axis.
    pub fn label(&self, v: f64) -> String {
        if self.integer && (v - v.round()).abs() > 1e-9 {
            return String::new();
        }
        tick(v)
    }
}

/// A tick label: the shortest of up to 4 significant digits, without trailing zeros (`1`, not
/// `1.0`; `0.05`; `10000`).
pub fn tick(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return if v.is_finite() {
            "0".into()
        } else {
            v.to_string()
        };
    }
    let digits = (3 - v.abs().log10().floor() as i32).clamp(0, 12) as usize;
    let text = format!("{v:.digits$}");
    let text = if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        text
    };
    if text == "-0" { "0".into() } else { text }
}

/// The range `0 ..= max` with headroom for a y axis from zero, and whether every value is zero
/// (then the range is `0 ..= 1`, said in the figure rather than drawn as six ticks of `0`).
pub fn from_zero(max: f64) -> (f64, bool) {
    if max > 0.0 && max.is_finite() {
        (max * 1.08, false)
    } else {
        (1.0, true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_ticks_and_scales_follow_the_data() {
        assert_eq!(TimeUnit::for_max_s(90.0), TimeUnit::Seconds);
        assert_eq!(TimeUnit::for_max_s(1800.0), TimeUnit::Minutes);
        assert_eq!(TimeUnit::for_max_s(9000.0), TimeUnit::Hours);
        assert_eq!(
            [tick(1.0), tick(0.05), tick(10000.0), tick(2.5), tick(-0.0)],
            ["1", "0.05", "10000", "2.5", "0"]
        );
        assert_eq!(tick(0.001), "0.001");
        // Counts: integer ticks, one per value.
        let agents = AxisScale::of([1.0, 2.0, 10.0], None);
        assert!(agents.integer && !agents.log);
        assert_eq!(agents.labels(), 10);
        assert_eq!(
            (agents.label(3.0), agents.label(2.5)),
            ("3".into(), String::new())
        );
        // The prior from 0.001 to 0.5: more than two decades, a log axis.
        let prior = AxisScale::of([0.001, 0.01, 0.1, 0.5], None);
        assert!(prior.log && !prior.integer);
        // Two decades or less stay linear unless asked; zero never goes on a log axis.
        assert!(!AxisScale::of([1.0, 100.0], None).log);
        assert!(AxisScale::of([1.0, 100.0], Some(true)).log);
        assert!(!AxisScale::of([0.0, 0.5, 1.0], Some(true)).log);
        assert_eq!(from_zero(0.0), (1.0, true));
    }
}
