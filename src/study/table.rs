//! The estimator table: every sampled estimator of a sweep judged on the same inputs
//! against the same ground truth.
//!
//! From a sweep's rows ([`crate::study::sweep`], typically `--vary estimator=... --vary
//! samples=...`), one [`TableRow`] per (estimator, sample count, `r_max`, RSM size),
//! averaged over the swept seeds (and over any other varied parameter):
//!
//! * `share_of_t`: `mean(S) / mean(T)` over the covered pixels (1 + the `S - T` term's
//!   share);
//! * `relative_mse_vs_t`: the relative MSE of `S` against `T`;
//! * `target` and `relative_mse_vs_target`: the estimator's own expectation, [`Target`]
//!   (`Dr` for the estimators that sample the disc, `D` for those that sample the whole
//!   map), and the relative MSE of `S` against it: the part of the error that more
//!   samples remove;
//! * `flip_vs_t`: the mean FLIP of `S` against `T`;
//! * `scale_factor`, `scaled_relative_mse`: the best single factor `s* = sum S T / sum
//!   S^2` and the relative MSE of `s* S` against `T` (structure and scale apart);
//! * `gather_seconds`: the wall-clock seconds of the gather of `S` for the frame (the
//!   RSM's rendering excluded; under load this is only indicative).
//!
//! And per (estimator, `r_max`, RSM size) the smallest swept sample count whose FLIP
//! against `T` is below [`FLIP_GOAL`] ([`Reach`]), or none up to the largest swept.

use std::fmt::Write as _;

use crate::settings::Estimator;
use crate::study::sweep::{Parameter, SweepRow, Value};

/// The FLIP against `T` the table asks each estimator to reach.
pub const FLIP_GOAL: f64 = 0.05;

/// What a sampled estimator converges to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// `Dr`, the exhaustive sum over the disc.
    Disc,
    /// `D`, the exhaustive sum over the map.
    Map,
}

impl Target {
    /// The quantity's name, `Dr` or `D`.
    pub fn name(self) -> &'static str {
        match self {
            Target::Disc => "Dr",
            Target::Map => "D",
        }
    }
}

/// The target of `estimator`: `D` for the estimators that sample the whole map, `Dr` for
/// the others (every estimator that draws its samples from the disc, `babylon` and `fwog`
/// included, whatever their bias against it).
pub fn target(estimator: Estimator) -> Target {
    match estimator {
        Estimator::ExhaustiveMap | Estimator::FluxImportance => Target::Map,
        _ => Target::Disc,
    }
}

/// One line of the table (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct TableRow {
    /// The scene.
    pub scene: String,
    /// The estimator.
    pub estimator: Estimator,
    /// Gather samples per receiver.
    pub samples: u32,
    /// The disc's radius, a fraction of the map's side.
    pub r_max: f32,
    /// The RSM's side, texels.
    pub rsm_size: u32,
    /// How many sweep points were averaged (seeds).
    pub points: usize,
    /// `mean(S) / mean(T)`.
    pub share_of_t: f64,
    /// Relative MSE of `S` against `T`.
    pub relative_mse_vs_t: f64,
    /// The estimator's own target.
    pub target: Target,
    /// Relative MSE of `S` against its target.
    pub relative_mse_vs_target: f64,
    /// Mean FLIP of `S` against `T`.
    pub flip_vs_t: f64,
    /// The best single scale factor of `S` against `T`.
    pub scale_factor: f64,
    /// Relative MSE of the scaled `S` against `T`.
    pub scaled_relative_mse: f64,
    /// Seconds of the gather of `S`, wall clock.
    pub gather_seconds: f64,
    /// The limits every disc estimator, every map estimator and every RSM converge to:
    /// `mean(Dr) / mean(T)`, `mean(D) / mean(T)` and `mean(U) / mean(T)` (from the error
    /// terms' shares), and the FLIP of `U` against `T`: what even the converged RSM of a
    /// fine map scores, visibility and the references' noise included.
    pub limits: [f64; 4],
}

/// The sample count an estimator needs to reach [`FLIP_GOAL`] against `T`.
#[derive(Clone, Debug, PartialEq)]
pub struct Reach {
    /// The estimator.
    pub estimator: Estimator,
    /// The disc's radius.
    pub r_max: f32,
    /// The RSM's side.
    pub rsm_size: u32,
    /// The smallest swept sample count with FLIP below the goal, if any.
    pub samples: Option<u32>,
    /// The largest swept sample count.
    pub max_samples: u32,
}

impl Reach {
    /// `64`, or `not reached up to 1024`.
    pub fn text(&self) -> String {
        match self.samples {
            Some(k) => k.to_string(),
            None => format!("not reached up to {}", self.max_samples),
        }
    }
}

