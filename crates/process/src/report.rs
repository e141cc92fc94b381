//! The crossing report, as the processor makes it. Its format is defined once, in
//! `driveby_wire::report` (versioned, with its JSON Schema); this module re-exports it and turns
//! the signal chain's indicators into the report's.

pub use driveby_wire::report::{
    Band, ChangeStat, CrossingReport, DampingIndicator, GnssStats, IndicatorKind, Indicators,
    Outcome, PsdExcerpt, Quality, QualityFlag, ReportError, SCHEMA_VERSION, Truth,
};

/// The report's record of driveby-dsp's indicators.
pub fn indicators_record(i: &driveby_dsp::indicators::Indicators) -> Indicators {
    Indicators {
        band: Band {
            lo_hz: i.band.lo_hz,
            hi_hz: i.band.hi_hz,
        },
        df_hz: i.df_hz,
        resolution_hz: i.resolution_hz,
        peak_psd: i.peak_psd,
        peak_bin_freq_hz: i.peak_bin_freq_hz,
        peak_freq_hz: i.peak_freq_hz,
        peak_psd_interpolated: i.peak_psd_interpolated,
        peak_at_band_edge: i.peak_at_band_edge,
        band_power: i.band_power,
        half_power_bandwidth_hz: i.half_power_bandwidth_hz,
        damping_ratio: i.damping_ratio,
        band_power_ratio: i.band_power_ratio,
    }
}
