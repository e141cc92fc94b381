//! The coupled vehicle-bridge system, stepped in time with no iteration.
//!
//! Displacements are measured from static equilibrium on flat rigid ground, positive upward.
//! The bridge and vehicle blocks of the effective stiffness are constant (the vehicle block
//! includes its tyres on rigid ground) and are factorised once; the wheels on the deck couple
//! them through a rank-m term (m wheels on the deck). Each step eliminates the vehicle DOFs
//! (Schur complement on the few axle DOFs) and corrects the bridge solve with the push-through
//! (Woodbury) identity, so a step costs one dense bridge mat-vec plus O(m) columns.

use nalgebra::{DMatrix, DVector};

use crate::beam::ShapeVector;
use crate::bridge::Bridge;
use crate::error::{Result, VbiError};
use crate::integrator::StepCoefficients;
use crate::motion::{SolverSettings, SpeedProfile};
use crate::road::RoadProfile;
use crate::sparse::CsrMatrix;
use crate::vehicle::VehicleModel;

/// One tyre contact.
#[derive(Debug, Clone, PartialEq)]
pub struct Wheel {
    /// Distance behind the front axle.
    pub offset_m: f64,
    /// The axle's hop DOF in the vehicle block; `None` for a prescribed moving force.
    pub axle_dof: Option<usize>,
    /// Static load carried, N (positive pushing down on the road).
    pub static_load_n: f64,
    pub tyre_stiffness_npm: f64,
    pub tyre_damping_nspm: f64,
}

/// The vehicle as the solver sees it: its matrices on rigid ground and its wheels.
#[derive(Debug, Clone)]
pub struct VehicleBlock {
    pub mass: DMatrix<f64>,
    pub damping: DMatrix<f64>,
    pub stiffness: DMatrix<f64>,
    pub wheels: Vec<Wheel>,
}

impl VehicleBlock {
    /// The block of a vehicle model.
    pub fn from_model(model: &VehicleModel) -> Result<Self> {
        let m = model.matrices()?;
        let wheels = model
            .axles
            .iter()
            .enumerate()
            .map(|(i, a)| Wheel {
                offset_m: a.x_m,
                axle_dof: Some(m.axle_dofs[i]),
                static_load_n: m.static_loads_n[i],
                tyre_stiffness_npm: a.tyre_stiffness_npm,
                tyre_damping_nspm: a.tyre_damping_nspm,
            })
            .collect();
        Ok(Self {
            mass: m.mass,
            damping: m.damping,
            stiffness: m.stiffness,
            wheels,
        })
    }

    /// Constant forces (offset behind the first, magnitude downward) with no vehicle dynamics.
    pub fn moving_forces(forces: &[(f64, f64)]) -> Self {
        Self {
            mass: DMatrix::zeros(0, 0),
            damping: DMatrix::zeros(0, 0),
            stiffness: DMatrix::zeros(0, 0),
            wheels: forces
                .iter()
                .map(|&(offset_m, force_n)| Wheel {
                    offset_m,
                    axle_dof: None,
                    static_load_n: force_n,
                    tyre_stiffness_npm: 0.0,
                    tyre_damping_nspm: 0.0,
                })
                .collect(),
        }
    }

    fn dofs(&self) -> usize {
        self.mass.nrows()
    }
}

/// Time histories of one wheel.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AxleTrace {
    /// Acceleration of the axle's (unsprung) mass: what an accelerometer on the axle reads.
    pub accel_mps2: Vec<f64>,
    /// Tyre force pushing the wheel up (static load plus dynamic part), N.
    pub contact_force_n: Vec<f64>,
    /// Road height under the wheel.
    pub road_m: Vec<f64>,
    /// Bridge deflection under the wheel (zero off the deck).
    pub bridge_defl_m: Vec<f64>,
}

/// Everything one run records, sampled every time step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Crossing {
    pub dt_s: f64,
    pub span_m: f64,
    /// Offsets of the wheels behind the front axle, in driving order.
    pub axle_offsets_m: Vec<f64>,
    pub t_s: Vec<f64>,
    /// Front-axle position from the start of the bridge (negative on the approach).
    pub x_front_m: Vec<f64>,
    pub speed_mps: Vec<f64>,
    pub axles: Vec<AxleTrace>,
    pub midspan_disp_m: Vec<f64>,
    pub midspan_accel_mps2: Vec<f64>,
}

