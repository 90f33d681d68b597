//! Image files: PNG (8-bit sRGB, dithered) and OpenEXR (linear 32-bit float), written
//! atomically — to a temporary file in the destination's folder, then renamed over it — so
//! an interrupted or failed write never leaves a partial file behind.

use crate::render::Film;
use crate::sampler::PixelRng;
use rayon::prelude::*;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// The file formats the renderer writes, chosen by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// `.png`: 8-bit sRGB with triangular dither.
    Png,
    /// `.exr`: linear RGB, 32-bit float.
    Exr,
}

/// Why an image could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The extension names no format we write.
    #[error("cannot tell the image format of `{0}`: the file name must end in .png or .exr")]
    UnknownFormat(PathBuf),
    /// Input/output failure.
    #[error("could not write `{path}`: {source}")]
    Io {
        /// The destination.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The folder the file would go in does not exist or is not a folder.
    #[error("cannot write `{path}`: the folder `{}` does not exist", .folder.display())]
    NoFolder {
        /// The destination.
        path: PathBuf,
        /// Its folder.
        folder: PathBuf,
    },
    /// The destination is a folder.
    #[error("cannot write `{0}`: it is a folder")]
    IsFolder(PathBuf),
    /// The write was cancelled (the destination is untouched).
    #[error("cancelled before `{0}` was written")]
    Cancelled(PathBuf),
    /// The encoder failed.
    #[error("could not encode `{path}`: {message}")]
    Encode {
        /// The destination.
        path: PathBuf,
        /// Why.
        message: String,
    },
}

impl Format {
    /// The format named by `path`'s extension (case-insensitive).
    ///
    /// # Errors
    /// [`OutputError::UnknownFormat`].
    pub fn of(path: &Path) -> Result<Self, OutputError> {
        // `.png` alone is a name with no extension to the standard library (a hidden
        // file's); it is still a PNG file.
        let extension = path.extension().or_else(|| {
            path.file_name()
                .and_then(|n| n.to_str())
                .and_then(|n| n.strip_prefix('.'))
                .map(std::ffi::OsStr::new)
        });
        match extension
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("png") => Ok(Self::Png),
            Some("exr") => Ok(Self::Exr),
            _ => Err(OutputError::UnknownFormat(path.to_owned())),
        }
    }
}

/// The destination's temporary file as the encoders see it: every write fails once
/// `cancel` is set, so that a long encode stops at its next write instead of running to
/// its end. The EXR encoder writes each block as it is compressed, so it stops at once
/// (9000², 0.07 s after the signal, where it ran on for 4 s); the PNG encoder compresses
/// the whole image before its first write, so it stops only then (1.3 s at 9000², from
/// 2.6 s, the sRGB conversion before it checked too).
struct Cancellable<'a, W> {
    inner: W,
    cancel: Option<&'a AtomicBool>,
}

/// Whether `cancel` is given and set.
fn is_set(cancel: Option<&AtomicBool>) -> bool {
    cancel.is_some_and(|c| c.load(Ordering::SeqCst))
}

impl<W: Write> Write for Cancellable<'_, W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if is_set(self.cancel) {
            return Err(std::io::Error::other("cancelled"));
        }
        self.inner.write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl<W: std::io::Seek> std::io::Seek for Cancellable<'_, W> {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        self.inner.seek(pos)
    }
}

/// The largest finite `f32`: film values beyond it (an exposure of 10³⁰⁰) are written
/// as it, not as +∞, in EXR files.
const LARGEST_F32: f32 = f32::MAX;