fn int_of(row: &SweepRow, p: Parameter) -> u32 {
    match row.value(p) {
        Some(Value::Int(n)) => u32::try_from(n).unwrap_or(u32::MAX),
        _ => 0,
    }
}

fn real_of(row: &SweepRow, p: Parameter) -> f32 {
    row.value(p).and_then(Value::as_f64).unwrap_or(0.0) as f32
}

fn estimator_of(row: &SweepRow) -> Estimator {
    match row.value(Parameter::Estimator) {
        Some(Value::Estimator(e)) => e,
        _ => Estimator::Unbiased,
    }
}

/// The table of a sweep of `scene`: rows grouped by (estimator, samples, `r_max`, RSM
/// size) in the order first met, each the mean of its points.
pub fn rows(scene: &str, sweep: &[SweepRow]) -> Vec<TableRow> {
    let mut out: Vec<TableRow> = Vec::new();
    for r in sweep {
        let (Some(total), Some(sampling)) = (r.term("total_sampled"), r.term("sampling")) else {
            continue;
        };
        let estimator = estimator_of(r);
        let target = target(estimator);
        let key = (
            estimator,
            int_of(r, Parameter::Samples),
            real_of(r, Parameter::RMax),
            int_of(r, Parameter::RsmSize),
        );
        let relative_mse_vs_target = match target {
            Target::Disc => sampling.metrics.relative_mse,
            Target::Map => r.fit.relative_mse_vs_d,
        };
        let share = |name: &str| r.term(name).map_or(0.0, |t| t.metrics.share_of_t);
        // Dr - T = (S - T) - (S - Dr); D - T = (Dr - T) - (Dr - D); U - T is visibility.
        let dr = total.metrics.share_of_t - sampling.metrics.share_of_t;
        let limits = [
            1.0 + dr,
            1.0 + dr - share("truncation"),
            1.0 + share("visibility"),
            r.term("visibility").map_or(0.0, |t| t.metrics.flip),
        ];
        let values = [
            1.0 + total.metrics.share_of_t,
            total.metrics.relative_mse,
            relative_mse_vs_target,
            total.metrics.flip,
            r.fit.scale_factor,
            r.fit.scaled_relative_mse,
            r.seconds.s,
        ];
        let k = match out
            .iter()
            .position(|t| (t.estimator, t.samples, t.r_max, t.rsm_size) == key)
        {
            Some(k) => k,
            None => {
                out.push(TableRow {
                    scene: scene.to_string(),
                    estimator,
                    samples: key.1,
                    r_max: key.2,
                    rsm_size: key.3,
                    points: 0,
                    share_of_t: 0.0,
                    relative_mse_vs_t: 0.0,
                    target,
                    relative_mse_vs_target: 0.0,
                    flip_vs_t: 0.0,
                    scale_factor: 0.0,
                    scaled_relative_mse: 0.0,
                    gather_seconds: 0.0,
                    limits,
                });
                out.len() - 1
            }
        };
        let t = &mut out[k];
        // Running mean: x_n = x_{n-1} + (v - x_{n-1}) / n.
        t.points += 1;
        let n = t.points as f64;
        for (field, v) in [
            &mut t.share_of_t,
            &mut t.relative_mse_vs_t,
            &mut t.relative_mse_vs_target,
            &mut t.flip_vs_t,
            &mut t.scale_factor,
            &mut t.scaled_relative_mse,
            &mut t.gather_seconds,
        ]
        .into_iter()
        .zip(values)
        {
            *field += (v - *field) / n;
        }
    }
    out
}

/// Per (estimator, `r_max`, RSM size), in the order first met: the smallest sample count
/// whose FLIP against `T` is below [`FLIP_GOAL`].
pub fn reaches(rows: &[TableRow]) -> Vec<Reach> {
    let mut out: Vec<Reach> = Vec::new();
    for r in rows {
        let key = (r.estimator, r.r_max, r.rsm_size);
        let k = match out
            .iter()
            .position(|q| (q.estimator, q.r_max, q.rsm_size) == key)
        {
            Some(k) => k,
            None => {
                out.push(Reach {
                    estimator: r.estimator,
                    r_max: r.r_max,
                    rsm_size: r.rsm_size,
                    samples: None,
                    max_samples: 0,
                });
                out.len() - 1
            }
        };
        let q = &mut out[k];
        q.max_samples = q.max_samples.max(r.samples);
        if r.flip_vs_t < FLIP_GOAL && q.samples.is_none_or(|s| r.samples < s) {
            q.samples = Some(r.samples);
        }
    }
    out
}

fn reach_of<'a>(reaches: &'a [Reach], r: &TableRow) -> Option<&'a Reach> {
    reaches
        .iter()
        .find(|q| (q.estimator, q.r_max, q.rsm_size) == (r.estimator, r.r_max, r.rsm_size))
}