impl Crossing {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// Whether nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// Sampling rate, Hz.
    pub fn fs_hz(&self) -> f64 {
        1.0 / self.dt_s
    }
}

/// Where and how long to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSpan {
    /// Front-axle position at t = 0, from the start of the bridge.
    pub x_start_front_m: f64,
    /// Simulated time.
    pub duration_s: f64,
}

/// A wheel on the deck at one instant.
#[derive(Clone, Copy)]
struct Contact {
    wheel: usize,
    shape: ShapeVector,
}

/// One wheel at one instant: road under it and its place on the deck (zero shape off it).
#[derive(Clone, Copy)]
struct WheelSample {
    road_m: f64,
    slope: f64,
    shape: ShapeVector,
    /// Static plus road force on the deck, N downward (meaningful where `shape` is non-zero).
    deck_force_n: f64,
}

/// Loads at one instant, kept per wheel so the recorder can reuse them.
#[derive(Default)]
struct Loads {
    t_s: f64,
    speed_mps: f64,
    vehicle: Vec<f64>,
    wheels: Vec<WheelSample>,
}

/// Precomputed, constant parts of the stepping problem.
struct Solver<'a> {
    bridge: &'a Bridge,
    vehicle: &'a VehicleBlock,
    road: &'a RoadProfile,
    motion: SpeedProfile,
    x0: f64,
    coef: StepCoefficients,
    /// Inverse of the bridge block K + c_m M + c_c C.
    bridge_inverse: DMatrix<f64>,
    /// Inverse of the vehicle block (tyres on rigid ground included).
    vehicle_inverse: DMatrix<f64>,
    mass_b: CsrMatrix,
    damping_b: CsrMatrix,
    /// s_i = k_t + c_c c_t: each wheel's weight in the effective coupling.
    coupling: Vec<f64>,
}

impl Solver<'_> {
    fn x_front(&self, t: f64) -> f64 {
        self.x0 + self.motion.distance_m(t)
    }

    fn contacts(&self, t: f64, out: &mut Vec<Contact>) {
        out.clear();
        let xf = self.x_front(t);
        for (i, w) in self.vehicle.wheels.iter().enumerate() {
            let shape = self.bridge.beam.shape_at(xf - w.offset_m);
            if !shape.is_zero() {
                out.push(Contact { wheel: i, shape });
            }
        }
    }

    /// Road and static loads at time t, written into `out` without allocating.
    fn fill_loads(&self, t: f64, out: &mut Loads) {
        let xf = self.x_front(t);
        let speed = self.motion.speed_at(t);
        out.t_s = t;
        out.speed_mps = speed;
        out.vehicle.clear();
        out.vehicle.resize(self.vehicle.dofs(), 0.0);
        out.wheels.clear();
        for w in &self.vehicle.wheels {
            let x = xf - w.offset_m;
            let (r, slope) = self.road.height_and_slope(x);
            let road_force = w.tyre_stiffness_npm * r + w.tyre_damping_nspm * slope * speed;
            if let Some(d) = w.axle_dof {
                out.vehicle[d] += road_force;
            }
            out.wheels.push(WheelSample {
                road_m: r,
                slope,
                shape: self.bridge.beam.shape_at(x),
                deck_force_n: w.static_load_n + road_force,
            });
        }
    }

    fn loads(&self, t: f64) -> Loads {
        let mut out = Loads::default();
        self.fill_loads(t, &mut out);
        out
    }
}

/// y += A x for a small dense matrix, column by column (nalgebra stores columns contiguously).
fn add_matvec(a: &DMatrix<f64>, x: &[f64], y: &mut [f64]) {
    let rows = a.nrows();
    if rows == 0 {
        return;
    }
    for (col, xj) in a.as_slice().chunks_exact(rows).zip(x) {
        if *xj != 0.0 {
            for (yi, aij) in y.iter_mut().zip(col) {
                *yi += aij * xj;
            }
        }
    }
}

