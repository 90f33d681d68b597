//! The chapter's bounded-error quadrature, as printed with its misprints corrected
//! (`docs/errata.md`): fold at the closest approach, trapezoid estimate per region, the Euler
//! bound δ_R = w·|σ_l − σ_r|·h, stop when e^(−τ)·(e^(δτ) − 1) ≤ ε, else bisect the region
//! of largest δ_R. Kept beside [`bounded`](super::bounded) so the two can be compared.
//!
//! Radial layers sharing a centre are integrated as their (still monotone) sum; each
//! planar layer on its own; the groups share ε through the one stopping rule.

use super::along::Grouping;
use super::bounded::{INFINITE, ROUNDING, for_each_piece, groups_of};
use super::{DepthError, Estimate};
use crate::Ray;
use crate::density::DensityModel;
use arrayvec::ArrayVec;

/// Regions the chapter's method may hold; beyond, it reports that ε was not met.
pub const REGIONS: usize = 1024;

#[derive(Clone, Copy)]
struct Region {
    group: u8,
    weight: f64,
    l: f64,
    r: f64,
    f_l: f64,
    f_r: f64,
}

impl Region {
    fn tau(&self) -> f64 {
        self.weight * 0.5 * (self.f_l + self.f_r) * (self.r - self.l)
    }
    fn delta(&self) -> f64 {
        self.weight * (self.f_l - self.f_r).abs() * (self.r - self.l)
    }
}

/// τ over [0, `t_end`] by the chapter's method with tolerance `epsilon`.
pub fn optical_depth(
    model: &DensityModel,
    ray: &Ray,
    t_end: f64,
    epsilon: f64,
) -> Result<Estimate, DepthError> {
    super::method::checked(t_end, &super::Method::BoundedChapter { epsilon })?;
    let groups = groups_of(model, ray, Grouping::Monotone)?;
    let mut regions = ArrayVec::<Region, REGIONS>::new();
    let mut evaluations = 0u64;
    let mut full = false;
    let tails = for_each_piece(
        &groups,
        t_end,
        false,
        super::along::GAUSSIAN_TAIL_EXPONENT,
        &mut |group, p| {
            let (f_l, f_r) = (group.eval_sum(p.lo), group.eval_sum(p.hi));
            evaluations += 2;
            let region = Region {
                group: p.group as u8,
                weight: p.weight,
                l: p.lo,
                r: p.hi,
                f_l,
                f_r,
            };
            full |= regions.try_push(region).is_err();
        },
    );
    let Some(tails) = tails else {
        return Ok(INFINITE);
    };
    // The tails enter as the middle of their bracket with half its width as error.
    // The totals afresh: kept up to date by differences, they lose what is small beside
    // a region that was once huge (τ came out negative); the answer is summed anew.
    let totals = |regions: &ArrayVec<Region, REGIONS>| {
        (
            tails.lo + 0.5 * tails.width + regions.iter().map(Region::tau).sum::<f64>(),
            0.5 * tails.width + regions.iter().map(Region::delta).sum::<f64>(),
        )
    };
    let (mut tau, mut delta) = totals(&regions);
    loop {
        if tau == f64::INFINITY || tau.is_nan() {
            // σ overflowed somewhere: τ is beyond f64, the transmittance 0.
            return Ok(Estimate {
                tau: f64::INFINITY,
                evaluations,
            });
        }
        let mut error = (-tau).exp() * delta.exp_m1();
        if error.is_nan() {
            // 0·∞ where τ and δ are both huge: the same bound as e^(δ−τ) − e^(−τ).
            error = (delta - tau).exp() - (-tau).exp();
        }
        // Within ε less what rounding can move T by (at most 1024 + 64 positive terms
        // summed, each within (S + ~760)·u: see `bounded`'s module, whose bound this
        // shares).
        if error <= epsilon - ROUNDING {
            let fresh = totals(&regions);
            if fresh != (tau, delta) {
                (tau, delta) = fresh;
                continue;
            }
            return Ok(Estimate { tau, evaluations });
        }
        // (No region: the error is all in the tails.)
        let Some(widest) =
            (0..regions.len()).max_by(|&a, &b| regions[a].delta().total_cmp(&regions[b].delta()))
        else {
            return Err(DepthError::EpsilonNotMet {
                epsilon,
                achieved: error + ROUNDING,
            });
        };
        let r = regions[widest];
        let m = 0.5 * r.l + 0.5 * r.r;
        if full || regions.is_full() || !(r.l < m && m < r.r) {
            return Err(DepthError::EpsilonNotMet {
                epsilon,
                achieved: error + ROUNDING,
            });
        }
        let f_m = groups[r.group as usize].eval_sum(m);
        evaluations += 1;
        let (left, right) = (
            Region {
                r: m,
                f_r: f_m,
                ..r
            },
            Region {
                l: m,
                f_l: f_m,
                ..r
            },
        );
        tau += left.tau() + right.tau() - r.tau();
        delta += left.delta() + right.delta() - r.delta();
        regions[widest] = left;
        regions.push(right);
    }
}
