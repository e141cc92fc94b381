//! The fleet statistic, pure: each trailer's own change statistic on a bridge with its
//! permutation p-value, the trailers' p-values combined into one per bridge (Stouffer), and the
//! rule that tells a trailer problem from a bridge problem.
//!
//! **Per trailer.** Trailers differ in vehicle, payload and sensor, so each keeps its own
//! baseline per bridge, as the processor does (driveby_process::baseline): its first
//! `baseline` usable crossings of the bridge (gross outliers screened and replaced, at most
//! [`MAX_EXCLUDED_SHARE`] of them) against its last `sliding` usable crossings, compared at
//! matched speed and fitted to each crossing's expected 2 % -> 3 % fall. The statistic's
//! p-value is a permutation test over splits of baseline and current set together, drawn at
//! random and sequentially (Besag & Clifford 1991, "Sequential Monte Carlo p-values",
//! Biometrika 78: 301-304): splits are drawn until `stop_after` of them reach the statistic,
//! at the `l`-th draw, giving `p = stop_after / l`, or until `draws` are drawn with `g` fewer
//! reaching it, giving `(1 + g) / (1 + draws)`. Or the exact share when every split is
//! enumerated. With no change the crossings are exchangeable, so `P(p <= a) <= a` for every
//! `a`, whatever the indicator's distribution; the sequential stop keeps that guarantee and
//! the full test's floor, and an unchanged trailer's p-value costs about `stop_after / p`
//! splits instead of `draws`.
//!
//! **Per bridge.** A damping change moves every trailer's statistic the same way and by about
//! the same amount (the statistic is in units of the expected fall), so the trailers' evidence
//! adds up: Stouffer's `Z = sum(Phi^-1(1 - p_i)) / sqrt(K)`, standard normal (or below: the
//! p-values are super-uniform) with no change for any K, since different trailers' crossings
//! are independent. Fisher's `-2 sum ln p_i` is as well calibrated but is carried by the single
//! smallest p-value, which is what a faulty trailer produces; a Sidak-corrected minimum uses only
//! one trailer and loses power as K grows. The alarm threshold is `Phi^-1(1 - alarm_rate)`, and
//! a bridge is evaluated at most once per `evaluate_every` (a day by default), so that the
//! false-alarm rate per evaluation bounds a yearly one.
//!
//! **Trailer problems.** A trailer whose statistic moves (two-sided p below `move_p`) alone
//! (while at most `flag_fleet_share` of the other trailers' on that bridge move) on at least
//! `flag_share` of its compared bridges is flagged, and left out of every bridge's Z while
//! flagged. A sensor's gain or a payload moves a trailer on every bridge; a bridge's change
//! moves every trailer on one bridge.

use std::time::Duration;

use driveby_dsp::normalise::{
    gross_outliers, partition, sensitivity_weighted_change, split_null_by,
};
use driveby_dsp::roc::normal_quantile;
use driveby_dsp::stats::special::normal_sf;
use driveby_wire::report::CrossingReport;

/// A baseline crossing farther than this from the others, in robust local sigmas, is excluded
/// (the processor's cut: driveby_process::baseline::OUTLIER_CUT_SIGMAS).
pub const OUTLIER_CUT_SIGMAS: f64 = 8.0;
/// At most this share of a baseline is excluded (the processor's).
pub const MAX_EXCLUDED_SHARE: f64 = 0.1;

/// How the fleet statistic is computed (fleet.toml `[statistic]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StatConfig {
    /// Crossings in each trailer's baseline of a bridge.
    pub baseline: usize,
    /// Each trailer's current set: its last usable crossings of the bridge.
    pub sliding: usize,
    /// Splits drawn for a p-value; its smallest value is `1 / (draws + 1)`, so it must be
    /// below `alarm_rate` for one trailer alone to raise an alarm.
    pub draws: usize,
    /// The sequential p-value stops drawing once this many splits reached the statistic
    /// (Besag & Clifford's `h`); `0` draws all `draws` splits every time.
    pub stop_after: usize,
    /// False alarms per evaluation of a bridge, state 'warning'.
    pub warning_rate: f64,
    /// False alarms per evaluation of a bridge, state 'alarm'. A bridge is evaluated at most
    /// once per `evaluate_every`, so its false alarms in a year are at most
    /// `alarm_rate * year / evaluate_every` (the union bound over its evaluations): with the
    /// defaults, 0.05 / 365 once a day, 5 % a year.
    pub alarm_rate: f64,
    /// A bridge is evaluated at most this often (wall clock of the database), however many
    /// stored crossings queue it meanwhile; zero evaluates it on every change.
    pub evaluate_every: Duration,
    /// A trailer's statistic "moved" on a bridge when its two-sided p-value is below this.
    pub move_p: f64,
    /// A trailer is judged only with this many compared bridges.
    pub flag_min_bridges: usize,
    /// ... and flagged when it moved alone on at least this share of them; alone: while at
    /// most this share of the other trailers on the bridge moved.
    pub flag_share: f64,
    pub flag_fleet_share: f64,
}