/// Column `j` of a dense matrix as a slice.
fn column(a: &DMatrix<f64>, j: usize) -> &[f64] {
    let rows = a.nrows();
    &a.as_slice()[j * rows..(j + 1) * rows]
}

/// State of one subsystem.
struct State {
    u: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
}

fn inverse_spd(m: &DMatrix<f64>, what: &str) -> Result<DMatrix<f64>> {
    if m.nrows() == 0 {
        return Ok(DMatrix::zeros(0, 0));
    }
    m.clone()
        .cholesky()
        .map(|c| c.inverse())
        .ok_or_else(|| VbiError::numerical(what, "effective stiffness is not positive definite"))
}

/// Runs the coupled system and records every step.
///
/// Unless `settings.settle_s` is 0, the vehicle first drives alone over the road before the
/// start (at the starting speed, with a coarser step) until its own transients have died out,
/// so the recorded run starts in dynamic steady state rather than in a quasi-static guess.
pub fn run(
    bridge: &Bridge,
    vehicle: &VehicleBlock,
    road: &RoadProfile,
    motion: SpeedProfile,
    span: RunSpan,
    settings: &SolverSettings,
) -> Result<Crossing> {
    settings.validate()?;
    motion.validate()?;
    let dt = settings.dt_s;
    let steps = (span.duration_s / dt).round() as usize;
    if steps == 0 || !span.duration_s.is_finite() {
        return Err(VbiError::config(
            "solver",
            "the run must last at least one time step",
        ));
    }
    // The time-stepping needs the motion defined over the last step (and Wilson's overshoot).
    motion.time_to_travel(motion.distance_m(span.duration_s))?;
    let solver = Solver::new(
        bridge,
        vehicle,
        road,
        motion,
        span.x_start_front_m,
        settings.scheme,
        dt,
    )?;
    let settle_s = match settings.settle_s {
        Some(s) => s,
        None => auto_settle_s(vehicle)?,
    };
    // Settling needs the whole vehicle clear of the deck; a start on the deck stays quasi-static.
    let clear = span.x_start_front_m < -1.0
        || span.x_start_front_m - vehicle_length(vehicle) > bridge.span_m();
    let (mut sb, mut sv) =
        if settle_s > 0.0 && vehicle.dofs() > 0 && clear && span.x_start_front_m < -1.0 {
            // Sampling well above the road's highest excitation (4 cycle/m at this speed) keeps
            // it from aliasing into the vehicle's slow modes.
            let dt_pre = SETTLE_STEP_S
                .min(1.0 / (4.0 * motion.speed_mps + 5.0))
                .max(dt);
            let pre_steps = (settle_s / dt_pre).ceil() as usize;
            let v0 = motion.speed_mps;
            let x_pre = span.x_start_front_m - v0 * dt_pre * pre_steps as f64;
            let pre = Solver::new(
                bridge,
                vehicle,
                road,
                SpeedProfile::constant(v0),
                x_pre,
                settings.scheme,
                dt_pre,
            )?;
            let (mut sb, mut sv) = initial_state(&pre)?;
            pre.step_loop(&mut sb, &mut sv, pre_steps, None);
            (sb, sv)
        } else {
            initial_state(&solver)?
        };
    let mut out = Recorder::new(&solver, steps + 1);
    out.record(&solver, &solver.loads(0.0), &sb, &sv);
    solver.step_loop(&mut sb, &mut sv, steps, Some(&mut out));
    Ok(out.finish())
}

/// Longest step of the settling drive: coarse, since only the vehicle's slow modes (which the
/// approach cannot damp out) must come out right; faster transients die on the approach.
const SETTLE_STEP_S: f64 = 8e-3;

fn vehicle_length(v: &VehicleBlock) -> f64 {
    v.wheels.iter().map(|w| w.offset_m).fold(0.0, f64::max)
}

