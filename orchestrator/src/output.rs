//! Shapes that the outputs share (docs/OUTPUTS.md): a cell or a grid's size by its two axes,
//! and the sensor by its options' names. One definition each, so that a run's record, its
//! trace and the tables built from them name the same thing the same way.

use serde::{Deserialize, Serialize};

/// A pair along the grid's two axes, written `{"a": .., "b": ..}`: for a cell its 1-based
/// column `a` (1 to A) and row `b` (1 to B), as in the thesis; for a grid its size, A columns
/// and B rows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(from = "AbFields")]
pub struct Ab {
    /// Column (1-based), or the number of columns.
    pub a: u32,
    /// Row (1-based), or the number of rows.
    pub b: u32,
}

impl Ab {
    /// `[a, b]`.
    pub fn pair(self) -> [u32; 2] {
        [self.a, self.b]
    }
}

/// An [`Ab`] as read: also the bare pair `[a, b]` that traces and records held before issue
/// 35 (so older traces still replay).
#[derive(Deserialize)]
#[serde(untagged)]
enum AbFields {
    Named { a: u32, b: u32 },
    Pair([u32; 2]),
}

impl From<AbFields> for Ab {
    fn from(f: AbFields) -> Self {
        match f {
            AbFields::Named { a, b } => Self { a, b },
            AbFields::Pair([a, b]) => Self { a, b },
        }
    }
}

impl From<[u32; 2]> for Ab {
    fn from([a, b]: [u32; 2]) -> Self {
        Self { a, b }
    }
}

impl std::fmt::Display for Ab {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "({}, {})", self.a, self.b)
    }
}

/// The sensor model as its options are named (`--ptp`, `--pfp`, `--prior`, `--p-sure`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(from = "SensorFields")]
pub struct SensorOptions {
    /// `P_TP`: the chance that a sample of a fire cell is positive.
    pub ptp: f64,
    /// `P_FP`: the chance that a sample of a cell without fire is positive.
    pub pfp: f64,
    /// Every cell's prior of fire (with a prior map, the map's mean).
    pub prior: f64,
    /// The posterior at which a cell is confirmed.
    #[serde(rename = "p-sure")]
    pub p_sure: f64,
}

/// [`SensorOptions`] as read: also the bare `[P_TP, P_FP, prior, p_sure]` of traces written
/// before issue 35.
#[derive(Deserialize)]
#[serde(untagged)]
enum SensorFields {
    Named {
        ptp: f64,
        pfp: f64,
        prior: f64,
        #[serde(rename = "p-sure")]
        p_sure: f64,
    },
    List([f64; 4]),
}

impl From<SensorFields> for SensorOptions {
    fn from(f: SensorFields) -> Self {
        let [ptp, pfp, prior, p_sure] = match f {
            SensorFields::Named {
                ptp,
                pfp,
                prior,
                p_sure,
            } => [ptp, pfp, prior, p_sure],
            SensorFields::List(list) => list,
        };
        Self {
            ptp,
            pfp,
            prior,
            p_sure,
        }
    }
}

impl From<&arson_protocol::params::SensorModel> for SensorOptions {
    fn from(m: &arson_protocol::params::SensorModel) -> Self {
        Self {
            ptp: m.p_tp,
            pfp: m.p_fp,
            prior: m.prior,
            p_sure: m.p_sure,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_and_sensors_read_named_and_as_the_old_bare_lists() {
        let named: Ab =
            serde_json::from_str(r#"{"a": 3, "b": 7}"#).unwrap_or_else(|e| panic!("{e}"));
        let pair: Ab = serde_json::from_str("[3, 7]").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((named, pair), (Ab { a: 3, b: 7 }, Ab { a: 3, b: 7 }));
        assert_eq!(
            serde_json::to_string(&named).ok().as_deref(),
            Some(r#"{"a":3,"b":7}"#)
        );
        let s: SensorOptions =
            serde_json::from_str("[0.9, 0.05, 0.01, 0.95]").unwrap_or_else(|e| panic!("{e}"));
        let text = serde_json::to_string(&s).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(text, r#"{"ptp":0.9,"pfp":0.05,"prior":0.01,"p-sure":0.95}"#);
        let back: SensorOptions = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(back, s);
        assert!(serde_json::from_str::<Ab>(r#"{"a": 3}"#).is_err());
    }
}