/// The columns of `estimators.csv`.
pub const CSV_COLUMNS: [&str; 19] = [
    "scene",
    "estimator",
    "samples",
    "r_max",
    "rsm_size",
    "points",
    "share_of_t",
    "relative_mse_vs_t",
    "target",
    "relative_mse_vs_target",
    "flip_vs_t",
    "scale_factor",
    "scaled_relative_mse",
    "gather_seconds",
    "samples_for_flip_below_0.05",
    "dr_share_of_t",
    "d_share_of_t",
    "u_share_of_t",
    "u_flip_vs_t",
];

/// `estimators.csv`: a header, then one line per row (no field holds a comma).
pub fn csv_text(rows: &[TableRow]) -> String {
    let reaches = reaches(rows);
    let mut out = CSV_COLUMNS.join(",");
    out.push('\n');
    for r in rows {
        let reach = reach_of(&reaches, r).map(Reach::text).unwrap_or_default();
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{:e},{:e},{},{:e},{:e},{:e},{:e},{:e},{},{:e},{:e},{:e},{:e}",
            r.scene.replace(',', ";"),
            r.estimator.name(),
            r.samples,
            r.r_max,
            r.rsm_size,
            r.points,
            r.share_of_t,
            r.relative_mse_vs_t,
            r.target.name(),
            r.relative_mse_vs_target,
            r.flip_vs_t,
            r.scale_factor,
            r.scaled_relative_mse,
            r.gather_seconds,
            reach,
            r.limits[0],
            r.limits[1],
            r.limits[2],
            r.limits[3]
        );
    }
    out
}

const HEADINGS: [&str; 11] = [
    "estimator",
    "K",
    "mean(S)/mean(T)",
    "rel. MSE vs T",
    "target",
    "rel. MSE vs target",
    "FLIP vs T",
    "scale s*",
    "rel. MSE of s* S vs T",
    "gather s",
    "K for FLIP < 0.05",
];

fn cells(r: &TableRow, reach: &str) -> [String; 11] {
    [
        r.estimator.name().to_string(),
        r.samples.to_string(),
        format!("{:.3}", r.share_of_t),
        format!("{:.3e}", r.relative_mse_vs_t),
        r.target.name().to_string(),
        format!("{:.3e}", r.relative_mse_vs_target),
        format!("{:.3}", r.flip_vs_t),
        format!("{:.3}", r.scale_factor),
        format!("{:.3e}", r.scaled_relative_mse),
        format!("{:.2}", r.gather_seconds),
        reach.to_string(),
    ]
}

/// The table as Markdown (one table; `r_max` and the RSM size in a line above it when
/// they are the same for every row, as columns of the estimator otherwise).
pub fn markdown(rows: &[TableRow]) -> String {
    let reaches = reaches(rows);
    let mut out = String::new();
    let uniform = rows
        .windows(2)
        .all(|w| (w[0].r_max, w[0].rsm_size) == (w[1].r_max, w[1].rsm_size));
    if let (true, Some(first)) = (uniform, rows.first()) {
        let [dr, d, u, u_flip] = first.limits;
        let _ = writeln!(
            out,
            "`r_max` = {}, RSM {}x{}; means over {} seed(s) per row. What the estimators \
             converge to, as a share of `mean(T)`: `Dr` {dr:.3}, `D` {d:.3} (`U` {u:.3}); \
             FLIP of `U` against `T`: {u_flip:.3}.\n",
            first.r_max, first.rsm_size, first.rsm_size, first.points
        );
    }
    let _ = writeln!(out, "| {} |", HEADINGS.join(" | "));
    let _ = writeln!(out, "|{}", " --- |".repeat(HEADINGS.len()));
    for r in rows {
        let reach = reach_of(&reaches, r).map(Reach::text).unwrap_or_default();
        let mut c = cells(r, &reach);
        if !uniform {
            c[0] = format!("{} (r_max {}, RSM {})", c[0], r.r_max, r.rsm_size);
        }
        let _ = writeln!(out, "| {} |", c.join(" | "));
    }
    out
}

