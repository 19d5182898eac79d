//! ARSOn's lab bench: what turns Monte Carlo runs and coverage plans into files people read.
//!
//! - [`sweep`]: sweep files into validated jobs ([`sweep::Sweep`]), every cell's psychic time and
//!   lower bound ([`sweep::baselines`]), the atomic job store with its tables `runs.csv`,
//!   `summary.csv` and `baselines.csv` and the merge of shards ([`sweep::store`]), and a sweep's
//!   figures and their choices, what `arson plot` redraws ([`sweep::plots`]).
//! - [`manifest`]: the provenance of an output folder (`manifest.json`): the only wall-clock
//!   reads.
//! - [`figures`]: boxplots, line figures in small multiples, run pictures and coverage pictures
//!   (SVG with plotters, PNG through resvg, PDF through svg2pdf), with axis choices made from the
//!   data ([`figures::axis`]); [`coverage_plots`]: chapter 3's maps and overlap figure;
//!   [`coverage_figures`]: every figure of chapter 3 into one folder.
//! - [`references`]: reference lines for the mean plots, read from CSV and kept in the sweep's
//!   folder (`references.csv`).
//! - [`replay`]: one traced run read back from a trace, for its picture ([`replay::picture`])
//!   and for the self-contained page that plays it ([`replay::page`]).
//! - [`report`]: the human summary and the JSON report of `arson run`.
//!
//! Everything here is deterministic but the manifest: the same jobs give the same bytes.

pub mod compare;
pub mod coverage_figures;
pub mod coverage_plots;
pub mod figures;
pub mod manifest;
pub mod references;
pub mod replay;
pub mod report;
pub mod sweep;
