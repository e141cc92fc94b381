//! What the detection study simulates: the bridges (span, road), the bridge states compared
//! with the baseline, the seasons and the trip-to-trip confounders, the worlds (a road, a
//! trailer and a noise stream each) split into training and held-out, and the numbers of
//! crossings and trials. The full plan and the `--quick` plan differ only in size.

use driveby_vbi::RoadClass;
use serde::Serialize;

/// One monitored bridge: span and road class; every world draws its own road of that class.
#[derive(Debug, Clone, Serialize)]
pub struct Case {
    pub id: String,
    pub span_m: f64,
    #[serde(serialize_with = "road_letter")]
    pub road: RoadClass,
    /// Worlds used to choose the indicator (0 for a case only evaluated).
    pub training_worlds: usize,
    /// Worlds the reported numbers come from, never used for a choice.
    pub heldout_worlds: usize,
    /// States simulated (indices into [`STATES`]).
    pub states: Vec<usize>,
    /// Crossings simulated per (world, season) of the unchanged bridge.
    pub baseline_pool: usize,
    /// Crossings simulated per (world, season) of each changed state.
    pub changed_pool: usize,
    /// Numbers of crossings per state the trials compare.
    pub crossings: Vec<usize>,
}

fn road_letter<S: serde::Serializer>(c: &RoadClass, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(&c.letter())
}

/// A state of the bridge.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct State {
    pub id: &'static str,
    /// How the report names it.
    pub label: &'static str,
    pub damping_percent: f64,
    /// Crack depth over beam depth at the paper's crack position; 0 for none.
    pub crack_delta: f64,
}

const fn state(id: &'static str, label: &'static str, d: f64, crack: f64) -> State {
    State {
        id,
        label,
        damping_percent: d,
        crack_delta: crack,
    }
}

/// The unchanged bridge (index 0) and the changed states.
pub const STATES: [State; 6] = [
    state("baseline", "unchanged (2 %)", 2.0, 0.0),
    state("damping_2.5", "2 -> 2.5 %", 2.5, 0.0),
    state("damping_3", "2 -> 3 %", 3.0, 0.0),
    state("damping_4", "2 -> 4 %", 4.0, 0.0),
    state("crack_0.1", "crack 0.1", 2.0, 0.1),
    state("crack_0.2", "crack 0.2", 2.0, 0.2),
];

/// The headline change: 2 % -> 3 % damping.
pub const HEADLINE_STATE: usize = 2;

/// A season: a 91-day window of the year. Day 0 is 1 January.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Season {
    pub id: &'static str,
    pub first_day: f64,
}

/// The four seasons (meteorological: December-February is winter).
pub const SEASONS: [Season; 4] = [
    Season {
        id: "winter",
        first_day: -31.0,
    },
    Season {
        id: "spring",
        first_day: 59.0,
    },
    Season {
        id: "summer",
        first_day: 151.0,
    },
    Season {
        id: "autumn",
        first_day: 243.0,
    },
];

/// Days in a season's window.
pub const SEASON_DAYS: f64 = 91.0;

/// How the bridge and the vehicle vary from one crossing to the next. Standard deviations in
/// percent (normal), speed uniform.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Variation {
    pub speed_min_mps: f64,
    pub speed_max_mps: f64,
    /// Seasonal swing of the bridge's frequencies: amplitude of the yearly cosine, percent of
    /// the annual mean (stiffest on [`Variation::coldest_day`]). Stiffness goes as its square.
    pub season_amplitude_percent: f64,
    /// Day of the year the bridge is stiffest.
    pub coldest_day: f64,
    /// Day-to-day weather on top of the season, percent of frequency.
    pub weather_percent: f64,
    /// Truck payload: its body mass and pitch inertia, trip to trip.
    pub truck_load_percent: f64,
    /// Trailer body mass and pitch inertia (equipment, fuel).
    pub trailer_load_percent: f64,
    /// Tyre stiffness common to all tyres (pressure, temperature, wear), trip to trip.
    pub tyre_common_percent: f64,
    /// Tyre stiffness of each tyre on its own.
    pub tyre_each_percent: f64,
    /// Suspension stiffness and damping common to all axles.
    pub suspension_percent: f64,
    /// How far one trailer of the type differs from another: each property of each axle and
    /// the bodies' masses, drawn once per world.
    pub trailer_unit_percent: f64,
    /// GNSS position error of the crossing window, m (one error per crossing, along the road).
    pub gnss_error_m: f64,
    /// Sensor noise, percent of each channel's standard deviation (vbi::noise).
    pub noise_percent: f64,
}

