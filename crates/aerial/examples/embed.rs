//! Embedding aerial in a renderer: what to prepare once per frame, what to call per ray,
//! and the batched form for many camera rays from one eye.
//!
//! `cargo run --release -p aerial --example embed`
//!
//! The scene: the chapter's Figure 18.5 (a mist over the ground plane, the "minimal
//! Rayleigh" haze), and a planet's atmosphere with no closed form seen through the same
//! haze, every channel certified within ε.

use aerial::density::{DensityModel, ExponentialMist, ExponentialRadial};
use aerial::depth::{DirectionLanes, Method};
use aerial::lanes::LANES;
use aerial::scatter::{Haze, LightPath, Rgb};
use aerial::{DVec3, Ray};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // Once per scene: the model and what it does to colour. Constructors check their
    // parameters and name the bad one (a negative density is an error, not a NaN later).
    let mist = ExponentialMist::new(0.0005, 0.15)?;
    let haze = Haze::default(); // air colour (1, 0.65, 0.5), extinction ratios (3, 7.5, 60)

    // Once per frame: the mist prepared for rays from the eye (σ at the eye taken once).
    let eye = DVec3::new(0.0, 0.0, 2.0);
    let from_eye = mist.from_origin(eye);

    // Per ray: τ to the hit, then the haze. A dark surface turns blue with distance.
    let surface = Rgb::splat(0.05);
    println!("a dark wall seen through the mist (linear RGB):");
    for distance in [10.0, 100.0, 1000.0] {
        let ray = Ray::new(eye, DVec3::new(0.0, 1.0, -0.001))?; // any length: normalised
        let tau = from_eye.optical_depth(&ray, distance);
        let seen = haze.composite(surface, tau);
        println!("  {distance:>6} units: τ = {tau:.6}, colour {seen:.4}");
    }

    // Many rays from the eye: LANES at a time, directions as three arrays of components.
    // Where some lane is outside the batched form's quick domain it returns None, and the
    // batch is taken ray by ray; either way the results agree to a few ulp.
    let rays: Vec<Ray> = (0..LANES)
        .map(|i| {
            Ray::new(
                eye,
                DVec3::new(0.3 - 0.02 * i as f64, 1.0, -0.002 * i as f64),
            )
        })
        .collect::<Result<_, _>>()?;
    let mut directions: DirectionLanes = [[0.0; LANES]; 3];
    let mut t_end = [0.0; LANES];
    for (lane, ray) in rays.iter().enumerate() {
        let d = ray.direction();
        (
            directions[0][lane],
            directions[1][lane],
            directions[2][lane],
        ) = (d.x, d.y, d.z);
        t_end[lane] = 50.0 + 10.0 * lane as f64; // the hit distances the tracer found
    }
    let tau = from_eye
        .optical_depth_lanes(&directions, &t_end)
        .unwrap_or_else(|| std::array::from_fn(|i| from_eye.optical_depth(&rays[i], t_end[i])));
    let transmittance = haze.transmittance_lanes(tau); // [channel][lane]
    for (lane, ray) in rays.iter().enumerate() {
        let one = from_eye.optical_depth(ray, t_end[lane]);
        assert!((tau[lane] - one).abs() <= 1e-13 * one, "lane {lane}");
        let t = Rgb::new(
            transmittance[0][lane],
            transmittance[1][lane],
            transmittance[2][lane],
        );
        let by_lanes = haze.blend(t, surface);
        let ray_by_ray = haze.composite(surface, one);
        assert!((by_lanes - ray_by_ray).abs().max_element() <= 1e-13);
    }
    println!("{LANES} rays in lanes agree with the same rays one by one");

    // A planet whose atmosphere has no closed form (σ = 3·e^(−200·(r − 1)), radius 1),
    // through the same haze, each channel's transmittance certified within ε = 1/512:
    // prepare a LightPath with the haze's ratios once, then ask it per ray. (τ from
    // `bounded` alone certifies e^(−τ) only; blue's e^(−60·τ) could be off by ~60·ε.)
    let air = DensityModel::from(ExponentialRadial::new(3.0, 200.0, 1.0, 1.05, DVec3::ZERO)?);
    let bounded = Method::Bounded {
        epsilon: 1.0 / 512.0,
    };
    let per_channel = LightPath::new(&air, haze.extinction(), &bounded)?;
    println!("the planet's limb, the ground black (each channel within 1/512):");
    for height in [0.002, 0.01, 0.03] {
        let grazing = Ray::new(DVec3::new(-2.0, 1.0 + height, 0.0), DVec3::X)?;
        let tau_c = per_channel.optical_depth_along(&grazing, f64::INFINITY)?;
        let seen = haze.blend((-tau_c).exp(), Rgb::ZERO);
        println!("  {height:>5} above the ground: colour {seen:.4}");
    }

    // Bad input is an error that names what is wrong, never a panic or a NaN.
    let refused = ExponentialMist::new(-1.0, 0.15).unwrap_err();
    println!("refused: {refused}");
    Ok(())
}
