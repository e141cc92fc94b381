//! Cross-section properties by span (the paper's span study): T-beams from 9 to 21 m by monotone
//! cubic interpolation of a published table, and a 25 m Y-beam. The table is data
//! (`presets/sections.toml`), not code.

use serde::Deserialize;

use crate::error::{Result, VbiError};

const SECTIONS_TOML: &str = include_str!("../presets/sections.toml");

#[derive(Debug, Deserialize)]
struct Table {
    youngs_modulus_pa: f64,
    t_beam: TBeam,
    single: Vec<Single>,
}

#[derive(Debug, Deserialize)]
struct TBeam {
    mass_per_span_kgpm_per_m: f64,
    span_m: Vec<f64>,
    second_moment_m4: Vec<f64>,
}

#[derive(Debug, Deserialize)]
struct Single {
    name: String,
    span_m: f64,
    mass_per_length_kgpm: f64,
    second_moment_m4: f64,
}

/// Section properties for one span.
#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    pub name: String,
    pub youngs_modulus_pa: f64,
    pub mass_per_length_kgpm: f64,
    pub second_moment_m4: f64,
}

/// The section the span study uses for `span_m`.
pub fn section_for_span(span_m: f64) -> Result<Section> {
    let table: Table = toml::from_str(SECTIONS_TOML).map_err(|e| VbiError::Parse {
        what: "built-in presets/sections.toml".into(),
        reason: e.to_string(),
    })?;
    if let Some(s) = table
        .single
        .iter()
        .find(|s| (s.span_m - span_m).abs() < 1e-9)
    {
        return Ok(Section {
            name: s.name.clone(),
            youngs_modulus_pa: table.youngs_modulus_pa,
            mass_per_length_kgpm: s.mass_per_length_kgpm,
            second_moment_m4: s.second_moment_m4,
        });
    }
    let t = &table.t_beam;
    let (lo, hi) = (t.span_m[0], t.span_m[t.span_m.len() - 1]);
    if !(lo..=hi).contains(&span_m) {
        return Err(VbiError::config(
            "bridge.span_m",
            format!(
                "no tabulated section for {span_m} m (T-beams cover {lo}..{hi} m, Y-beam 25 m); \
                 give bridge.mass_per_length_kgpm and bridge.second_moment_m4"
            ),
        ));
    }
    Ok(Section {
        name: "T-beam".into(),
        youngs_modulus_pa: table.youngs_modulus_pa,
        mass_per_length_kgpm: t.mass_per_span_kgpm_per_m * span_m,
        second_moment_m4: pchip(&t.span_m, &t.second_moment_m4, span_m),
    })
}

/// Monotone piecewise-cubic Hermite interpolation (Fritsch-Carlson slopes, as scipy's PCHIP).
pub fn pchip(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let n = xs.len();
    let h: Vec<f64> = xs.windows(2).map(|w| w[1] - w[0]).collect();
    let delta: Vec<f64> = (0..n - 1).map(|k| (ys[k + 1] - ys[k]) / h[k]).collect();
    let mut d = vec![0.0; n];
    for k in 1..n - 1 {
        if delta[k - 1] * delta[k] > 0.0 {
            let w1 = 2.0 * h[k] + h[k - 1];
            let w2 = h[k] + 2.0 * h[k - 1];
            d[k] = (w1 + w2) / (w1 / delta[k - 1] + w2 / delta[k]);
        }
    }
    let end = |h0: f64, h1: f64, d0: f64, d1: f64| {
        let s = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
        if s.signum() != d0.signum() {
            0.0
        } else if d0.signum() != d1.signum() && s.abs() > 3.0 * d0.abs() {
            3.0 * d0
        } else {
            s
        }
    };
    d[0] = end(h[0], h[1], delta[0], delta[1]);
    d[n - 1] = end(h[n - 2], h[n - 3], delta[n - 2], delta[n - 3]);
    let k = xs.partition_point(|&v| v <= x).clamp(1, n - 1) - 1;
    let t = (x - xs[k]) / h[k];
    let (t2, t3) = (t * t, t * t * t);
    (2.0 * t3 - 3.0 * t2 + 1.0) * ys[k]
        + (t3 - 2.0 * t2 + t) * h[k] * d[k]
        + (-2.0 * t3 + 3.0 * t2) * ys[k + 1]
        + (t3 - t2) * h[k] * d[k + 1]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fifteen_metre_section_is_the_papers_beam() {
        let s = section_for_span(15.0).expect("tabulated");
        assert_eq!(s.mass_per_length_kgpm, 28_125.0);
        assert!((s.second_moment_m4 - 0.5273).abs() < 1e-12);
    }

    #[test]
    fn interpolated_spans_lie_between_their_neighbours() {
        let s10 = section_for_span(10.0).expect("tabulated");
        let s20 = section_for_span(20.0).expect("tabulated");
        assert!(s10.second_moment_m4 > 0.1139 && s10.second_moment_m4 < 0.2080);
        assert!(s20.second_moment_m4 > 1.0717 && s20.second_moment_m4 < 1.4470);
        assert_eq!(section_for_span(25.0).expect("Y-beam").name, "Y-beam");
        assert!(section_for_span(30.0).is_err());
    }
}
