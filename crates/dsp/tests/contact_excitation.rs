//! Analytic checks of the contact-point inversion (against an independent 4-DOF forward solve)
//! and of the moving-load excitation model (against the closed-form modal response of one
//! moving force, Fryba 1972), with the damping fit on an exactly scaled prediction.

use std::f64::consts::PI;

use driveby_dsp::contact::{AxleParams, ContactOptions, HalfCar, contact_accelerations};
use realfft::num_complex::Complex64;

fn trailer() -> HalfCar {
    let axle = AxleParams {
        unsprung_mass_kg: 700.0,
        suspension_stiffness_npm: 400e3,
        suspension_damping_nspm: 10e3,
        tyre_stiffness_npm: 1750e3,
        tyre_damping_nspm: 500.0,
    };
    HalfCar {
        body_mass_kg: 5000.0,
        pitch_inertia_kgm2: 8000.0,
        front_arm_m: 0.8,
        rear_arm_m: 1.2,
        front: axle,
        rear: AxleParams {
            unsprung_mass_kg: 650.0,
            ..axle
        },
    }
}

/// Forward problem solved independently: the 4 x 4 dynamic stiffness of (bounce, pitch, axle f,
/// axle r) driven by contact displacements r, solved by Gaussian elimination.
#[allow(clippy::needless_range_loop)] // Gaussian elimination reads best with indices.
fn forward_axle_displacements(car: &HalfCar, f_hz: f64, r: [Complex64; 2]) -> [Complex64; 2] {
    let w = 2.0 * PI * f_hz;
    let i = Complex64::new(0.0, 1.0);
    let ax = [car.front, car.rear];
    let arm = [car.front_arm_m, -car.rear_arm_m];
    let mut k = [[Complex64::new(0.0, 0.0); 5]; 4];
    for j in 0..2 {
        let zs = ax[j].suspension_stiffness_npm + i * w * ax[j].suspension_damping_nspm;
        let zt = ax[j].tyre_stiffness_npm + i * w * ax[j].tyre_damping_nspm;
        // Suspension between attachment y_s + arm theta and axle j: element vector e.
        let e = [
            1.0,
            arm[j],
            if j == 0 { -1.0 } else { 0.0 },
            if j == 1 { -1.0 } else { 0.0 },
        ];
        for a in 0..4 {
            for b in 0..4 {
                k[a][b] += zs * e[a] * e[b];
            }
        }
        k[2 + j][2 + j] += zt - w * w * ax[j].unsprung_mass_kg;
        k[2 + j][4] += zt * r[j];
    }
    k[0][0] -= w * w * car.body_mass_kg;
    k[1][1] -= w * w * car.pitch_inertia_kgm2;
    for c in 0..4 {
        let p = k[c][c];
        for a in c + 1..4 {
            let m = k[a][c] / p;
            for b in c..5 {
                let v = k[c][b];
                k[a][b] -= m * v;
            }
        }
    }
    let mut y = [Complex64::new(0.0, 0.0); 4];
    for a in (0..4).rev() {
        let mut s = k[a][4];
        for b in a + 1..4 {
            s -= k[a][b] * y[b];
        }
        y[a] = s / k[a][a];
    }
    [y[2], y[3]]
}

#[test]
fn contact_transfer_inverts_an_independent_forward_solve() {
    let car = trailer();
    for f in [0.7, 2.0, 5.65, 9.0, 20.0] {
        let r = [Complex64::new(1e-3, 2e-4), Complex64::new(-3e-4, 5e-4)];
        let yu = forward_axle_displacements(&car, f, r);
        let t = car.contact_transfer(f);
        for row in 0..2 {
            let back = t[row][0] * yu[0] + t[row][1] * yu[1];
            assert!(
                (back - r[row]).norm() < 1e-9 * r[row].norm().max(1e-3),
                "f {f} row {row}"
            );
        }
    }
}