impl Default for Variation {
    fn default() -> Self {
        Self {
            speed_min_mps: 15.0,
            speed_max_mps: 25.0,
            season_amplitude_percent: 2.0,
            coldest_day: 20.0,
            weather_percent: 0.4,
            truck_load_percent: 10.0,
            trailer_load_percent: 2.0,
            tyre_common_percent: 3.0,
            tyre_each_percent: 0.5,
            suspension_percent: 1.0,
            trailer_unit_percent: 2.0,
            gnss_error_m: 2.5,
            noise_percent: 2.0,
        }
    }
}

impl Variation {
    /// The bridge's frequency factor (1 = annual mean) on `day` of the year, without weather.
    pub fn season_factor(&self, day: f64) -> f64 {
        let phase = 2.0 * std::f64::consts::PI * (day - self.coldest_day) / 365.0;
        1.0 + self.season_amplitude_percent / 100.0 * phase.cos()
    }
}

/// The whole study.
#[derive(Debug, Clone, Serialize)]
pub struct Plan {
    pub cases: Vec<Case>,
    /// Index of the headline case in `cases`: the only one with training worlds.
    pub headline_case: usize,
    /// Seasons simulated (indices into [`SEASONS`]).
    pub seasons: Vec<usize>,
    /// Trials per (world, cell).
    pub trials: usize,
    pub variation: Variation,
    /// False-alarm rate the alarm is set for (the shipped `BaselineConfig` default).
    pub false_alarm_rate: f64,
    /// Detection rate the goal asks for.
    pub required_detection: f64,
    /// Most crossings per state the goal allows.
    pub goal_crossings: usize,
    /// The number of crossings per state the indicator is chosen at, on the training worlds.
    pub choice_crossings: usize,
    /// Worst false-alarm rate over season pairs an indicator may have on the training worlds
    /// to be chosen for its detection.
    pub choice_max_false_alarm: f64,
}

fn case(span_m: f64, road: RoadClass, worlds: [usize; 2], pools: [usize; 2]) -> Case {
    Case {
        id: format!("span{span_m:.0}_class{}", road.letter()),
        span_m,
        road,
        training_worlds: worlds[0],
        heldout_worlds: worlds[1],
        states: vec![0, HEADLINE_STATE],
        baseline_pool: pools[0],
        changed_pool: pools[1],
        crossings: vec![10],
    }
}

impl Plan {
    /// The full study: the headline bridge, class B and the other spans.
    pub fn full() -> Self {
        let mut head = case(15.0, RoadClass::A, [3, 3], [80, 40]);
        head.states = (0..STATES.len()).collect();
        head.crossings = vec![5, 10, 15, 20];
        Self {
            cases: vec![
                head,
                case(15.0, RoadClass::B, [0, 2], [60, 30]),
                case(10.0, RoadClass::A, [0, 2], [60, 30]),
                case(20.0, RoadClass::A, [0, 2], [60, 30]),
                case(25.0, RoadClass::A, [0, 2], [60, 30]),
            ],
            headline_case: 0,
            seasons: (0..SEASONS.len()).collect(),
            trials: 80,
            variation: Variation::default(),
            false_alarm_rate: driveby_wire::config::BaselineConfig::default().false_alarm_rate,
            required_detection: 0.95,
            goal_crossings: 10,
            choice_crossings: 10,
            choice_max_false_alarm: 0.10,
        }
    }

    /// A seconds-long version of the headline case for tests: two seasons, small pools.
    pub fn quick() -> Self {
        let mut head = case(15.0, RoadClass::A, [1, 1], [8, 4]);
        head.states = (0..STATES.len()).collect();
        head.crossings = vec![3];
        Self {
            cases: vec![head],
            headline_case: 0,
            seasons: vec![0, 1],
            trials: 3,
            variation: Variation::default(),
            false_alarm_rate: driveby_wire::config::BaselineConfig::default().false_alarm_rate,
            required_detection: 0.95,
            goal_crossings: 10,
            choice_crossings: 3,
            choice_max_false_alarm: 0.10,
        }
    }

    /// The worlds of case `case`: training ones first, then held-out ones. A world's index
    /// keys every draw of its road, trailer, noise and trips, so two indices never share one.
    pub fn worlds(&self, case: usize) -> Vec<World> {
        let Some(c) = self.cases.get(case) else {
            return Vec::new();
        };
        (0..c.training_worlds + c.heldout_worlds)
            .map(|k| World {
                case,
                index: k,
                role: if k < c.training_worlds {
                    Role::Training
                } else {
                    Role::HeldOut
                },
            })
            .collect()
    }
}

/// What a world's crossings are used for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Choosing the indicator.
    Training,
    /// Reporting: never used for a choice.
    HeldOut,
}

/// One realisation of a case: its own road, its own trailer of the type, its own noise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct World {
    pub case: usize,
    pub index: usize,
    pub role: Role,
}