/// Time for the vehicle's slowest-decaying mode to fall to 1e-3 of its amplitude (2 to 60 s);
/// the approach then takes it further (a factor 6 on 100 m at 20 m/s for the quarter car).
///
/// Modal damping is estimated from the undamped modes (phi^T C phi / 2 per mass-normalised
/// mode), which is ample for choosing a duration.
pub fn auto_settle_s(vehicle: &VehicleBlock) -> Result<f64> {
    if vehicle.dofs() == 0 {
        return Ok(0.0);
    }
    let modes = crate::modal::modal_analysis(&vehicle.stiffness, &vehicle.mass)?;
    let mut slowest = f64::INFINITY;
    for r in 0..modes.circular_frequencies_rad_s.len() {
        let phi = modes.shapes.column(r);
        let m = (phi.transpose() * &vehicle.mass * phi)[(0, 0)];
        let c = (phi.transpose() * &vehicle.damping * phi)[(0, 0)];
        slowest = slowest.min(c / (2.0 * m));
    }
    if slowest <= 0.0 {
        return Ok(60.0);
    }
    Ok(((1e3_f64).ln() / slowest).clamp(2.0, 60.0))
}

impl<'a> Solver<'a> {
    fn new(
        bridge: &'a Bridge,
        vehicle: &'a VehicleBlock,
        road: &'a RoadProfile,
        motion: SpeedProfile,
        x0: f64,
        scheme: crate::motion::Scheme,
        dt: f64,
    ) -> Result<Self> {
        let coef = StepCoefficients::new(scheme, dt);
        let beam = &bridge.beam;
        let bridge_block =
            &beam.stiffness + &beam.mass * coef.c_m + &bridge.damping_matrix * coef.c_c;
        let vehicle_block =
            &vehicle.stiffness + &vehicle.mass * coef.c_m + &vehicle.damping * coef.c_c;
        Ok(Solver {
            bridge,
            vehicle,
            road,
            motion,
            x0,
            coef,
            bridge_inverse: inverse_spd(&bridge_block, "bridge block")?,
            vehicle_inverse: inverse_spd(&vehicle_block, "vehicle block")?,
            mass_b: CsrMatrix::from_dense(&beam.mass),
            damping_b: CsrMatrix::from_dense(&bridge.damping_matrix),
            coupling: vehicle
                .wheels
                .iter()
                .map(|w| w.tyre_stiffness_npm + coef.c_c * w.tyre_damping_nspm)
                .collect(),
        })
    }

