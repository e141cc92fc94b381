//! bridges.toml: the monitored bridges (deck centreline ends, span, expected frequency and
//! analysis band) and the flat-earth geometry that places a GNSS fix along a deck.
//!
//! Over a few hundred metres an equirectangular projection about the deck start is accurate to
//! millimetres, which is all a crossing detector needs.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{Check, ConfigError, parse_toml, read};

/// Mean Earth radius (IUGG), m.
pub const EARTH_RADIUS_M: f64 = 6_371_008.8;

/// A WGS84 position.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LatLon {
    pub lat_deg: f64,
    pub lon_deg: f64,
}

/// One monitored bridge.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BridgeEntry {
    /// Short stable identifier used in reports and the results store.
    pub id: String,
    /// Human-readable name.
    pub name: String,
    /// Span length, m.
    pub span_m: f64,
    /// Centreline point where the deck starts (the usual direction of travel runs start to end).
    pub deck_start: LatLon,
    /// Centreline point where the deck ends.
    pub deck_end: LatLon,
    /// Expected first natural frequency, Hz, if known.
    #[serde(default)]
    pub expected_f1_hz: Option<f64>,
    /// Analysis band [lo, hi] in Hz; around the expected frequency when absent.
    #[serde(default)]
    pub band_hz: Option<[f64; 2]>,
}

/// Position relative to a deck: distance along the centreline from the deck start (towards the
/// deck end positive) and to the left of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeckPosition {
    pub along_m: f64,
    pub left_m: f64,
}

impl BridgeEntry {
    /// East and north of `p` relative to the deck start, m.
    pub fn east_north_m(&self, p: LatLon) -> (f64, f64) {
        let lat0 = self.deck_start.lat_deg.to_radians();
        let east = (p.lon_deg - self.deck_start.lon_deg).to_radians() * lat0.cos() * EARTH_RADIUS_M;
        let north = (p.lat_deg - self.deck_start.lat_deg).to_radians() * EARTH_RADIUS_M;
        (east, north)
    }

    /// Length of the deck centreline between its two ends, m.
    pub fn deck_length_m(&self) -> f64 {
        let (e, n) = self.east_north_m(self.deck_end);
        e.hypot(n)
    }

    /// Heading from deck start to deck end, degrees clockwise from north.
    pub fn heading_deg(&self) -> f64 {
        let (e, n) = self.east_north_m(self.deck_end);
        e.atan2(n).to_degrees().rem_euclid(360.0)
    }

    /// Where `p` lies relative to the deck.
    pub fn position(&self, p: LatLon) -> DeckPosition {
        let (de, dn) = self.east_north_m(self.deck_end);
        let len = de.hypot(dn);
        let (ue, un) = (de / len, dn / len);
        let (e, n) = self.east_north_m(p);
        DeckPosition {
            along_m: e * ue + n * un,
            left_m: -e * un + n * ue,
        }
    }

    /// The centreline point `along_m` from the deck start (extended straight beyond the ends).
    pub fn point_along(&self, along_m: f64) -> LatLon {
        let (de, dn) = self.east_north_m(self.deck_end);
        let len = de.hypot(dn);
        let (e, n) = (de / len * along_m, dn / len * along_m);
        let lat0 = self.deck_start.lat_deg.to_radians();
        LatLon {
            lat_deg: self.deck_start.lat_deg + (n / EARTH_RADIUS_M).to_degrees(),
            lon_deg: self.deck_start.lon_deg + (e / (EARTH_RADIUS_M * lat0.cos())).to_degrees(),
        }
    }

    /// The analysis band: as configured, else +-40 % around the expected frequency.
    pub fn band(&self) -> Option<[f64; 2]> {
        self.band_hz
            .or_else(|| self.expected_f1_hz.map(|f| [0.6 * f, 1.4 * f]))
    }
}

/// The whole bridges.toml.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BridgesConfig {
    #[serde(rename = "bridge")]
    pub bridges: Vec<BridgeEntry>,
}

