//! The integrator and the film: one radiance estimate per sample, stratified and jittered
//! within each pixel, rendered in tiles on a rayon thread pool.

use crate::Rgb;
use crate::atmosphere::{Composition, ConeComposition, HazeLanes, RayLanes, cone_around};
use crate::camera::Camera;
use crate::sampler::{PixelRng, sample_offset, strata};
use crate::scene::Scene;
use crate::shapes::Hit;
use aerial::Ray;
use aerial::depth::DepthError;
use aerial::lanes::LANES;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Tile edge in pixels: small enough to balance two threads on a small image, large enough
/// that scheduling costs nothing.
pub const TILE: u32 = 16;

/// A linear-RGB image, row-major from the top-left pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width·height` linear RGB values, after exposure.
    pub pixels: Vec<[f32; 3]>,
}

impl Film {
    /// The pixel at column `x`, row `y`.
    pub fn get(&self, x: u32, y: u32) -> [f32; 3] {
        self.pixels[(y * self.width + x) as usize]
    }
}

/// What a render cost.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RenderStats {
    /// Primary rays traced (width·height·samples).
    pub camera_rays: u64,
    /// Shadow rays traced toward lights: from surface hits and from points in the air
    /// (the single-scattering and physical-sky marches).
    pub shadow_rays: u64,
    /// Wall-clock time of the render.
    pub elapsed: Duration,
}

impl RenderStats {
    /// All rays traced.
    pub fn rays(&self) -> u64 {
        self.camera_rays + self.shadow_rays
    }

    /// Rays per second of wall-clock time.
    pub fn rays_per_second(&self) -> f64 {
        self.rays() as f64 / self.elapsed.as_secs_f64().max(1e-9)
    }
}

/// How to run a render (not what to render: that is the [`Scene`]).
#[derive(Clone, Copy, Default)]
pub struct RenderOptions<'a> {
    /// Worker threads; `None`: rayon's default (one per core). A pool of that many threads
    /// is built on the first render from a calling thread and kept, idle, for the next
    /// render from that thread with the same count (the last two counts asked for are
    /// kept), so that a sequence of frames does not start threads for each.
    pub threads: Option<usize>,
    /// Called with the number of pixels just finished, from worker threads.
    pub progress: Option<&'a (dyn Fn(u64) + Sync)>,
    /// Checked before every pixel: once set, the render stops with
    /// [`RenderError::Cancelled`] (set it from a signal handler to interrupt a render).
    pub cancel: Option<&'a AtomicBool>,
}

/// Why a render failed.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// An optical depth could not be computed.
    #[error("atmosphere: {0}")]
    Depth(#[from] DepthError),
    /// The thread pool could not be built.
    #[error("could not start {threads} render threads: {source}")]
    Threads {
        /// Threads asked for.
        threads: usize,
        /// Why.
        source: rayon::ThreadPoolBuildError,
    },
    /// [`RenderOptions::cancel`] was set.
    #[error("cancelled")]
    Cancelled,
    /// A bad image size.
    #[error("image size {width}×{height} is not allowed: each side must be 1 to 65536 pixels")]
    Size {
        /// Width asked for.
        width: u32,
        /// Height asked for.
        height: u32,
    },
    /// The frame's buffer could not be allocated.
    #[error(
        "not enough memory for a {width}×{height} frame ({} MiB of 32-bit float RGB)",
        frame_bytes(*width, *height) >> 20
    )]
    Memory {
        /// Width asked for.
        width: u32,
        /// Height asked for.
        height: u32,
    },
}

/// Bytes of a `width`×`height` film: three `f32` per pixel (exact: u32² × 12 < 2¹²⁸).
fn frame_bytes(width: u32, height: u32) -> u128 {
    u128::from(width) * u128::from(height) * std::mem::size_of::<[f32; 3]>() as u128
}

/// A zeroed frame of `pixels` pixels, or [`RenderError::Memory`] where the allocator
/// refuses it: a fallible reservation is tried (and freed) first, because `vec!` would
/// abort the process. The frame itself is then `vec!`'s zeroed allocation, whose pages the
/// workers touch first (a fallible reservation followed by `resize` would zero them all
/// on this thread).
fn zeroed_frame(pixels: usize, width: u32, height: u32) -> Result<Vec<[f32; 3]>, RenderError> {
    Vec::<[f32; 3]>::new()
        .try_reserve_exact(pixels)
        .map_err(|_| RenderError::Memory { width, height })?;
    Ok(vec![[0.0; 3]; pixels])
}

