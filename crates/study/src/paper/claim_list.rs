//! The paper's claims on the method, the quarter-car pair, the crack study and the
//! truck-trailer base case (Figs. 3-10, Tables 2-3). The sweeps are in [`super::claim_sweeps`].

use super::claims::{Claim, Draft, Facts, Verdict, drop_percent, falls_at_f1, num, nums};
use super::experiments::{PAPER_TABLE3, strictly_falling};

/// Every claim, in the paper's order.
pub fn all(f: &Facts) -> Vec<Claim> {
    let mut out = vec![
        fig3(f),
        linearity(f),
        quarter(f, "C03", "Fig. 5", "fig05-difference", "Rayleigh"),
        quarter(f, "C04", "Fig. 6", "fig06-difference", "hysteresis"),
        models_agree(f),
        crack_fast(f),
        crack_order(f),
        table2(f),
        table3(
            f,
            "C09",
            "table3",
            "the simulator's default road (to 4 cycle/m)",
        ),
        table3(f, "C10", "table3-fineroad", "a road extended to 8 cycle/m"),
    ];
    out.extend(super::claim_truck::all(f));
    out.extend(super::claim_sweeps::all(f));
    out.extend(super::claim_noise::all(f));
    out
}

fn fig3(f: &Facts) -> Claim {
    let d = Draft {
        id: "C01",
        source: "Fig. 3",
        paper: "The effect of bridge damping is hardly visible in the bridge displacement under \
                each axle (Fig. 3a) but clearly evident in the difference (Fig. 3b).",
        parts: &["displacement (quarter pair, 0-5 % Rayleigh)"],
        criterion: "relative change 0 % -> 5 % damping, max|y0 - y5| / max|y0|, at least 3x \
                    larger for the difference than for the displacement under axle 1",
    };
    let curves = &f.summary.displacement;
    let (Some(c0), Some(c5)) = (
        curves.iter().find(|c| c.damping_percent == 0.0),
        curves.iter().find(|c| c.damping_percent == 5.0),
    ) else {
        return d.judge(None);
    };
    let rel = |a: &[f64], b: &[f64]| {
        let dmax = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        let amax = a.iter().map(|x| x.abs()).fold(0.0, f64::max);
        100.0 * dmax / amax
    };
    let single = rel(&c0.front_m, &c5.front_m);
    let diff = rel(&c0.diff_m, &c5.diff_m);
    let smax = c0.front_m.iter().map(|x| x.abs()).fold(0.0, f64::max);
    let dmax = c0.diff_m.iter().map(|x| x.abs()).fold(0.0, f64::max);
    d.judge(Some((
        diff >= 3.0 * single,
        format!(
            "max |displacement| under axle 1 {} mm, of the difference {} mm; change with \
             damping 0 -> 5 %: {:.1} % under axle 1, {:.1} % in the difference ({:.1}x)",
            num(1e3 * smax),
            num(1e3 * dmax),
            single,
            diff,
            diff / single
        ),
    )))
}