    /// Advances both states by `steps`, recording after each step if asked to.
    fn step_loop(
        &self,
        sb: &mut State,
        sv: &mut State,
        steps: usize,
        mut out: Option<&mut Recorder>,
    ) {
        let solver = self;
        let coef = self.coef;
        let vehicle = self.vehicle;
        let dt = coef.dt_s;
        let nb = self.bridge.beam.dofs();
        let nv = vehicle.dofs();
        let mut bridge_active = sb.u.iter().any(|&x| x != 0.0);
        let mut loads_now = solver.loads(0.0);
        let mut loads_next = solver.loads(0.0);
        let mut contacts = Vec::new();
        let (mut wm_b, mut wc_b) = (vec![0.0; nb], vec![0.0; nb]);
        let (mut wm_v, mut wc_v) = (vec![0.0; nv], vec![0.0; nv]);
        let mut rhs_b = vec![0.0; nb];
        let mut rhs_v = vec![0.0; nv];
        let mut g = vec![0.0; nv];
        let mut z_b = vec![0.0; nb];
        let mut scratch = BridgeScratch::new(nb);
        let lam = coef.lambda;
        for n in 0..steps {
            let t = n as f64 * dt;
            solver.fill_loads(t + dt, &mut loads_next);
            solver.contacts(t + lam * dt, &mut contacts);
            bridge_active |=
                !contacts.is_empty() || loads_next.wheels.iter().any(|w| !w.shape.is_zero());

            // Vehicle right-hand side.
            coef.rhs_combinations(&sv.u, &sv.v, &sv.a, &mut wm_v, &mut wc_v);
            for ((r, now), next) in rhs_v
                .iter_mut()
                .zip(&loads_now.vehicle)
                .zip(&loads_next.vehicle)
            {
                *r = (1.0 - lam) * now + lam * next;
            }
            add_matvec(&vehicle.mass, &wm_v, &mut rhs_v);
            add_matvec(&vehicle.damping, &wc_v, &mut rhs_v);
            if bridge_active {
                coef.rhs_combinations(&sb.u, &sb.v, &sb.a, &mut wm_b, &mut wc_b);
                rhs_b.fill(0.0);
                for (loads, weight) in [(&loads_now, 1.0 - lam), (&loads_next, lam)] {
                    for w in &loads.wheels {
                        if !w.shape.is_zero() {
                            w.shape.add_scaled_to(&mut rhs_b, -weight * w.deck_force_n);
                        }
                    }
                }
                solver.mass_b.mul_add(&wm_b, &mut rhs_b);
                solver.damping_b.mul_add(&wc_b, &mut rhs_b);
                // Tyre damping couples the C-weighted state terms across the contact.
                for c in &contacts {
                    let w = &vehicle.wheels[c.wheel];
                    if w.tyre_damping_nspm != 0.0 {
                        let rel = c.shape.dot(&wc_b) - w.axle_dof.map_or(0.0, |d| wc_v[d]);
                        c.shape.add_scaled_to(&mut rhs_b, w.tyre_damping_nspm * rel);
                        if let Some(d) = w.axle_dof {
                            // C_v already holds the tyre's own diagonal term.
                            rhs_v[d] -= w.tyre_damping_nspm * c.shape.dot(&wc_b);
                        }
                    }
                }
            }
            g.fill(0.0);
            add_matvec(&solver.vehicle_inverse, &rhs_v, &mut g);
            if bridge_active {
                solve_bridge(solver, &contacts, &g, &mut rhs_b, &mut scratch, &mut z_b);
                // Vehicle: z_v = g + B_v^{-1} E S N z_b.
                for c in &contacts {
                    if let Some(d) = vehicle.wheels[c.wheel].axle_dof {
                        let f = solver.coupling[c.wheel] * c.shape.dot(&z_b);
                        for (gi, bi) in g.iter_mut().zip(column(&solver.vehicle_inverse, d)) {
                            *gi += f * bi;
                        }
                    }
                }
                coef.update(&mut sb.u, &mut sb.v, &mut sb.a, &z_b);
            }
            coef.update(&mut sv.u, &mut sv.v, &mut sv.a, &g);
            std::mem::swap(&mut loads_now, &mut loads_next);
            if let Some(out) = out.as_deref_mut() {
                out.record(solver, &loads_now, sb, sv);
            }
        }
    }
}

/// Buffers of the bridge solve, reused across steps.
struct BridgeScratch {
    y: Vec<f64>,
    /// A^{-1} N_i^T for each wheel on the deck, one after another.
    columns: Vec<f64>,
}

impl BridgeScratch {
    fn new(nb: usize) -> Self {
        Self {
            y: vec![0.0; nb],
            columns: Vec::with_capacity(8 * nb),
        }
    }
}