impl Default for StatConfig {
    fn default() -> Self {
        Self {
            baseline: 50,
            sliding: 20,
            draws: 9999,
            stop_after: 20,
            warning_rate: 0.05,
            alarm_rate: 0.05 / 365.0,
            evaluate_every: Duration::from_secs(86_400),
            move_p: 0.01,
            flag_min_bridges: 3,
            flag_share: 0.5,
            flag_fleet_share: 0.2,
        }
    }
}

/// The most false alarms a bridge can raise in a year with no change: the union bound over
/// the evaluations a year holds at `evaluate_every` (None when every change is evaluated, which
/// bounds nothing).
pub fn yearly_alarm_bound(cfg: &StatConfig) -> Option<f64> {
    let every = cfg.evaluate_every.as_secs_f64();
    (every > 0.0).then(|| (cfg.alarm_rate * 365.0 * 86_400.0 / every).min(1.0))
}

/// One crossing usable for the statistic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Usable {
    pub value: f64,
    pub speed_mps: f64,
    pub expected_fall: f64,
}

/// The indicator kind and usable figures of a stored report (JSON), if it is usable: complete,
/// no quality flag, a finite damping indicator and a positive speed. Reads only those fields
/// (the evaluation sends no more for rows stored before migration 0016).
pub fn usable(report_json: &str) -> Option<(String, Usable)> {
    let r: serde_json::Value = serde_json::from_str(report_json).ok()?;
    let complete = r.get("complete")?.as_bool()?;
    let no_flags = r.get("quality")?.get("flags")?.as_array()?.is_empty();
    let d = r.get("damping")?;
    usable_fields(
        complete,
        no_flags,
        d.get("kind")?.as_str()?,
        d.get("value")?.as_f64()?,
        d.get("expected_fall")
            .and_then(|v| v.as_f64())
            .unwrap_or(1.0),
        r.get("speed_mps")?.as_f64()?,
    )
}

/// The same for a report already read, as the ingest worker stores it in the crossing's
/// `stat_*` columns (migration 0016).
pub fn usable_report(r: &CrossingReport) -> Option<(String, Usable)> {
    let d = r.damping.as_ref()?;
    usable_fields(
        r.complete,
        r.quality.flags.is_empty(),
        d.kind.name(),
        d.value,
        d.expected_fall,
        r.speed_mps,
    )
}

/// The one rule behind [`usable`] and [`usable_report`].
fn usable_fields(
    complete: bool,
    no_flags: bool,
    kind: &str,
    value: f64,
    expected_fall: f64,
    speed_mps: f64,
) -> Option<(String, Usable)> {
    let u = Usable {
        value,
        speed_mps,
        expected_fall,
    };
    let finite = u.value.is_finite() && u.expected_fall.is_finite() && u.speed_mps.is_finite();
    (complete && no_flags && finite && u.speed_mps > 0.0).then(|| (kind.to_owned(), u))
}

/// One trailer's standing on one bridge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrailerStat {
    pub baseline_n: usize,
    pub sliding_n: usize,
    /// `None` while learning (or when no current crossing responds to the change).
    pub statistic: Option<f64>,
    /// One-sided permutation p-value of `statistic` (large statistic: small p).
    pub p_value: Option<f64>,
}

