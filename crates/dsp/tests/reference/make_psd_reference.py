#!/usr/bin/env python3
"""Reference vectors for driveby-dsp, computed with numpy + scipy.

Writes, next to this script:
  psd_reference.json   -- scipy.signal.periodogram / welch (scaling='density',
                          one-sided) on fixed inputs, for tests/scipy_psd.rs;
  stats_reference.json -- scipy.stats ttest_ind(equal_var=False) and
                          mannwhitneyu(two-sided, asymptotic, continuity) on
                          fixed samples, plus scipy.special values of the
                          special functions, for tests/scipy_stats.rs.

Inputs come from numpy's PCG64 generator with fixed seeds and are stored in
the JSON themselves, so the Rust tests never need to reproduce the generator.
Rerun (python3 make_psd_reference.py) after changing a case; the output is
deterministic for a given numpy/scipy version.
"""

import json
import pathlib

import numpy as np
import scipy
import scipy.signal as sig
import scipy.special as sp
import scipy.stats as st

HERE = pathlib.Path(__file__).resolve().parent


def signals():
    """Deterministic test records: noise + sines + a trend + an offset."""
    rng = np.random.default_rng(20240601)
    fs = 1000.0
    out = {}
    n = 1000
    t = np.arange(n) / fs
    out["mixed_1000"] = (
        0.7
        + 0.35 * t
        + np.sin(2 * np.pi * 5.65 * t)
        + 0.3 * np.sin(2 * np.pi * 48.2 * t + 0.4)
        + 0.2 * rng.standard_normal(n)
    )
    out["noise_777"] = rng.standard_normal(777) * 0.05 + 0.01
    n = 3000
    t = np.arange(n) / fs
    out["chirpy_3000"] = (
        np.exp(-0.3 * t) * np.sin(2 * np.pi * (4.0 + 2.0 * t) * t)
        + 0.1 * rng.standard_normal(n)
        - 0.25 * t
    )
    return fs, out


def periodogram_case(name, x, fs, window, detrend, nfft):
    f, p = sig.periodogram(
        x, fs=fs, window=window, nfft=nfft, detrend=detrend,
        return_onesided=True, scaling="density",
    )
    return {
        "name": name, "kind": "periodogram", "signal": None,
        "window": window, "detrend": detrend or "none",
        "nfft": nfft, "freq_hz": f.tolist(), "density": p.tolist(),
    }


def welch_case(name, x, fs, window, nperseg, noverlap, nfft, detrend):
    f, p = sig.welch(
        x, fs=fs, window=window, nperseg=nperseg, noverlap=noverlap, nfft=nfft,
        detrend=detrend, return_onesided=True, scaling="density", average="mean",
    )
    return {
        "name": name, "kind": "welch", "signal": None,
        "window": window, "detrend": detrend or "none",
        "nperseg": nperseg, "noverlap": noverlap, "nfft": nfft,
        "freq_hz": f.tolist(), "density": p.tolist(),
    }


def psd_reference():
    fs, xs = signals()
    cases = []

    def add(signal, case):
        case["signal"] = signal
        cases.append(case)

    m = xs["mixed_1000"]
    add("mixed_1000", periodogram_case("pgram_boxcar_constant_len", m, fs, "boxcar", "constant", None))
    # nfft = 1024 is the paper's next-power-of-two convention for 1000 samples.
    add("mixed_1000", periodogram_case("pgram_boxcar_none_pow2", m, fs, "boxcar", False, 1024))
    add("mixed_1000", periodogram_case("pgram_hann_linear_pow2", m, fs, "hann", "linear", 1024))
    add("mixed_1000", periodogram_case("pgram_hamming_constant_fixed1500", m, fs, "hamming", "constant", 1500))
    add("mixed_1000", periodogram_case("pgram_blackman_linear_len", m, fs, "blackman", "linear", None))
    o = xs["noise_777"]
    add("noise_777", periodogram_case("pgram_boxcar_none_odd", o, fs, "boxcar", False, None))
    add("noise_777", periodogram_case("pgram_hann_constant_odd_fixed999", o, fs, "hann", "constant", 999))
    c = xs["chirpy_3000"]
    add("chirpy_3000", welch_case("welch_hann_default_256", c, fs, "hann", 256, None, None, "constant"))
    add("chirpy_3000", welch_case("welch_boxcar_linear_200_50_512", c, fs, "boxcar", 200, 50, 512, "linear"))
    add("chirpy_3000", welch_case("welch_hann_none_255_100", c, fs, "hann", 255, 100, None, False))
    add("noise_777", welch_case("welch_hamming_constant_128_0", o, fs, "hamming", 128, 0, None, "constant"))
    add("mixed_1000", welch_case("welch_blackman_linear_1000_whole", m, fs, "blackman", 1000, 0, 2048, "linear"))
    return {
        "generator": "make_psd_reference.py",
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "fs_hz": fs,
        "signals": {k: v.tolist() for k, v in xs.items()},
        "cases": cases,
    }


