//! A precomputed transmittance table for radial atmospheres, so that the extinction of the
//! light on its way to a sample costs O(1) instead of an integration.
//!
//! **What it stores.** For a shell of air about a centre c between the ground radius r_g and
//! the top radius r_t, the per-channel optical depth τ_c(r, μ) from a point at radius r
//! along a direction of zenith cosine μ (μ = (p − c)·ω/r) to the top of the atmosphere, for
//! every ray that does *not* meet the ground sphere r_g. A ray that meets the ground (μ below
//! the horizon μ_h = −√(1 − (r_g/r)²), or a point below the ground) is reported as blocked
//! ([`TransmittanceTable::optical_depth`] returns `None`, transmittance 0): the ground is
//! opaque. (A point less than [`GROUND_TOLERANCE`]·r_g below the ground, as a ray's hit on
//! the ground sphere may round, is taken to stand on it.) The density model is not consulted there at all. Points above the top are moved
//! along the ray to where it enters the top sphere (τ = 0 if it never does).
//!
//! **Parametrisation** (Bruneton, "Precomputed atmospheric scattering", 2017 version): with
//! H = √(r_t² − r_g²), ρ = √(r² − r_g²) and d the distance to the top along the ray,
//! d_min = r_t − r, d_max = ρ + H,
//!
//! x_r = ρ/H, x_μ = (d − d_min)/(d_max − d_min),
//!
//! both in [0, 1]; x_μ = 0 is the zenith and x_μ = 1 the horizon (the ray grazing the
//! ground). The map spends its nodes where τ changes fastest, near the horizon and near the
//! ground. The table holds τ_c at an n_r × n_μ grid of equally spaced (x_r, x_μ) and
//! interpolates bilinearly.
//!
//! **Error contract.** The build refines the grid (doubling n_r − 1 and/or n_μ − 1, from
//! 9 × 33) until, at every midpoint between two neighbouring nodes along x_r, along x_μ, and
//! at every cell centre (where bilinear interpolation of a smooth function errs most), the
//! interpolated transmittance e^(−τ_c) of every channel is within 7ε/8 of the node
//! function's own value there. The node function (the caller's `tau`) must itself be within
//! ε/16 of the true transmittance; the interpolated transmittance is then within ε of the
//! truth at every checked point. This is **measured, not certified** between the checked
//! points; [`TransmittanceTable::measured_error`] reports the largest difference found and
//! the tests measure it again against the `reference` integrator at random (r, μ). The grid
//! is capped at [`MAX_NODES`] nodes; an ε that needs more fails with
//! [`DepthError::TableTooFine`], as soon as the measured convergence shows that no grid
//! within the cap can meet it (see [`TransmittanceTable::build`]).

use super::{LightPath, Rgb};
use crate::DVec3;
use crate::density::DensityModel;
use crate::depth::{DepthError, Method};
#[cfg(feature = "parallel")]
use rayon::prelude::*;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The most nodes a table may hold (n_r·n_μ); 2²⁰ RGB nodes take 24 MiB.
pub const MAX_NODES: usize = 1 << 20;

/// Points less than this relative distance below the ground are taken to stand on it (a
/// ray's hit on a sphere of the ground radius rounds to either side).
pub const GROUND_TOLERANCE: f64 = 1e-9;

/// Whether a point at radius `r` from the centre is below a ground sphere of radius
/// `ground`, beyond the rounding of a hit on it ([`GROUND_TOLERANCE`]): the rule the table
/// and [`Sky::march`](super::Sky::march) share.
#[inline]
pub(crate) fn below_ground(r: f64, ground: f64) -> bool {
    r < ground * (1.0 - GROUND_TOLERANCE)
}

/// The first grid: 9 × 33 nodes (8 × 32 cells).
const START: (usize, usize) = (9, 33);

/// Per-channel optical depth to the top of a radial atmosphere as a function of radius and
/// zenith cosine, interpolated from a grid (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct TransmittanceTable {
    center: DVec3,
    ground: f64,
    top: f64,
    /// H = √(r_t² − r_g²).
    horizon: f64,
    n_r: usize,
    n_mu: usize,
    /// τ per channel, row `i` (x_r = i/(n_r − 1)) then column `j` (x_μ = j/(n_μ − 1)).
    values: Vec<Rgb>,
    epsilon: f64,
    measured: f64,
    evaluations: u64,
}

