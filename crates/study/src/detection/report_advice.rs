//! The last part of REPORT.md: what an alarm does and does not mean, and which functions the
//! processor should call by default.

use std::fmt::Write as _;

use super::cases::Plan;
use super::report::Study;

/// "What an alarm means" and "Recommendation for the processor".
pub fn advice(study: &Study, plan: &Plan) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "## What an alarm means\n");
    let _ = writeln!(
        s,
        "An alarm says: the current crossings' response near the bridge's first frequency, \
         divided by what their speeds alone would produce, is lower than the baseline's at the same \
         speeds by more than splits of the baseline itself give in 95 % of cases. A user **can** \
         conclude that the bridge now returns less energy to the trailer near f1 at equal \
         excitation - consistent with higher damping - and that it deserves a closer look. A \
         user **cannot** conclude that the bridge is damaged or weaker: damping also changes \
         with temperature, bearings, surfacing and traffic on the other lane; resurfacing \
         changes the road and invalidates the baseline; a different truck, payload layout or \
         tyre set changes the excitation; and 5 % of alarms on an unchanged bridge are false by \
         construction (more if the baseline was collected in another season or speed range). \
         No alarm is not a clean bill of health either: a 2 % -> 2.5 % damping change is caught \
         only part of the time, and cracks that mainly lower the frequency mostly go undetected \
         with the crossing counts studied. An alarm is a prompt to inspect or instrument the \
         bridge, not a diagnosis.\n"
    );
    let best = study.headline.recommended_indicator;
    let _ = writeln!(s, "## Recommendation for the processor\n");
    let _ = writeln!(
        s,
        "Default indicator: `{best}`: the highest detection rate averaged over every N and both \
         designs for the headline comparison ({:.2}; oracles excluded), which is steadier than \
         the first N to reach 95 % (that moves by a grid step with the road realisation). \
         Thresholds calibrated empirically per bridge, not from a nominal t distribution. Per \
         crossing:\n",
        study.headline.recommended_mean_detection
    );
    let _ = writeln!(
        s,
        "1. `driveby_dsp::align::align_by_distance` (or `align_constant_speed`) on the two \
         sensor axles; keep the rear sensor's time on the deck (`diff`)."
    );
    let (quantity, call) = if best.contains("band_power") {
        (
            "band power",
            "driveby_dsp::indicators::band_power(&spec, band)",
        )
    } else {
        (
            "peak",
            "driveby_dsp::indicators::find_peak(&spec, band)?.bin_psd",
        )
    };
    let _ = writeln!(
        s,
        "2. `spec = driveby_dsp::psd::periodogram(&diff, fs_hz, &PeriodogramOptions::paper())`; \
         band = the registry's intact f1 +/- 15 %; the {quantity}: `measured = {call}`."
    );
    let _ = writeln!(
        s,
        "3. `pred = driveby_dsp::excitation::predicted_difference(&ModeOne {{ span_m, f1_hz, \
         damping_ratio: 0.02 }}, &MovingLoads {{ offsets_m, loads_n }}, speed_mps, fs_hz, \
         front_sensor_offset_m, rear_sensor_offset_m)` with the vehicle's nominal axle offsets \
         (behind its first axle) and static loads; the same periodogram and the same call give \
         `predicted`."
    );
    let _ = writeln!(
        s,
        "4. Store `value = ln(measured / predicted)`, the crossing's speed, and the paper's peak \
         beside it.\n"
    );
    let _ = writeln!(
        s,
        "Change statistic over a baseline set B and a current set C: `median(B) - median(C)` \
         for a `*_median` winner, `mean(B) - mean(C)` otherwise (for `*_speed_matched`: \
         `-driveby_dsp::normalise::speed_matched_change(B_values, B_speeds, C_values, \
         C_speeds)`; for `*_speed_weighted`: the same with `speed_weighted_change`; for \
         `*_sensitivity_weighted`: `-sensitivity_weighted_change(B_values, B_speeds, C_values, \
         C_speeds, C_falls)`, each crossing's fall `ln(predicted / predicted at damping + 1 %)` \
         from the same prediction, and `split_null_by` for its splits). Alarm when \
         it exceeds the upper 5 % of the same statistic over random splits of the bridge's own \
         baseline into a pseudo-baseline and a pseudo-current set of C's size \
         (`driveby_dsp::normalise::split_null` with the same change function, then \
         `driveby_dsp::roc::threshold_at_far`). Collect a baseline of {} crossings or more: it \
         lowers the current crossings needed (second column above).\n",
        plan.reference_baseline
    );
    let _ = writeln!(
        s,
        "`driveby process` does exactly this (crates/process: `damping`, `baseline`), with the \
         vehicle from trailer.toml `[vehicle]`; the section \"The processor's alarm, as \
         shipped\" above measures its false alarms and detections on this study's crossings."
    );
    s
}