/// Solves the bridge block with the wheels' coupling for the bridge displacement `z_b`.
///
/// (A + N^T T N) z = r' with T = S - S Q S, Q = E^T B_v^{-1} E, r' = r + N^T S E^T B_v^{-1} r_v;
/// push-through: z = y - A^{-1} N^T (I + T W)^{-1} T N y, y = A^{-1} r', W = N A^{-1} N^T.
fn solve_bridge(
    s: &Solver,
    contacts: &[Contact],
    g: &[f64],
    rhs_b: &mut [f64],
    scratch: &mut BridgeScratch,
    z_b: &mut [f64],
) {
    let wheels = &s.vehicle.wheels;
    let nb = rhs_b.len();
    for c in contacts {
        if let Some(d) = wheels[c.wheel].axle_dof {
            c.shape.add_scaled_to(rhs_b, s.coupling[c.wheel] * g[d]);
        }
    }
    let y = &mut scratch.y;
    {
        let mut yv = nalgebra::DVectorViewMut::from_slice(y, nb);
        let r = nalgebra::DVectorView::from_slice(rhs_b, nb);
        yv.gemv(1.0, &s.bridge_inverse, &r, 0.0);
    }
    let y = &scratch.y;
    z_b.copy_from_slice(y);
    let m = contacts.len();
    if m == 0 {
        return;
    }
    let cols = &mut scratch.columns;
    cols.clear();
    cols.resize(m * nb, 0.0);
    for (i, c) in contacts.iter().enumerate() {
        let col = &mut cols[i * nb..(i + 1) * nb];
        for k in 0..4 {
            let wk = c.shape.weights[k];
            if wk != 0.0 {
                for (ci, ai) in col
                    .iter_mut()
                    .zip(column(&s.bridge_inverse, c.shape.dofs[k]))
                {
                    *ci += wk * ai;
                }
            }
        }
    }
    let mut t = DMatrix::zeros(m, m);
    for (i, ci) in contacts.iter().enumerate() {
        let si = s.coupling[ci.wheel];
        t[(i, i)] = si;
        for (j, cj) in contacts.iter().enumerate() {
            if let (Some(di), Some(dj)) = (wheels[ci.wheel].axle_dof, wheels[cj.wheel].axle_dof) {
                t[(i, j)] -= si * s.vehicle_inverse[(di, dj)] * s.coupling[cj.wheel];
            }
        }
    }
    let mut w = DMatrix::zeros(m, m);
    let mut ny = DVector::zeros(m);
    for (i, ci) in contacts.iter().enumerate() {
        ny[i] = ci.shape.dot(y);
        for j in 0..m {
            w[(i, j)] = ci.shape.dot(&cols[j * nb..(j + 1) * nb]);
        }
    }
    let lhs = DMatrix::identity(m, m) + &t * w;
    let rhs = &t * ny;
    // I + T W is non-singular for positive-definite blocks; an exactly singular one (which
    // cannot arise from a valid vehicle) would leave the uncorrected solve.
    if let Some(corr) = lhs.lu().solve(&rhs) {
        for j in 0..m {
            for (zi, ci) in z_b.iter_mut().zip(&cols[j * nb..(j + 1) * nb]) {
                *zi -= corr[j] * ci;
            }
        }
    }
}

/// Quasi-static start: the coupled static solution under the loads at t = 0, the velocity
/// that follows the road slope, and the acceleration that satisfies the equations of motion.
fn initial_state(s: &Solver) -> Result<(State, State)> {
    let (nb, nv) = (s.bridge.beam.dofs(), s.vehicle.dofs());
    let n = nb + nv;
    let mut k = DMatrix::zeros(n, n);
    let mut c = DMatrix::zeros(n, n);
    let mut m = DMatrix::zeros(n, n);
    k.view_mut((0, 0), (nb, nb))
        .copy_from(&s.bridge.beam.stiffness);
    c.view_mut((0, 0), (nb, nb))
        .copy_from(&s.bridge.damping_matrix);
    m.view_mut((0, 0), (nb, nb)).copy_from(&s.bridge.beam.mass);
    k.view_mut((nb, nb), (nv, nv))
        .copy_from(&s.vehicle.stiffness);
    c.view_mut((nb, nb), (nv, nv)).copy_from(&s.vehicle.damping);
    m.view_mut((nb, nb), (nv, nv)).copy_from(&s.vehicle.mass);
    let mut contacts = Vec::new();
    s.contacts(0.0, &mut contacts);
    for ct in &contacts {
        let w = &s.vehicle.wheels[ct.wheel];
        for (mat, coef) in [
            (&mut k, w.tyre_stiffness_npm),
            (&mut c, w.tyre_damping_nspm),
        ] {
            couple(mat, &ct.shape, w.axle_dof.map(|d| nb + d), coef);
        }
    }
    let loads = s.loads(0.0);
    let speed = s.motion.speed_at(0.0);
    let xf = s.x_front(0.0);
    let mut r = DVector::zeros(n);
    let mut r_dot = DVector::zeros(n);
    for (i, f) in loads.vehicle.iter().enumerate() {
        r[nb + i] = *f;
    }
    for w in &loads.wheels {
        for q in 0..4 {
            r[w.shape.dofs[q]] -= w.shape.weights[q] * w.deck_force_n;
        }
    }
    for w in &s.vehicle.wheels {
        let x = xf - w.offset_m;
        let (_, slope) = s.road.height_and_slope(x);
        let rate = w.tyre_stiffness_npm * slope * speed;
        if let Some(d) = w.axle_dof {
            r_dot[nb + d] += rate;
        }
        let shape = s.bridge.beam.shape_at(x);
        for q in 0..4 {
            r_dot[shape.dofs[q]] -= shape.weights[q] * rate;
        }
    }
    let kc = k
        .clone()
        .cholesky()
        .ok_or_else(|| VbiError::numerical("initial state", "stiffness not positive definite"))?;
    let u = kc.solve(&r);
    let v = kc.solve(&r_dot);
    let resid = &r - &c * &v - &k * &u;
    let a = m
        .cholesky()
        .ok_or_else(|| VbiError::numerical("initial state", "mass not positive definite"))?
        .solve(&resid);
    let split = |x: &DVector<f64>| (x.as_slice()[..nb].to_vec(), x.as_slice()[nb..].to_vec());
    let (ub, uv) = split(&u);
    let (vb, vv) = split(&v);
    let (ab, av) = split(&a);
    Ok((
        State {
            u: ub,
            v: vb,
            a: ab,
        },
        State {
            u: uv,
            v: vv,
            a: av,
        },
    ))
}

