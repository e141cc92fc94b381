//! What `sim:SCENARIO` names: a built-in (`default`, or `route`: three crossings of the default
//! scenario with different seeds and speeds), a vbi scenario TOML file, or a route TOML file of
//! several crossings:
//!
//! ```toml
//! gap_s = 5.0                     # quiet driving between crossings
//! [[crossing]]
//! scenario = "heavy.toml"         # optional, relative to this file; the default scenario if absent
//! seed = 7                        # optional overrides
//! speed_mps = 18.0
//! damping_percent = 3.0
//! ```
//!
//! A route may also name nodes that send nothing (`silent_nodes = [2]`, top level), to show
//! what a dead sensor node looks like downstream.

use std::path::{Path, PathBuf};

use driveby_vbi::{RoadSurface, Scenario};
use serde::Deserialize;

use super::sim::SimCrossing;
use crate::error::SourceError;

/// Default quiet time between crossings of a route, s.
pub const DEFAULT_GAP_S: f64 = 5.0;

/// A parsed route: crossings and the gap between them.
#[derive(Debug, Clone)]
pub struct Route {
    /// Crossings in driving order.
    pub crossings: Vec<SimCrossing>,
    /// Quiet driving between crossings, s.
    pub gap_s: f64,
    /// Node ids whose frames the simulator does not send.
    pub silent_nodes: Vec<u8>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RouteFile {
    #[serde(default)]
    gap_s: Option<f64>,
    #[serde(default)]
    silent_nodes: Vec<u8>,
    crossing: Vec<RouteEntry>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RouteEntry {
    #[serde(default)]
    scenario: Option<PathBuf>,
    #[serde(default)]
    seed: Option<u64>,
    #[serde(default)]
    speed_mps: Option<f64>,
    #[serde(default)]
    damping_percent: Option<f64>,
}

fn sim_err(e: impl std::fmt::Display) -> SourceError {
    SourceError::Sim(e.to_string())
}

fn read(path: &Path, what: &'static str) -> Result<String, SourceError> {
    std::fs::read_to_string(path).map_err(|source| SourceError::File {
        what,
        path: path.to_owned(),
        source,
    })
}

/// A scenario and the road CSV it needs.
fn crossing(scenario: Scenario) -> Result<SimCrossing, SourceError> {
    let road_csv = match (&scenario.road.class, &scenario.road.csv) {
        (RoadSurface::Csv, Some(p)) => Some(read(Path::new(p), "road profile")?),
        _ => None,
    };
    Ok(SimCrossing { scenario, road_csv })
}

/// Resolves `sim:SPEC`.
pub fn load(spec: &str) -> Result<Route, SourceError> {
    let default = || Scenario::default_crossing().map_err(sim_err);
    match spec {
        "default" => {
            return Ok(Route {
                crossings: vec![crossing(default()?)?],
                gap_s: DEFAULT_GAP_S,
                silent_nodes: Vec::new(),
            });
        }
        "route" => {
            let mut crossings = Vec::new();
            for (seed, speed_mps) in [(1, 18.0), (2, 20.0), (3, 22.0)] {
                let mut s = default()?;
                s.seed = seed;
                s.motion.speed_mps = speed_mps;
                crossings.push(crossing(s)?);
            }
            return Ok(Route {
                crossings,
                gap_s: DEFAULT_GAP_S,
                silent_nodes: Vec::new(),
            });
        }
        _ => {}
    }
    let path = Path::new(spec);
    if !path.exists() {
        return Err(SourceError::Sim(format!(
            "unknown scenario `{spec}`: not `default`, `route` or an existing TOML file"
        )));
    }
    let text = read(path, "scenario file")?;
    let table: toml::Table = toml::from_str(&text)
        .map_err(|e| SourceError::Sim(format!("cannot parse {}: {e}", path.display())))?;
    if !table.contains_key("crossing") {
        let s = Scenario::from_toml(&text, &path.display().to_string()).map_err(sim_err)?;
        return Ok(Route {
            crossings: vec![crossing(s)?],
            gap_s: DEFAULT_GAP_S,
            silent_nodes: Vec::new(),
        });
    }
    let route: RouteFile = toml::from_str(&text)
        .map_err(|e| SourceError::Sim(format!("cannot parse route {}: {e}", path.display())))?;
    let base = path.parent().unwrap_or(Path::new("."));
    let mut crossings = Vec::with_capacity(route.crossing.len());
    for (i, e) in route.crossing.iter().enumerate() {
        let mut s = match &e.scenario {
            Some(p) => {
                let p = base.join(p);
                Scenario::from_toml(&read(&p, "scenario file")?, &p.display().to_string())
                    .map_err(sim_err)?
            }
            None => default()?,
        };
        if let Some(seed) = e.seed {
            s.seed = seed;
        }
        if let Some(v) = e.speed_mps {
            s.motion.speed_mps = v;
        }
        if let Some(d) = e.damping_percent {
            s.bridge.damping.ratio_percent = d;
        }
        s.validate()
            .map_err(|err| SourceError::Sim(format!("{} crossing[{i}]: {err}", path.display())))?;
        crossings.push(crossing(s)?);
    }
    let gap_s = route.gap_s.unwrap_or(DEFAULT_GAP_S);
    if !(gap_s.is_finite() && (0.0..=3600.0).contains(&gap_s)) {
        return Err(SourceError::Sim(format!(
            "{}: gap_s = {gap_s} is not allowed (allowed: 0 to 3600)",
            path.display()
        )));
    }
    Ok(Route {
        crossings,
        gap_s,
        silent_nodes: route.silent_nodes,
    })
}
