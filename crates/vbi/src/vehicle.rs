//! Vehicles described by data: rigid bodies (bounce, optionally pitch) carried by axles, each
//! axle an unsprung mass on a suspension above a tyre.
//!
//! One description covers the paper's models: a sprung mass (one axle, no body), a quarter car
//! (one body, one axle), a pair of independent quarter cars, and the truck (5 DOF) towing a
//! trailer (4 DOF). DOFs are ordered body by body (bounce, then pitch if it has one), then axle
//! hops in driving order. Displacements are measured upward from static equilibrium on a flat
//! rigid road; pitch is positive nose-up, so a point ahead of the centre of gravity rises.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::{Result, VbiError, require_non_negative, require_positive};

/// A rigid body of the vehicle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Body {
    pub name: String,
    pub mass_kg: f64,
    /// Pitch inertia about the centre of gravity; absent for a body that only bounces.
    #[serde(default)]
    pub pitch_inertia_kgm2: Option<f64>,
    /// Centre of gravity, metres behind the vehicle's front axle.
    pub x_cg_m: f64,
}

/// An axle: position, suspension to its body (if any) and tyre.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axle {
    /// Metres behind the vehicle's front axle.
    pub x_m: f64,
    /// Name of the body its suspension carries; absent for a lone sprung mass on its tyre.
    #[serde(default)]
    pub body: Option<String>,
    /// Mass that moves with the axle (for a lone sprung mass: its whole mass).
    pub unsprung_mass_kg: f64,
    #[serde(default)]
    pub suspension_stiffness_npm: f64,
    #[serde(default)]
    pub suspension_damping_nspm: f64,
    pub tyre_stiffness_npm: f64,
    #[serde(default)]
    pub tyre_damping_nspm: f64,
}

/// A whole vehicle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleModel {
    pub name: String,
    #[serde(default = "default_gravity")]
    pub gravity_mps2: f64,
    #[serde(default)]
    pub bodies: Vec<Body>,
    pub axles: Vec<Axle>,
    /// The two instrumented axles (1-based, driving order) whose accelerations are subtracted.
    #[serde(default)]
    pub sensor_axles: Option<[usize; 2]>,
}

fn default_gravity() -> f64 {
    9.81
}

/// Mass, damping and stiffness of a vehicle standing on rigid ground (tyres included), and
/// where each axle's hop sits among the DOFs.
#[derive(Debug, Clone)]
pub struct VehicleMatrices {
    pub mass: DMatrix<f64>,
    pub damping: DMatrix<f64>,
    pub stiffness: DMatrix<f64>,
    /// Index of each axle's hop DOF.
    pub axle_dofs: Vec<usize>,
    /// Static load each tyre carries, N (positive in compression).
    pub static_loads_n: Vec<f64>,
}

impl VehicleModel {
    /// Checks the description, naming the first field that is wrong.
    pub fn validate(&self) -> Result<()> {
        require_positive("vehicle.gravity_mps2", self.gravity_mps2)?;
        if self.axles.is_empty() {
            return Err(VbiError::config(
                "vehicle.axles",
                "a vehicle needs at least one axle",
            ));
        }
        for (b, body) in self.bodies.iter().enumerate() {
            let key = |f: &str| format!("vehicle.bodies[{b}].{f}");
            require_positive(&key("mass_kg"), body.mass_kg)?;
            if let Some(i) = body.pitch_inertia_kgm2 {
                require_positive(&key("pitch_inertia_kgm2"), i)?;
            }
            if !body.x_cg_m.is_finite() {
                return Err(VbiError::config(key("x_cg_m"), "must be finite"));
            }
            if self.bodies[..b].iter().any(|o| o.name == body.name) {
                return Err(VbiError::config(
                    key("name"),
                    format!("duplicate body `{}`", body.name),
                ));
            }
            let carried: Vec<&Axle> = self
                .axles
                .iter()
                .filter(|a| a.body.as_deref() == Some(body.name.as_str()))
                .collect();
            let needed = if body.pitch_inertia_kgm2.is_some() {
                2
            } else {
                1
            };
            let distinct = carried
                .iter()
                .map(|a| a.x_m)
                .fold(Vec::<f64>::new(), |mut v, x| {
                    if !v.iter().any(|&y| (y - x).abs() < 1e-9) {
                        v.push(x);
                    }
                    v
                })
                .len();
            if distinct < needed {
                return Err(VbiError::config(
                    key("name"),
                    format!(
                        "body `{}` is carried by {distinct} axle position(s) but needs {needed} \
                         ({})",
                        body.name,
                        if needed == 2 {
                            "it pitches"
                        } else {
                            "it bounces"
                        }
                    ),
                ));
            }
        }
        let mut last_x = f64::NEG_INFINITY;
        for (i, a) in self.axles.iter().enumerate() {
            let key = |f: &str| format!("vehicle.axles[{i}].{f}");
            if !a.x_m.is_finite() || a.x_m < last_x {
                return Err(VbiError::config(
                    key("x_m"),
                    format!(
                        "axles must be listed front to rear (x_m non-decreasing), got {}",
                        a.x_m
                    ),
                ));
            }
            last_x = a.x_m;
            require_positive(&key("unsprung_mass_kg"), a.unsprung_mass_kg)?;
            require_positive(&key("tyre_stiffness_npm"), a.tyre_stiffness_npm)?;
            require_non_negative(&key("tyre_damping_nspm"), a.tyre_damping_nspm)?;
            require_non_negative(&key("suspension_stiffness_npm"), a.suspension_stiffness_npm)?;
            require_non_negative(&key("suspension_damping_nspm"), a.suspension_damping_nspm)?;
            if let Some(name) = &a.body {
                if !self.bodies.iter().any(|b| &b.name == name) {
                    let names: Vec<&str> = self.bodies.iter().map(|b| b.name.as_str()).collect();
                    return Err(VbiError::config(
                        key("body"),
                        format!("no body named `{name}`; bodies are {names:?}"),
                    ));
                }
                require_positive(&key("suspension_stiffness_npm"), a.suspension_stiffness_npm)?;
            }
        }
        if self.axles.first().is_some_and(|a| a.x_m != 0.0) {
            return Err(VbiError::config(
                "vehicle.axles[0].x_m",
                "the front axle defines the origin: its x_m must be 0",
            ));
        }
        if let Some([a, b]) = self.sensor_axles {
            let n = self.axles.len();
            if a == 0 || b == 0 || a > n || b > n || a >= b {
                return Err(VbiError::config(
                    "vehicle.sensor_axles",
                    format!("must name two axles 1..={n}, front first, got [{a}, {b}]"),
                ));
            }
        }
        Ok(())
    }