/// A pool for `threads` (as asked: 0 is rayon's default size) for renders started from
/// this thread, kept for the next render: with a new pool per render `planes`'
/// two-thread speedup was 1.86×, with the pool kept 1.94× (paired bench; its frames take
/// ~6 ms on two threads). Kept per calling thread, so that renders started at once from
/// different threads get pools of their own (a render started from inside another's
/// pool, while that one waits, may share it: still correct, only slower). The last two
/// counts asked for are kept; an older pool's threads end with its last user.
pub fn thread_pool(threads: usize) -> Result<std::sync::Arc<rayon::ThreadPool>, RenderError> {
    type Pools = Vec<(usize, std::sync::Arc<rayon::ThreadPool>)>;
    thread_local! {
        static POOLS: std::cell::RefCell<Pools> = const { std::cell::RefCell::new(Vec::new()) };
    }
    let build = || {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map(std::sync::Arc::new)
            .map_err(|source| RenderError::Threads { threads, source })
    };
    // While the thread's locals are torn down: a pool for this render only.
    let cached = POOLS.try_with(|pools| {
        let mut pools = pools.borrow_mut();
        if let Some((_, pool)) = pools.iter().find(|(asked, _)| *asked == threads) {
            return Ok(pool.clone());
        }
        let pool = build()?;
        if pools.len() == 2 {
            pools.remove(0);
        }
        pools.push((threads, pool.clone()));
        Ok(pool)
    });
    cached.unwrap_or_else(|_| build())
}

/// Per-ray counters, summed over tiles.
#[derive(Clone, Copy, Default)]
struct Counts {
    camera: u64,
    shadow: u64,
}

impl std::ops::Add for Counts {
    type Output = Counts;
    fn add(self, other: Counts) -> Counts {
        Counts {
            camera: self.camera + other.camera,
            shadow: self.shadow + other.shadow,
        }
    }
}

impl Scene {
    /// The nearest hit along `ray` over all objects ([`Aggregate::nearest_hit`](crate::shapes::Aggregate::nearest_hit)).
    #[inline]
    pub fn nearest_hit(&self, ray: &Ray) -> Option<Hit> {
        self.objects.nearest_hit(ray)
    }

    /// Whether the light in unit direction `toward` is blocked from the surface `hit`.
    ///
    /// The shadow ray starts off the surface along the normal by 2⁻³⁰·(|point| +
    /// [`Hit::scale`]) and then takes every t > 0, whatever the scene's units or where it
    /// sits in the world: a wall 1 m tall on a planet of radius 6.36·10⁶ m centred at the
    /// origin keeps its shadow to 1 cm (a 10⁻⁷·|point| offset and as much of the ray
    /// skipped, as before, cut 0.64 m off every shadow there) and a sphere of radius
    /// 6.36·10⁹ does not shadow itself. 2⁻³⁰ is ~10⁷ u: the relief planet's hits on its
    /// curved patches lie within ~2·10⁻¹⁰ of the surface (measured along the terminator
    /// of `planet-shadowed`, where 2⁻⁴⁰ started shadow rays inside the ground), the other
    /// shapes' within a few u. (A convex surface the ray leaves from outside is not met
    /// again; a concave one is, as it should be.)
    pub fn in_shadow(&self, hit: &Hit, toward: aerial::DVec3) -> bool {
        const CLEARANCE: f64 = 1.0 / (1u64 << 30) as f64;
        let offset = CLEARANCE * (hit.point.abs().max_element() + hit.scale);
        let Ok(ray) = Ray::new(hit.point + hit.normal * offset, toward) else {
            return false;
        };
        self.objects.occludes(&ray, 0.0, f64::INFINITY)
    }

    /// Whether the light in unit direction `toward` is blocked from `point` in the air
    /// (a sample of single scattering or the physical sky; no surface, so the shadow ray
    /// starts at the point and skips its first 10⁻⁷·(1 + |point|), which keeps a sample
    /// that lies on the surface the view ray ends at from shadowing itself).
    pub fn in_shadow_in_the_air(&self, point: aerial::DVec3, toward: aerial::DVec3) -> bool {
        let skip = 1e-7 * (1.0 + point.abs().max_element());
        let Ok(ray) = Ray::new(point, toward) else {
            return false;
        };
        self.objects.occludes(&ray, skip, f64::INFINITY)
    }

