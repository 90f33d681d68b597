//! The adaptive step rule's contract at high exposure, where a stretch of shadowed air lies
//! in front of brightly lit air: a step in the shadow sees no light (its opacity error was
//! weighted by 1), yet the pixel behind it is exposure·I of the lit air. Reference: the
//! closed form [`mist_under_overhead_light`] (no march involved; checked against a 10⁶-step
//! march by the library's unit tests).
//!
//! Run against the code before the check after a pass (808815d, one pass with w from the
//! step's own samples), both tests fail:
//! `shadowed_then_lit_rays_meet_their_tolerance_at_high_exposure` has 24 of its 400 rays
//! over tolerance (at exposures 35 to 100; the worst is 3.33× `tolerance`, at exposure
//! 100), and `the_reviewers_worst_case_meets_its_tolerance` errs by 2.02×.

use aerial::density::{DensityModel, ExponentialMist};
use aerial::scatter::{Rgb, SingleScattering, StepRule, mist_under_overhead_light};
use aerial::{DVec3, Ray};

/// A mist σ = A·e^(−B·z) lit straight from above, the light cut off on [`t_dark`, `t_lit`)
/// along the ray (both in t; the shadow at least 0.32 long, more than `max_step`).
struct Case {
    a: f64,
    b: f64,
    h0: f64,
    z_d: f64,
    length: f64,
    t_dark: f64,
    t_lit: f64,
    extinction: Rgb,
    exposure: f64,
    tolerance: f64,
    max_step: f64,
}

impl Case {
    /// The pixel error |exposure·ΔC| + |ΔT| (surface 1) in the worst channel, over
    /// `tolerance`, and the samples spent.
    fn error_over_tolerance(&self) -> (f64, u64) {
        let mist = ExponentialMist::new(self.a, self.b).unwrap();
        let model: DensityModel = mist.into();
        let d_x = (1.0 - self.z_d * self.z_d).sqrt();
        let shader = SingleScattering {
            extinction: self.extinction,
            exposure: self.exposure,
            step: StepRule::Adaptive {
                tolerance: self.tolerance,
                min_step: 1e-12,
                max_step: self.max_step,
                clear_step: None,
            },
        };
        let ray = Ray::new(
            DVec3::new(0.0, 0.0, self.h0),
            DVec3::new(d_x, 0.0, self.z_d),
        )
        .unwrap();
        let (k, a, b) = (self.extinction, self.a, self.b);
        let (t_dark, t_lit) = (self.t_dark, self.t_lit);
        let light = |p: DVec3| {
            let t = p.x / d_x;
            if (t_dark..t_lit).contains(&t) {
                Rgb::ZERO
            } else {
                (-k * a * (-b * p.z).exp() / b).exp()
            }
        };
        let got = shader.march(&model, &ray, self.length, light).unwrap();
        let want = mist_under_overhead_light(&mist, &ray, self.length, &[t_dark, t_lit], k);
        let err = ((got.color - self.exposure * want.color).abs()
            + (got.transmittance - want.transmittance).abs())
        .max_element();
        (err / self.tolerance, got.evaluations)
    }
}

/// 400 random mists and rays, dark over the first 20–80 % of the ray (from its start or a
/// little after it) and lit beyond, at exposures 25 to 100 and tolerances 10⁻² to 10⁻⁴:
/// every pixel within its tolerance.
#[test]
fn shadowed_then_lit_rays_meet_their_tolerance_at_high_exposure() {
    let mut state = 0x1234_5678_9abc_def1u64;
    let mut uniform = move |lo: f64, hi: f64| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        lo + (hi - lo) * ((state >> 11) as f64 / (1u64 << 53) as f64)
    };
    let (mut worst, mut failures, mut report) = (0.0f64, 0, String::new());
    let n = 400;
    for i in 0..n {
        let length = uniform(2.0, 20.0);
        let t_lit = uniform(0.2, 0.8) * length;
        let case = Case {
            a: uniform(0.05, 3.0),
            b: uniform(0.3, 4.0),
            h0: uniform(0.5, 3.0),
            z_d: uniform(-0.6, 0.6),
            length,
            t_dark: if i % 3 == 0 {
                uniform(0.0, 0.2) * t_lit
            } else {
                1e-13
            },
            t_lit,
            extinction: Rgb::new(uniform(0.5, 2.0), uniform(1.0, 5.0), uniform(2.0, 30.0)),
            exposure: [25.0, 35.0, 50.0, 70.0, 100.0][i % 5],
            tolerance: [1e-2, 1.0 / 512.0, 1e-3, 1e-4][(i / 5) % 4],
            max_step: 0.25,
        };
        let (r, _) = case.error_over_tolerance();
        if r > 1.0 {
            failures += 1;
            report += &format!(
                "\n  case {i}: exposure {}, tolerance {:e}: error/tolerance {r:.3}",
                case.exposure, case.tolerance
            );
        }
        worst = worst.max(r);
    }
    assert!(
        failures == 0,
        "{failures}/{n} rays over tolerance (worst {worst:.3}):{report}"
    );
    assert!(
        worst > 1e-2,
        "the cases test something: worst error/tolerance {worst}"
    );
}

/// The physics review's worst case (finding F1: 2.14× tolerance at its unrounded values).
#[test]
fn the_reviewers_worst_case_meets_its_tolerance() {
    // Its values as printed, to three decimals. At these the one-pass rule erred by 2.02×.
    let case = Case {
        a: 0.392,
        b: 3.681,
        h0: 1.469,
        z_d: -0.102,
        length: 19.09,
        t_dark: 1e-13,
        t_lit: 12.58,
        extinction: Rgb::new(0.962, 1.516, 27.0),
        exposure: 50.0,
        tolerance: 1e-3,
        max_step: 0.25,
    };
    let (r, samples) = case.error_over_tolerance();
    assert!(r <= 1.0, "error/tolerance {r:.3} ({samples} samples)");
}
