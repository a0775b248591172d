//! The one error type of env-core: every fallible call returns [`Error`].

use std::fmt;

/// One invalid field: its dotted path, the offending value, and why it is rejected.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FieldError {
    /// Dotted path of the field, e.g. `valve.spool_mass`.
    pub field: String,
    /// The rejected value, as text.
    pub value: String,
    /// Why it is rejected.
    pub reason: String,
}

impl fmt::Display for FieldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} = {}: {}", self.field, self.value, self.reason)
    }
}

/// Errors of env-core.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Parameters failed validation; every bad field is listed.
    #[error("invalid parameters: {}", join(.0))]
    InvalidParams(Vec<FieldError>),
    /// A parameter or snapshot file could not be parsed.
    #[error("cannot parse {what}: {message}")]
    Parse {
        /// What was being parsed (file name or format).
        what: String,
        /// The parser's message.
        message: String,
    },
    /// An input array or argument has the wrong size or content.
    #[error("invalid input `{field}`: {reason}")]
    InvalidInput {
        /// Name of the argument.
        field: String,
        /// Why it is rejected.
        reason: String,
    },
    /// File I/O failed.
    #[error("I/O error on {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
}

/// `x` as written in a file: exponent notation far from 1 (`1e300`, not 301 digits).
pub(crate) fn show(x: f64) -> String {
    if x != 0.0 && !(1e-4..1e6).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        x.to_string()
    }
}

fn join(errors: &[FieldError]) -> String {
    errors
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}

impl Error {
    /// The same error with `prefix.` put before every invalid field's path (for parameters
    /// nested in a larger structure, e.g. `env[3]`).
    pub fn within(self, prefix: &str) -> Self {
        match self {
            Error::InvalidParams(mut errs) => {
                for err in &mut errs {
                    err.field = format!("{prefix}.{}", err.field);
                }
                Error::InvalidParams(errs)
            }
            other => other,
        }
    }

    /// Shorthand for [`Error::InvalidInput`].
    pub fn input(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::InvalidInput {
            field: field.into(),
            reason: reason.into(),
        }
    }
}

/// Checks an input array before any work: `expected` entries (`why` says where that count
/// comes from, e.g. "the batch has 4 envs") and every entry finite.
pub fn check_entries<T: Copy + Into<f64> + fmt::Display>(
    field: &str,
    values: &[T],
    expected: usize,
    why: impl FnOnce() -> String,
) -> Result<()> {
    if values.len() != expected {
        return Err(Error::input(
            field,
            format!("has {} entries, {}", values.len(), why()),
        ));
    }
    if let Some(i) = values.iter().position(|&v| !v.into().is_finite()) {
        return Err(Error::input(field, format!("entry {i} is {}", values[i])));
    }
    Ok(())
}

/// Result alias of env-core.
pub type Result<T> = std::result::Result<T, Error>;

/// Collects field errors during validation, so that every bad field is reported at once.
#[derive(Debug, Default)]
pub struct Validator {
    prefix: Vec<String>,
    errors: Vec<FieldError>,
}

impl Validator {
    /// An empty validator.
    pub fn new() -> Self {
        Self::default()
    }

    /// Runs `f` with `name` pushed onto the field path.
    pub fn scope(&mut self, name: &str, f: impl FnOnce(&mut Self)) {
        self.prefix.push(name.to_string());
        f(self);
        self.prefix.pop();
    }

    fn path(&self, name: &str) -> String {
        let mut p = self.prefix.join(".");
        if !p.is_empty() {
            p.push('.');
        }
        p.push_str(name);
        p
    }

    /// Records an error on field `name` of the current scope.
    pub fn fail(&mut self, name: &str, value: impl fmt::Display, reason: impl Into<String>) {
        let field = self.path(name);
        self.errors.push(FieldError {
            field,
            value: value.to_string(),
            reason: reason.into(),
        });
    }

    /// Checks that `value` is finite; returns whether it is.
    pub fn finite(&mut self, name: &str, value: f64) -> bool {
        if value.is_finite() {
            true
        } else {
            self.fail(name, value, "must be finite");
            false
        }
    }

    /// Checks `value > 0` and finite.
    pub fn positive(&mut self, name: &str, value: f64) {
        if self.finite(name, value) && value <= 0.0 {
            self.fail(name, value, "must be > 0");
        }
    }

    /// Checks `value >= 0` and finite.
    pub fn non_negative(&mut self, name: &str, value: f64) {
        if self.finite(name, value) && value < 0.0 {
            self.fail(name, value, "must be >= 0");
        }
    }

    /// Checks `lo <= value <= hi` and finite.
    pub fn within(&mut self, name: &str, value: f64, lo: f64, hi: f64) {
        if self.finite(name, value) && !(lo..=hi).contains(&value) {
            self.fail(name, value, format!("must lie in [{lo}, {hi}]"));
        }
    }

    /// Whether field `name` of the current scope has failed already.
    pub fn failed_here(&self, name: &str) -> bool {
        self.failed(&self.path(name))
    }

    /// Records that field `name` breaks a relation with another field, unless it has failed
    /// already (a field is reported once: its own range first).
    pub fn broken(&mut self, name: &str, value: impl fmt::Display, reason: impl Into<String>) {
        if !self.failed_here(name) {
            self.fail(name, value, reason);
        }
    }

    /// Whether the field at the absolute dotted path `field` has failed already.
    pub fn failed(&self, field: &str) -> bool {
        self.errors.iter().any(|e| e.field == field)
    }

    /// Whether nothing has failed so far.
    pub fn errors_empty(&self) -> bool {
        self.errors.is_empty()
    }

    /// Finishes: `Ok(())` or every recorded error.
    pub fn finish(self) -> Result<()> {
        if self.errors.is_empty() {
            Ok(())
        } else {
            Err(Error::InvalidParams(self.errors))
        }
    }
}
