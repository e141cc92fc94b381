//! Step coefficients of the two implicit schemes, written in one form so the coupled solver does
//! not care which it runs.
//!
//! Both solve K_hat U_s = R_hat with K_hat = K + c_m M + c_c C and
//! R_hat = R(t + lambda dt) + M (m_u U + m_v V + m_a A) + C (k_u U + k_v V + k_a A),
//! then update A' = p_u (U_s - U) + p_v V + p_a A, V' = V + q_0 A + q_1 A',
//! U' = U + dt V + r_0 A + r_1 A'. Wilson-theta follows Bathe's form (lambda = theta); Newmark's
//! average-acceleration rule has lambda = 1 and U' = U_s.

use crate::motion::Scheme;

/// Coefficients of one scheme at one step size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepCoefficients {
    pub dt_s: f64,
    /// Fraction of the step at which equilibrium is imposed (theta for Wilson, 1 for Newmark).
    pub lambda: f64,
    pub c_m: f64,
    pub c_c: f64,
    pub m_u: f64,
    pub m_v: f64,
    pub m_a: f64,
    pub k_u: f64,
    pub k_v: f64,
    pub k_a: f64,
    pub p_u: f64,
    pub p_v: f64,
    pub p_a: f64,
    pub q_0: f64,
    pub q_1: f64,
    pub r_0: f64,
    pub r_1: f64,
}

impl StepCoefficients {
    /// Coefficients for `scheme` at step `dt_s`.
    pub fn new(scheme: Scheme, dt_s: f64) -> Self {
        match scheme {
            Scheme::WilsonTheta { theta } => {
                let tau = theta * dt_s;
                let a0 = 6.0 / (tau * tau);
                let a1 = 3.0 / tau;
                let a2 = 2.0 * a1;
                let a3 = tau / 2.0;
                let a8 = dt_s * dt_s / 6.0;
                Self {
                    dt_s,
                    lambda: theta,
                    c_m: a0,
                    c_c: a1,
                    m_u: a0,
                    m_v: a2,
                    m_a: 2.0,
                    k_u: a1,
                    k_v: 2.0,
                    k_a: a3,
                    p_u: a0 / theta,
                    p_v: -a2 / theta,
                    p_a: 1.0 - 3.0 / theta,
                    q_0: dt_s / 2.0,
                    q_1: dt_s / 2.0,
                    r_0: 2.0 * a8,
                    r_1: a8,
                }
            }
            Scheme::NewmarkAverage => {
                let b0 = 4.0 / (dt_s * dt_s);
                let b1 = 2.0 / dt_s;
                let b2 = 4.0 / dt_s;
                Self {
                    dt_s,
                    lambda: 1.0,
                    c_m: b0,
                    c_c: b1,
                    m_u: b0,
                    m_v: b2,
                    m_a: 1.0,
                    k_u: b1,
                    k_v: 1.0,
                    k_a: 0.0,
                    p_u: b0,
                    p_v: -b2,
                    p_a: -1.0,
                    q_0: dt_s / 2.0,
                    q_1: dt_s / 2.0,
                    r_0: dt_s * dt_s / 4.0,
                    r_1: dt_s * dt_s / 4.0,
                }
            }
        }
    }

    /// Advances (u, v, a) in place given the solved displacement `u_s` at t + lambda dt.
    pub fn update(&self, u: &mut [f64], v: &mut [f64], a: &mut [f64], u_s: &[f64]) {
        for i in 0..u.len() {
            let a_new = self.p_u * (u_s[i] - u[i]) + self.p_v * v[i] + self.p_a * a[i];
            let v_new = v[i] + self.q_0 * a[i] + self.q_1 * a_new;
            u[i] += self.dt_s * v[i] + self.r_0 * a[i] + self.r_1 * a_new;
            v[i] = v_new;
            a[i] = a_new;
        }
    }

    /// The M- and C-weighted state combinations that enter R_hat.
    pub fn rhs_combinations(
        &self,
        u: &[f64],
        v: &[f64],
        a: &[f64],
        wm: &mut [f64],
        wc: &mut [f64],
    ) {
        for i in 0..u.len() {
            wm[i] = self.m_u * u[i] + self.m_v * v[i] + self.m_a * a[i];
            wc[i] = self.k_u * u[i] + self.k_v * v[i] + self.k_a * a[i];
        }
    }
}

/// Steps a single-DOF oscillator m x'' + c x' + k x = f(t) from rest; used to check the schemes.
pub fn step_sdof(
    scheme: Scheme,
    dt_s: f64,
    (m, c, k): (f64, f64, f64),
    (x0, v0): (f64, f64),
    force: impl Fn(f64) -> f64,
    steps: usize,
) -> Vec<f64> {
    let s = StepCoefficients::new(scheme, dt_s);
    let k_hat = k + s.c_m * m + s.c_c * c;
    let (mut u, mut v) = ([x0], [v0]);
    let mut a = [(force(0.0) - c * v0 - k * x0) / m];
    let mut out = Vec::with_capacity(steps + 1);
    out.push(x0);
    let (mut wm, mut wc) = ([0.0], [0.0]);
    for n in 0..steps {
        let t = n as f64 * dt_s;
        let r = force(t) + s.lambda * (force(t + dt_s) - force(t));
        s.rhs_combinations(&u, &v, &a, &mut wm, &mut wc);
        let u_s = [(r + m * wm[0] + c * wc[0]) / k_hat];
        s.update(&mut u, &mut v, &mut a, &u_s);
        out.push(u[0]);
    }
    out
}
