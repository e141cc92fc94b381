//! The paper's claims on the truck-trailer base case (Fig. 10): single axles against the
//! difference, the bridge-mounted sensor, and the removal of the road.

use super::claims::{Claim, Draft, Facts, drop_percent, falls_at_f1, num, nums, spread_percent};
use super::experiments::strictly_falling;

/// The Fig. 10 claims, in the paper's order.
pub fn all(f: &Facts) -> Vec<Claim> {
    vec![
        single_axles(f),
        tt_difference(f),
        midspan(f),
        spread_ratio(f),
        road_removed(f),
        paper_number(f),
    ]
}

fn single_axles(f: &Facts) -> Claim {
    let d = Draft {
        id: "C11",
        source: "Fig. 10(a, b)",
        paper: "A single trailer axle's PSD shows no peak at the bridge frequency and no clear \
                distinction between damping levels: the vehicle's own vibration dominates.",
        parts: &["fig10-axle4", "fig10-axle5"],
        criterion: "for both axles the band peak is below the spectrum's maximum (0.5-25 Hz) and \
                    the spread of the band peak over damping is under 10 %",
    };
    let out = (|| {
        let mut ok = true;
        let mut parts = Vec::new();
        for id in ["fig10-axle4", "fig10-axle5"] {
            let pts = f.points(id)?;
            let peaks = f.peaks(id)?;
            let g = pts[0].global_max_psd?;
            let spread = spread_percent(&peaks);
            ok &= peaks[0] < g && spread < 10.0;
            parts.push(format!(
                "{}: band peak {} vs spectrum max {} (m/s²)²/Hz, spread over damping {:.1} %",
                &id[6..],
                num(peaks[0]),
                num(g),
                spread
            ));
        }
        Some((ok, parts.join("; ")))
    })();
    d.judge(out)
}

fn tt_difference(f: &Facts) -> Claim {
    let d = Draft {
        id: "C12",
        source: "Fig. 10(c)",
        paper: "Truck-trailer, 20 m/s, 15 m: the axle-4/axle-5 difference shows a clear peak at \
                5.86 Hz (the bridge frequency within the resolution) whose height falls with damping.",
        parts: &["fig10-difference"],
        criterion: "peak strictly falling, every peak bin within one bin of f1, and the band peak \
                    is the spectrum's maximum (0.5-25 Hz) at 0 % damping",
    };
    let out = (|| {
        let (falls, near) = falls_at_f1(f, "fig10-difference")?;
        let pts = f.points("fig10-difference")?;
        let peaks = f.peaks("fig10-difference")?;
        let clear = pts[0].global_max_psd? <= peaks[0] * (1.0 + 1e-12);
        Some((
            falls && near && clear,
            format!(
                "peak PSD {} (m/s²)²/Hz at {} Hz; drop 0 -> 5 %: {:.1} %",
                nums(&peaks),
                nums(&f.freqs("fig10-difference")?),
                drop_percent(&peaks)
            ),
        ))
    })();
    d.judge(out)
}

fn midspan(f: &Facts) -> Claim {
    let d = Draft {
        id: "C13",
        source: "Fig. 10(d), Conclusions",
        paper: "The bridge mid-span acceleration peaks at the same 5.86 Hz and is similarly \
                distinct: the drive-by result is of similar quality to a bridge-mounted sensor.",
        parts: &[
            "fig10-midspan",
            "fig10-midspan-front-window",
            "fig10-difference",
        ],
        criterion: "mid-span peak bins equal the difference's at every damping level and the \
                    mid-span peak also falls strictly; the mid-span PSD over the rear sensor \
                    axle's time on the deck (the difference's own window) decides, the front \
                    axle's window is reported beside it",
    };
    let out = (|| {
        let m = f.freqs("fig10-midspan")?;
        let dfr = f.freqs("fig10-difference")?;
        let mp = f.peaks("fig10-midspan")?;
        let mf = f.freqs("fig10-midspan-front-window")?;
        let mfp = f.peaks("fig10-midspan-front-window")?;
        let holds = |freqs: &[f64], peaks: &[f64]| freqs == dfr && strictly_falling(peaks);
        Some((
            holds(&m, &mp),
            format!(
                "rear axle's window: mid-span peak {} (m/s²)²/Hz at {} Hz (falls {:.1} %); front \
                 axle's window: {} at {} Hz (falls {:.1} %, would {}hold); difference at {} Hz",
                nums(&mp),
                nums(&m),
                drop_percent(&mp),
                nums(&mfp),
                nums(&mf),
                drop_percent(&mfp),
                if holds(&mf, &mfp) { "" } else { "not " },
                nums(&dfr)
            ),
        ))
    })();
    d.judge(out)
}

fn spread_ratio(f: &Facts) -> Claim {
    let d = Draft {
        id: "C14",
        source: "Fig. 10, Introduction",
        paper: "Subtracting the axles is why the method beats single-axle drive-by monitoring: \
                damping shows in the difference, not in one axle.",
        parts: &[
            "fig10-difference",
            "fig10-axle4",
            "fig05-difference",
            "fig05-axle1",
        ],
        criterion: "spread of the band peak over damping levels at least 5x larger for the \
                    difference than for the single axle, for the truck-trailer and the quarter pair",
    };
    let out = (|| {
        let r_tt = spread_percent(&f.peaks("fig10-difference")?)
            / spread_percent(&f.peaks("fig10-axle4")?);
        let r_q = spread_percent(&f.peaks("fig05-difference")?)
            / spread_percent(&f.peaks("fig05-axle1")?);
        Some((
            r_tt >= 5.0 && r_q >= 5.0,
            format!(
                "spread ratio difference / single axle: truck-trailer {r_tt:.1}, quarter pair {r_q:.1}"
            ),
        ))
    })();
    d.judge(out)
}

fn paper_number(f: &Facts) -> Claim {
    let d = Draft {
        id: "C16",
        source: "Fig. 10 / Fig. 11 text",
        paper: "At 20 m/s the peak PSD falls by 1.8 (paper's units 'm² s⁻³') from 0 % to 1 % damping.",
        parts: &["fig10-difference"],
        criterion: "our drop within a factor 2 of 1.8 (the vehicle properties are substitutes, \
                    so the absolute level is not expected to match)",
    };
    let out = f.peaks("fig10-difference").and_then(|p| {
        let drop = p.first()? - p.get(1)?;
        Some((
            (0.9..=3.6).contains(&drop),
            format!("our drop 0 -> 1 %: {} (m/s²)²/Hz", num(drop)),
        ))
    });
    d.judge(out)
}

fn road_removed(f: &Facts) -> Claim {
    let d = Draft {
        id: "C15",
        source: "Introduction, Figs. 3-5, 10",
        paper: "Subtracting the time-shifted axle accelerations removes most of the influence of \
                the road profile.",
        parts: &[
            "fig10-difference",
            "smooth-difference",
            "fig10-axle4",
            "smooth-axle4",
        ],
        criterion: "difference peak on road A within 25 % of the same run on a smooth road, \
                    while a single axle's peak grows more than 10x with the road",
    };
    let out = (|| {
        let dr = f.peaks("fig10-difference")?[0] / f.peaks("smooth-difference")?[0];
        let ar = f.peaks("fig10-axle4")?[0] / f.peaks("smooth-axle4")?[0];
        Some((
            (0.75..=1.25).contains(&dr) && ar > 10.0,
            format!(
                "0 % damping, road A over smooth road: difference peak x{}, axle-4 peak x{}",
                num(dr),
                num(ar)
            ),
        ))
    })();
    d.judge(out)
}