    /// Distance from the front axle to the last axle.
    pub fn length_m(&self) -> f64 {
        self.axles.last().map_or(0.0, |a| a.x_m)
    }

    /// Number of DOFs.
    pub fn dofs(&self) -> usize {
        self.body_dofs().1 + self.axles.len()
    }

    /// First DOF index of each body, and the number of body DOFs.
    fn body_dofs(&self) -> (Vec<usize>, usize) {
        let mut first = Vec::with_capacity(self.bodies.len());
        let mut n = 0;
        for b in &self.bodies {
            first.push(n);
            n += if b.pitch_inertia_kgm2.is_some() { 2 } else { 1 };
        }
        (first, n)
    }

    /// The axle spacing between the two sensor axles, if the vehicle has them.
    pub fn sensor_spacing_m(&self) -> Option<f64> {
        self.sensor_axles
            .map(|[a, b]| self.axles[b - 1].x_m - self.axles[a - 1].x_m)
    }

    /// Assembles the matrices on rigid ground and computes the static tyre loads.
    pub fn matrices(&self) -> Result<VehicleMatrices> {
        self.validate()?;
        let (first, n_body) = self.body_dofs();
        let n = n_body + self.axles.len();
        let mut mass = DMatrix::zeros(n, n);
        let mut damping = DMatrix::zeros(n, n);
        let mut stiffness = DMatrix::zeros(n, n);
        for (b, body) in self.bodies.iter().enumerate() {
            mass[(first[b], first[b])] = body.mass_kg;
            if let Some(i) = body.pitch_inertia_kgm2 {
                mass[(first[b] + 1, first[b] + 1)] = i;
            }
        }
        let mut axle_dofs = Vec::with_capacity(self.axles.len());
        for (i, axle) in self.axles.iter().enumerate() {
            let u = n_body + i;
            axle_dofs.push(u);
            mass[(u, u)] = axle.unsprung_mass_kg;
            stiffness[(u, u)] += axle.tyre_stiffness_npm;
            damping[(u, u)] += axle.tyre_damping_nspm;
            if let Some(name) = &axle.body {
                let b = self
                    .bodies
                    .iter()
                    .position(|body| &body.name == name)
                    .ok_or_else(|| {
                        VbiError::config(format!("vehicle.axles[{i}].body"), "unknown body")
                    })?;
                let body = &self.bodies[b];
                // Suspension stretch = y_u - (y_s + lever * theta); lever > 0 ahead of the CG.
                let mut a = vec![(u, 1.0), (first[b], -1.0)];
                if body.pitch_inertia_kgm2.is_some() {
                    a.push((first[b] + 1, -(body.x_cg_m - axle.x_m)));
                }
                for &(p, vp) in &a {
                    for &(q, vq) in &a {
                        stiffness[(p, q)] += axle.suspension_stiffness_npm * vp * vq;
                        damping[(p, q)] += axle.suspension_damping_nspm * vp * vq;
                    }
                }
            }
        }
        // Static loads: the vehicle settles under gravity on rigid ground; each tyre's
        // compression times its stiffness is the load it carries (handles tandems exactly).
        let mut gravity = DVector::zeros(n);
        for (b, body) in self.bodies.iter().enumerate() {
            gravity[first[b]] = -body.mass_kg * self.gravity_mps2;
        }
        for (i, axle) in self.axles.iter().enumerate() {
            gravity[n_body + i] = -axle.unsprung_mass_kg * self.gravity_mps2;
        }
        let sag = stiffness
            .clone()
            .cholesky()
            .ok_or_else(|| {
                VbiError::numerical(
                    "vehicle statics",
                    "stiffness on rigid ground is not positive definite",
                )
            })?
            .solve(&gravity);
        let static_loads_n = self
            .axles
            .iter()
            .enumerate()
            .map(|(i, a)| -a.tyre_stiffness_npm * sag[n_body + i])
            .collect();
        Ok(VehicleMatrices {
            mass,
            damping,
            stiffness,
            axle_dofs,
            static_loads_n,
        })
    }
}