    /// Surface colour at a hit: albedo × (ambient + Σ lights·max(0, n·l)·visible·T_sun),
    /// T_sun the transmittance from the hit to space toward the light through every
    /// physical atmosphere (1 without one: the chapter's models do not dim the light on
    /// surfaces).
    ///
    /// # Errors
    /// An optical depth toward the light failed.
    // Always inlined, as `surface_counted`: left a call in the lanes' tile loop, its
    // result was read back through memory wider than written (a store-forwarding stall
    // per sample; inlined, `planes` 9.6 → 9.2 ms with air, 7.56 → 7.3 ms without).
    #[inline(always)]
    fn shade(&self, hit: &Hit, counts: &mut Counts) -> Result<Rgb, DepthError> {
        if self.lights.is_empty() {
            return Ok(hit.albedo * self.ambient);
        }
        let mut irradiance = self.ambient;
        for light in &self.lights {
            let cos = hit.normal.dot(light.direction());
            if cos <= 0.0 {
                continue;
            }
            counts.shadow += 1;
            if !self.in_shadow(hit, light.direction()) {
                let mut radiance = light.radiance() * cos;
                for atmosphere in &self.atmospheres {
                    radiance *= atmosphere.sunlight(hit.point, hit.normal, light.direction())?;
                }
                irradiance += radiance;
            }
        }
        Ok(hit.albedo * irradiance)
    }

    /// The colour seen along a primary ray, before exposure: the shaded surface (or the
    /// background) composited through every atmosphere up to the hit (or to infinity).
    ///
    /// # Errors
    /// An optical depth failed.
    pub fn radiance(&self, ray: &Ray) -> Result<Rgb, DepthError> {
        let air = Composition::new(&self.atmospheres, ray.origin());
        self.radiance_counted(ray, &air.everywhere(), &mut Counts::default())
    }

    /// The shaded surface a camera ray meets and its distance (the background and +∞
    /// when it meets none), counting the ray and its shadow rays.
    ///
    /// # Errors
    /// An optical depth toward a light failed.
    // Always inlined: returned through memory, its colour was read back wider than it was
    // written (a store-forwarding stall per sample; the bare frames' time moved by up to
    // 40 % with unrelated changes elsewhere).
    #[inline(always)]
    fn surface_counted(&self, ray: &Ray, counts: &mut Counts) -> Result<(Rgb, f64), DepthError> {
        counts.camera += 1;
        Ok(match self.nearest_hit(ray) {
            Some(hit) => (self.shade(&hit, counts)?, hit.t),
            None => (self.background, f64::INFINITY),
        })
    }

    /// [`Scene::radiance`] with the atmospheres prepared once per render.
    fn radiance_counted(
        &self,
        ray: &Ray,
        air: &ConeComposition<'_, '_>,
        counts: &mut Counts,
    ) -> Result<Rgb, DepthError> {
        let (surface, t_end) = self.surface_counted(ray, counts)?;
        // The shadow rays from points in the air (single scattering, the physical sky).
        let air_shadows = std::cell::Cell::new(0);
        let lights = |p: aerial::DVec3, visit: &mut dyn FnMut(aerial::DVec3, Rgb)| {
            for light in &self.lights {
                air_shadows.set(air_shadows.get() + 1);
                // A point in the air: no surface normal, so the shadow ray starts at p.
                if !self.in_shadow_in_the_air(p, light.direction()) {
                    visit(light.direction(), light.radiance());
                }
            }
        };
        let seen = air.composite(ray, t_end, surface, &lights);
        counts.shadow += air_shadows.get();
        seen
    }

    /// The camera for this scene's image size.
    pub fn camera(&self) -> Camera {
        self.camera_for(self.image.width, self.image.height)
    }

    /// The camera for another image size (the view is the same; the aspect follows the size).
    pub fn camera_for(&self, width: u32, height: u32) -> Camera {
        let v = &self.view;
        Camera::new(
            v.position,
            v.look_at,
            v.up,
            v.fov,
            width.max(1),
            height.max(1),
        )
        .expect("the view was checked when the scene was read")
    }

    /// Renders the scene at its [`image`](Scene::image) settings.
    ///
    /// # Errors
    /// [`RenderError`].
    pub fn render(&self, options: &RenderOptions<'_>) -> Result<(Film, RenderStats), RenderError> {
        let start = Instant::now();
        let (width, height) = (self.image.width, self.image.height);
        if !(1..=65536).contains(&width) || !(1..=65536).contains(&height) {
            return Err(RenderError::Size { width, height });
        }
        let run = || self.render_tiles(width, height, options);
        let (pixels, counts) = match options.threads {
            None => run()?,
            Some(threads) => thread_pool(threads)?.install(run)?,
        };
        let stats = RenderStats {
            camera_rays: counts.camera,
            shadow_rays: counts.shadow,
            elapsed: start.elapsed(),
        };
        Ok((
            Film {
                width,
                height,
                pixels,
            },
            stats,
        ))
    }

