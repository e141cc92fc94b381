//! bridges.toml: the monitored bridges (deck centreline ends, span, expected frequency and
//! analysis band) and the flat-earth geometry that places a GNSS fix along a deck.
//!
//! The analysis band a crossing's peak is searched in comes from what the configs know: the
//! bridge's expected f1 here and the trailer's own resonances in trailer.toml
//! ([`BridgeEntry::analysis_band`]), so a trailer resonance is not taken for the bridge.
//!
//! Over a few hundred metres an equirectangular projection about the deck start is accurate to
//! millimetres, which is all a crossing detector needs.

use serde::{Deserialize, Serialize};

use super::trailer::TrailerResonances;
use super::{Check, ConfigError, ConfigFile, parse_toml};

/// Half-width of the default band around the expected f1 where no trailer resonance is near,
/// as a fraction of f1.
pub const BAND_HALF_WIDTH: f64 = 0.4;

/// The default band must reach at least this far on both sides of f1 (a fraction of f1): the
/// bridge's frequency under a vehicle and over a year's temperatures moves by a few per cent,
/// and the peak needs bins inside the band on both sides to be a maximum, not a slope.
pub const MIN_BAND_HALF_WIDTH: f64 = 0.1;

/// Why a bridge has no analysis band.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BandError {
    #[error("bridge {bridge}: neither band_hz nor expected_f1_hz is set in bridges.toml")]
    Unknown { bridge: String },
    #[error(
        "bridge {bridge}: band_hz [{lo_hz}, {hi_hz}] holds the trailer's {key} = {freq_hz} Hz \
         (trailer.toml): a peak there is the trailer, not the bridge; narrow band_hz or remove \
         it to use the default band around expected_f1_hz"
    )]
    HoldsTrailerResonance {
        bridge: String,
        lo_hz: f64,
        hi_hz: f64,
        key: &'static str,
        freq_hz: f64,
    },
    #[error(
        "bridge {bridge}: expected_f1_hz = {f1_hz} Hz is too close to the trailer's {key} = \
         {freq_hz} Hz (trailer.toml) for a band of at least +-{min_percent} % that stays nearer \
         the bridge than the trailer; set band_hz by hand or measure with another trailer"
    )]
    TrailerResonanceTooClose {
        bridge: String,
        f1_hz: f64,
        key: &'static str,
        freq_hz: f64,
        min_percent: f64,
    },
}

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

    /// The band a crossing's peak is searched in, `[lo, hi]` Hz.
    ///
    /// `band_hz` as configured, refused if it holds one of the trailer's resonances. Otherwise
    /// +-40 % around `expected_f1_hz`, with each edge pulled in to the geometric mean of f1 and
    /// the nearest trailer resonance on that side: every frequency in the band is then nearer
    /// the bridge than the trailer on a ratio scale, the scale on which a resonance's response
    /// falls off (it is a function of f / f_r). The band must still reach
    /// [`MIN_BAND_HALF_WIDTH`] on both sides of f1: a resonance at least 21 % above f1 or 19 %
    /// below it.
    pub fn analysis_band(
        &self,
        trailer: Option<&TrailerResonances>,
    ) -> Result<[f64; 2], BandError> {
        let resonances: Vec<(&'static str, f64)> =
            trailer.map(|t| t.named_hz().to_vec()).unwrap_or_default();
        if let Some([lo, hi]) = self.band_hz {
            return match resonances.iter().find(|(_, f)| (lo..=hi).contains(f)) {
                Some(&(key, freq_hz)) => Err(BandError::HoldsTrailerResonance {
                    bridge: self.id.clone(),
                    lo_hz: lo,
                    hi_hz: hi,
                    key,
                    freq_hz,
                }),
                None => Ok([lo, hi]),
            };
        }
        let f1 = self.expected_f1_hz.ok_or_else(|| BandError::Unknown {
            bridge: self.id.clone(),
        })?;
        let (mut lo, mut hi) = ((1.0 - BAND_HALF_WIDTH) * f1, (1.0 + BAND_HALF_WIDTH) * f1);
        for (key, f) in resonances {
            let edge = (f1 * f).sqrt();
            let too_close = BandError::TrailerResonanceTooClose {
                bridge: self.id.clone(),
                f1_hz: f1,
                key,
                freq_hz: f,
                min_percent: 100.0 * MIN_BAND_HALF_WIDTH,
            };
            if f >= f1 {
                if edge < (1.0 + MIN_BAND_HALF_WIDTH) * f1 {
                    return Err(too_close);
                }
                hi = hi.min(edge);
            } else {
                if edge > (1.0 - MIN_BAND_HALF_WIDTH) * f1 {
                    return Err(too_close);
                }
                lo = lo.max(edge);
            }
        }
        Ok([lo, hi])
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

impl ConfigFile for BridgesConfig {
    fn check(&self, origin: &str) -> Result<(), ConfigError> {
        self.validate(origin)
    }
}

impl BridgesConfig {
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

    /// Checks that every bridge has an analysis band with this trailer
    /// ([`BridgeEntry::analysis_band`]), so a process can refuse a bad pair of files at start
    /// instead of failing each crossing.
    pub fn check_bands(&self, trailer: Option<&TrailerResonances>) -> Result<(), BandError> {
        self.bridges
            .iter()
            .try_for_each(|b| b.analysis_band(trailer).map(|_| ()))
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

    #[test]
    fn the_default_band_keeps_clear_of_the_trailer_and_refuses_what_cannot() {
        let b = BridgesConfig::from_toml_str(DEMO_BRIDGES, "bridges.toml").expect("valid file");
        let b = &b.bridges[0];
        let f1 = 5.655;
        let trailer = TrailerResonances {
            body_bounce_hz: 1.81,
            wheel_hop_hz: 8.85,
        };
        // Without resonances: +-40 %. With them: the upper edge at sqrt(f1 * 8.85) = 7.0744 Hz,
        // the lower one stays at 0.6 f1 (sqrt(f1 * 1.81) = 3.199 Hz is farther out).
        assert_eq!(
            b.analysis_band(None),
            Ok([(1.0 - BAND_HALF_WIDTH) * f1, (1.0 + BAND_HALF_WIDTH) * f1])
        );
        let [lo, hi] = b.analysis_band(Some(&trailer)).expect("band");
        assert!(
            (lo - 3.393).abs() < 1e-12 && (hi - 7.074_373).abs() < 1e-6,
            "{lo} {hi}"
        );
        // A body mode close below f1 pulls the lower edge up the same way.
        let body = TrailerResonances {
            body_bounce_hz: 4.0,
            ..trailer
        };
        let [lo, _] = b.analysis_band(Some(&body)).expect("band");
        assert!((lo - (4.0 * f1).sqrt()).abs() < 1e-12, "{lo}");
        // A wheel hop 20 % above f1 leaves less than +10 %: refused, naming the key.
        let close = TrailerResonances {
            wheel_hop_hz: 1.2 * f1,
            ..trailer
        };
        let e = b.analysis_band(Some(&close)).expect_err("too close");
        assert!(
            e.to_string().contains("resonances.wheel_hop_hz") && e.to_string().contains("demo-15m"),
            "{e}"
        );
        // A hand-set band is used as it is, unless it holds a resonance.
        let hand = BridgeEntry {
            band_hz: Some([4.0, 8.0]),
            ..b.clone()
        };
        assert_eq!(hand.analysis_band(Some(&trailer)), Ok([4.0, 8.0]));
        let wide = BridgeEntry {
            band_hz: Some([4.0, 10.0]),
            ..b.clone()
        };
        let e = wide
            .analysis_band(Some(&trailer))
            .expect_err("holds the wheel hop");
        assert!(matches!(
            e,
            BandError::HoldsTrailerResonance {
                key: "resonances.wheel_hop_hz",
                ..
            }
        ));
        let cfg = BridgesConfig {
            bridges: vec![
                b.clone(),
                BridgeEntry {
                    id: "wide".into(),
                    ..wide.clone()
                },
            ],
        };
        assert!(
            cfg.bridges[..1]
                .iter()
                .all(|b| b.analysis_band(Some(&trailer)).is_ok())
        );
        assert!(matches!(
            cfg.check_bands(Some(&trailer)),
            Err(BandError::HoldsTrailerResonance { ref bridge, .. }) if bridge == "wide"
        ));
        assert_eq!(cfg.check_bands(None), Ok(()));
        let none = BridgeEntry {
            expected_f1_hz: None,
            ..b.clone()
        };
        assert!(matches!(
            none.analysis_band(Some(&trailer)),
            Err(BandError::Unknown { .. })
        ));
    }
}