#[test]
fn contact_accelerations_recover_a_band_limited_burst() {
    // Contact accelerations: Gaussian-windowed tones at 5 Hz (front) and 8 Hz (rear), built
    // from exact FFT bins so the forward response can be applied bin by bin.
    let (fs, n) = (1000.0, 4096);
    let car = trailer();
    let burst = |f0: f64, t0: f64| -> Vec<f64> {
        (0..n)
            .map(|k| {
                let t = k as f64 / fs;
                (-((t - t0) / 0.4).powi(2)).exp() * (2.0 * PI * f0 * t).sin()
            })
            .collect()
    };
    let (rf, rr) = (burst(5.0, 2.0), burst(8.0, 2.1));
    // Axle accelerations by the forward model, one DFT bin at a time (record padded to 2n so the
    // burst's spectrum is sampled finely; it is zero near the ends anyway).
    let m = 2 * n;
    let dft = |x: &[f64]| -> Vec<Complex64> {
        (0..200)
            .map(|k| {
                x.iter()
                    .enumerate()
                    .map(|(j, v)| Complex64::from_polar(*v, -2.0 * PI * (k * j) as f64 / m as f64))
                    .sum()
            })
            .collect()
    };
    let take = 200; // bins up to 200 * fs / m = 24 Hz carry the bursts
    let (sf, sr) = (dft(&rf), dft(&rr));
    let mut af = vec![0.0; n];
    let mut ar = vec![0.0; n];
    for k in 1..take {
        let f = k as f64 * fs / m as f64;
        let yu = forward_axle_displacements(&car, f, [sf[k], sr[k]]);
        for j in 0..n {
            let e = Complex64::from_polar(2.0 / m as f64, 2.0 * PI * (k * j) as f64 / m as f64);
            af[j] += (yu[0] * e).re;
            ar[j] += (yu[1] * e).re;
        }
    }
    let opts = ContactOptions {
        highpass_hz: 1.0,
        lowpass_hz: 30.0,
        taper_hz: 10.0,
    };
    let c = contact_accelerations(&af, &ar, fs, &car, &opts).expect("contact");
    let err = |a: &[f64], b: &[f64]| -> f64 {
        let e: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
        let s: f64 = b.iter().map(|y| y * y).sum();
        (e / s).sqrt()
    };
    assert!(
        err(&c.front_mps2, &rf) < 0.02,
        "front {}",
        err(&c.front_mps2, &rf)
    );
    assert!(
        err(&c.rear_mps2, &rr) < 0.02,
        "rear {}",
        err(&c.rear_mps2, &rr)
    );
    assert!(contact_accelerations(&af, &ar[..10], fs, &car, &opts).is_err());
}

#[test]
fn modal_response_matches_the_closed_form_for_one_moving_force() {
    use driveby_dsp::excitation::{ModeOne, MovingLoads, modal_response, predicted_difference};
    // q'' + 2 xi w q' + w^2 q = P sin(Omega t), Omega = pi v / L, from rest (Fryba 1972).
    let mode = ModeOne {
        span_m: 15.0,
        f1_hz: 5.65,
        damping_ratio: 0.02,
    };
    let (p, v, fs) = (1.0e5, 20.0, 1000.0);
    let loads = MovingLoads {
        offsets_m: vec![0.0],
        loads_n: vec![p],
    };
    let n = (mode.span_m / v * fs) as usize;
    let q = modal_response(&mode, &loads, v, fs, n).expect("response");
    let w = 2.0 * PI * mode.f1_hz;
    let xi = mode.damping_ratio;
    let om = PI * v / mode.span_m;
    let den = (w * w - om * om).powi(2) + (2.0 * xi * w * om).powi(2);
    let (s, c) = ((w * w - om * om) * p / den, -2.0 * xi * w * om * p / den);
    let a = -c;
    let wd = w * (1.0 - xi * xi).sqrt();
    let b = (xi * w * a - s * om) / wd;
    let exact = |t: f64| {
        s * (om * t).sin()
            + c * (om * t).cos()
            + (-xi * w * t).exp() * (a * (wd * t).cos() + b * (wd * t).sin())
    };
    let peak = q.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for (i, qi) in q.iter().enumerate() {
        let e = exact(i as f64 / fs);
        assert!((qi - e).abs() < 1e-6 * peak, "sample {i}: {qi} vs {e}");
    }
    let d = predicted_difference(&mode, &loads, v, fs, 8.3, 10.3).expect("difference");
    assert!(
        (d.len() as f64 - mode.span_m / v * fs).abs() < 4.0,
        "{}",
        d.len()
    );
    assert!(predicted_difference(&mode, &loads, v, fs, 10.3, 8.3).is_err());
}

#[test]
fn damping_fit_recovers_the_damping_of_a_scaled_prediction() {
    use driveby_dsp::excitation::{
        ModeOne, MovingLoads, fit_damping_to_prediction, predicted_difference,
    };
    let loads = MovingLoads {
        offsets_m: vec![0.0, 4.0, 5.3, 8.3, 10.3],
        loads_n: vec![6e4, 1e5, 1e5, 3e4, 3e4],
    };
    let mode = ModeOne {
        span_m: 15.0,
        f1_hz: 5.65,
        damping_ratio: 0.03,
    };
    let truth = predicted_difference(&mode, &loads, 20.0, 1000.0, 8.3, 10.3).expect("pred");
    let measured: Vec<f64> = truth.iter().map(|v| -2.5 * v).collect();
    let grid: Vec<f64> = (0..24).map(|k| 0.005 * 1.15f64.powi(k)).collect();
    let fit = fit_damping_to_prediction(
        &measured,
        &ModeOne {
            damping_ratio: 0.02,
            ..mode
        },
        &loads,
        20.0,
        1000.0,
        [8.3, 10.3],
        (4.0, 7.5),
        &grid,
    )
    .expect("fit");
    assert!((fit.damping_ratio - 0.03).abs() < 0.002, "{fit:?}");
    assert!(
        (fit.amplitude - 2.5).abs() < 0.1 && fit.misfit < 1e-3,
        "{fit:?}"
    );
}