/// The table as an HTML section for the sweep's report (`escape` is the report's).
pub fn html(rows: &[TableRow], escape: impl Fn(&str) -> String) -> String {
    let reaches = reaches(rows);
    let mut h = String::from(
        "<h2>Estimators</h2><p>Each sampled estimator on the same RSM against the same \
         ground truth T, averaged over the swept seeds: mean(S)/mean(T), the relative MSE \
         against T and against the estimator's own target (Dr for the disc, D for the whole \
         map), FLIP against T, the best single scale factor s* = sum S T / sum S<sup>2</sup> \
         and the relative MSE that remains after it (structure without scale), the \
         gather's wall-clock seconds, and the smallest swept sample count with FLIP below \
         0.05 (also in <code>estimators.csv</code>).</p><div class=\"scroll\"><table><tr>",
    );
    for c in ["r_max", "RSM"].iter().chain(HEADINGS.iter()) {
        let _ = write!(h, "<th>{}</th>", escape(c));
    }
    h.push_str("</tr>");
    for r in rows {
        let reach = reach_of(&reaches, r).map(Reach::text).unwrap_or_default();
        let _ = write!(h, "<tr><td>{}</td><td>{}</td>", r.r_max, r.rsm_size);
        for c in cells(r, &reach) {
            let _ = write!(h, "<td>{}</td>", escape(&c));
        }
        h.push_str("</tr>");
    }
    h.push_str("</table></div>");
    if let Some(first) = rows.first() {
        let [dr, d, u, u_flip] = first.limits;
        let _ = write!(
            h,
            "<p>What the estimators converge to, as a share of mean(T) (r_max {}, RSM {}): \
             Dr {dr:.3}, D {d:.3}, U {u:.3}; FLIP of U against T: {u_flip:.3}.</p>",
            first.r_max, first.rsm_size
        );
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::decomposition::TermMetrics;
    use crate::study::sweep::{SampledFit, StageSeconds, SweepTerm};

    fn term(name: &str, share: f64, rel: f64, flip: f64) -> SweepTerm {
        SweepTerm {
            metrics: TermMetrics {
                name: name.into(),
                expression: String::new(),
                mean: [0.0; 3],
                share_of_t: share,
                mean_abs: 0.0,
                rmse: 0.0,
                relative_mse: rel,
                flip,
                noise_floor: 0.0,
            },
            relative_mse_floor: 0.0,
            rmse_floor: 0.0,
        }
    }

    fn row(e: Estimator, samples: u64, seed: u64, share: f64, flip: f64) -> SweepRow {
        SweepRow {
            index: 0,
            parameters: vec![
                (Parameter::Samples, Value::Int(samples)),
                (Parameter::RsmSize, Value::Int(64)),
                (Parameter::RMax, Value::Real(0.1)),
                (Parameter::Estimator, Value::Estimator(e)),
                (Parameter::Seed, Value::Int(seed)),
            ],
            min_distance: 0.0,
            spp: 4,
            reference_seed: 0,
            terms: vec![
                term("sampling", 0.0, 0.5, 0.0),
                term("total_sampled", share, 0.25, flip),
            ],
            recomputed_fraction: 0.0,
            fit: SampledFit {
                scale_factor: 2.0,
                scaled_relative_mse: 0.125,
                relative_mse_vs_d: 0.75,
            },
            seconds: StageSeconds {
                s: 1.0 + seed as f64,
                ..StageSeconds::default()
            },
        }
    }

    #[test]
    fn rows_average_over_seeds_and_reaches_find_the_first_count_below_the_goal() {
        let sweep = [
            row(Estimator::Paper, 16, 0, -0.8, 0.2),
            row(Estimator::Paper, 16, 1, -0.6, 0.1),
            row(Estimator::Paper, 64, 0, -0.5, 0.04),
            row(Estimator::Fwog, 16, 0, -0.9, 0.3),
            row(Estimator::Fwog, 64, 0, -0.9, 0.3),
        ];
        let t = rows("box", &sweep);
        assert_eq!(t.len(), 4);
        assert_eq!(
            (t[0].estimator, t[0].samples, t[0].points),
            (Estimator::Paper, 16, 2)
        );
        assert!((t[0].share_of_t - 0.3).abs() < 1e-12, "{}", t[0].share_of_t);
        assert!((t[0].flip_vs_t - 0.15).abs() < 1e-12);
        assert!((t[0].gather_seconds - 1.5).abs() < 1e-12);
        assert_eq!(t[0].target, Target::Disc);
        assert_eq!(t[0].relative_mse_vs_target, 0.5);
        assert_eq!((t[0].scale_factor, t[0].scaled_relative_mse), (2.0, 0.125));
        let r = reaches(&t);
        assert_eq!(r.len(), 2);
        assert_eq!(r[0].text(), "64");
        assert_eq!(r[1].text(), "not reached up to 64");
        let csv = csv_text(&t);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 5);
        assert_eq!(lines[0].split(',').count(), CSV_COLUMNS.len());
        assert!(
            lines[1].starts_with("box,paper,16,0.1,64,2,"),
            "{}",
            lines[1]
        );
        assert!(lines[4].contains(",not reached up to 64,"), "{}", lines[4]);
        let md = markdown(&t);
        assert!(md.contains("| fwog | 64 |"), "{md}");
        assert_eq!(target(Estimator::ExhaustiveMap), Target::Map);
        // Dr - T = (S - T) - (S - Dr): -0.8 - 0 for the first point.
        assert!((t[0].limits[0] - 0.2).abs() < 1e-12, "{:?}", t[0].limits);
    }
}