impl Default for BridgesConfig {
    /// The demo bridge the built-in simulator crosses.
    fn default() -> Self {
        // Parsing the committed text keeps one source of truth for the demo bridge.
        parse_toml(DEMO_BRIDGES, "built-in bridges.toml").unwrap_or(Self {
            bridges: Vec::new(),
        })
    }
}

/// The committed firmware-config/bridges.toml, for defaults and tests.
pub const DEMO_BRIDGES: &str = include_str!("../../../../firmware-config/bridges.toml");

impl BridgesConfig {
    /// Reads and validates a bridges file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, ConfigError> {
        let path = path.as_ref();
        Self::from_toml_str(&read(path)?, &path.display().to_string())
    }

    /// Parses and validates bridges.toml text; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let cfg: Self = parse_toml(text, origin)?;
        cfg.validate(origin)?;
        Ok(cfg)
    }

    /// Checks every bridge.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let c = Check { origin };
        for (i, b) in self.bridges.iter().enumerate() {
            let key = |k: &str| format!("bridge[{i}].{k}");
            c.require(
                !b.id.trim().is_empty(),
                key("id"),
                "\"\"",
                "a non-empty identifier",
            )?;
            c.require(
                !self.bridges[..i].iter().any(|o| o.id == b.id),
                key("id"),
                &b.id,
                "an identifier not used by another bridge",
            )?;
            c.range(&key("span_m"), b.span_m, 1.0, 500.0)?;
            for (name, p) in [("deck_start", b.deck_start), ("deck_end", b.deck_end)] {
                c.range(&key(&format!("{name}.lat_deg")), p.lat_deg, -85.0, 85.0)?;
                c.range(&key(&format!("{name}.lon_deg")), p.lon_deg, -180.0, 180.0)?;
            }
            let len = b.deck_length_m();
            c.require(
                (len - b.span_m).abs() <= 0.2 * b.span_m + 2.0,
                key("deck_end"),
                format!("{len:.1} m from deck_start"),
                format!("a point about span_m = {} m from deck_start", b.span_m),
            )?;
            if let Some(f) = b.expected_f1_hz {
                c.range(&key("expected_f1_hz"), f, 0.1, 100.0)?;
            }
            if let Some([lo, hi]) = b.band_hz {
                c.require(
                    lo.is_finite() && hi.is_finite() && 0.0 < lo && lo < hi,
                    key("band_hz"),
                    format!("[{lo}, {hi}]"),
                    "[lo, hi] with 0 < lo < hi",
                )?;
            }
        }
        Ok(())
    }

    /// The bridge with this id.
    pub fn bridge(&self, id: &str) -> Option<&BridgeEntry> {
        self.bridges.iter().find(|b| b.id == id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn committed_bridges_file_parses_and_places_points_on_the_deck() {
        let cfg = BridgesConfig::from_toml_str(DEMO_BRIDGES, "bridges.toml").expect("valid file");
        let b = &cfg.bridges[0];
        assert!(
            (b.deck_length_m() - b.span_m).abs() < 0.01,
            "{}",
            b.deck_length_m()
        );
        for along in [-100.0, 0.0, 7.5, 15.0, 40.0] {
            let p = b.position(b.point_along(along));
            assert!(
                (p.along_m - along).abs() < 1e-6 && p.left_m.abs() < 1e-6,
                "{p:?}"
            );
        }
    }

    #[test]
    fn bad_values_name_the_key() {
        let text = DEMO_BRIDGES.replace("span_m = 15.0", "span_m = 150.0");
        let err = BridgesConfig::from_toml_str(&text, "b.toml").expect_err("deck too short");
        assert!(err.to_string().contains("bridge[0].deck_end"), "{err}");
        let text = DEMO_BRIDGES.replace("span_m = 15.0", "span_m = -1.0");
        let err = BridgesConfig::from_toml_str(&text, "b.toml").expect_err("negative span");
        assert!(err.to_string().contains("bridge[0].span_m"), "{err}");
    }
}