/// The point at radius `r` on the centre's +z axis and the unit direction of zenith cosine
/// `mu` in the x–z plane: the ray a node stands for.
fn node_ray(center: DVec3, r: f64, mu: f64) -> (DVec3, DVec3) {
    let mu = mu.clamp(-1.0, 1.0);
    let sin = ((1.0 - mu) * (1.0 + mu)).sqrt();
    (center + DVec3::new(0.0, 0.0, r), DVec3::new(sin, 0.0, mu))
}

/// The least and the most an axis's worst error may have fallen by in its last halving for
/// the build to take it as the regime where bilinear interpolation errs as the spacing
/// squared (a fall of 4). A fall outside (an error that stalled, say, at a kink of τ
/// between nodes that the next grid may put on a node) foresees nothing.
const SQUARED_FALL: (f64, f64) = (3.0, 4.5);

/// The points (i, j) of a rows × cols check grid, row by row: the order the build
/// evaluates and stores them in.
fn grid_points(rows: usize, cols: usize) -> impl Iterator<Item = (usize, usize)> {
    (0..rows).flat_map(move |i| (0..cols).map(move |j| (i, j)))
}

/// Whether the worst errors along x_r and along x_μ (`worst[0]`, `worst[1]`) fell by
/// [`SQUARED_FALL`] along each axis the last refinement halved (`refined`, from `before`).
fn falls_squared(before: [f64; 3], worst: [f64; 3], (r, mu): (bool, bool)) -> bool {
    let falls = |axis: usize| {
        let fall = before[axis] / worst[axis];
        (SQUARED_FALL.0..=SQUARED_FALL.1).contains(&fall)
    };
    (!r || falls(0)) && (!mu || falls(1))
}

/// Whether an n_r × n_μ grid refined i times along x_r and j along x_μ, within
/// [`MAX_NODES`], could bring the worst errors along each axis within `budget` if each
/// halving divided its axis's error by 4.5 (more than the regime's 4, a margin for falls
/// measured slightly above it): the least such i and j,
/// (2ⁱ·(n_r − 1) + 1)·(2ʲ·(n_μ − 1) + 1) nodes within the cap.
fn within_cap_at_squared_rate(n_r: usize, n_mu: usize, worst: [f64; 3], budget: f64) -> bool {
    let halvings = |error: f64| {
        let mut count = 0u32;
        while error / SQUARED_FALL.1.powi(count as i32) > budget {
            count += 1;
        }
        count
    };
    let refined = |n: usize, times: u32| {
        (n - 1)
            .checked_mul(1usize.checked_shl(times)?)?
            .checked_add(1)
    };
    match (
        refined(n_r, halvings(worst[0])),
        refined(n_mu, halvings(worst[1])),
    ) {
        (Some(rows), Some(cols)) => rows.checked_mul(cols).is_some_and(|n| n <= MAX_NODES),
        _ => false,
    }
}