    /// Renders the frame in parallel tiles written straight into it: the frame is cut
    /// into bands of [`TILE`] rows, each band's rows at tile edges, and every tile gets
    /// its own row pieces (no tile buffers, no serial copy into the frame; the frame's
    /// pages are first touched by the workers).
    fn render_tiles(
        &self,
        width: u32,
        height: u32,
        options: &RenderOptions<'_>,
    ) -> Result<(Vec<[f32; 3]>, Counts), RenderError> {
        let camera = self.camera_for(width, height);
        let air = Composition::new(&self.atmospheres, self.view.position);
        let tiles_across = width.div_ceil(TILE) as usize;
        let mut pixels = zeroed_frame(width as usize * height as usize, width, height)?;
        let counts = pixels
            .par_chunks_mut((TILE * width) as usize)
            .enumerate()
            .map(|(band, rows)| {
                let y0 = band as u32 * TILE;
                let mut tiles: Vec<Vec<&mut [[f32; 3]]>> = (0..tiles_across)
                    .map(|_| Vec::with_capacity(TILE as usize))
                    .collect();
                for row in rows.chunks_mut(width as usize) {
                    for (tile, piece) in row.chunks_mut(TILE as usize).enumerate() {
                        tiles[tile].push(piece);
                    }
                }
                tiles
                    .into_par_iter()
                    .enumerate()
                    // One batch for the tiles of each of rayon's jobs (it is 3.6 KB: built
                    // and moved for each tile it cost `mandala` 2 % of its frame).
                    .map_init(
                        || Box::new(Batch::new(&camera)),
                        |batch, (tile, mut rows)| {
                            let x0 = tile as u32 * TILE;
                            let counts = self.render_tile(
                                &camera,
                                &air,
                                batch,
                                (x0, y0),
                                &mut rows,
                                options.cancel,
                            )?;
                            if let Some(progress) = options.progress {
                                progress(rows.iter().map(|r| r.len() as u64).sum());
                            }
                            Ok::<_, RenderError>(counts)
                        },
                    )
                    .try_reduce(Counts::default, |a, b| Ok(a + b))
            })
            .try_reduce(Counts::default, |a, b| Ok(a + b))?;
        Ok((pixels, counts))
    }

    /// Renders the tile whose top-left pixel is (`x0`, `y0`) into `rows`, its row pieces
    /// from top to bottom. Where every atmosphere the tile can see is a plain haze with a
    /// closed form, the air of [`LANES`] samples is composited at once ([`HazeLanes`]): the
    /// samples' surfaces are still found and shaded one by one in the same order, and
    /// each pixel sums its samples in the same order, so the film is the ray-by-ray one to
    /// within the lanes' rounding, whatever the threads.
    fn render_tile(
        &self,
        camera: &Camera,
        air: &Composition<'_>,
        batch: &mut Batch,
        (x0, y0): (u32, u32),
        rows: &mut [&mut [[f32; 3]]],
        cancel: Option<&AtomicBool>,
    ) -> Result<Counts, RenderError> {
        let mut counts = Counts::default();
        let width = rows.first().map_or(0, |r| r.len());
        let air = tile_air(camera, air, x0, y0, width as f64, rows.len() as f64);
        debug_assert_eq!(batch.filled, 0, "the last tile flushed its batch");
        let mut sums = vec![Rgb::ZERO; width * rows.len()];
        match air.haze_lanes() {
            Some(lanes) => {
                self.for_each_sample(camera, x0, y0, rows, cancel, |pixel, ray| {
                    let (color, t) = self.surface_counted(&ray, &mut counts)?;
                    if batch.push(ray, t, color, pixel) {
                        batch.flush(&lanes, &air, &mut sums)?;
                    }
                    Ok(())
                })?;
                batch.flush(&lanes, &air, &mut sums)?;
            }
            None => self.for_each_sample(camera, x0, y0, rows, cancel, |pixel, ray| {
                // No call into an empty composition: it was 18 % of `planes`' frame
                // without air, 15 % of `mandala`'s.
                sums[pixel] += if air.leaves_untouched(&ray) {
                    self.surface_counted(&ray, &mut counts)?.0
                } else {
                    self.radiance_counted(&ray, &air, &mut counts)?
                };
                Ok(())
            })?,
        }
        let scale = self.image.exposure / f64::from(self.image.samples.max(1));
        for (row, sums) in rows.iter_mut().zip(sums.chunks(width.max(1))) {
            for (pixel, &sum) in row.iter_mut().zip(sums) {
                let c = (sum * scale).as_vec3();
                *pixel = [c.x, c.y, c.z];
            }
        }
        Ok(counts)
    }