def stats_reference():
    rng = np.random.default_rng(7)
    pairs = {
        "normal_shift": (rng.normal(1.0, 0.2, 50), rng.normal(1.1, 0.3, 50)),
        "unequal_sizes": (rng.normal(5.0, 1.0, 12), rng.normal(5.4, 2.5, 31)),
        "lognormal_small": (rng.lognormal(0.0, 0.5, 8), rng.lognormal(0.3, 0.5, 9)),
        # Rounded values force ties, exercising the tie correction.
        "tied": (np.round(rng.normal(3.0, 1.0, 40)), np.round(rng.normal(3.4, 1.0, 35))),
        "identical_means": (np.array([1.0, 2.0, 3.0, 4.0]), np.array([2.5, 2.4, 2.6, 2.5, 2.5])),
        "far_apart": (rng.normal(0.0, 1.0, 30), rng.normal(4.0, 1.0, 30)),
    }
    tests = []
    for name, (a, b) in pairs.items():
        t = st.ttest_ind(a, b, equal_var=False)
        u = st.mannwhitneyu(a, b, alternative="two-sided", method="asymptotic", use_continuity=True)
        tests.append({
            "name": name, "a": a.tolist(), "b": b.tolist(),
            "welch_t": float(t.statistic), "welch_df": float(t.df), "welch_p": float(t.pvalue),
            "mwu_u": float(u.statistic), "mwu_p": float(u.pvalue),
            "mean_a": float(np.mean(a)), "std_a": float(np.std(a, ddof=1)),
            "sem_a": float(st.sem(a)), "median_a": float(np.median(a)),
        })
    xs = [-3.0, -1.2, -0.3, 0.0, 0.1, 0.5, 0.9, 1.4, 1.999, 2.0, 2.7, 3.5, 5.0, 8.0, 12.0, 26.0]
    erfc = [{"x": x, "value": float(sp.erfc(x))} for x in xs]
    gammaln = [{"x": x, "value": float(sp.gammaln(x))}
               for x in [0.01, 0.3, 0.5, 1.0, 1.5, 2.0, 3.7, 10.0, 57.25, 300.5, 5000.0]]
    betainc = [{"a": a, "b": b, "x": x, "value": float(sp.betainc(a, b, x))}
               for a, b, x in [(0.5, 0.5, 0.2), (2.0, 3.0, 0.4), (10.0, 0.5, 0.95),
                               (0.5, 10.0, 0.01), (25.0, 0.5, 0.6), (150.0, 0.5, 0.99),
                               (3.3, 7.7, 0.31), (1.0, 1.0, 0.77)]]
    t_sf = [{"t": t, "df": df, "value": float(st.t.sf(t, df))}
            for t, df in [(0.0, 3.0), (0.7, 1.0), (1.96, 10.0), (2.5, 4.5), (-1.3, 7.2),
                          (4.0, 57.3), (8.0, 30.0), (1.0, 1000.0), (3.0, 20000.0), (12.0, 5.0)]]
    norm_sf = [{"z": z, "value": float(st.norm.sf(z))}
               for z in [-2.0, 0.0, 0.5, 1.0, 1.96, 3.0, 5.0, 10.0, 30.0]]
    return {
        "generator": "make_psd_reference.py",
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "tests": tests,
        "erfc": erfc, "gammaln": gammaln, "betainc": betainc,
        "t_sf": t_sf, "norm_sf": norm_sf,
    }


def main():
    for name, data in [("psd_reference.json", psd_reference()),
                       ("stats_reference.json", stats_reference())]:
        path = HERE / name
        path.write_text(json.dumps(data, indent=1) + "\n")
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