impl TransmittanceTable {
    /// Builds the table of the shell about `center` from `ground` to `top` (scene units,
    /// 0 ≤ `ground` < `top`), refining until the measured interpolation error is within
    /// `epsilon` (see the module's error contract).
    ///
    /// `tau(point, direction)` is the per-channel optical depth from `point` along the unit
    /// `direction` to the top of the atmosphere, ignoring the ground; it must be within
    /// ε/16 in transmittance of the truth in every channel, finite and ≥ 0. It is called
    /// on rayon's current pool (with the default feature `parallel`; without it, on the
    /// calling thread), in no set order (the nodes are independent): the table, and which
    /// error is returned, are the same whatever the threads.
    ///
    /// Each refinement halves the spacing along x_r, x_μ or both, and each node costs a
    /// call of `tau` (a [`LightPath`] integration for [`TransmittanceTable::for_model`],
    /// ~50 µs for the physical sky), so the last grids cost most: the largest within the
    /// cap, 2²⁰ nodes and ~4·2²⁰ checked points, takes minutes. Once τ is resolved,
    /// bilinear interpolation errs as the spacing squared, so halving the spacing along
    /// an axis divides the error along it (at the midpoints between nodes on it) by about
    /// 4. When the last refinement divided each refined axis's error by 3 to 4.5 (that
    /// regime reached), the build stops as soon as even a fall of 4.5 per halving would
    /// need more halvings than the cap allows.
    ///
    /// # Errors
    /// [`DepthError::BadParameter`] for a shell or ε out of range ([1e−9, 0.5]) or a `tau`
    /// that is negative or NaN; [`DepthError::TableTooFine`] if more than [`MAX_NODES`]
    /// nodes would be needed, measured or foreseen as above; any error of `tau`.
    pub fn build(
        center: DVec3,
        ground: f64,
        top: f64,
        epsilon: f64,
        tau: impl Fn(DVec3, DVec3) -> Result<Rgb, DepthError> + Sync,
    ) -> Result<Self, DepthError> {
        Method::Bounded { epsilon }.validate()?;
        if !center.is_finite() {
            return Err(bad("center", "must be finite", center.length()));
        }
        if !(ground >= 0.0 && ground.is_finite()) {
            return Err(bad("ground", "must be finite and ≥ 0", ground));
        }
        if !(top > ground && top.is_finite()) {
            return Err(bad("top", "must be finite and > ground", top));
        }
        let horizon = ((top - ground) * (top + ground)).sqrt();
        let mut table = Self {
            center,
            ground,
            top,
            horizon,
            n_r: START.0,
            n_mu: START.1,
            values: Vec::new(),
            epsilon,
            measured: 0.0,
            evaluations: 0,
        };
        let budget = 7.0 / 8.0 * epsilon;
        // The check grid: every node, every edge midpoint and every cell centre.
        let (mut rows, mut cols) = (2 * START.0 - 1, 2 * START.1 - 1);
        let mut fine: Vec<Rgb> = Vec::new();
        // The last grid's worst errors and which axes were refined since.
        let mut previous: Option<([f64; 3], (bool, bool))> = None;
        // τ at the check points (i, j) of a rows × cols grid, on rayon's pool (each an
        // integration: nearly all of the build's time), in order. On failure, the first
        // error in that order, whatever the threads: the points after the first failure
        // found so far are skipped, those before it are all evaluated.
        let evaluate = |table: &mut Self, points: &[(usize, usize)], rows: usize, cols: usize| {
            table.evaluations += points.len() as u64;
            let shell = &*table;
            let mut values = vec![Rgb::ZERO; points.len()];
            let first_failure = AtomicUsize::new(usize::MAX);
            let failure: Mutex<Option<DepthError>> = Mutex::new(None);
            let node = |(k, value): (usize, &mut Rgb)| {
                if k > first_failure.load(Ordering::Relaxed) {
                    return;
                }
                let (i, j) = points[k];
                let x_r = i as f64 / (rows - 1) as f64;
                let x_mu = j as f64 / (cols - 1) as f64;
                let (r, mu) = shell.unmap(x_r, x_mu);
                let (p, w) = node_ray(center, r, mu);
                let t = tau(p, w).and_then(|t| match super::first_failing(t, |x| x >= 0.0) {
                    None => Ok(t),
                    Some(value) => Err(bad("tau", "must be ≥ 0 and not NaN", value)),
                });
                match t {
                    Ok(t) => *value = t,
                    Err(e) => {
                        let mut failure =
                            failure.lock().unwrap_or_else(|poison| poison.into_inner());
                        if k < first_failure.load(Ordering::Relaxed) {
                            first_failure.store(k, Ordering::Relaxed);
                            *failure = Some(e);
                        }
                    }
                }
            };
            #[cfg(feature = "parallel")]
            values.par_iter_mut().enumerate().for_each(node);
            #[cfg(not(feature = "parallel"))]
            values.iter_mut().enumerate().for_each(node);
            match failure
                .into_inner()
                .unwrap_or_else(|poison| poison.into_inner())
            {
                Some(e) => Err(e),
                None => Ok(values),
            }
        };
        let everywhere: Vec<(usize, usize)> = grid_points(rows, cols).collect();
        fine.extend(evaluate(&mut table, &everywhere, rows, cols)?);
        loop {
            // The coarse grid is the fine one's even rows and columns.
            table.n_r = rows.div_ceil(2);
            table.n_mu = cols.div_ceil(2);
            table.values = (0..table.n_r)
                .flat_map(|i| (0..table.n_mu).map(move |j| (i, j)))
                .map(|(i, j)| fine[2 * i * cols + 2 * j])
                .collect();
            // Largest |ΔT| at r-midpoints, μ-midpoints and cell centres.
            let mut worst = [0.0f64; 3];
            for i in 0..rows {
                for j in 0..cols {
                    let kind = match (i % 2, j % 2) {
                        (0, 0) => continue,
                        (1, 0) => 0,
                        (0, 1) => 1,
                        _ => 2,
                    };
                    let got = table.interpolate(i as f64 / 2.0, j as f64 / 2.0);
                    let want = fine[i * cols + j];
                    let dt = ((-got).exp() - (-want).exp()).abs().max_element();
                    worst[kind] = worst[kind].max(dt);
                }
            }
            table.measured = worst[0].max(worst[1]).max(worst[2]);
            if table.measured <= budget {
                return Ok(table);
            }
            let too_fine = |foreseen| DepthError::TableTooFine {
                epsilon,
                measured: table.measured,
                nodes: table.n_r * table.n_mu,
                max_nodes: MAX_NODES,
                foreseen,
            };
            if let Some((before, refined)) = previous
                && falls_squared(before, worst, refined)
                && !within_cap_at_squared_rate(table.n_r, table.n_mu, worst, budget)
            {
                return Err(too_fine(true));
            }
            let (mut more_r, mut more_mu) = (worst[0] > budget / 2.0, worst[1] > budget / 2.0);
            if !more_r && !more_mu {
                (more_r, more_mu) = (true, true);
            }
            // The check grid after halving along x_r (`r`) and/or x_μ (`mu`), and its nodes.
            let grid_after = |r: bool, mu: bool| {
                let rows = if r { 2 * rows - 1 } else { rows };
                let cols = if mu { 2 * cols - 1 } else { cols };
                (rows, cols, rows.div_ceil(2) * cols.div_ceil(2))
            };
            // At the cap, halve only the axis that errs most, where that still fits.
            if more_r && more_mu && grid_after(true, true).2 > MAX_NODES {
                (more_r, more_mu) = (worst[0] >= worst[1], worst[0] < worst[1]);
            }
            let (new_rows, new_cols, new_nodes) = grid_after(more_r, more_mu);
            if new_nodes > MAX_NODES {
                return Err(too_fine(false));
            }
            previous = Some((worst, (more_r, more_mu)));
            // The new check grid contains the old one: reuse its values, evaluate the rest.
            let old_index = |i: usize, j: usize| {
                let old_i = if more_r {
                    i.is_multiple_of(2).then_some(i / 2)
                } else {
                    Some(i)
                };
                let old_j = if more_mu {
                    j.is_multiple_of(2).then_some(j / 2)
                } else {
                    Some(j)
                };
                Some(old_i? * cols + old_j?)
            };
            let new_points: Vec<(usize, usize)> = grid_points(new_rows, new_cols)
                .filter(|&(i, j)| old_index(i, j).is_none())
                .collect();
            let mut new_values = evaluate(&mut table, &new_points, new_rows, new_cols)?.into_iter();
            let mut next = Vec::with_capacity(new_rows * new_cols);
            for i in 0..new_rows {
                for j in 0..new_cols {
                    next.push(match old_index(i, j) {
                        Some(k) => fine[k],
                        None => new_values.next().expect("one value per new point"),
                    });
                }
            }
            (fine, rows, cols) = (next, new_rows, new_cols);
        }
    }