    /// Calls `each(pixel, ray)` for every sample of the tile whose top-left pixel is
    /// (`x0`, `y0`) and whose rows are `rows`, pixel by pixel (row-major, `pixel` its
    /// index within the tile) and sample by sample: stratified and jittered, with the
    /// pixel's own generator. Checks `cancel` before every pixel.
    fn for_each_sample(
        &self,
        camera: &Camera,
        x0: u32,
        y0: u32,
        rows: &[&mut [[f32; 3]]],
        cancel: Option<&AtomicBool>,
        mut each: impl FnMut(usize, Ray) -> Result<(), RenderError>,
    ) -> Result<(), RenderError> {
        let samples = self.image.samples.max(1);
        let grid = strata(samples);
        let mut pixel = 0;
        for (y, row) in (y0..).zip(rows) {
            for x in (x0..).take(row.len()) {
                if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                    return Err(RenderError::Cancelled);
                }
                let mut rng = PixelRng::new(self.image.seed, x, y, 0);
                for i in 0..samples {
                    let (u, v) = sample_offset(i, grid, &mut rng);
                    each(pixel, camera.ray(f64::from(x) + u, f64::from(y) + v))?;
                }
                pixel += 1;
            }
        }
        Ok(())
    }
}

/// Up to [`LANES`] samples whose surfaces are found, waiting for their air: rays, ends and
/// surface colours ([`RayLanes`]) and the pixel (within the tile) each is of.
struct Batch {
    lanes: RayLanes,
    pixel: [usize; LANES],
    filled: usize,
}

impl Batch {
    fn new(camera: &Camera) -> Self {
        Self {
            lanes: RayLanes::new(camera.ray(0.5, 0.5)),
            pixel: [0; LANES],
            filled: 0,
        }
    }

    /// Adds a sample; whether the batch is now full.
    fn push(&mut self, ray: Ray, t_end: f64, surface: Rgb, pixel: usize) -> bool {
        let i = self.filled;
        self.lanes.set(i, ray, t_end, surface);
        self.pixel[i] = pixel;
        self.filled += 1;
        self.filled == LANES
    }

    /// Composites the samples' air and adds each to its pixel's sum; empties the batch.
    /// (The lanes past `filled` are computed and dropped.)
    fn flush(
        &mut self,
        lanes: &HazeLanes<'_>,
        air: &ConeComposition<'_, '_>,
        sums: &mut [Rgb],
    ) -> Result<(), RenderError> {
        let filled = std::mem::take(&mut self.filled);
        if filled == 0 {
            return Ok(());
        }
        // The lanes past `filled` become copies of the first: left stale (from another
        // tile, whichever the worker took before) they could decide whether the batch
        // takes the lanes' forms, and so the bits of the others, by the threads' order.
        for lane in filled..LANES {
            self.lanes.copy_lane(0, lane);
        }
        if lanes.composite(&mut self.lanes) {
            for (lane, &pixel) in self.pixel.iter().enumerate().take(filled) {
                sums[pixel] += self.lanes.color(lane);
            }
        } else {
            // An end the lanes do not take: ray by ray, which reports it. No lights:
            // `haze_lanes` admits only plain hazes, which do not use them.
            for (lane, &pixel) in self.pixel.iter().enumerate().take(filled) {
                let (ray, t_end) = (self.lanes.ray(lane), self.lanes.t_end(lane));
                sums[pixel] += air.composite(ray, t_end, self.lanes.color(lane), &|_, _| {})?;
            }
        }
        Ok(())
    }
}

/// The cone (axis, half-angle) around `camera`'s rays through the corners of the film
/// rectangle [`x0`, `x1`] × [`y0`, `y1`] ([`cone_around`]). The camera's direction is
/// affine in the film point before it is normalised, so every ray through the rectangle
/// is a positive combination of the corner rays and lies in that cone.
pub fn film_cone(camera: &Camera, x0: f64, y0: f64, x1: f64, y1: f64) -> (aerial::DVec3, f64) {
    let corners =
        [(x0, y0), (x1, y0), (x0, y1), (x1, y1)].map(|(x, y)| camera.ray(x, y).direction());
    cone_around(&corners)
}

