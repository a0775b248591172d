//! The one place where errors become Python exceptions.
//!
//! Tree (all in `clutch_env`, raised by every front end of the package):
//!
//! ```text
//! ClutchEnvError(Exception)
//! ├── InvalidParamsError(ClutchEnvError, ValueError)   env_core::Error::InvalidParams
//! ├── InvalidInputError(ClutchEnvError, ValueError)    env_core::Error::InvalidInput
//! ├── ParseError(ClutchEnvError, ValueError)           env_core::Error::Parse, bad option values
//! ├── InvalidTypeError(ClutchEnvError, TypeError)       an option or argument of the wrong type
//! ├── ClutchIOError(ClutchEnvError, OSError)           env_core::Error::Io
//! └── InternalError(ClutchEnvError, RuntimeError)      a Rust panic, caught before the FFI
//! ```
//!
//! One rule classifies every bad option, whichever front it reaches ([`from_serde`] and the
//! core's validation; `clutch_env._options.jsonable` for what Python alone sees): a value of
//! the wrong JSON type is `InvalidTypeError` (with the names allowed where a name is
//! expected); a number the option cannot hold, whether its Rust type refuses it (`threads=-1`),
//! it exceeds 64 bits (`2**70`), it is not finite, or validation finds it out of range
//! (`threads=5000`), is `InvalidParamsError` with its `(field, value, reason)`; an unknown name
//! (field, variant, preset) is `ParseError`, as is a parameter file that does not parse (its
//! parser reports no option path). Arguments that are not options (actions, seeds,
//! masks) are `InvalidInputError`.
//!
//! Bad input extends `ValueError` (as pydantic's `ValidationError` does), so callers may catch
//! either the package's class or the builtin one. Every message starts with the option or
//! argument it is about; `InvalidParamsError.errors` lists `(field, value, reason)` triples and
//! `InvalidInputError.field` names the argument.

use env_core::error::FieldError;
use env_core::Error;
use pyo3::exceptions::{PyException, PyOSError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};
use std::any::Any;

/// Errors of the binding: the core's, plus what only the binding can detect.
#[derive(Debug)]
pub enum BindError {
    /// An error of env-core, optionally about a named option (prefixed to its message).
    Core {
        /// The core error.
        error: Error,
        /// The option it came from, if the core does not name it.
        option: Option<&'static str>,
    },
    /// An option of the wrong type (`path` is the dotted option name).
    OptionType {
        /// Dotted option name.
        path: String,
        /// What was expected and found.
        message: String,
    },
    /// An option with a value that cannot be parsed (unknown field or variant, out of range).
    OptionValue {
        /// Dotted option name.
        path: String,
        /// Why.
        message: String,
    },
    /// A Rust panic, caught; the object is unusable afterwards.
    Panic(String),
    /// An earlier panic left the object in an unknown state.
    Poisoned,
}

impl From<Error> for BindError {
    fn from(error: Error) -> Self {
        BindError::Core {
            error,
            option: None,
        }
    }
}

impl BindError {
    /// A core error about option `option`.
    pub fn about(option: &'static str, error: Error) -> Self {
        BindError::Core {
            error,
            option: Some(option),
        }
    }

    /// The message of a caught panic payload.
    pub fn panic(payload: Box<dyn Any + Send>) -> Self {
        let msg = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        BindError::Panic(msg)
    }
}

/// A serde error with its option path, classified by the one rule of the module docs: a
/// wrong JSON type is [`BindError::OptionType`], a number outside what its Rust type holds
/// (`-1` for a count) an invalid parameter (as the validator's out-of-range values are), an
/// unknown name [`BindError::OptionValue`].
pub fn from_serde(e: serde_path_to_error::Error<serde_json::Error>) -> BindError {
    classify(e.path().to_string(), e.inner())
}

/// [`from_serde`] of an error at option path `path` (`.` for the root).
fn classify(path: String, inner: &serde_json::Error) -> BindError {
    let inner = inner.to_string();
    // serde_json appends the position in the JSON text, which the caller never wrote.
    let message = match inner.rfind(" at line ") {
        Some(k) => inner[..k].to_string(),
        None => inner,
    };
    // `invalid type: ...` and `invalid value: ...` are serde's fixed wordings for
    // `de::Error::invalid_type` and `de::Error::invalid_value`.
    if message.starts_with("invalid type") {
        return BindError::OptionType { path, message };
    }
    if let Some(rest) = message.strip_prefix("invalid value: integer `") {
        if let Some((value, expected)) = rest.split_once("`, expected ") {
            let reason = match expected {
                "usize" | "u64" => "must be an integer in [0, 2^64)".to_string(),
                "u32" => format!("must be an integer in [0, {}]", u32::MAX),
                "u16" => format!("must be an integer in [0, {}]", u16::MAX),
                "u8" => format!("must be an integer in [0, {}]", u8::MAX),
                other => format!("expected {other}"),
            };
            return BindError::from(Error::InvalidParams(vec![FieldError {
                field: path,
                value: value.to_string(),
                reason,
            }]));
        }
    }
    BindError::OptionValue { path, message }
}