    /// The table of `model`'s light extinction: τ_c = k_c·τ with k = `extinction`, the
    /// nodes by a [`LightPath`] with [`Method::Bounded`] at ε/16 (every channel's node
    /// transmittance within ε/16). The shell: centre and ground radius of the model
    /// (the `radius` of an `exponential_radial`, the first radius of a `radial_profile`,
    /// the smallest of a sum's layers), top where its density ends (the largest
    /// `max_radius` or last profile radius).
    ///
    /// # Errors
    /// [`DepthError::NoTable`] for a model that is not radial with a
    /// bounded support about one centre (homogeneous, mist, Gaussian, sums with those or
    /// with layers about different centres); [`DepthError::BadParameter`] for an ε whose
    /// nodes `bounded` cannot certify to ε/16 (ε < 3.2·10⁻⁸·spread, spread the largest
    /// over the smallest non-zero `extinction`), or naming `extinction` where no ε can
    /// (spread > 1.5·10⁷); otherwise as
    /// [`TransmittanceTable::build`].
    pub fn for_model(
        model: &DensityModel,
        extinction: Rgb,
        epsilon: f64,
    ) -> Result<Self, DepthError> {
        let (center, ground, top) = radial_shell(model).ok_or(DepthError::NoTable {
            model: model.kind(),
        })?;
        Method::Bounded { epsilon }.validate()?;
        // A `LightPath` certifies each channel within max(ε′, 2·spread·10⁻⁹) (spread: the
        // largest over the smallest non-zero extinction; no extinction needs nothing
        // certified): the nodes meet ε/16 only where that floor does not bind.
        let node_epsilon = epsilon / 16.0;
        let least = super::least_positive(extinction);
        if least < f64::INFINITY {
            let spread = extinction.max_element() / least;
            let floor = 2.0 * spread * Method::MIN_EPSILON;
            if floor > 0.5 / 16.0 {
                // No ε in range would do: the channels are what is wrong.
                return Err(bad(
                    "extinction",
                    "must not have channels too far apart for a transmittance table: \
                     largest over smallest non-zero ratio ≤ 1.5·10⁷",
                    spread,
                ));
            }
            if node_epsilon < floor {
                return Err(bad(
                    "epsilon",
                    "must be ≥ 3.2·10⁻⁸ times the largest over the smallest extinction \
                     for a table: its nodes are certified to ε/16, and `bounded` to 10⁻⁹ \
                     per unit of that spread at best",
                    epsilon,
                ));
            }
        }
        let light = LightPath::new(
            model,
            extinction,
            &Method::Bounded {
                // (Below `bounded`'s least only without extinction, where nothing counts.)
                epsilon: node_epsilon.max(Method::MIN_EPSILON),
            },
        )?;
        Self::build(center, ground, top, epsilon, |p, w| {
            light.optical_depth(p, w)
        })
    }

