//! What the detection study simulates: the bridges (span, road, trailer mismatch), the bridge
//! states compared with the baseline, the crossing-to-crossing variation, and the numbers of
//! crossings and trials. The full plan and the `--quick` plan differ only in size.

use driveby_vbi::RoadClass;
use driveby_wire::config::BaselineConfig;
use serde::Serialize;

/// One monitored bridge with one trailer: everything shared by all its crossings.
#[derive(Debug, Clone, Serialize)]
pub struct Case {
    pub id: String,
    pub span_m: f64,
    #[serde(serialize_with = "road_letter")]
    pub road: RoadClass,
    /// Relative difference of every property of the rear sensor axle from the front one.
    pub axle_mismatch_percent: f64,
    /// Crossings simulated per bridge state.
    pub pool_per_state: usize,
}

fn road_letter<S: serde::Serializer>(c: &RoadClass, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(&c.letter())
}

/// A state of the bridge.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct State {
    pub id: &'static str,
    pub damping_percent: f64,
    /// Crack depth over beam depth at the paper's crack position; 0 for none.
    pub crack_delta: f64,
}

/// The baseline (index 0) and the changed states.
pub const STATES: [State; 6] = [
    State {
        id: "baseline",
        damping_percent: 2.0,
        crack_delta: 0.0,
    },
    State {
        id: "damping_2.5",
        damping_percent: 2.5,
        crack_delta: 0.0,
    },
    State {
        id: "damping_3",
        damping_percent: 3.0,
        crack_delta: 0.0,
    },
    State {
        id: "damping_4",
        damping_percent: 4.0,
        crack_delta: 0.0,
    },
    State {
        id: "crack_0.1",
        damping_percent: 2.0,
        crack_delta: 0.1,
    },
    State {
        id: "crack_0.2",
        damping_percent: 2.0,
        crack_delta: 0.2,
    },
];

/// The headline comparison: baseline against this state.
pub const HEADLINE_STATE: usize = 2;

/// How the vehicle and its run vary from one crossing to the next (standard deviations in
/// percent, normal; the speed uniform).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Variation {
    pub speed_min_mps: f64,
    pub speed_max_mps: f64,
    /// Truck payload: its body mass and pitch inertia.
    pub truck_load_percent: f64,
    /// Trailer body mass and pitch inertia (equipment, fuel, a passenger).
    pub trailer_load_percent: f64,
    /// Tyre stiffness common to all tyres (pressure, temperature).
    pub tyre_common_percent: f64,
    /// Tyre stiffness of each tyre on its own.
    pub tyre_each_percent: f64,
    /// Suspension stiffness and damping common to all axles (temperature, wear).
    pub suspension_percent: f64,
    /// Sensor noise, percent of each channel's standard deviation (vbi::noise).
    pub noise_percent: f64,
}

impl Default for Variation {
    fn default() -> Self {
        Self {
            speed_min_mps: 18.0,
            speed_max_mps: 22.0,
            truck_load_percent: 5.0,
            trailer_load_percent: 2.0,
            tyre_common_percent: 2.0,
            tyre_each_percent: 0.3,
            suspension_percent: 1.0,
            noise_percent: 2.0,
        }
    }
}

/// The whole study.
#[derive(Debug, Clone, Serialize)]
pub struct Plan {
    pub cases: Vec<Case>,
    /// Index of the headline case in `cases`.
    pub headline_case: usize,
    /// Crossings per state compared in one trial.
    pub crossings: Vec<usize>,
    /// Trials per (case, state, N): the null trials and the changed trials each.
    pub trials: usize,
    pub variation: Variation,
    /// False-alarm rate at which detection is read.
    pub false_alarm_rate: f64,
    /// Detection rate a number of crossings must reach to count as "needed".
    pub required_detection: f64,
    /// Size of the long-established baseline of the second design (baseline of this many
    /// crossings against N current ones).
    pub reference_baseline: usize,
    /// Designs `[baseline crossings, sliding set]` checked with the processor's own alarm
    /// (detection::deployed); in the full plan the first is the one the processor ships
    /// (`BaselineConfig::default()`).
    pub deployed: Vec<[usize; 2]>,
    /// Unchanged-state crossings per run of the headline case's error budget (detection::budget).
    pub budget_crossings: usize,
}

fn case(span_m: f64, road: RoadClass, mismatch: f64, pool: usize) -> Case {
    Case {
        id: format!("span{span_m:.0}_class{}_axle{mismatch}", road.letter()),
        span_m,
        road,
        axle_mismatch_percent: mismatch,
        pool_per_state: pool,
    }
}

impl Plan {
    /// The full study: the headline bridge, its variants (1 % mismatch, class B) and the spans.
    pub fn full() -> Self {
        Self {
            cases: vec![
                case(15.0, RoadClass::A, 0.5, 400),
                case(15.0, RoadClass::A, 1.0, 250),
                case(15.0, RoadClass::B, 0.5, 250),
                case(10.0, RoadClass::A, 0.5, 250),
                case(20.0, RoadClass::A, 0.5, 250),
                case(25.0, RoadClass::A, 0.5, 250),
            ],
            headline_case: 0,
            crossings: vec![1, 2, 3, 5, 7, 10, 15, 20, 30, 50],
            trials: 400,
            variation: Variation::default(),
            false_alarm_rate: 0.05,
            required_detection: 0.95,
            reference_baseline: 50,
            deployed: {
                let shipped = BaselineConfig::default();
                vec![
                    [shipped.crossings, shipped.sliding],
                    [50, 10],
                    [100, 10],
                    [200, 10],
                ]
            },
            budget_crossings: 150,
        }
    }

    /// A seconds-long version of the headline case for tests.
    pub fn quick() -> Self {
        Self {
            cases: vec![case(15.0, RoadClass::A, 0.5, 8)],
            headline_case: 0,
            crossings: vec![1, 2, 5],
            trials: 40,
            variation: Variation::default(),
            false_alarm_rate: 0.05,
            required_detection: 0.95,
            reference_baseline: 10,
            deployed: vec![[5, 2], [6, 1]],
            budget_crossings: 10,
        }
    }
}