/// The sRGB transfer function of a linear value in [0, 1].
#[inline]
pub fn srgb_encode(linear: f32) -> f32 {
    let c = linear.clamp(0.0, 1.0);
    if c >= 1.0 {
        // Exactly: the formula gives 1 − 2⁻²⁴ in f32.
        1.0
    } else if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// The inverse of [`srgb_encode`].
#[inline]
pub fn srgb_decode(encoded: f32) -> f32 {
    if encoded <= 0.040_45 {
        encoded / 12.92
    } else {
        ((encoded + 0.055) / 1.055).powf(2.4)
    }
}

/// The dither generator of pixel (`x`, `y`).
fn dither_of(x: u32, y: u32) -> PixelRng {
    PixelRng::new(0x5EED_D17E, x, y, 1)
}

/// The 8-bit sRGB code of linear channel value `c`, dithered by the next two numbers of
/// its pixel's `rng` (triangular, ±1 code value).
fn srgb8(c: f32, rng: &mut PixelRng) -> u8 {
    let v = srgb_encode(c) * 255.0;
    let dither = (rng.next_f64() + rng.next_f64() - 1.0) as f32;
    // Exact black and white stay exact: no dither at the ends of the range.
    let q = if v <= 0.0 || v >= 255.0 {
        v
    } else {
        v + dither
    };
    q.round().clamp(0.0, 255.0) as u8
}

/// 8-bit sRGB bytes of the film, row-major RGB, with a triangular (TPDF) dither of ±1 code
/// value seeded per pixel, so that smooth haze gradients do not band and the result is the
/// same on every run. Rows in parallel on rayon's pool (each pixel's bytes depend on that
/// pixel alone, so the threads change no byte): one thread took ~0.1 s for 2560 × 1440,
/// a third of `planes`' whole command at one sample per pixel.
pub fn to_srgb8(film: &Film) -> Vec<u8> {
    let width = film.width as usize;
    let mut out = vec![0u8; film.pixels.len() * 3];
    if width == 0 {
        return out;
    }
    out.par_chunks_mut(width * 3)
        .zip(film.pixels.par_chunks(width))
        .enumerate()
        .for_each(|(y, (bytes, row))| {
            for ((x, pixel), bytes) in (0u32..).zip(row).zip(bytes.chunks_exact_mut(3)) {
                let mut rng = dither_of(x, y as u32);
                for (&c, byte) in pixel.iter().zip(bytes) {
                    *byte = srgb8(c, &mut rng);
                }
            }
        });
    out
}

/// The folder `path` goes in (`.` for a bare file name).
fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// A temporary file beside `path`, removed when dropped unless persisted.
fn temporary_beside(path: &Path) -> Result<tempfile::NamedTempFile, OutputError> {
    let dir = folder_of(path);
    if !dir.is_dir() {
        return Err(OutputError::NoFolder {
            path: path.to_owned(),
            folder: dir.to_owned(),
        });
    }
    if path.is_dir() {
        return Err(OutputError::IsFolder(path.to_owned()));
    }
    tempfile::Builder::new()
        .prefix(".aerial-")
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(|source| OutputError::Io {
            path: path.to_owned(),
            // The reason alone: tempfile's message names its own random file name, which
            // the user never asked for.
            source: std::io::Error::new(
                source.kind(),
                format!(
                    "cannot create a file in `{}`: {}",
                    dir.display(),
                    // The system's own reason, without the " at path …" tempfile appends.
                    source
                        .to_string()
                        .split(" at path ")
                        .next()
                        .unwrap_or_default()
                ),
            ),
        })
}

/// Checks, before any rendering, that an image could be written to `path`: a known
/// extension, an existing folder in which a file can be created, and not a folder itself.
/// Nothing is left behind.
///
/// # Errors
/// [`OutputError`].
pub fn check_writable(path: &Path) -> Result<Format, OutputError> {
    let format = Format::of(path)?;
    drop(temporary_beside(path)?);
    Ok(format)
}

/// Writes `film` to `path` in the format its extension names, atomically.
///
/// # Errors
/// [`OutputError`]; the destination is then untouched.
pub fn write_image(film: &Film, path: &Path) -> Result<(), OutputError> {
    write_image_unless(film, path, None)
}

/// [`write_image`], abandoned (no output, no temporary file) if `cancel` is set before
/// the file is renamed into place.
///
/// # Errors
/// [`OutputError`], [`OutputError::Cancelled`]; the destination is then untouched.
pub fn write_image_unless(
    film: &Film,
    path: &Path,
    cancel: Option<&AtomicBool>,
) -> Result<(), OutputError> {
    let format = Format::of(path)?;
    let io = |source| OutputError::Io {
        path: path.to_owned(),
        source,
    };
    let mut tmp = temporary_beside(path)?;
    let file = Cancellable {
        inner: tmp.as_file_mut(),
        cancel,
    };
    let cancelled = || is_set(cancel);
    // A failure while cancelled is the cancellation (the writer's refusal made it).
    let unless_cancelled = |e: OutputError| {
        if cancelled() {
            OutputError::Cancelled(path.to_owned())
        } else {
            e
        }
    };
    let encode_error = |e: &dyn std::fmt::Display| {
        unless_cancelled(OutputError::Encode {
            path: path.to_owned(),
            message: e.to_string(),
        })
    };
    match format {
        Format::Png => {
            let bytes = to_srgb8(film);
            if cancelled() {
                return Err(OutputError::Cancelled(path.to_owned()));
            }
            let mut w = BufWriter::new(file);
            let encoder = image::codecs::png::PngEncoder::new(&mut w);
            image::ImageEncoder::write_image(
                encoder,
                &bytes,
                film.width,
                film.height,
                image::ExtendedColorType::Rgb8,
            )
            .map_err(|e| encode_error(&e))?;
            w.flush().map_err(|e| unless_cancelled(io(e)))?;
        }
        Format::Exr => {
            use exr::prelude::*;
            let channels = SpecificChannels::rgb(|Vec2(x, y): Vec2<usize>| {
                // (+∞ only: a NaN stays NaN, not the brightest value.)
                let [r, g, b] = film.pixels[y * film.width as usize + x]
                    .map(|c| if c == f32::INFINITY { LARGEST_F32 } else { c });
                (r, g, b)
            });
            // Scan lines in increasing order, so that the file's bytes do not depend on
            // which of the encoder's threads finished first (the default order is
            // unspecified: the same picture gave a different file each run); PIZ, lossless
            // (the default RLE hardly shrinks float noise: `planes` at 4096², 1 spp, 198 MB
            // in 0.4–0.9 s by RLE, 89 MB in 1.2 s by PIZ, 131 MB in 2.4 s by ZIP).
            let encoding = Encoding {
                compression: Compression::PIZ,
                blocks: Blocks::ScanLines,
                line_order: LineOrder::Increasing,
            };
            let image = Image::from_encoded_channels(
                (film.width as usize, film.height as usize),
                encoding,
                channels,
            );
            image
                .write()
                .to_buffered(BufWriter::new(file))
                .map_err(|e| encode_error(&e))?;
        }
    }
    // Temporary files are private (0600); the picture gets the permissions of the file it
    // replaces, or the usual 0644.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(path).map_or(0o644, |m| m.permissions().mode() & 0o7777);
        tmp.as_file()
            .set_permissions(std::fs::Permissions::from_mode(mode))
            .map_err(io)?;
    }
    tmp.as_file().sync_all().map_err(io)?;
    if cancelled() {
        return Err(OutputError::Cancelled(path.to_owned()));
    }
    tmp.persist(path).map_err(|e| io(e.error))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The encoders' writer fails from the first write after the flag is set (so a long
    /// encode stops within a buffer), and passes everything through before it.
    #[test]
    fn the_cancellable_writer_stops_at_the_flag() {
        let flag = AtomicBool::new(false);
        let mut w = Cancellable {
            inner: Vec::new(),
            cancel: Some(&flag),
        };
        w.write_all(b"abc").unwrap();
        flag.store(true, Ordering::SeqCst);
        assert!(w.write_all(b"def").is_err());
        assert_eq!(w.inner, b"abc");
        let mut never = Cancellable {
            inner: Vec::new(),
            cancel: None,
        };
        never.write_all(b"abc").unwrap();
        assert_eq!(never.inner, b"abc");
    }

    /// Film values beyond f32's range (exposure 10³⁰⁰) are written as the largest finite
    /// f32, not +∞; the EXR read back by the exr crate's reader.
    #[test]
    fn exr_values_stay_finite() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bright.exr");
        let film = Film {
            width: 2,
            height: 1,
            pixels: vec![[f32::INFINITY, 1.0, 0.0], [0.5, f32::INFINITY, 2.0]],
        };
        write_image(&film, &path).unwrap();
        let read = exr::prelude::read_first_rgba_layer_from_file(
            &path,
            |res, _| vec![[0f32; 3]; res.width() * res.height()],
            |px, pos, (r, g, b, _a): (f32, f32, f32, f32)| px[pos.x()] = [r, g, b],
        )
        .unwrap();
        assert_eq!(
            read.layer_data.channel_data.pixels,
            [[f32::MAX, 1.0, 0.0], [0.5, f32::MAX, 2.0]]
        );
    }

    /// The transfer curve against the sRGB standard (IEC 61966-2-1: 12.92·L up to
    /// 0.0031308, 1.055·L^(1/2.4) − 0.055 above), evaluated at 30 digits with mpmath, not
    /// by this code: within 2 f32 ulp. (The round trip below would pass with any exponent.)
    #[test]
    #[allow(clippy::excessive_precision)] // mpmath digits kept as printed
    fn srgb_encoding_is_the_standards_curve() {
        for (linear, want) in [
            (0.5f32, 0.735_356_983_052_449_443_762_f64),
            (0.18, 0.461_356_129_500_441_619_156),
            (0.9, 0.954_687_171_885_866_223_207),
            (0.001, 0.012_919_999_999_999_999_929),
            (0.0031308, 0.040_449_935_999_999_999_778),
        ] {
            // The reference is for the decimal linear value; the f32 input is within half
            // an f32 ulp of it, which moves the curve by less than its slope times that.
            let got = f64::from(srgb_encode(linear));
            assert!(
                (got - want).abs() <= 2.0 * f64::from(f32::EPSILON) * want,
                "encode({linear}) = {got}, the standard's {want}"
            );
        }
        // 8 bits: 0.5 linear is code 187.516; the triangular dither on ±1 rounds it to
        // 187, 188 or (rarely) 189, never further, and on average keeps it.
        let mut rng = dither_of(3, 4);
        let mut sum = 0u32;
        for _ in 0..4000 {
            let code = srgb8(0.5, &mut rng);
            assert!((187..=189).contains(&code), "{code}");
            sum += u32::from(code);
        }
        let mean = f64::from(sum) / 4000.0;
        assert!((mean - 187.516).abs() < 0.03, "mean code {mean}");
    }

    #[test]
    fn srgb_round_trips() {
        for i in 0..=100 {
            let v = i as f32 / 100.0;
            assert!((srgb_decode(srgb_encode(v)) - v).abs() < 1e-6);
        }
        assert_eq!(srgb_encode(-1.0), 0.0);
        assert_eq!(srgb_encode(2.0), 1.0);
    }

    #[test]
    fn dither_is_within_one_code_value_and_keeps_black_and_white() {
        let film = Film {
            width: 64,
            height: 1,
            pixels: (0..64)
                .map(|i| [0.0, 1.0, srgb_decode(i as f32 / 63.0)])
                .collect(),
        };
        let bytes = to_srgb8(&film);
        for (i, px) in bytes.chunks(3).enumerate() {
            assert_eq!((px[0], px[1]), (0, 255));
            let exact = i as f32 / 63.0 * 255.0;
            assert!(
                (f32::from(px[2]) - exact).abs() <= 1.5,
                "{i}: {} vs {exact}",
                px[2]
            );
        }
    }

    /// The rows in parallel against the encoding taken pixel by pixel in order (each
    /// channel's code with its pixel's own (x, y)-seeded dither): the same bytes for
    /// films whose width does not divide their size, in both orientations, and none for
    /// an empty film.
    #[test]
    fn the_rows_in_parallel_are_the_pixels_in_order() {
        for (width, height) in [(7u32, 5u32), (5, 7), (1, 9), (33, 2)] {
            let pixels: Vec<[f32; 3]> = (0..width * height)
                .map(|i| {
                    let v = i as f32 / (width * height) as f32;
                    [v, 1.0 - v, (7.0 * v).fract()]
                })
                .collect();
            let film = Film {
                width,
                height,
                pixels,
            };
            let mut want = Vec::new();
            for y in 0..height {
                for x in 0..width {
                    let mut rng = dither_of(x, y);
                    for c in film.get(x, y) {
                        want.push(srgb8(c, &mut rng));
                    }
                }
            }
            assert_eq!(to_srgb8(&film), want, "{width}×{height}");
        }
        let empty = Film {
            width: 0,
            height: 4,
            pixels: Vec::new(),
        };
        assert!(to_srgb8(&empty).is_empty());
    }

    #[test]
    fn rejects_unknown_extensions() {
        assert!(matches!(
            Format::of(Path::new("a.jpg")),
            Err(OutputError::UnknownFormat(_))
        ));
        assert_eq!(Format::of(Path::new("A.PNG")).unwrap(), Format::Png);
    }
}