    /// Whether [`TransmittanceTable::for_model`] can tabulate `model` (radial with a
    /// bounded support about one centre).
    pub fn supports(model: &DensityModel) -> bool {
        radial_shell(model).is_some()
    }

    /// (centre, ground, top) of the shell [`TransmittanceTable::for_model`] would use for
    /// `model`, or `None` where it cannot tabulate it.
    pub fn shell_of(model: &DensityModel) -> Option<(DVec3, f64, f64)> {
        radial_shell(model)
    }

    /// (r, μ) of the table coordinates (x_r, x_μ) ∈ [0, 1]².
    fn unmap(&self, x_r: f64, x_mu: f64) -> (f64, f64) {
        let rho = self.horizon * x_r;
        let r = (rho * rho + self.ground * self.ground)
            .sqrt()
            .clamp(self.ground, self.top);
        let d_min = self.top - r;
        let d_max = rho + self.horizon;
        let d = d_min + x_mu * (d_max - d_min);
        // r_t² = r² + d² + 2rdμ along the ray.
        let mu = if d > 0.0 {
            ((self.top - r) * (self.top + r) - d * d) / (2.0 * r * d)
        } else {
            1.0
        };
        (r, mu.clamp(-1.0, 1.0))
    }

    /// Bilinear interpolation at fractional node indices (`u`, `v`) ∈ [0, n_r − 1] ×
    /// [0, n_μ − 1].
    #[inline]
    fn interpolate(&self, u: f64, v: f64) -> Rgb {
        let i = (u as usize).min(self.n_r - 2);
        let j = (v as usize).min(self.n_mu - 2);
        let (fu, fv) = (u - i as f64, v - j as f64);
        let row = i * self.n_mu + j;
        let (a, b) = (self.values[row], self.values[row + 1]);
        let (c, d) = (
            self.values[row + self.n_mu],
            self.values[row + self.n_mu + 1],
        );
        let lower = a + (b - a) * fv;
        let upper = c + (d - c) * fv;
        lower + (upper - lower) * fu
    }