/// The atmospheres for the camera rays through the film rectangle [x₀, x₀ + `width`] ×
/// [y₀, y₀ + `height`] (a tile; jittered samples stay inside their pixels): those left out
/// by [`Composition::within_cone`] for the rectangle's [`film_cone`].
fn tile_air<'c, 'a>(
    camera: &Camera,
    air: &'c Composition<'a>,
    x0: u32,
    y0: u32,
    width: f64,
    height: f64,
) -> ConeComposition<'c, 'a> {
    let (x0, y0) = (f64::from(x0), f64::from(y0));
    let (axis, half_angle) = film_cone(camera, x0, y0, x0 + width, y0 + height);
    air.within_cone(axis, half_angle)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atmosphere::Atmosphere;
    use crate::scene::builtin;
    use aerial::depth::Method;
    use proptest::prelude::*;

    /// A batch reused from tile to tile gives a partial batch the same bits as a fresh
    /// one: a batch first filled with samples outside the mist's form in lanes (rays
    /// 10⁴ long, |x| > 1/2) and flushed, then given a few samples inside it, sums exactly
    /// what a fresh batch sums for those samples, and its unused lanes are copies of the
    /// first. (Left stale, the first samples would send the second batch's mist ray by
    /// ray, whose bits may differ in the last place.)
    #[test]
    fn a_reused_batch_gives_a_partial_batch_the_bits_of_a_fresh_one() {
        let scene = builtin::find("planes").unwrap().scene().unwrap();
        let camera = scene.camera();
        let air = Composition::new(&scene.atmospheres, scene.view.position);
        let cone = air.everywhere();
        let lanes = cone.haze_lanes().expect("planes' mist");
        // Near the horizon, hundreds of metres out: τ ~ 0.1, so that the depth's last bits
        // reach the colour's.
        let sample = |i: usize| camera.ray(300.0 + 7.0 * i as f64, 180.0);
        let partial = |batch: &mut Batch, sums: &mut Vec<Rgb>| {
            for i in 0..5 {
                assert!(!batch.push(sample(i), 200.0 + 40.0 * i as f64, Rgb::splat(0.5), i));
            }
            batch.flush(&lanes, &cone, sums).unwrap();
        };
        let mut fresh = Batch::new(&camera);
        let mut want = vec![Rgb::ZERO; 5];
        partial(&mut fresh, &mut want);
        let mut reused = Batch::new(&camera);
        let mut scratch = vec![Rgb::ZERO; LANES];
        for i in 0..LANES {
            let full = reused.push(camera.ray(300.0, 100.0 + i as f64), 1e4, Rgb::ONE, i);
            assert_eq!(full, i + 1 == LANES);
        }
        reused.flush(&lanes, &cone, &mut scratch).unwrap();
        let mut got = vec![Rgb::ZERO; 5];
        partial(&mut reused, &mut got);
        for (got, want) in got.iter().zip(&want) {
            assert_eq!(
                got.to_array().map(f64::to_bits),
                want.to_array().map(f64::to_bits)
            );
        }
        // What makes it so: the lanes past the five were made copies of the first.
        for lane in 5..LANES {
            assert_eq!(
                reused.lanes.t_end(lane),
                reused.lanes.t_end(0),
                "lane {lane}"
            );
            assert_eq!(reused.lanes.ray(lane), reused.lanes.ray(0), "lane {lane}");
        }
    }

    /// Pixel (`x`, `y`) recomputed sample by sample by [`Scene::radiance`] (the ray-by-ray
    /// composition, libm's `expm1` and `exp`), summed in the render's order and scaled.
    fn ray_by_ray_pixel(scene: &Scene, camera: &Camera, x: u32, y: u32) -> [f32; 3] {
        let samples = scene.image.samples.max(1);
        let grid = strata(samples);
        let mut rng = PixelRng::new(scene.image.seed, x, y, 0);
        let mut sum = Rgb::ZERO;
        for i in 0..samples {
            let (u, v) = sample_offset(i, grid, &mut rng);
            sum += scene
                .radiance(&camera.ray(f64::from(x) + u, f64::from(y) + v))
                .unwrap();
        }
        (sum * (scene.image.exposure / f64::from(samples)))
            .as_vec3()
            .to_array()
    }

    /// A frame the allocator cannot give is an error naming its size, not an abort: a
    /// pixel count whose bytes exceed `isize::MAX` (no allocator can give it, whatever the
    /// machine's memory) is refused, and the message gives the MiB a real size would take.
    #[test]
    fn a_frame_too_large_to_allocate_is_an_error_not_an_abort() {
        let refused = zeroed_frame(usize::MAX / 8, 65536, 65536).unwrap_err();
        assert!(matches!(refused, RenderError::Memory { .. }), "{refused:?}");
        assert_eq!(
            refused.to_string(),
            "not enough memory for a 65536×65536 frame (49152 MiB of 32-bit float RGB)"
        );
        assert_eq!(zeroed_frame(6, 3, 2).unwrap(), vec![[0.0; 3]; 6]);
    }

    /// The film of the lanes path ([`HazeLanes`], [`LANES`] samples' air at once) against
    /// every sample recomputed alone by [`Scene::radiance`] (the ray-by-ray composition,
    /// libm's `expm1` and `exp`) and summed in the same order: every channel of every
    /// pixel within one `f32` rounding plus 10⁻¹³ (the two paths' bounds on the
    /// transmittance t, kept absolute in (1 − t)·haze colour where t ≈ 1), on the
    /// chapter's four scenes (mists, radial Gaussians with their culls, lights and
    /// shadows) at several sample counts (so batches straddle pixels and rows, and the
    /// last batch of a tile is partial).
    #[test]
    fn the_lanes_path_is_the_ray_by_ray_film_to_an_f32_rounding() {
        for (name, samples) in [
            ("planes", 3),
            ("landscape", 1),
            ("planes", 5),
            ("mandala", 2),
            ("planet", 1),
        ] {
            let mut scene = builtin::find(name).unwrap().scene().unwrap();
            (scene.image.width, scene.image.height, scene.image.samples) = (53, 29, samples);
            let air = Composition::new(&scene.atmospheres, scene.view.position);
            assert!(
                air.everywhere().haze_lanes().is_some(),
                "{name} takes the lanes"
            );
            let (film, _) = scene.render(&RenderOptions::default()).unwrap();
            let camera = scene.camera();
            let mut changed = 0;
            for y in 0..29 {
                for x in 0..53 {
                    let want = ray_by_ray_pixel(&scene, &camera, x, y);
                    let got = film.get(x, y);
                    for c in 0..3 {
                        let tolerance = f32::EPSILON * want[c].abs().max(got[c].abs()) + 1e-13;
                        assert!(
                            (got[c] - want[c]).abs() <= tolerance,
                            "{name} ({x}, {y}) channel {c}: {} vs {}",
                            got[c],
                            want[c]
                        );
                    }
                    changed += usize::from(got != [0.0; 3]);
                }
            }
            assert!(
                changed > 150,
                "{name}: the film is not blank ({changed} pixels)"
            );
        }
    }

    /// Tiles that no atmosphere reaches skip the composition, and those it reaches do
    /// not: on `mandala` with one small Gaussian of its outer ring left (its reach misses
    /// most tiles), taken by a 64-step trapezoid rather than its closed form so that no
    /// tile takes the lanes, every pixel is exactly the ray-by-ray one (an empty
    /// composition returns the surface colour; a composition skipped where the Gaussian
    /// reaches would lose it). That a scene without atmospheres gives the film of one
    /// with its atmospheres at density 0 is tested in `tests/render.rs`.
    #[test]
    fn tiles_no_atmosphere_reaches_are_the_ray_by_ray_film_exactly() {
        let mut scene = builtin::find("mandala").unwrap().scene().unwrap();
        let one = &scene.atmospheres[9];
        let by_steps = Method::Fixed { steps: 64 };
        let by_steps = Atmosphere::new(one.model().clone(), by_steps, one.haze()).unwrap();
        scene.atmospheres = vec![by_steps];
        (scene.image.width, scene.image.height, scene.image.samples) = (96, 54, 2);
        let camera = scene.camera();
        let air = Composition::new(&scene.atmospheres, scene.view.position);
        let (film, _) = scene.render(&RenderOptions::default()).unwrap();
        let (mut untouched, mut reached, mut hazy) = (0, 0, 0);
        for ty in 0..54u32.div_ceil(TILE) {
            for tx in 0..96u32.div_ceil(TILE) {
                let (x0, y0) = (tx * TILE, ty * TILE);
                let (w, h) = (TILE.min(96 - x0), TILE.min(54 - y0));
                let cone = tile_air(&camera, &air, x0, y0, f64::from(w), f64::from(h));
                assert!(cone.haze_lanes().is_none(), "no lanes");
                let clear = cone.candidates().is_empty();
                (untouched, reached) = (
                    untouched + usize::from(clear),
                    reached + usize::from(!clear),
                );
                for y in y0..y0 + h {
                    for x in x0..x0 + w {
                        let got = film.get(x, y);
                        assert_eq!(got, ray_by_ray_pixel(&scene, &camera, x, y), "({x}, {y})");
                        // Where the Gaussian shows over black space.
                        hazy += usize::from(!clear && got[0] > 1e-3);
                    }
                }
            }
        }
        assert!(
            untouched > 5 && reached > 0 && hazy > 20,
            "{untouched} untouched, {reached} reached, {hazy} hazy pixels"
        );
    }

    /// (kind, density, falloff, centre, colour, extinction) of [`random_haze_scene`].
    type RandomHaze = (u8, f64, f64, [f64; 3], [f64; 3], [f64; 3]);

    /// A 24×16 scene for the test below: a wall, a sphere, a plane and a light, seen from
    /// near `eye` through `atmospheres`, each (kind: mist, radial Gaussian or fog;
    /// density; falloff; Gaussian centre; haze colour; extinction ratios).
    fn random_haze_scene(atmospheres: &[RandomHaze], eye: [f64; 3]) -> Scene {
        let mut toml = format!(
            "[image]\nwidth = 24\nheight = 16\nsamples = 2\n\n\
             [camera]\nposition = [{:e}, {:e}, {:e}]\nlook_at = [0.0, 30.0, 1.0]\nfov = 70.0\n\n\
             [ambient]\ncolor = [0.3, 0.3, 0.3]\n\n\
             [[light]]\nkind = \"distant\"\ndirection = [0.3, -0.5, 0.8]\n\n\
             [[object]]\nkind = \"wall\"\ncorner = [-2.0, 0.0, 0.0]\nedge_u = [0.0, 500.0, 0.0]\nedge_v = [0.0, 0.0, 4.0]\ncolor = [0.0, 0.0, 0.0]\n\n\
             [[object]]\nkind = \"sphere\"\ncenter = [1.5, 12.0, 1.0]\nradius = 1.0\ncolor = [0.9, 0.8, 0.7]\n\n\
             [[object]]\nkind = \"plane\"\npoint = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\ncolor = [0.2, 0.2, 0.2]\n",
            eye[0], eye[1], eye[2]
        );
        for &(kind, density, falloff, center, color, extinction) in atmospheres {
            let model = match kind % 3 {
                0 => format!(
                    "{{ kind = \"exponential_mist\", density = {density:e}, falloff = {falloff:e} }}"
                ),
                1 => format!(
                    "{{ kind = \"gaussian_radial\", density = {density:e}, falloff = {falloff:e}, center = [{:e}, {:e}, {:e}] }}",
                    center[0], center[1], center[2]
                ),
                _ => format!("{{ kind = \"homogeneous\", density = {density:e} }}"),
            };
            toml += &format!(
                "\n[[atmosphere]]\nmodel = {model}\nscattering = {{ kind = \"haze\", color = [{:e}, {:e}, {:e}], extinction = [{:e}, {:e}, {:e}] }}\n",
                color[0], color[1], color[2], extinction[0], extinction[1], extinction[2]
            );
        }
        Scene::from_toml(&toml, "random-haze").unwrap()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(120))]

        /// Random closed-form hazes (1 to 3 of mists, radial Gaussians and fogs, densities
        /// and falloffs over many decades, hazes with and without a common base and with
        /// channels without extinction) rendered by the lanes and recomputed sample by
        /// sample ray by ray: every channel of every pixel within one `f32` rounding plus
        /// 10⁻¹³ per haze times the largest colour in play (the surfaces' ≤ 1.2 here, the
        /// hazes' up to 4). The two paths' transmittances t agree to the sum of their
        /// powers' bounds ((7n + 2kτ + 2)·u and (3n + 2kτ + 2)·u, u = 2⁻⁵³, n ≤ 64,
        /// [`aerial::scatter::CommonBase`]); a haze's colour t·C + (1 − t)·A then moves by
        /// |Δt|·|C − A| ≤ (10n + 4kτ·e^(−kτ) + 4)·u·max(|C|, |A|) < 7.2·10⁻¹⁴·max(|C|, |A|)
        /// (kτ·e^(−kτ) ≤ 1/e), and the later hazes carry it on scaled by their t ≤ 1, so the
        /// errors add over the hazes. Fails if the lanes' τ is
        /// off by 10⁻⁶.
        #[test]
        fn the_lanes_match_the_ray_by_ray_film_on_random_closed_form_hazes(
            atmospheres in proptest::collection::vec(
                (
                    0u8..3,
                    (-6.0..1.0f64).prop_map(|e| 10f64.powf(e)),
                    (-4.0..2.0f64).prop_map(|e| 10f64.powf(e)),
                    proptest::array::uniform3(-20.0..20.0f64),
                    proptest::array::uniform3(0.0..4.0f64),
                    proptest::prop_oneof![
                        proptest::strategy::Just([3.0, 7.5, 60.0]),
                        proptest::strategy::Just([60.0, 7.5, 3.0]),
                        proptest::strategy::Just([0.0, 2.0, 5.0]),
                        proptest::array::uniform3(0.0..70.0f64),
                    ],
                ),
                1..4,
            ),
            eye in proptest::array::uniform3(-1.0..1.0f64),
        ) {
            let mut scene = random_haze_scene(&atmospheres, [eye[0], eye[1] - 6.0, eye[2] + 1.5]);
            let air = Composition::new(&scene.atmospheres, scene.view.position);
            prop_assert!(air.everywhere().haze_lanes().is_some());
            scene.image.exposure = 1.0;
            let (film, _) = scene.render(&RenderOptions::default()).unwrap();
            let camera = scene.camera();
            let brightest = atmospheres
                .iter()
                .flat_map(|a| a.4)
                .fold(1.2f64, f64::max);
            let rounding = 1e-13 * atmospheres.len() as f64 * brightest;
            for y in 0..scene.image.height {
                for x in 0..scene.image.width {
                    let want = ray_by_ray_pixel(&scene, &camera, x, y);
                    let got = film.get(x, y);
                    for c in 0..3 {
                        let close = f64::from((got[c] - want[c]).abs())
                            <= f64::from(f32::EPSILON * want[c].abs().max(got[c].abs())) + rounding;
                        prop_assert!(close, "({}, {}) channel {}: {} vs {}", x, y, c, got[c], want[c]);
                    }
                }
            }
        }
    }
}