fn quarter(
    f: &Facts,
    id: &'static str,
    source: &'static str,
    part: &'static str,
    model: &str,
) -> Claim {
    let paper: &'static str = if model == "Rayleigh" {
        "Quarter-car pair, 20 m/s, 15 m: the difference PSD peaks near the bridge frequency and \
         its peak falls markedly as (Rayleigh) damping rises 0-5 %."
    } else {
        "The same with hysteresis damping: the peak near the bridge frequency falls with damping."
    };
    let d = Draft {
        id,
        source,
        paper,
        parts: if model == "Rayleigh" {
            &["fig05-difference", "fig05-difference-wideband"]
        } else {
            &["fig06-difference"]
        },
        criterion: "peak PSD (highest bin in f1 +/- 15 %) strictly falling over the damping \
                    levels and every peak bin within one bin spacing of f1",
    };
    let out = (|| {
        let (falls, near) = falls_at_f1(f, part)?;
        let peaks = f.peaks(part)?;
        let freqs = f.freqs(part)?;
        let mut ours = format!(
            "peak PSD {} (m/s²)²/Hz at {} Hz (f1 = {} Hz, bin {} Hz); drop 0 -> 5 %: {:.1} %",
            nums(&peaks),
            nums(&freqs),
            num(f.f1_hz(part)?),
            num(f.df_hz(part)?),
            drop_percent(&peaks)
        );
        let first = f.points(part)?.first()?;
        if let (Some(g), Some(gf)) = (first.global_max_psd, first.global_max_freq_hz)
            && g > peaks[0]
        {
            ours.push_str(&format!(
                ". Caveat: the spectrum's maximum ({} at {} Hz, 0 %) lies outside the peak band; \
                 the bridge shows as a secondary peak",
                num(g),
                num(gf)
            ));
        }
        if model == "Rayleigh"
            && let (Some(w), Some(wf)) = (
                f.peaks("fig05-difference-wideband"),
                f.freqs("fig05-difference-wideband"),
            )
        {
            if wf[0] == freqs[0] {
                ours.push_str(&format!(
                    ". In a wider band (f1 +/- 30 %) the highest bin at 0 % is the same, {} Hz",
                    num(wf[0])
                ));
            } else {
                ours.push_str(&format!(
                    ". In a wider band (f1 +/- 30 %) the highest bin at 0 % moves to {} Hz, \
                     towards the cars' wheel hop, and falls {:.1} % from 0 to 5 %",
                    num(wf[0]),
                    drop_percent(&w)
                ));
            }
        }
        Some((falls && near, ours))
    })();
    d.judge(out)
}

fn models_agree(f: &Facts) -> Claim {
    let d = Draft {
        id: "C05",
        source: "Figs. 5-6",
        paper: "Rayleigh and hysteresis damping models yield the same results.",
        parts: &["fig05-difference", "fig06-difference"],
        criterion: "peak PSD of the two models within 5 % of each other at every damping level",
    };
    let out = (|| {
        let r = f.peaks("fig05-difference")?;
        let h = f.peaks("fig06-difference")?;
        let (rp, hp) = (f.points("fig05-difference")?, f.points("fig06-difference")?);
        // Compare level by level (the quick mode runs fewer hysteresis levels).
        let worst = hp
            .iter()
            .zip(&h)
            .filter_map(|(q, b)| {
                let k = rp
                    .iter()
                    .position(|p| p.damping_percent == q.damping_percent)?;
                Some(100.0 * (r[k] - b).abs() / r[k])
            })
            .fold(0.0, f64::max);
        Some((
            worst <= 5.0,
            format!("largest difference between the models: {worst:.2} %"),
        ))
    })();
    d.judge(out)
}

fn crack_fast(f: &Facts) -> Claim {
    let d = Draft {
        id: "C06",
        source: "Fig. 7",
        paper: "At 20 m/s the spectral resolution (+/- 0.48 Hz) hides the crack: the peaks for \
                crack depths 0-40 % all sit at 5.86 Hz.",
        parts: &["fig07-crack"],
        criterion: "peak bins of delta = 0 .. 0.4 all equal, half the bin spacing 0.48 +/- 0.01 Hz",
    };
    let out = (|| {
        let fr = f.freqs("fig07-crack")?;
        let df = f.df_hz("fig07-crack")?;
        let first = *fr.first()?;
        let same = fr.iter().take(5).all(|&x| x == first);
        Some((
            same && (df / 2.0 - 0.48).abs() < 0.01,
            format!(
                "peak bins for delta 0 .. 0.5: {} Hz; bin spacing {} Hz (+/- {} Hz)",
                nums(&fr),
                num(df),
                num(df / 2.0)
            ),
        ))
    })();
    d.judge(out)
}

fn crack_order(f: &Facts) -> Claim {
    let d = Draft {
        id: "C07",
        source: "Fig. 7",
        paper: "At 20 m/s the peaks appear out of order with crack depth, so the PSD cannot \
                indicate the crack.",
        parts: &["fig07-crack"],
        criterion: "peak PSD neither strictly falling nor strictly rising with crack depth",
    };
    let out = f.peaks("fig07-crack").map(|p| {
        let rev: Vec<f64> = p.iter().rev().copied().collect();
        (
            !strictly_falling(&p) && !strictly_falling(&rev),
            format!("peak PSD for delta 0 .. 0.5: {}", nums(&p)),
        )
    });
    d.judge(out)
}