    /// Per-channel τ from `point` along the unit `direction` to the top of the atmosphere,
    /// interpolated; `None` where the ground sphere blocks the ray (see the module).
    /// Directions are taken as unit vectors; a non-finite input is blocked.
    #[inline]
    pub fn optical_depth(&self, point: DVec3, direction: DVec3) -> Option<Rgb> {
        let v = point - self.center;
        let mut r = v.length();
        // b = r·μ.
        let mut b = v.dot(direction);
        if !(r.is_finite() && b.is_finite()) {
            return None;
        }
        let (g, top) = (self.ground, self.top);
        if r < g {
            // A point on the ground rounded to just below it (a ray's hit) stands on it.
            if below_ground(r, g) {
                return None;
            }
            r = g;
        }
        if b < 0.0 && b * b >= (r - g) * (r + g) {
            return None;
        }
        if r >= top {
            // Enter the top sphere, if the ray does: t = −b − √(b² − (r² − r_t²)).
            let disc = b * b - (r - top) * (r + top);
            if b >= 0.0 || disc <= 0.0 {
                return Some(Rgb::ZERO);
            }
            let t = -b - disc.sqrt();
            b = (b + t).min(0.0);
            r = top;
        }
        let rho = ((r - g) * (r + g)).max(0.0).sqrt();
        let disc = (b * b + (top - r) * (top + r)).max(0.0);
        let d = (disc.sqrt() - b).max(0.0);
        let (d_min, d_max) = (top - r, rho + self.horizon);
        let x_mu = ((d - d_min) / (d_max - d_min)).clamp(0.0, 1.0);
        let x_r = (rho / self.horizon).clamp(0.0, 1.0);
        Some(self.interpolate(x_r * (self.n_r - 1) as f64, x_mu * (self.n_mu - 1) as f64))
    }

    /// e^(−τ_c) per channel from `point` toward the unit `direction`, 0 where the ground
    /// blocks the way.
    #[inline]
    pub fn transmittance(&self, point: DVec3, direction: DVec3) -> Rgb {
        match self.optical_depth(point, direction) {
            Some(tau) => (-tau).exp(),
            None => Rgb::ZERO,
        }
    }

    /// (n_r, n_μ): the grid's nodes along x_r and x_μ.
    pub fn resolution(&self) -> (usize, usize) {
        (self.n_r, self.n_mu)
    }

    /// The nodes' per-channel τ, row by row: node (i, j), at x_r = i/(n_r − 1) and
    /// x_μ = j/(n_μ − 1) (the module's parametrisation), is `values()[i·n_μ + j]`. For a
    /// caller that caches the table or uploads it as a texture and interpolates it as
    /// [`TransmittanceTable::optical_depth`] does (bilinearly in (x_r, x_μ)).
    pub fn values(&self) -> &[Rgb] {
        &self.values
    }

    /// The ε the table was built for.
    pub fn epsilon(&self) -> f64 {
        self.epsilon
    }

    /// The largest |ΔT| found between the interpolated table and the node function at the
    /// checked points (≤ 7ε/8).
    pub fn measured_error(&self) -> f64 {
        self.measured
    }

    /// Calls of the node function spent building (nodes and checked points of every grid
    /// tried, each evaluated once).
    pub fn evaluations(&self) -> u64 {
        self.evaluations
    }

    /// (centre, ground radius, top radius) of the shell, scene units.
    pub fn shell(&self) -> (DVec3, f64, f64) {
        (self.center, self.ground, self.top)
    }
}

fn bad(field: &'static str, rule: &'static str, value: f64) -> DepthError {
    DepthError::BadParameter { field, rule, value }
}

