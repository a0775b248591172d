//! Coil-current profiles for open-loop runs (the runs themselves: `crate::plant::open_loop`).
//!
//! A profile is a list of `(t [s], i_c [A])` samples, interpolated linearly and held after
//! the last one. The built-in `fig6` profile resembles the sample current of the paper's
//! model validation (Fig. 6): closed at rest, a step to full current that opens the clutch,
//! a hold, a partial current that brings the bearing back towards the kiss point, and a ramp
//! to zero current that re-clamps the plate.

use crate::error::{Error, Result};

/// A piecewise-linear current profile.
#[derive(Debug, Clone, PartialEq)]
pub struct CurrentProfile {
    points: Vec<(f64, f64)>,
}

/// The rule for sample `k` of every profile (in memory or streamed): time finite, ≥ 0 and
/// after the previous sample's `previous`; current finite.
fn check_sample(k: usize, t: f64, i: f64, previous: Option<f64>) -> Result<()> {
    if !t.is_finite() || t < 0.0 {
        return Err(Error::input(
            "profile",
            format!("sample {k}: t = {t} must be finite and >= 0"),
        ));
    }
    if !i.is_finite() {
        return Err(Error::input(
            "profile",
            format!("sample {k}: i_c = {i} must be finite"),
        ));
    }
    if previous.is_some_and(|last| t <= last) {
        return Err(Error::input(
            "profile",
            format!("sample {k}: t = {t} must exceed the previous time"),
        ));
    }
    Ok(())
}

/// Names of the built-in profiles.
pub const BUILTIN_PROFILES: &[&str] = &["fig6"];

impl CurrentProfile {
    /// A profile from samples: times finite, strictly increasing, starting at ≥ 0; currents finite.
    pub fn new(points: Vec<(f64, f64)>) -> Result<Self> {
        if points.is_empty() {
            return Err(Error::input("profile", "needs at least one sample"));
        }
        for (k, &(t, i)) in points.iter().enumerate() {
            check_sample(k, t, i, k.checked_sub(1).map(|j| points[j].0))?;
        }
        Ok(Self { points })
    }

    /// A built-in profile by name (see [`BUILTIN_PROFILES`]).
    pub fn builtin(name: &str) -> Result<Self> {
        match name {
            "fig6" => Self::new(vec![
                (0.0, 0.0),
                (0.05, 0.0),
                (0.06, 1.5),
                (0.40, 1.5),
                (0.42, 0.75),
                (0.70, 0.75),
                (1.00, 0.0),
                (1.40, 0.0),
            ]),
            other => Err(Error::input(
                "profile",
                format!(
                    "no built-in profile `{other}` (known: {})",
                    BUILTIN_PROFILES.join(", ")
                ),
            )),
        }
    }

    /// Parses CSV text with columns `t,i_c` (a header line is optional; `#` starts a comment;
    /// a UTF-8 byte-order mark is skipped), at most [`MAX_PROFILE_ROWS`] samples.
    pub fn from_csv(text: &str) -> Result<Self> {
        Self::new(CsvPoints::new(text.as_bytes()).collect::<Result<_>>()?)
    }

    /// Current at time `t` \[A\].
    pub fn eval(&self, t: f64) -> f64 {
        let p = &self.points;
        if t <= p[0].0 {
            return p[0].1;
        }
        let k = p.partition_point(|&(ti, _)| ti <= t);
        if k >= p.len() {
            return p[p.len() - 1].1;
        }
        let ((t0, i0), (t1, i1)) = (p[k - 1], p[k]);
        i0 + (i1 - i0) * (t - t0) / (t1 - t0)
    }

    /// Time of the last sample \[s\].
    pub fn duration(&self) -> f64 {
        self.points[self.points.len() - 1].0
    }
}

/// Most samples of a profile file: a longer one is an error before any work (the open-loop
/// run streams the file, so this bounds time, not memory).
pub const MAX_PROFILE_ROWS: usize = 100_000_000;

/// The samples `(t, i_c)` of CSV text read line by line (constant memory): the rules of
/// [`CurrentProfile::from_csv`] and [`CurrentProfile::new`] (times finite, ≥ 0, strictly
/// increasing; currents finite), checked as they come; at most [`MAX_PROFILE_ROWS`].
pub struct CsvPoints<R> {
    lines: std::io::Lines<R>,
    line: usize,
    count: usize,
    last_t: Option<f64>,
    failed: bool,
}

impl<R: std::io::BufRead> CsvPoints<R> {
    /// The samples of `reader`.
    pub fn new(reader: R) -> Self {
        Self {
            lines: reader.lines(),
            line: 0,
            count: 0,
            last_t: None,
            failed: false,
        }
    }

