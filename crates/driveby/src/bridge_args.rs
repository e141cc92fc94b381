//! Bridge flags shared by `modal` and `simulate`, applied on top of a bridge configuration.

use clap::Args;
use driveby_vbi::{BridgeConfig, Crack, DampingModel, PAPER_BEAM_DEPTH_M, PAPER_CRACK_AT_M};

#[derive(Args, Debug, Clone, Default)]
pub struct BridgeArgs {
    /// Span in metres; the section (E, mu, J) then comes from the span table
    /// (T-beams 9-21 m, Y-beam 25 m) unless given below.
    #[arg(long)]
    pub span_m: Option<f64>,
    /// Number of beam elements.
    #[arg(long)]
    pub elements: Option<usize>,
    /// Young's modulus, Pa.
    #[arg(long)]
    pub youngs_modulus_pa: Option<f64>,
    /// Mass per unit length, kg/m.
    #[arg(long)]
    pub mass_per_length_kgpm: Option<f64>,
    /// Second moment of area, m^4.
    #[arg(long)]
    pub second_moment_m4: Option<f64>,
    /// Crack depth over beam depth (0 to 0.5 in the paper); replaces any cracks in the file.
    #[arg(long)]
    pub crack_delta: Option<f64>,
    /// Crack position from the start of the span [default: 3.75, quarter span of 15 m].
    #[arg(long)]
    pub crack_at_m: Option<f64>,
    /// Beam depth that sets the 3-depth damaged zone [default: 1.1].
    #[arg(long)]
    pub beam_depth_m: Option<f64>,
    /// Bridge damping ratio, percent (Rayleigh on modes 1 and 2, or hysteretic).
    #[arg(long)]
    pub damping_percent: Option<f64>,
    /// Damping model: rayleigh or hysteresis.
    #[arg(long)]
    pub damping_model: Option<DampingModel>,
}

impl BridgeArgs {
    /// Applies the given flags to `cfg`.
    pub fn apply(&self, cfg: &mut BridgeConfig) {
        if let Some(span) = self.span_m {
            cfg.span_m = span;
            cfg.youngs_modulus_pa = None;
            cfg.mass_per_length_kgpm = None;
            cfg.second_moment_m4 = None;
        }
        if let Some(n) = self.elements {
            cfg.elements = n;
        }
        if let Some(e) = self.youngs_modulus_pa {
            cfg.youngs_modulus_pa = Some(e);
        }
        if let Some(mu) = self.mass_per_length_kgpm {
            cfg.mass_per_length_kgpm = Some(mu);
        }
        if let Some(j) = self.second_moment_m4 {
            cfg.second_moment_m4 = Some(j);
        }
        if self.crack_delta.is_some() || self.crack_at_m.is_some() || self.beam_depth_m.is_some() {
            let base = cfg.cracks.first().copied().unwrap_or(Crack {
                delta: 0.0,
                at_m: PAPER_CRACK_AT_M,
                beam_depth_m: PAPER_BEAM_DEPTH_M,
            });
            cfg.cracks = vec![Crack {
                delta: self.crack_delta.unwrap_or(base.delta),
                at_m: self.crack_at_m.unwrap_or(base.at_m),
                beam_depth_m: self.beam_depth_m.unwrap_or(base.beam_depth_m),
            }];
        }
        if let Some(p) = self.damping_percent {
            cfg.damping.ratio_percent = p;
        }
        if let Some(m) = self.damping_model {
            cfg.damping.model = m;
        }
    }
}
