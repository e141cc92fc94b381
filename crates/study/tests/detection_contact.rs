//! The contact-point reconstruction (driveby_dsp::contact) against the simulator's own truth:
//! a truck-trailer crossing without noise, whose contact-point displacement under each trailer
//! wheel (road plus bridge deflection) the simulator records. Its second time difference and
//! the reconstruction from the axle accelerations must carry the same power band by band
//! (10 % from 5 to 20 Hz, 30 % from 2 to 5 Hz near the trailer's body modes).

use driveby_dsp::contact::{AxleParams, ContactOptions, HalfCar, contact_accelerations};
use driveby_dsp::indicators::{Band, band_power};
use driveby_dsp::psd::{PeriodogramOptions, periodogram};
use driveby_vbi::{Scenario, VehiclePreset};

#[test]
fn reconstructed_contact_acceleration_matches_the_simulated_contact_point() {
    let mut sc = Scenario::default_crossing().expect("default scenario");
    sc.bridge.damping.ratio_percent = 2.0;
    let sim = sc.simulate(None).expect("crossing");
    let v = VehiclePreset::TruckTrailer.model().expect("preset");
    let [f, r] = v
        .sensor_axles
        .map(|[a, b]| [a - 1, b - 1])
        .expect("sensor axles");
    let body = &v.bodies[1];
    let p = |i: usize| AxleParams {
        unsprung_mass_kg: v.axles[i].unsprung_mass_kg,
        suspension_stiffness_npm: v.axles[i].suspension_stiffness_npm,
        suspension_damping_nspm: v.axles[i].suspension_damping_nspm,
        tyre_stiffness_npm: v.axles[i].tyre_stiffness_npm,
        tyre_damping_nspm: v.axles[i].tyre_damping_nspm,
    };
    let car = HalfCar {
        body_mass_kg: body.mass_kg,
        pitch_inertia_kgm2: body.pitch_inertia_kgm2.expect("trailer pitch inertia"),
        front_arm_m: body.x_cg_m - v.axles[f].x_m,
        rear_arm_m: v.axles[r].x_m - body.x_cg_m,
        front: p(f),
        rear: p(r),
    };
    let c = &sim.crossing;
    let fs = c.fs_hz();
    let rec = contact_accelerations(
        &c.axles[f].accel_mps2,
        &c.axles[r].accel_mps2,
        fs,
        &car,
        &ContactOptions::default(),
    )
    .expect("reconstruction");
    for (axle, got) in [(f, &rec.front_mps2), (r, &rec.rear_mps2)] {
        let disp: Vec<f64> = c.axles[axle]
            .road_m
            .iter()
            .zip(&c.axles[axle].bridge_defl_m)
            .map(|(a, b)| a + b)
            .collect();
        let truth: Vec<f64> = disp
            .windows(3)
            .map(|w| (w[2] - 2.0 * w[1] + w[0]) * fs * fs)
            .collect();
        // Skip the first and last second (start-up transient, FFT edges).
        let skip = fs as usize;
        let n = truth.len();
        let t = &truth[skip..n - skip];
        let g = &got[skip + 1..n + 1 - skip];
        let opts = PeriodogramOptions::paper();
        let (pt, pg) = (
            periodogram(t, fs, &opts).expect("psd"),
            periodogram(g, fs, &opts).expect("psd"),
        );
        // Within 10 % of the power from 5 to 20 Hz (the bridge band and the hop mode); below
        // 5 Hz, near the trailer's body modes, the inversion is looser (measured: up to 20 %).
        let bands = [
            (2.0, 5.0, 0.3),
            (5.0, 8.0, 0.1),
            (8.0, 12.0, 0.1),
            (12.0, 20.0, 0.1),
        ];
        for (lo, hi, tol) in bands {
            let band = Band::new(lo, hi).expect("band");
            let ratio = band_power(&pg, band).expect("bp") / band_power(&pt, band).expect("bp");
            assert!(
                (ratio - 1.0).abs() < tol,
                "axle {axle} {lo}-{hi} Hz: ratio {ratio}"
            );
        }
        // Without the inversion the axle's own response differs grossly near its hop mode.
        let raw = &c.axles[axle].accel_mps2[skip + 1..n + 1 - skip];
        let pr = periodogram(raw, fs, &opts).expect("psd");
        let band = Band::new(8.0, 12.0).expect("band");
        let raw_ratio = band_power(&pr, band).expect("bp") / band_power(&pt, band).expect("bp");
        assert!((raw_ratio - 1.0).abs() > 0.3, "raw ratio {raw_ratio}");
    }
}
