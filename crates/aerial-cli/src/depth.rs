//! `aerial depth`: a streaming JSON Lines front end to the optical-depth integrators.
//!
//! One output line per input line, in order, written as soon as it is known; memory is
//! bounded by the longest accepted line ([`MAX_LINE_BYTES`]), not by the stream's length.

use aerial::density::DensityModel;
use aerial::depth::{DepthError, Estimate, Method};
use aerial::scatter::transmittance;
use aerial::{DVec3, Ray};
use serde::{Deserialize, Serialize};
use std::io::{self, BufRead, ErrorKind, Write};
use std::process::ExitCode;

/// Lines longer than this are answered with an error (and skipped) instead of being read.
pub const MAX_LINE_BYTES: usize = 1 << 20;

/// One query line.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Query {
    model: DensityModel,
    origin: [f64; 3],
    direction: [f64; 3],
    /// Distance along the unit direction; omitted or null: unbounded.
    #[serde(default)]
    t_end: Option<f64>,
    #[serde(default)]
    method: Option<String>,
    /// Transmittance tolerance of the bounded methods (accepted and unused by
    /// `closed_form`, which is exact).
    #[serde(default)]
    epsilon: Option<f64>,
    /// Step count of `fixed`.
    #[serde(default)]
    steps: Option<u64>,
    /// Step control of `march`.
    #[serde(default)]
    k: Option<f64>,
    #[serde(default)]
    min_step: Option<f64>,
    #[serde(default)]
    max_step: Option<f64>,
    /// Relative tolerance of `reference`.
    #[serde(default)]
    rel_tol: Option<f64>,
}

impl Query {
    /// The method named, with its parameters (defaults where omitted); parameters that
    /// belong to another method are errors.
    fn method(&self) -> Result<Method, String> {
        let name = self.method.as_deref().unwrap_or("closed_form");
        let given = [
            ("epsilon", self.epsilon.is_some()),
            ("steps", self.steps.is_some()),
            ("k", self.k.is_some()),
            ("min_step", self.min_step.is_some()),
            ("max_step", self.max_step.is_some()),
            ("rel_tol", self.rel_tol.is_some()),
        ];
        let (method, takes): (Method, &[&str]) = match name {
            "closed_form" => (Method::ClosedForm, &["epsilon"]),
            "bounded" => (
                Method::Bounded {
                    epsilon: self.epsilon.unwrap_or(Method::DEFAULT_EPSILON),
                },
                &["epsilon"],
            ),
            "bounded_chapter" => (
                Method::BoundedChapter {
                    epsilon: self.epsilon.unwrap_or(Method::DEFAULT_EPSILON),
                },
                &["epsilon"],
            ),
            "march" => {
                let Method::March {
                    k,
                    min_step,
                    max_step,
                } = Method::CHAPTER_MARCH
                else {
                    unreachable!()
                };
                (
                    Method::March {
                        k: self.k.unwrap_or(k),
                        min_step: self.min_step.unwrap_or(min_step),
                        max_step: self.max_step.unwrap_or(max_step),
                    },
                    &["k", "min_step", "max_step"],
                )
            }
            "fixed" => (
                Method::Fixed {
                    steps: self.steps.ok_or("method `fixed` needs `steps`")?,
                },
                &["steps"],
            ),
            "reference" => (
                Method::Reference {
                    rel_tol: self.rel_tol.unwrap_or(1e-12),
                },
                &["rel_tol"],
            ),
            other => {
                return Err(format!(
                    "unknown method `{other}`; expected one of {}",
                    METHODS.map(|m| format!("`{m}`")).join(", ")
                ));
            }
        };
        if let Some((field, _)) = given.iter().find(|(f, set)| *set && !takes.contains(f)) {
            return Err(format!("`{field}` does not apply to method `{name}`"));
        }
        method.validate().map_err(|e| e.to_string())?;
        Ok(method)
    }
}

/// One answer line.
#[derive(Serialize)]
#[serde(untagged)]
enum Answer {
    Depth {
        /// τ, or null when infinite.
        tau: Option<f64>,
        transmittance: f64,
        evaluations: u64,
    },
    Error {
        error: String,
    },
}

/// The methods `depth` knows by name.
const METHODS: [&str; 6] = [
    "closed_form",
    "bounded",
    "bounded_chapter",
    "march",
    "fixed",
    "reference",
];

fn answer(query: Query) -> Result<Answer, String> {
    let ray = Ray::new(DVec3::from(query.origin), DVec3::from(query.direction))
        .map_err(|e| e.to_string())?;
    let t_end = match query.t_end {
        None => f64::INFINITY,
        Some(t) if t >= 0.0 => t,
        // The library's error, which writes the value short (−1e−300 in 6 characters, not
        // 303).
        Some(t) => {
            return Err(DepthError::BadParameter {
                field: "t_end",
                rule: "must be ≥ 0 or null",
                value: t,
            }
            .to_string());
        }
    };
    let method = query.method()?;
    // An `epsilon` beside `closed_form` is unused, but checked as `bounded` would check it,
    // so that a query valid for one method is valid for the other.
    if method == Method::ClosedForm
        && let Some(epsilon) = query.epsilon
    {
        Method::Bounded { epsilon }
            .validate()
            .map_err(|e| e.to_string())?;
    }
    let Estimate { tau, evaluations } = query
        .model
        .optical_depth(&ray, t_end, &method)
        .map_err(|e| e.to_string())?;
    Ok(Answer::Depth {
        tau: tau.is_finite().then_some(tau),
        transmittance: transmittance(tau),
        evaluations,
    })
}