    fn parse(&mut self, raw: &str) -> Result<Option<(f64, f64)>> {
        let n = self.line;
        let raw = if n == 1 {
            raw.strip_prefix('\u{feff}').unwrap_or(raw)
        } else {
            raw
        };
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            return Ok(None);
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != 2 {
            return Err(Error::input(
                "profile",
                format!("line {n}: expected 2 columns `t,i_c`, got {}", fields.len()),
            ));
        }
        let (t, i) = match (fields[0].parse::<f64>(), fields[1].parse::<f64>()) {
            (Ok(t), Ok(i)) => (t, i),
            _ if self.count == 0 && fields[0] == "t" => return Ok(None),
            _ => {
                return Err(Error::input(
                    "profile",
                    format!("line {n}: `{line}` is not two numbers"),
                ))
            }
        };
        let k = self.count;
        if k >= MAX_PROFILE_ROWS {
            return Err(Error::input(
                "profile",
                format!("line {n}: more than {MAX_PROFILE_ROWS} samples"),
            ));
        }
        check_sample(k, t, i, self.last_t)?;
        self.last_t = Some(t);
        self.count += 1;
        Ok(Some((t, i)))
    }
}

impl<R: std::io::BufRead> Iterator for CsvPoints<R> {
    type Item = Result<(f64, f64)>;

    fn next(&mut self) -> Option<Self::Item> {
        while !self.failed {
            self.line += 1;
            let item = match self.lines.next()? {
                Ok(raw) => self.parse(&raw).transpose(),
                Err(e) => Some(Err(Error::input(
                    "profile",
                    format!("line {}: {e}", self.line),
                ))),
            };
            if let Some(r) = item {
                self.failed = r.is_err();
                return Some(r);
            }
        }
        None
    }
}

/// Linear interpolation of samples that arrive in time order, for times that do not
/// decrease (an open-loop run): holds two samples, whatever the profile's length.
pub struct StreamingProfile<I> {
    points: I,
    prev: (f64, f64),
    next: Option<(f64, f64)>,
}

impl<I: Iterator<Item = Result<(f64, f64)>>> StreamingProfile<I> {
    /// The profile of `points` (at least one).
    pub fn new(mut points: I) -> Result<Self> {
        let first = points
            .next()
            .unwrap_or_else(|| Err(Error::input("profile", "needs at least one sample")))?;
        let next = points.next().transpose()?;
        Ok(Self {
            points,
            prev: first,
            next,
        })
    }

    /// Current at `t` \[A\] (as [`CurrentProfile::eval`]); `t` must not decrease between calls.
    pub fn eval(&mut self, t: f64) -> Result<f64> {
        while let Some(n) = self.next.filter(|n| n.0 <= t) {
            self.prev = n;
            self.next = self.points.next().transpose()?;
        }
        let (t0, i0) = self.prev;
        Ok(match self.next {
            _ if t <= t0 => i0,
            Some((t1, i1)) => i0 + (i1 - i0) * (t - t0) / (t1 - t0),
            None => i0,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_and_interpolation() {
        let p = CurrentProfile::from_csv("t,i_c\n0,0\n1,1 # ramp\n\n2,1\n").unwrap();
        assert_eq!(p.eval(0.5), 0.5);
        assert_eq!(p.eval(5.0), 1.0);
        assert!(CurrentProfile::from_csv("0,0\n0,1\n").is_err());
        assert!(CurrentProfile::from_csv("0,x\n").is_err());
        // A byte-order mark before the header is skipped.
        let bom = CurrentProfile::from_csv("\u{feff}t,i_c\n0,0\n1,1\n").unwrap();
        assert_eq!(bom.eval(0.25), 0.25);
    }

    #[test]
    fn streaming_interpolation_equals_the_stored_profile() {
        let text = "t,i_c\n0.1,0\n0.3,1\n0.35,-2\n1,0.5\n";
        let stored = CurrentProfile::from_csv(text).unwrap();
        let mut streamed = StreamingProfile::new(CsvPoints::new(text.as_bytes())).unwrap();
        for k in 0..1200 {
            let t = k as f64 * 1e-3;
            assert_eq!(streamed.eval(t).unwrap(), stored.eval(t), "t = {t}");
        }
        let e = CsvPoints::new("0,0\n0,1\n".as_bytes())
            .collect::<Result<Vec<_>>>()
            .unwrap_err();
        assert!(e.to_string().contains("previous time"), "{e}");
    }
}