/// A trailer's statistic on a bridge from its usable crossings, oldest first. `seed_key` fixes
/// the splits (bridge and trailer), so every worker computes the same p-value.
pub fn trailer_stat(seed_key: &str, crossings: &[Usable], cfg: &StatConfig) -> TrailerStat {
    let mut base: Vec<Usable> = Vec::with_capacity(cfg.baseline);
    let budget_all = (cfg.baseline as f64 * MAX_EXCLUDED_SHARE) as usize;
    let mut excluded = 0;
    let mut next = 0;
    while base.len() < cfg.baseline && next < crossings.len() {
        base.push(crossings[next]);
        next += 1;
        if base.len() == cfg.baseline && excluded < budget_all {
            let v: Vec<f64> = base.iter().map(|u| u.value).collect();
            let s: Vec<f64> = base.iter().map(|u| u.speed_mps).collect();
            if let Ok(mut out) = gross_outliers(&v, &s, OUTLIER_CUT_SIGMAS, budget_all - excluded) {
                out.sort_unstable();
                for &i in out.iter().rev() {
                    base.remove(i);
                }
                excluded += out.len();
            }
        }
    }
    let rest = &crossings[next..];
    let current = &rest[rest.len().saturating_sub(cfg.sliding)..];
    let learning = TrailerStat {
        baseline_n: base.len(),
        sliding_n: current.len(),
        statistic: None,
        p_value: None,
    };
    if base.len() < cfg.baseline || current.is_empty() {
        return learning;
    }
    match permutation_p(seed_key, &base, current, cfg.draws, cfg.stop_after) {
        Some((s, p)) => TrailerStat {
            statistic: Some(s),
            p_value: Some(p),
            ..learning
        },
        None => learning,
    }
}

fn change(base: [&[f64]; 2], cur: [&[f64]; 3]) -> driveby_dsp::Result<f64> {
    sensitivity_weighted_change(base[0], base[1], cur[0], cur[1], cur[2]).map(|c| -c)
}

/// The statistic of `current` against `base` and its one-sided permutation p-value, drawn
/// sequentially: stopped once `stop_after` splits reached the statistic (`0`: never stopped
/// early). The splits are those of the full test, in the same order, so the sequential
/// p-value and the full one see the same draws up to the stop.
pub fn permutation_p(
    seed_key: &str,
    base: &[Usable],
    current: &[Usable],
    draws: usize,
    stop_after: usize,
) -> Option<(f64, f64)> {
    let col = |x: &[Usable], f: fn(&Usable) -> f64| -> Vec<f64> { x.iter().map(f).collect() };
    let (bv, bs) = (col(base, |u| u.value), col(base, |u| u.speed_mps));
    let (cv, cs, cf) = (
        col(current, |u| u.value),
        col(current, |u| u.speed_mps),
        col(current, |u| u.expected_fall),
    );
    let statistic = change([&bv, &bs], [&cv, &cs, &cf]).ok()?;
    let pool: Vec<Usable> = base.iter().chain(current).copied().collect();
    let (pv, ps, pf) = (
        col(&pool, |u| u.value),
        col(&pool, |u| u.speed_mps),
        col(&pool, |u| u.expected_fall),
    );
    let (n, m) = (base.len(), current.len());
    let seed = fnv1a(seed_key.as_bytes()) ^ ((n as u64) << 32 | m as u64);
    let total = binomial(n + m, m);
    let exact = total <= draws as f64;
    // Draws made and how many reached the statistic; once `stop_after` did, the remaining
    // splits are not evaluated (the exact enumeration is never stopped).
    let (mut drawn, mut above) = (0_usize, 0_usize);
    let stop = if exact || stop_after == 0 {
        usize::MAX
    } else {
        stop_after
    };
    split_null_by(n + m, m, draws, seed, |in_current| {
        if above >= stop {
            return Ok(f64::NAN);
        }
        let (b_v, s_v) = partition(&pv, in_current);
        let (b_s, s_s) = partition(&ps, in_current);
        let (_, s_f) = partition(&pf, in_current);
        let c = change([&b_v, &b_s], [&s_v, &s_s, &s_f])?;
        drawn += 1;
        above += usize::from(c >= statistic);
        Ok(c)
    })
    .ok()?;
    // Every split enumerated (the real one among them): the exact share. Stopped: h / l.
    // Drawn in full: the real split counts as one more draw.
    let p = if exact || above >= stop {
        above as f64 / drawn as f64
    } else {
        (1 + above) as f64 / (1 + drawn) as f64
    };
    Some((statistic, p.clamp(f64::MIN_POSITIVE, 1.0)))
}