/// `value` deserialised as a `T`, the option `root` (`""` for the whole configuration): every
/// error named by its option path and classified by [`from_serde`]; a value of the wrong type
/// where a name is expected (`action_mode = 1`) also lists the names allowed there.
pub fn deserialize_option<T: serde::de::DeserializeOwned>(
    value: &serde_json::Value,
    root: &str,
) -> BindResult<T> {
    let full = |path: &serde_path_to_error::Path| {
        let p = path.to_string();
        match (root, p.as_str()) {
            (r, ".") => r.to_string(),
            ("", _) => p,
            (r, _) => format!("{r}.{p}"),
        }
    };
    let e = match serde_path_to_error::deserialize::<_, T>(value) {
        Ok(t) => return Ok(t),
        Err(e) => e,
    };
    let path = full(e.path());
    let mut err = classify(path, e.inner());
    // serde's enum visitor says only `expected string or map`: ask it for the names by
    // putting a name no enum has at the same place.
    if let BindError::OptionType { message, .. } = &mut err {
        if let Some(head) = message.strip_suffix("expected string or map") {
            let mut probe = value.clone();
            if let Some(slot) = slot_at(&mut probe, e.path()) {
                *slot = serde_json::Value::String("\u{1}".into());
                if let Err(again) = serde_path_to_error::deserialize::<_, T>(&probe) {
                    let text = again.inner().to_string();
                    if let Some(k) = text.find("expected ") {
                        let names = text[k..].split(" at line ").next().unwrap_or_default();
                        *message = format!("{head}{names}");
                    }
                }
            }
        }
    }
    Err(err)
}

/// The value at a serde path inside `v`.
fn slot_at<'a>(
    v: &'a mut serde_json::Value,
    path: &serde_path_to_error::Path,
) -> Option<&'a mut serde_json::Value> {
    use serde_path_to_error::Segment;
    path.iter().try_fold(v, |v, seg| match seg {
        Segment::Seq { index } => v.get_mut(*index),
        Segment::Map { key } => v.get_mut(key.as_str()),
        Segment::Enum { .. } | Segment::Unknown => Some(v),
    })
}

struct Classes {
    base: Py<PyType>,
    invalid_params: Py<PyType>,
    invalid_input: Py<PyType>,
    parse: Py<PyType>,
    invalid_type: Py<PyType>,
    io: Py<PyType>,
    internal: Py<PyType>,
}

static CLASSES: PyOnceLock<Classes> = PyOnceLock::new();

fn new_class(
    py: Python<'_>,
    name: &str,
    bases: Vec<Bound<'_, PyType>>,
    doc: &str,
) -> PyResult<Py<PyType>> {
    let dict = PyDict::new(py);
    dict.set_item("__module__", "clutch_env")?;
    dict.set_item("__doc__", doc)?;
    // Classes with several bases (ClutchEnvError and a builtin) need `type(name, bases, dict)`;
    // `create_exception!` takes one base only.
    let class = py
        .get_type::<PyType>()
        .call1((name, PyTuple::new(py, bases)?, dict))?;
    Ok(class.cast_into::<PyType>()?.unbind())
}

fn build(py: Python<'_>) -> PyResult<Classes> {
    let base = new_class(
        py,
        "ClutchEnvError",
        vec![py.get_type::<PyException>()],
        "Base class of every error raised by clutch_env.",
    )?;
    let with = |name: &str, builtin: Bound<'_, PyType>, doc: &str| {
        new_class(py, name, vec![base.bind(py).clone(), builtin], doc)
    };
    Ok(Classes {
        invalid_params: with(
            "InvalidParamsError",
            py.get_type::<PyValueError>(),
            "Options or parameters failed validation; `errors` lists (field, value, reason).",
        )?,
        invalid_input: with(
            "InvalidInputError",
            py.get_type::<PyValueError>(),
            "An argument (actions, reset mask, seed, ...) is invalid; `field` names it.",
        )?,
        parse: with(
            "ParseError",
            py.get_type::<PyValueError>(),
            "An option value or a file could not be parsed (unknown name, bad value).",
        )?,
        invalid_type: with(
            "InvalidTypeError",
            py.get_type::<PyTypeError>(),
            "An option or argument has the wrong type.",
        )?,
        io: with(
            "ClutchIOError",
            py.get_type::<PyOSError>(),
            "A file could not be read.",
        )?,
        internal: with(
            "InternalError",
            py.get_type::<PyRuntimeError>(),
            "A bug in clutch_env (a caught Rust panic); the object that raised it is unusable.",
        )?,
        base,
    })
}

fn classes(py: Python<'_>) -> PyResult<&Classes> {
    CLASSES.get_or_try_init(py, || build(py))
}

