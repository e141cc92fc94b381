//! The bridge as configured: section (given, or looked up by span), supports, damping and
//! damage, assembled into FE matrices with their modes.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use crate::beam::{Beam, BeamProperties, Support};
use crate::damage::{Crack, StiffnessProfile};
use crate::damping::Damping;
use crate::error::{Result, VbiError};
use crate::modal::{Modes, modal_analysis};
use crate::sections::section_for_span;

/// Bridge configuration as written in a scenario file.
///
/// Young's modulus, mass per length and second moment default to the span table
/// (REFERENCE section 1) when left out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BridgeConfig {
    pub span_m: f64,
    #[serde(default = "default_elements")]
    pub elements: usize,
    #[serde(default)]
    pub youngs_modulus_pa: Option<f64>,
    #[serde(default)]
    pub mass_per_length_kgpm: Option<f64>,
    #[serde(default)]
    pub second_moment_m4: Option<f64>,
    #[serde(default = "default_supports")]
    pub supports: [Support; 2],
    #[serde(default = "default_damping")]
    pub damping: Damping,
    #[serde(default)]
    pub cracks: Vec<Crack>,
    /// Optional stiffness factor per element (1 = intact), for damage given element by element.
    #[serde(default)]
    pub element_stiffness_factors: Vec<f64>,
}

fn default_elements() -> usize {
    20
}

fn default_supports() -> [Support; 2] {
    [Support::Pinned, Support::Pinned]
}

fn default_damping() -> Damping {
    Damping {
        model: Default::default(),
        ratio_percent: 0.0,
    }
}

impl BridgeConfig {
    /// The paper's 15 m beam with 20 elements, undamped.
    pub fn paper() -> Self {
        Self::for_span(15.0)
    }

    /// A simply supported beam of `span_m` with its section from the span table.
    pub fn for_span(span_m: f64) -> Self {
        Self {
            span_m,
            elements: default_elements(),
            youngs_modulus_pa: None,
            mass_per_length_kgpm: None,
            second_moment_m4: None,
            supports: default_supports(),
            damping: default_damping(),
            cracks: Vec::new(),
            element_stiffness_factors: Vec::new(),
        }
    }

    /// Resolves the section, from the configuration or the span table.
    pub fn properties(&self) -> Result<BeamProperties> {
        let (e, mu, j) = match (
            self.youngs_modulus_pa,
            self.mass_per_length_kgpm,
            self.second_moment_m4,
        ) {
            (Some(e), Some(mu), Some(j)) => (e, mu, j),
            (e, mu, j) => {
                let s = section_for_span(self.span_m)?;
                (
                    e.unwrap_or(s.youngs_modulus_pa),
                    mu.unwrap_or(s.mass_per_length_kgpm),
                    j.unwrap_or(s.second_moment_m4),
                )
            }
        };
        let props = BeamProperties {
            span_m: self.span_m,
            elements: self.elements,
            youngs_modulus_pa: e,
            mass_per_length_kgpm: mu,
            second_moment_m4: j,
            supports: self.supports,
        };
        props.validate()?;
        Ok(props)
    }
}

/// An assembled bridge: FE beam, damping matrix and modes of the damaged beam.
#[derive(Debug, Clone)]
pub struct Bridge {
    pub config: BridgeConfig,
    pub beam: Beam,
    pub damping_matrix: DMatrix<f64>,
    pub modes: Modes,
}

impl Bridge {
    /// Assembles the beam, solves its modes and builds the damping matrix from them.
    pub fn build(config: &BridgeConfig) -> Result<Self> {
        let props = config.properties()?;
        if !config.element_stiffness_factors.is_empty()
            && config.element_stiffness_factors.len() != props.elements
        {
            return Err(VbiError::config(
                "bridge.element_stiffness_factors",
                format!(
                    "needs one factor per element ({}), got {}",
                    props.elements,
                    config.element_stiffness_factors.len()
                ),
            ));
        }
        config.damping.validate()?;
        let rigidity = StiffnessProfile::new(
            props.flexural_rigidity_nm2(),
            props.span_m,
            &config.cracks,
            &config.element_stiffness_factors,
        )?;
        let beam = Beam::assemble(&props, &rigidity)?;
        let modes = modal_analysis(&beam.stiffness, &beam.mass)?;
        let w = &modes.circular_frequencies_rad_s;
        if w.len() < 2 {
            return Err(VbiError::config(
                "bridge.elements",
                "need at least two modes",
            ));
        }
        let damping_matrix = config
            .damping
            .matrix(&beam.mass, &beam.stiffness, w[0], w[1])?;
        Ok(Self {
            config: config.clone(),
            beam,
            damping_matrix,
            modes,
        })
    }

    /// Span length.
    pub fn span_m(&self) -> f64 {
        self.beam.properties.span_m
    }

    /// First natural frequencies in Hz.
    pub fn frequencies_hz(&self) -> Vec<f64> {
        self.modes.frequencies_hz()
    }
}