fn binomial(n: usize, k: usize) -> f64 {
    let k = k.min(n - k);
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// Stouffer's Z of one-sided p-values and its p-value; `None` for no p-value.
pub fn stouffer(p_values: &[f64]) -> Option<(f64, f64)> {
    if p_values.is_empty() {
        return None;
    }
    let sum: f64 = p_values
        .iter()
        .map(|&p| -normal_quantile(p.clamp(1e-300, 1.0 - 1e-16)))
        .sum();
    let z = sum / (p_values.len() as f64).sqrt();
    Some((z, normal_sf(z)))
}

/// A bridge's state from its Z (`None`: learning).
pub fn state(z: Option<f64>, cfg: &StatConfig) -> &'static str {
    match z {
        None => "learning",
        Some(z) if z > alarm_threshold(cfg) => "alarm",
        Some(z) if z > warning_threshold(cfg) => "warning",
        Some(_) => "normal",
    }
}

pub fn alarm_threshold(cfg: &StatConfig) -> f64 {
    -normal_quantile(cfg.alarm_rate)
}

pub fn warning_threshold(cfg: &StatConfig) -> f64 {
    -normal_quantile(cfg.warning_rate)
}

/// Whether a one-sided p-value "moved" (either way) at two-sided level `move_p`.
pub fn moved(p: f64, cfg: &StatConfig) -> bool {
    p.min(1.0 - p) * 2.0 < cfg.move_p
}

/// A trailer "moved alone" on a bridge when its statistic moved there while at most
/// `flag_fleet_share` of the other trailers' statistics on the bridge did (`others_moved` of
/// `others`); a bridge whose every trailer moved is a bridge problem.
pub fn moved_alone(moved: bool, others: usize, others_moved: usize, cfg: &StatConfig) -> bool {
    moved && (others == 0 || others_moved as f64 / others as f64 <= cfg.flag_fleet_share)
}

/// The trailer-problem verdict: it moved alone on `alone` of its `bridges` compared bridges.
pub fn trailer_problem(bridges: usize, alone: usize, cfg: &StatConfig) -> bool {
    bridges >= cfg.flag_min_bridges && alone as f64 / bridges as f64 >= cfg.flag_share
}

/// 64-bit FNV-1a: a fixed seed per key.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stouffer_of_one_p_is_its_own_z_and_of_opposites_is_zero() {
        let (z, p) = stouffer(&[0.025]).expect("a Z");
        assert!((z - 1.959_963_985).abs() < 1e-6, "{z}");
        assert!((p - 0.025).abs() < 1e-9);
        let (z, _) = stouffer(&[0.1, 0.9]).expect("a Z");
        assert!(z.abs() < 1e-9);
        // Four trailers each at z = 1: Z = 4 / 2 = 2.
        let p1 = normal_sf(1.0);
        let (z, _) = stouffer(&[p1; 4]).expect("a Z");
        assert!((z - 2.0).abs() < 1e-6, "{z}");
        assert!(stouffer(&[]).is_none());
    }

    #[test]
    fn usable_needs_a_complete_clean_report_with_a_finite_indicator() {
        let good = r#"{"complete":true,"speed_mps":20.0,"quality":{"flags":[]},
            "damping":{"kind":"excitation_norm","value":-1.5,"expected_fall":0.2}}"#;
        let (k, u) = usable(good).expect("usable");
        assert_eq!(k, "excitation_norm");
        assert_eq!(u.value, -1.5);
        assert_eq!(u.expected_fall, 0.2);
        for bad in [
            good.replace("true", "false"),
            good.replace("[]", "[\"saturation\"]"),
            good.replace("20.0", "0.0"),
            good.replace(r#""damping""#, r#""nodamping""#),
            "not json".to_owned(),
        ] {
            assert!(usable(&bad).is_none(), "{bad}");
        }
    }

    #[test]
    fn trailer_problem_needs_enough_bridges_moved_alone() {
        let cfg = StatConfig::default();
        assert!(moved_alone(true, 5, 1, &cfg));
        assert!(moved_alone(true, 0, 0, &cfg), "alone on the bridge");
        assert!(!moved_alone(true, 5, 3, &cfg), "the bridge moved");
        assert!(!moved_alone(false, 5, 0, &cfg));
        assert!(trailer_problem(4, 2, &cfg));
        assert!(!trailer_problem(2, 2, &cfg), "too few bridges");
        assert!(!trailer_problem(4, 1, &cfg), "alone on too few");
    }
}