/// Adds the exception classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let c = classes(py)?;
    for (name, class) in [
        ("ClutchEnvError", &c.base),
        ("InvalidParamsError", &c.invalid_params),
        ("InvalidInputError", &c.invalid_input),
        ("ParseError", &c.parse),
        ("InvalidTypeError", &c.invalid_type),
        ("ClutchIOError", &c.io),
        ("InternalError", &c.internal),
    ] {
        m.add(name, class.clone_ref(py))?;
    }
    Ok(())
}

fn raise(
    py: Python<'_>,
    pick: fn(&Classes) -> &Py<PyType>,
    message: String,
    attrs: &[(&str, Py<PyAny>)],
) -> PyErr {
    match classes(py) {
        Ok(c) => {
            let err = PyErr::from_type(pick(c).bind(py).clone(), message);
            let value = err.value(py);
            for (k, v) in attrs {
                // Attributes are a convenience; the message alone is complete.
                let _ = value.setattr(*k, v.clone_ref(py));
            }
            err
        }
        Err(e) => e,
    }
}

fn field_triples(py: Python<'_>, errors: &[FieldError]) -> Py<PyAny> {
    let items: Vec<(String, String, String)> = errors
        .iter()
        .map(|e| (e.field.clone(), e.value.clone(), e.reason.clone()))
        .collect();
    items
        .into_pyobject(py)
        .map(|l| l.into_any().unbind())
        .unwrap_or_else(|_| py.None())
}

fn text(py: Python<'_>, s: &str) -> Py<PyAny> {
    s.into_pyobject(py)
        .map(|o| o.into_any().unbind())
        .unwrap_or_else(|_| py.None())
}

impl BindError {
    /// The Python exception.
    pub fn into_py_err(self, py: Python<'_>) -> PyErr {
        match self {
            BindError::Core { error, option } => {
                let prefix = option.map(|o| format!("{o}: ")).unwrap_or_default();
                let message = format!("{prefix}{error}");
                match error {
                    Error::InvalidParams(errors) => raise(
                        py,
                        |c| &c.invalid_params,
                        message,
                        &[("errors", field_triples(py, &errors))],
                    ),
                    Error::InvalidInput { field, .. } => raise(
                        py,
                        |c| &c.invalid_input,
                        message,
                        &[("field", text(py, option.unwrap_or(&field)))],
                    ),
                    Error::Parse { .. } => raise(py, |c| &c.parse, message, &[]),
                    Error::Io { .. } => raise(py, |c| &c.io, message, &[]),
                }
            }
            BindError::OptionType { path, message } => raise(
                py,
                |c| &c.invalid_type,
                format!("option `{path}`: {message}"),
                &[("field", text(py, &path))],
            ),
            BindError::OptionValue { path, message } => raise(
                py,
                |c| &c.parse,
                format!("option `{path}`: {message}"),
                &[("field", text(py, &path))],
            ),
            BindError::Panic(msg) => raise(
                py,
                |c| &c.internal,
                format!("internal error (please report): {msg}"),
                &[],
            ),
            BindError::Poisoned => raise(
                py,
                |c| &c.internal,
                "this object hit an internal error earlier and cannot be used: create a new one"
                    .into(),
                &[],
            ),
        }
    }
}

/// Result of the binding's Rust-side work.
pub type BindResult<T> = std::result::Result<T, BindError>;

/// Converts a [`BindResult`] into a `PyResult`.
pub trait IntoPyResult<T> {
    /// The Python-side result.
    fn py_result(self, py: Python<'_>) -> PyResult<T>;
}

impl<T, E: Into<BindError>> IntoPyResult<T> for std::result::Result<T, E> {
    fn py_result(self, py: Python<'_>) -> PyResult<T> {
        self.map_err(|e| e.into().into_py_err(py))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> BindError {
        let de = &mut serde_json::Deserializer::from_str(text);
        let r: Result<env_core::EnvConfig, _> = serde_path_to_error::deserialize(de);
        from_serde(r.unwrap_err())
    }

    #[test]
    fn serde_errors_name_the_option() {
        match parse(r#"{"reward": {"time": "x"}}"#) {
            BindError::OptionType { path, message } => {
                assert_eq!(path, "reward.time");
                assert!(message.starts_with("invalid type"), "{message}");
                assert!(!message.contains("line"), "{message}");
            }
            other => panic!("{other:?}"),
        }
        match parse(r#"{"observation": "everything"}"#) {
            BindError::OptionValue { path, message } => {
                assert_eq!(path, "observation");
                assert!(message.contains("unknown variant"), "{message}");
            }
            other => panic!("{other:?}"),
        }
        match parse(r#"{"sensors": {"noise": 1}}"#) {
            BindError::OptionValue { path, message } => {
                assert!(path.starts_with("sensors"), "{path}");
                assert!(message.contains("unknown field `noise`"), "{message}");
            }
            other => panic!("{other:?}"),
        }
    }
}
