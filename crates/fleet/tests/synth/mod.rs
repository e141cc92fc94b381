//! Simulated fleets at the level of the damping indicator, for the fleet statistic's tests: each
//! trailer has its own indicator level (vehicle, payload, sensor), every bridge its own
//! speed curve, and each crossing a speed in 18-22 m/s, a scatter that triples near a
//! cancellation speed (18.5 m/s) and an expected 2 % -> 3 % fall that nearly vanishes there, as
//! docs/study-detection found of the processor's indicator. A damping change of `delta` (1 =
//! 2 % -> 3 %) lowers a crossing's indicator by `delta` times its expected fall; a sensor gain
//! `g` adds `2 ln g` (the PSD scales with its square).
#![allow(dead_code)]

use driveby_fleet::statistic::Usable;

/// splitmix64 with Box-Muller normals: small, seeded, reproducible.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed ^ 0x5eed_f1ee_7000_0000)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    pub fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// Scatter of the indicator away from the cancellation speed.
pub const SIGMA: f64 = 0.4;

/// The `delta` that gives a 2 % -> 3 % change the size the full held-out detection run
/// (docs/study-detection, 80 trials per world and cell, with its seasons, loads, tyres, speeds
/// and GNSS error) measured for the shipped indicator. Its detection at 5, 10 and 15 crossings
/// per state, same season and next, inverted through a normal approximation
/// (`(z(detection) + z(1 - false alarms)) / sqrt(N / 2)`), gives an effect of 0.05-0.22
/// scatters, mean 0.13; `delta` = 1 here is 0.465 scatters on average over 18-22 m/s (the
/// earlier reduced run's figure). So the measured change is about 0.28 of the nominal one.
pub const STUDY_DELTA: f64 = 0.28;

/// One crossing of bridge `bridge` by a trailer of level `level`, with a damping change
/// `delta` and a sensor gain `gain`.
pub fn crossing(rng: &mut Rng, bridge: usize, level: f64, delta: f64, gain: f64) -> Usable {
    let v = 18.0 + 4.0 * rng.uniform();
    let near = (-((v - 18.5) / 0.5).powi(2)).exp();
    let curve = 0.8 * (2.0 * std::f64::consts::PI * (v - 18.0) / (4.0 + bridge as f64)).sin();
    let fall = 0.25 * (1.0 - 0.8 * (-((v - 18.5) / 0.6).powi(2)).exp());
    let sigma = SIGMA * (1.0 + 2.0 * near);
    Usable {
        value: level + curve + sigma * rng.normal() - delta * fall + 2.0 * gain.ln(),
        speed_mps: v,
        expected_fall: fall,
    }
}

/// A trailer's `n_base` baseline crossings and `n_cur` current ones of a bridge; the change
/// and the gain apply to the current ones.
pub fn history(
    rng: &mut Rng,
    bridge: usize,
    n_base: usize,
    n_cur: usize,
    delta: f64,
    gain: f64,
) -> Vec<Usable> {
    let level = 0.5 * rng.normal();
    let mut out: Vec<Usable> = (0..n_base)
        .map(|_| crossing(rng, bridge, level, 0.0, 1.0))
        .collect();
    out.extend((0..n_cur).map(|_| crossing(rng, bridge, level, delta, gain)));
    out
}

/// A stored report's JSON with just the fields the fleet statistic reads.
pub fn report_json(u: &Usable, bridge_id: &str, t_enter_ns: u64) -> String {
    serde_json::json!({
        "bridge_id": bridge_id,
        "complete": true,
        "t_enter_ns": t_enter_ns,
        "speed_mps": u.speed_mps,
        "quality": {"flags": []},
        "damping": {"kind": "excitation_norm", "value": u.value, "expected_fall": u.expected_fall},
    })
    .to_string()
}