/// Parses and answers one line (without its terminator).
fn answer_line(line: &[u8]) -> Result<Answer, String> {
    let text = std::str::from_utf8(line)
        .map_err(|e| format!("not valid UTF-8 (byte {})", e.valid_up_to()))?;
    if text.trim().is_empty() {
        return Err("empty line; expected a JSON object".into());
    }
    let query: Query = serde_json::from_str(text).map_err(|e| json_error_message(&e))?;
    answer(query)
}

/// serde_json's message with its position rewritten as a column of this line.
fn json_error_message(e: &serde_json::Error) -> String {
    let text = e.to_string();
    let message = text
        .rsplit_once(" at line ")
        .map_or(text.as_str(), |(message, _)| message);
    let kind = match e.classify() {
        serde_json::error::Category::Syntax | serde_json::error::Category::Eof => "invalid JSON: ",
        _ => "",
    };
    format!(
        "{kind}{} (column {})",
        aerial_render::scene::in_plain_terms(message, "a JSON object"),
        e.column()
    )
}

/// Reads the next line into `buf` (terminator removed); returns `Ok(None)` at end of input
/// and `Ok(Some(false))` for a line over [`MAX_LINE_BYTES`], which is skipped.
fn next_line(input: &mut impl BufRead, buf: &mut Vec<u8>) -> io::Result<Option<bool>> {
    buf.clear();
    let mut seen_any = false;
    let mut too_long = false;
    loop {
        let chunk = match input.fill_buf() {
            Ok(c) => c,
            Err(e) if e.kind() == ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        if chunk.is_empty() {
            return Ok(seen_any.then_some(!too_long));
        }
        seen_any = true;
        let (part, done) = match chunk.iter().position(|&b| b == b'\n') {
            Some(i) => (&chunk[..i], Some(i + 1)),
            None => (chunk, None),
        };
        if !too_long {
            if buf.len() + part.len() > MAX_LINE_BYTES {
                too_long = true;
                buf.clear();
            } else {
                buf.extend_from_slice(part);
            }
        }
        let used = done.unwrap_or(chunk.len());
        input.consume(used);
        if done.is_some() {
            if buf.last() == Some(&b'\r') {
                buf.pop();
            }
            return Ok(Some(!too_long));
        }
    }
}

/// Runs `aerial depth` over `input`, writing answers to `output`.
pub fn run(input: impl io::Read, output: impl Write) -> ExitCode {
    let mut input = io::BufReader::new(input);
    let mut output = io::BufWriter::new(output);
    let mut buf = Vec::new();
    let mut any_error = false;
    let mut line_number = 0u64;
    loop {
        let line = match next_line(&mut input, &mut buf) {
            Ok(Some(line)) => line,
            Ok(None) => break,
            Err(e) => {
                eprintln!("aerial depth: cannot read standard input: {e}");
                return ExitCode::FAILURE;
            }
        };
        line_number += 1;
        let result = if line {
            answer_line(&buf)
        } else {
            Err(format!("line longer than {MAX_LINE_BYTES} bytes"))
        };
        let answer = result.unwrap_or_else(|message| {
            any_error = true;
            Answer::Error {
                error: format!("line {line_number}: {message}"),
            }
        });
        let written = serde_json::to_writer(&mut output, &answer)
            .map_err(io::Error::from)
            .and_then(|()| output.write_all(b"\n"))
            // Answer promptly when the caller may be waiting for us: nothing more is
            // buffered to read (asking the input for more would block until the caller
            // writes again, which it may not do before it has this answer).
            .and_then(|()| {
                if input.buffer().is_empty() {
                    output.flush()
                } else {
                    Ok(())
                }
            });
        match written {
            Ok(()) => {}
            // A closed stdout (`| head`) is the reader saying it has seen enough.
            Err(e) if e.kind() == ErrorKind::BrokenPipe => return ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("aerial depth: cannot write standard output: {e}");
                return ExitCode::FAILURE;
            }
        }
    }
    match output.flush() {
        Err(e) if e.kind() != ErrorKind::BrokenPipe => {
            eprintln!("aerial depth: cannot write standard output: {e}");
            ExitCode::FAILURE
        }
        _ if any_error => ExitCode::FAILURE,
        _ => ExitCode::SUCCESS,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines_of(input: &[u8]) -> Vec<Option<Vec<u8>>> {
        let mut reader = io::BufReader::with_capacity(7, input);
        let mut buf = Vec::new();
        let mut out = Vec::new();
        while let Some(ok) = next_line(&mut reader, &mut buf).unwrap() {
            out.push(ok.then(|| buf.clone()));
        }
        out
    }

    #[test]
    fn splits_lines_across_small_buffers_and_handles_crlf_and_no_final_newline() {
        assert_eq!(
            lines_of(b"abc\r\n\nlonger line here\nlast"),
            vec![
                Some(b"abc".to_vec()),
                Some(vec![]),
                Some(b"longer line here".to_vec()),
                Some(b"last".to_vec())
            ]
        );
    }

    #[test]
    fn overlong_lines_are_flagged_and_skipped() {
        let mut input = vec![b'x'; MAX_LINE_BYTES + 1];
        input.extend_from_slice(b"\nok\n");
        assert_eq!(lines_of(&input), vec![None, Some(b"ok".to_vec())]);
    }
}
