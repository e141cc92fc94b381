//! The prose of REPORT.md that interprets the numbers: what worked, what did not, what an
//! alarm means, and the recommendation for the processor. Numbers are read from the study;
//! the physical explanations are fixed text, each naming the table or test that supports it.

use std::fmt::Write as _;

use super::cases::{HEADLINE_STATE, Plan, STATES};
use super::indicators::{Indicator, Target};
use super::report::{Study, best_for};
use super::trials::cell;

fn need_text(n: Option<usize>, max: usize) -> String {
    n.map_or(format!("> {max}"), |n| n.to_string())
}

/// An indicator with its crossings needed (both designs), ROC area and detection rate.
type Row = (Indicator, Option<usize>, Option<usize>, f64, f64);

/// The closing sections of the report.
pub fn notes(study: &Study, plan: &Plan) -> String {
    let mut s = String::new();
    let head = &study.cases[plan.headline_case];
    let hstate = STATES[HEADLINE_STATE].id;
    let max = plan.crossings.last().copied().unwrap_or(0);
    let n_ref = plan
        .crossings
        .iter()
        .copied()
        .find(|&n| n >= 10)
        .unwrap_or(max);

    let _ = writeln!(
        s,
        "## What worked and what did not (headline case, 2 % -> 3 %)\n"
    );
    let _ = writeln!(
        s,
        "Ranked by crossings needed, then by ROC area at N = {n_ref}:\n"
    );
    let _ = writeln!(
        s,
        "| indicator | needed (N vs N) | needed (baseline {} vs N) | AUC at N = {n_ref} | detection at N = {n_ref} |",
        plan.reference_baseline
    );
    let _ = writeln!(s, "|---|---|---|---|---|");
    let mut rows: Vec<Row> = Indicator::ALL
        .iter()
        .map(|&i| {
            let c = cell(&head.trials.cells, hstate, n_ref, i.name());
            (
                i,
                head.needed(hstate, i.name()),
                head.needed_reference(hstate, i.name()),
                c.map_or(f64::NAN, |c| c.auc),
                c.map_or(f64::NAN, |c| c.operating_point.detection.rate),
            )
        })
        .collect();
    rows.sort_by(|a, b| {
        (a.1.unwrap_or(usize::MAX), -a.3)
            .partial_cmp(&(b.1.unwrap_or(usize::MAX), -b.3))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    for (i, n, r, a, d) in &rows {
        let _ = writeln!(
            s,
            "| `{}` | {} | {} | {:.2} | {:.2} |",
            i.name(),
            need_text(*n, max),
            need_text(*r, max),
            a,
            d
        );
    }
    let base = &head.states[0];
    let drop_percent = 100.0
        * (1.0
            - (head.states[HEADLINE_STATE].mean_ln_excitation_norm - base.mean_ln_excitation_norm)
                .exp());
    let _ = writeln!(s, "\nReading the tables:\n");
    let _ = writeln!(
        s,
        "- **Speed is the dominant nuisance, not noise.** Over one road profile the baseline's \
         ln(peak PSD) has a standard deviation of {:.2} across crossings, and a straight line in \
         speed alone explains R^2 = {:.2} of it (the true relation is smooth but strongly \
         curved). The vehicle's axles pump the first mode in or out of phase depending on speed \
         (the cancellation speeds of moving-load theory), so the peak swings by more than an \
         order of magnitude between 18 and 22 m/s, while 2 % -> 3 % damping lowers the \
         excitation-normalised peak by about {drop_percent:.0} %. Once the speed effect is \
         divided out (next point) the spread left for noise, axle mismatch, payload and tyre \
         drift together is {:.2}.",
        base.std_ln_peak_psd, head.speed_r2_ln_peak, base.std_ln_excitation_norm
    );
    let _ = writeln!(
        s,
        "- **Dividing by the predicted excitation works.** `excitation_norm_*` divide each \
         crossing's peak (or band power) by that of a moving-load prediction at the crossing's \
         speed (nominal axle loads and spacings, the registry's span and intact f1, a fixed \
         assumed 2 % damping; `driveby_dsp::excitation`). The spread falls from {:.2} to {:.2} \
         (ln units) on the baseline. Reading the band power instead of the highest bin, and \
         comparing medians instead of means (a few crossings near a cancellation speed, where \
         the prediction is small, give outlying ratios), gain further. Knowing each crossing's \
         true payload (`oracle_known_load_band_power`, not deployable as is) adds little: load \
         drift is not the main residual.",
        base.std_ln_peak_psd, base.std_ln_excitation_norm
    );
    let _ = writeln!(
        s,
        "- **Speed matching** (each current crossing against the baseline interpolated at the \
         same speed, `normalise::speed_matched_change`) removes the speed effect without a model \
         but needs a dense baseline: it pays off in the reference-baseline design, much less \
         when the baseline holds only a few crossings. The straight-line speed fit \
         (`speed_comp_*`) is too crude for the curved relation, and its nominal t threshold is \
         miscalibrated (table above). The spacing-filter gain (`gain_norm_peak_psd`) and the \
         single-axle band-power ratio normalise the wrong thing: the speed effect sits in the \
         bridge's excitation, not in the axle-difference filter or the road level."
    );
    let _ = writeln!(
        s,
        "- **Weighting by the baseline's scatter at each speed** \
         (`excitation_norm_speed_weighted`, `normalise::speed_weighted_change`) is the first \
         gain after the excitation normalisation. The normalised indicator is \
         heteroscedastic: near a cancellation speed (about 18 m/s on the 15 m span) its \
         crossing-to-crossing scatter is several times that at 21-22 m/s, and there the peak \
         carries little of the damping anyway. Each current crossing's residual is weighted by \
         the inverse of the mean squared leave-one-out residual of the baseline crossings \
         nearest in speed, and the threshold still comes from splits of the baseline. A \
         local-linear kernel smooth of the baseline over speed (bandwidth by cross-validation) \
         was also tried and gained nothing over plain speed matching: cross-validation picks the \
         bandwidth noisily, and the scatter, not the interpolation, dominates."
    );
    let _ = writeln!(
        s,
        "- **Weighting also by the predicted sensitivity** \
         (`excitation_norm_sensitivity_weighted`, `normalise::sensitivity_weighted_change`) is \
         the matched filter: the same moving-load prediction, run at 2 % and at 3 % damping, \
         says how far each crossing's indicator should fall at its speed, and the current \
         residuals are fitted to those falls with the scatter weights. Near a cancellation \
         speed the predicted peak hardly feels damping (on the 15 m span it even rises a little \
         below about 18.5 m/s), so those crossings count for little however quiet they are. The \
         mean predicted fall agrees with the simulated crossings' (section \"Where the scatter \
         comes from\")."
    );
    let _ = writeln!(
        s,
        "- **Contact-point conversion did not help.** The reconstruction itself is right (tests \
         `crates/study/tests/detection_contact.rs`, `crates/dsp/tests/contact_excitation.rs`), \
         but it is one linear filter applied to both axles: at each frequency it scales the \
         bridge part, the mismatch residual and the noise alike, so it cannot raise the \
         signal-to-nuisance ratio at f1; it only flattens the trailer's hop resonance elsewhere, \
         and with drifting tyres and nominal parameters it adds an error of its own."
    );
    let _ = writeln!(
        s,
        "- **Averaging spectra across crossings** before reading the peak (`ensemble_*`) behaves \
         like averaging the peaks: it leaves the speed effect in. Welch over a 0.75 s window (a \
         few half-window segments) only coarsens the resolution and is no better than the \
         whole-window periodogram; Hann and rectangular windows are alike."
    );
    let window_s = head.case.span_m / 20.0;
    let _ = writeln!(
        s,
        "- **Damping estimates failed.** At 20 m/s the rear sensor spends {window_s:.2} s on the \
         {:.0} m deck, so the spectrum resolves about 0.89 / {window_s:.2} = {:.1} Hz, while the \
         half-power bandwidth of the mode is 2 xi f1 = {:.2} Hz at 2 % and {:.2} Hz at 3 %. \
         Half-power widths (`ensemble_half_power`) and one-mode fits (`ensemble_fit_damping`, \
         `prediction_fit_damping`) measure the window, not the bridge: the damping fitted to the \
         moving-load prediction scatters by {:.3} around {:.3} whatever the state.",
        head.case.span_m,
        0.89 / window_s,
        0.04 * base.f1_hz,
        0.06 * base.f1_hz,
        base.std_fitted_damping,
        base.mean_fitted_damping
    );
    let mut hits = Vec::new();
    for o in &study.cases {
        for st in STATES.iter().filter(|st| st.crack_delta > 0.0) {
            let (ind, n) = best_for(o, st.id, Some(Target::FrequencyDown));
            if let Some(n) = n {
                hits.push(format!(
                    "{} {} with `{}` in {n}",
                    o.case.id,
                    st.id,
                    ind.name()
                ));
            }
        }
    }
    let hits = if hits.is_empty() {
        "none".to_string()
    } else {
        hits.join("; ")
    };
    let _ = writeln!(
        s,
        "- **Frequency from many crossings is weak at highway speed.** The interpolated peak \
         frequency is finer than a bin, but at 20 m/s the peak is one of the two sidebands \
         f1 +/- v / (2 L), and which one dominates changes with speed: its crossing-to-crossing \
         spread on the headline bridge ({:.2} Hz) is several times the 2-4 % drop \
         (0.11-0.22 Hz). Crack states a frequency-type indicator did detect (95 % at 5 %, \
         crossings per state): {hits}. Slow crossings (the paper's 1 m/s) remain the way to \
         read f1 itself.\n",
        base.std_fine_freq_hz
    );
    s.push_str(&super::report_advice::advice(study, plan));
    s
}