/// Adds coef * (N y_b - y_u)^T (N y_b - y_u) to a full coupled matrix.
fn couple(mat: &mut DMatrix<f64>, shape: &ShapeVector, axle: Option<usize>, coef: f64) {
    if coef == 0.0 {
        return;
    }
    let mut entries: Vec<(usize, f64)> = (0..4)
        .filter(|&q| shape.weights[q] != 0.0)
        .map(|q| (shape.dofs[q], shape.weights[q]))
        .collect();
    if let Some(d) = axle {
        entries.push((d, -1.0));
    }
    for &(p, wp) in &entries {
        for &(q, wq) in &entries {
            mat[(p, q)] += coef * wp * wq;
        }
    }
}

/// Collects the output channels step by step.
struct Recorder {
    out: Crossing,
    midspan: ShapeVector,
}

impl Recorder {
    fn new(s: &Solver, capacity: usize) -> Self {
        let wheels = &s.vehicle.wheels;
        let trace = || AxleTrace {
            accel_mps2: Vec::with_capacity(capacity),
            contact_force_n: Vec::with_capacity(capacity),
            road_m: Vec::with_capacity(capacity),
            bridge_defl_m: Vec::with_capacity(capacity),
        };
        Self {
            out: Crossing {
                dt_s: s.coef.dt_s,
                span_m: s.bridge.span_m(),
                axle_offsets_m: wheels.iter().map(|w| w.offset_m).collect(),
                t_s: Vec::with_capacity(capacity),
                x_front_m: Vec::with_capacity(capacity),
                speed_mps: Vec::with_capacity(capacity),
                axles: wheels.iter().map(|_| trace()).collect(),
                midspan_disp_m: Vec::with_capacity(capacity),
                midspan_accel_mps2: Vec::with_capacity(capacity),
            },
            midspan: s.bridge.beam.shape_at(0.5 * s.bridge.span_m()),
        }
    }

    fn record(&mut self, s: &Solver, loads: &Loads, sb: &State, sv: &State) {
        let t = loads.t_s;
        let speed = loads.speed_mps;
        self.out.t_s.push(t);
        self.out.x_front_m.push(s.x_front(t));
        self.out.speed_mps.push(speed);
        for ((w, sample), trace) in s
            .vehicle
            .wheels
            .iter()
            .zip(&loads.wheels)
            .zip(self.out.axles.iter_mut())
        {
            let defl = sample.shape.dot(&sb.u);
            let defl_rate = sample.shape.dot(&sb.v);
            let (yu, vu, au) = w
                .axle_dof
                .map_or((0.0, 0.0, 0.0), |d| (sv.u[d], sv.v[d], sv.a[d]));
            let force = w.static_load_n
                + w.tyre_stiffness_npm * (defl + sample.road_m - yu)
                + w.tyre_damping_nspm * (defl_rate + sample.slope * speed - vu);
            trace.accel_mps2.push(au);
            trace.contact_force_n.push(force);
            trace.road_m.push(sample.road_m);
            trace.bridge_defl_m.push(defl);
        }
        self.out.midspan_disp_m.push(self.midspan.dot(&sb.u));
        self.out.midspan_accel_mps2.push(self.midspan.dot(&sb.a));
    }

    fn finish(self) -> Crossing {
        self.out
    }
}