fn table2(f: &Facts) -> Claim {
    let d = Draft {
        id: "C08",
        source: "Table 2 / Table 3 'expected'",
        paper: "Eigen-analysis of the cracked beam gives 5.65, 5.53, 5.40, 5.26, 5.11, 4.97 Hz \
                for delta = 0 .. 0.5.",
        parts: &["table2"],
        criterion: "our modal f1 within 1 % of each expected value",
    };
    let out = f.freqs("table2").map(|ours| {
        let worst = ours
            .iter()
            .zip(PAPER_TABLE3.iter())
            .map(|(o, t)| 100.0 * (o - t.1).abs() / t.1)
            .fold(0.0, f64::max);
        (
            worst <= 1.0,
            format!(
                "modal f1 {} Hz; largest deviation {worst:.2} % (crack at 3.75 m, beam depth 1.1 m, \
                 chosen in the simulator to meet Table 3)",
                nums(&ours)
            ),
        )
    });
    d.judge(out)
}

fn table3(f: &Facts, id: &'static str, part: &'static str, road: &str) -> Claim {
    let d = Draft {
        id,
        source: "Fig. 8 / Table 3",
        paper: "At 1 m/s the difference PSD resolves the crack: the peak frequencies agree with \
                the expected ones (Table 3).",
        parts: if id == "C09" {
            &["table3", "fig08-crack"]
        } else {
            &["table3-fineroad", "fig08-fineroad-crack"]
        },
        criterion: "every peak bin within one bin spacing of our modal f1 of the same cracked \
                    beam and within 2 % of Table 3's 'from Fig. 8' column",
    };
    let out = (|| {
        let pts = f.points(part)?;
        let df = f.df_hz(part)?;
        let mut ok = true;
        let mut rows = Vec::new();
        for p in pts {
            let (pk, modal, paper) = (p.peak_freq_hz?, p.bridge_f1_hz?, p.paper_freq_hz?);
            let bins = (pk - modal) / df;
            let rel = 100.0 * (pk - paper) / paper;
            ok &= bins.abs() <= 1.0 + 1e-9 && rel.abs() <= 2.0;
            rows.push(format!(
                "delta {:.1}: {} Hz ({:+.1} bins from modal {}, {:+.1} % from paper {})",
                p.crack_delta?,
                num(pk),
                bins,
                num(modal),
                rel,
                num(paper)
            ));
        }
        Some((
            ok,
            format!("with {road}: {}; bin {} Hz", rows.join("; "), num(df)),
        ))
    })();
    d.judge(out)
}

/// Count of claims with each verdict.
pub fn tally(claims: &[Claim]) -> (usize, usize, usize) {
    let n = |v: Verdict| claims.iter().filter(|c| c.verdict == v).count();
    (n(Verdict::Held), n(Verdict::NotHeld), n(Verdict::NotRun))
}

fn linearity(f: &Facts) -> Claim {
    let criterion = format!(
        "a single quarter car driven by the difference of the pair's inputs (road plus bridge \
         deflection under each wheel), on a rigid road, against the difference of the pair's \
         axle accelerations at 20 m/s over class A, after the first second: RMS mismatch below \
         {} % of the difference's RMS",
        100.0 * super::LINEARITY_TOLERANCE
    );
    let d = Draft {
        id: "C02",
        source: "Fig. 4",
        paper: "A single quarter car driven by the difference profile of Fig. 3(b) gives \
                exactly the difference of the two axle accelerations (linearity).",
        parts: &[],
        criterion: "",
    };
    let mut claim = d.judge(f.summary.linearity.map(|l| {
        (
            l.mismatch_relative < super::LINEARITY_TOLERANCE,
            format!(
                "RMS mismatch {} m/s² against a difference of {} m/s² ({} of it) over {} \
                 samples, bridge damping {} %",
                num(l.mismatch_rms_mps2),
                num(l.difference_rms_mps2),
                num(l.mismatch_relative),
                l.samples,
                l.damping_percent
            ),
        )
    }));
    claim.criterion = criterion;
    claim
}