/// (centre, ground, top) of a radial model with bounded support about one centre.
fn radial_shell(model: &DensityModel) -> Option<(DVec3, f64, f64)> {
    match model {
        DensityModel::ExponentialRadial(m) => Some((m.center(), m.radius(), m.max_radius())),
        DensityModel::RadialProfile(m) => Some((m.center(), m.radii()[0], m.max_radius())),
        DensityModel::Sum(s) => {
            let mut shells = s.layers().iter().map(radial_shell);
            let (c, mut g, mut t) = shells.next()??;
            for shell in shells {
                let (c2, g2, t2) = shell?;
                if c2 != c {
                    return None;
                }
                (g, t) = (g.min(g2), t.max(t2));
            }
            (t > g).then_some((c, g, t))
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::density::{ExponentialMist, ExponentialRadial};

    #[test]
    fn the_map_and_its_inverse_agree() {
        let table =
            TransmittanceTable::build(DVec3::ZERO, 6360.0, 6420.0, 0.5, |_, _| Ok(Rgb::ZERO))
                .unwrap();
        for (x_r, x_mu) in [
            (0.0, 0.0),
            (0.3, 0.999),
            (1.0, 0.5),
            (0.01, 1.0),
            (0.7, 0.2),
        ] {
            let (r, mu) = table.unmap(x_r, x_mu);
            let (p, w) = node_ray(DVec3::ZERO, r, mu);
            // Recompute the coordinates the way a lookup does.
            let rho = ((r - 6360.0) * (r + 6360.0)).sqrt();
            let b = p.dot(w);
            let d = (b * b + (6420.0 - r) * (6420.0 + r)).sqrt() - b;
            let x = (d - (6420.0 - r)) / (rho + table.horizon - (6420.0 - r));
            assert!((rho / table.horizon - x_r).abs() < 1e-12, "{x_r}");
            assert!((x - x_mu).abs() < 1e-9, "{x_mu}: {x}");
        }
    }

    #[test]
    fn the_ground_blocks_and_above_the_top_is_clear() {
        let model: DensityModel = ExponentialRadial::new(1.0, 1.0, 10.0, 12.0, DVec3::ZERO)
            .unwrap()
            .into();
        let table = TransmittanceTable::for_model(&model, Rgb::ONE, 1.0 / 64.0).unwrap();
        let p = DVec3::new(0.0, 0.0, 10.5);
        let below = DVec3::new(1.0, 0.0, -0.5).normalize();
        assert_eq!(table.optical_depth(p, below), None);
        assert_eq!(
            table.transmittance(DVec3::new(0.0, 0.0, 9.0), DVec3::Z),
            Rgb::ZERO
        );
        // Looking away from the atmosphere from outside it: nothing in the way.
        assert_eq!(
            table.optical_depth(DVec3::new(0.0, 0.0, 20.0), DVec3::Z),
            Some(Rgb::ZERO)
        );
        // From outside toward it: the same as from where the ray enters.
        // Through the air into the ground (impact parameter 5.9): blocked.
        let into_ground = DVec3::new(0.2, 0.0, -1.0).normalize();
        assert_eq!(
            table.optical_depth(DVec3::new(0.0, 0.0, 30.0), into_ground),
            None
        );
        // Impact parameter 30·sin θ ≈ 10.9: through the air, above the ground.
        let w = DVec3::new(0.39, 0.0, -1.0).normalize();
        let outside = table.optical_depth(DVec3::new(0.0, 0.0, 30.0), w).unwrap();
        let t_enter = {
            let b = 30.0 * w.z;
            -b - (b * b - (30.0f64 * 30.0 - 144.0)).sqrt()
        };
        let entry = DVec3::new(0.0, 0.0, 30.0) + t_enter * w;
        let inside = table.optical_depth(entry, w).unwrap();
        assert!((outside - inside).abs().max_element() < 1e-9 * inside.max_element());
    }

    /// τ = c·x_r² (c·ρ²/H², from the node's radius) and nothing along μ: bilinear
    /// interpolation of a quadratic errs by exactly c·h²/4 in τ at every cell's midpoint
    /// (closed form), so the measured error is ΔT = e^(−a) − e^(−2a), a = c·h²/4, at the
    /// first cell's midpoint (where T is largest), it falls by about 4 with each
    /// refinement, and only the rows refine: 9, 17, …, 16 385 rows of 33 within the cap
    /// (32 769 × 33 is over 2²⁰). With c = 100 the finest grid errs by 9.31·10⁻⁸, within
    /// 7ε/8 for ε = 1.1·10⁻⁷ (built: nothing foreseen wrongly), and ε = 10⁻⁸ needs more
    /// than the cap. That failure is foreseen at 33 rows, the first grid whose error fell by
    /// 3 to 4.5 (3.56 from 17 rows; 2.6 from 9 to 17): 2.35·10⁻² there needs 10 halvings
    /// even at ÷4.5 (32 769 rows), not after the finest grid's 2·10⁶ evaluations.
    #[test]
    fn a_table_finer_than_its_cap_allows_is_foreseen_and_one_within_it_is_built() {
        let (ground, top, c) = (1.0, 2.0, 100.0);
        let h2 = (top - ground) * (top + ground);
        let tau =
            |p: DVec3, _: DVec3| Ok(Rgb::splat(c * (p.length_squared() - ground * ground) / h2));
        let error = |h: f64| {
            let a = c * h * h / 4.0;
            (-a).exp() - (-2.0 * a).exp()
        };
        let finest = TransmittanceTable::build(DVec3::ZERO, ground, top, 1.1e-7, tau).unwrap();
        assert_eq!(finest.resolution(), (16385, 33));
        assert!((finest.measured_error() / error(1.0 / 16384.0) - 1.0).abs() < 1e-6);
        match TransmittanceTable::build(DVec3::ZERO, ground, top, 1e-8, tau) {
            Err(DepthError::TableTooFine {
                measured,
                nodes,
                foreseen: true,
                ..
            }) => {
                assert_eq!(nodes, 33 * 33);
                assert!(
                    (measured / error(1.0 / 32.0) - 1.0).abs() < 1e-9,
                    "{measured}"
                );
            }
            other => panic!("{other:?}"),
        }
    }

    /// A kink of τ between nodes stalls the error (it fell by 1.0 from 9 to 17 rows for
    /// τ = |x_r − 3/32|) until a grid puts a node on it, where it vanishes: no failure may
    /// be foreseen from the stall. The table is built at 33 rows, as without foreseeing.
    #[test]
    fn a_stalled_error_foresees_nothing() {
        let (ground, top) = (1.0, 2.0);
        let h2 = (top - ground) * (top + ground);
        let tau = |p: DVec3, _: DVec3| {
            let x_r = ((p.length_squared() - ground * ground) / h2)
                .max(0.0)
                .sqrt();
            Ok(Rgb::splat((x_r - 3.0 / 32.0).abs()))
        };
        let table = TransmittanceTable::build(DVec3::ZERO, ground, top, 1e-9, tau).unwrap();
        assert_eq!(table.resolution(), (33, 33));
        assert!(table.measured_error() < 1e-12, "{}", table.measured_error());
    }

    /// The nodes are integrated on rayon's pool: one thread (the nodes in order) and
    /// three give the same table, and the same error where several nodes fail.
    #[test]
    #[cfg(feature = "parallel")]
    fn the_table_and_its_errors_do_not_depend_on_the_threads() {
        let on =
            |threads: usize,
             build: &(dyn Fn() -> Result<TransmittanceTable, DepthError> + Sync)| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap()
                    .install(build)
            };
        let model: DensityModel = ExponentialRadial::new(1.0, 1.0, 10.0, 12.0, DVec3::ZERO)
            .unwrap()
            .into();
        let table = || TransmittanceTable::for_model(&model, Rgb::new(1.0, 2.0, 4.0), 1.0 / 256.0);
        let serial = on(1, &table).unwrap();
        assert!(serial.evaluations() > 1000, "{}", serial.evaluations());
        assert_eq!(on(3, &table).unwrap(), serial);
        // Every node above radius 11 fails, each with its own radius: the first in the
        // check grid's order is reported.
        let failing = || {
            TransmittanceTable::build(DVec3::ZERO, 10.0, 12.0, 0.01, |p: DVec3, _| {
                let r = p.length();
                if r > 11.0 {
                    Err(bad("tau", "fails above 11", r))
                } else {
                    Ok(Rgb::ZERO)
                }
            })
        };
        let first = on(1, &failing).unwrap_err();
        assert!(matches!(first, DepthError::BadParameter { value, .. } if value > 11.0));
        assert_eq!(on(3, &failing).unwrap_err(), first);
    }

    #[test]
    fn non_radial_models_and_bad_shells_are_refused() {
        let mist: DensityModel = ExponentialMist::new(1.0, 1.0).unwrap().into();
        assert!(matches!(
            TransmittanceTable::for_model(&mist, Rgb::ONE, 0.01),
            Err(DepthError::NoTable {
                model: "exponential_mist"
            })
        ));
        let zero = |_: DVec3, _: DVec3| Ok(Rgb::ZERO);
        assert!(TransmittanceTable::build(DVec3::ZERO, 2.0, 1.0, 0.01, zero).is_err());
        assert!(TransmittanceTable::build(DVec3::ZERO, 1.0, 2.0, 0.0, zero).is_err());
        let nan = |_: DVec3, _: DVec3| Ok(Rgb::NAN);
        assert!(matches!(
            TransmittanceTable::build(DVec3::ZERO, 1.0, 2.0, 0.01, nan),
            Err(DepthError::BadParameter { field: "tau", .. })
        ));
    }
}
