//! The exception classes of vdrone and the mapping of the Rust errors onto them, by variant.
//!
//! ```text
//! ValueError
//! └── VdroneError            every error vdrone raises for a bad config, input or log
//!     ├── ConfigError        a config key or value (or a component parameter) is invalid
//!     │   └── ConfigTypeError   … because it has the wrong type (also a TypeError)
//!     ├── InputError         a run-time argument or measurement is invalid
//!     └── LogError           a flight record or log cannot be read or written
//! ```
//!
//! Every class derives from `ValueError`, so `except ValueError` keeps catching everything it
//! caught before the hierarchy existed; `ConfigTypeError` is also a `TypeError`. Python type
//! mismatches of plain arguments stay the built-in `TypeError`; I/O failures stay `OSError`.
//! The classes are created once per interpreter (their `__module__` is `vdrone`, which
//! re-exports them) and added to `vdrone._vdrone` by [`register`].

use pyo3::exceptions::{
    PyFileNotFoundError, PyOSError, PyPermissionError, PyTypeError, PyValueError,
};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};
use vd_sim::SimError;

/// One exception class of vdrone.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorClass {
    /// `VdroneError(ValueError)`: the base class.
    Vdrone,
    /// `ConfigError(VdroneError)`: an invalid config key/value or component parameter.
    Config,
    /// `ConfigTypeError(ConfigError, TypeError)`: a config value of the wrong type.
    ConfigType,
    /// `InputError(VdroneError)`: an invalid run-time argument or measurement.
    Input,
    /// `LogError(VdroneError)`: a flight record or log that cannot be read or written.
    Log,
}

static CLASSES: [PyOnceLock<Py<PyType>>; 5] = [
    PyOnceLock::new(),
    PyOnceLock::new(),
    PyOnceLock::new(),
    PyOnceLock::new(),
    PyOnceLock::new(),
];

impl ErrorClass {
    /// Every class, base first.
    pub const ALL: [Self; 5] = [
        Self::Vdrone,
        Self::Config,
        Self::ConfigType,
        Self::Input,
        Self::Log,
    ];

    /// The Python name of the class.
    pub fn name(self) -> &'static str {
        match self {
            Self::Vdrone => "VdroneError",
            Self::Config => "ConfigError",
            Self::ConfigType => "ConfigTypeError",
            Self::Input => "InputError",
            Self::Log => "LogError",
        }
    }

    fn doc(self) -> &'static str {
        match self {
            Self::Vdrone => {
                "Base of every error vdrone raises for a bad config, input or log (a ValueError)."
            }
            Self::Config => {
                "A config key or value, or a component parameter, is invalid; the message names \
                 the key path and the value."
            }
            Self::ConfigType => {
                "A config value has the wrong type (also a TypeError); the message names the key \
                 path."
            }
            Self::Input => {
                "A run-time argument or measurement is invalid (non-finite, wrong shape, bad time \
                 step, missing measurement, singular state); the message names it and its value."
            }
            Self::Log => "A flight record or log cannot be read or written.",
        }
    }

    fn bases<'py>(self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        match self {
            Self::Vdrone => PyTuple::new(py, [py.get_type::<PyValueError>()]),
            Self::Config | Self::Input | Self::Log => {
                PyTuple::new(py, [Self::Vdrone.type_object(py)?])
            }
            Self::ConfigType => PyTuple::new(
                py,
                [Self::Config.type_object(py)?, py.get_type::<PyTypeError>()],
            ),
        }
    }

    /// The Python class (created on first use).
    pub fn type_object(self, py: Python<'_>) -> PyResult<Bound<'_, PyType>> {
        let cell = &CLASSES[self as usize];
        let ty = cell.get_or_try_init(py, || -> PyResult<Py<PyType>> {
            let namespace = PyDict::new(py);
            namespace.set_item("__module__", "vdrone")?;
            namespace.set_item("__doc__", self.doc())?;
            let ty = py
                .get_type::<PyType>()
                .call1((self.name(), self.bases(py)?, namespace))?
                .cast_into::<PyType>()?;
            Ok(ty.unbind())
        })?;
        Ok(ty.bind(py).clone())
    }

    /// An error of this class with `message`.
    pub fn err(self, message: impl Into<String>) -> PyErr {
        let message = message.into();
        Python::attach(|py| match self.type_object(py) {
            Ok(ty) => PyErr::from_type(ty, message),
            Err(_) => PyValueError::new_err(message),
        })
    }
}

/// Adds every class to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    for class in ErrorClass::ALL {
        m.add(class.name(), class.type_object(m.py())?)?;
    }
    Ok(())
}

/// The class of a core error: a rejected parameter is a config error, everything else an input.
pub fn core_class(e: &vd_core::Error) -> ErrorClass {
    use vd_core::Error as E;
    match e {
        E::InvalidParameter { .. } => ErrorClass::Config,
        E::NonFinite { .. }
        | E::InvalidTimeStep { .. }
        | E::MissingMeasurement { .. }
        | E::NotUnitQuaternion { .. }
        | E::SingularAttitudeReference { .. }
        | E::StaleState { .. } => ErrorClass::Input,
    }
}

/// `serde`'s messages are its only discriminator between a wrong type and a wrong value
/// (`serde_json::Error` has no kind for it): `invalid type: …` / `invalid length …` are type
/// errors.
pub fn is_type_mismatch(serde_message: &str) -> bool {
    serde_message.starts_with("invalid type") || serde_message.starts_with("invalid length")
}

/// Maps a core error onto its class (see [`core_class`]).
pub fn core_err(e: vd_core::Error) -> PyErr {
    core_class(&e).err(e.to_string())
}

/// Maps a simulator error by variant: config → `ConfigError` (`ConfigTypeError` for a type
/// mismatch while parsing), run-time input → `InputError`, I/O → `OSError`, core → as
/// [`core_err`].
pub fn sim_err(e: SimError) -> PyErr {
    let class = match &e {
        SimError::InvalidConfig { .. } | SimError::SerializeConfig { .. } => ErrorClass::Config,
        SimError::ParseConfig { message, .. } if is_type_mismatch(message) => {
            ErrorClass::ConfigType
        }
        SimError::ParseConfig { .. } => ErrorClass::Config,
        SimError::InvalidInput { .. } => ErrorClass::Input,
        SimError::Core(core) => core_class(core),
        SimError::Io(io) => {
            return match io.kind() {
                std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(e.to_string()),
                std::io::ErrorKind::PermissionDenied => PyPermissionError::new_err(e.to_string()),
                _ => PyOSError::new_err(e.to_string()),
            };
        }
    };
    class.err(e.to_string())
}

/// An `InputError` naming an invalid argument.
pub fn input_err(message: impl Into<String>) -> PyErr {
    ErrorClass::Input.err(message)
}

/// Prefixes an error message with a context such as `sample 12`, keeping the error's class.
pub fn with_context(py: Python<'_>, err: PyErr, context: &str) -> PyErr {
    let message = format!("{context}: {}", err.value(py));
    PyErr::from_type(err.get_type(py), message)
}

#[cfg(test)]
mod tests {
    use super::*;
    use vd_core::Error as E;

    #[test]
    fn core_variants_map_to_their_class() {
        let invalid = E::InvalidParameter {
            field: "vdo.gain",
            value: -1.0,
            expected: vd_core::check::Expected::Positive,
        };
        assert_eq!(core_class(&invalid), ErrorClass::Config);
        for e in [
            E::NonFinite { field: "velocity" },
            E::InvalidTimeStep { dt: 0.0 },
            E::MissingMeasurement {
                field: "bus_voltage",
            },
            E::NotUnitQuaternion { norm: 2.0 },
            E::SingularAttitudeReference {
                cause: vd_core::Singularity::FreeFall,
            },
            E::StaleState { repeats: 1 },
        ] {
            assert_eq!(core_class(&e), ErrorClass::Input, "{e}");
        }
    }

    #[test]
    fn serde_type_mismatches_are_recognised() {
        assert!(is_type_mismatch("invalid type: string \"x\", expected f64"));
        assert!(is_type_mismatch(
            "invalid length 2, expected an array of length 3"
        ));
        assert!(!is_type_mismatch("unknown field `durration`"));
        let names: Vec<&str> = ErrorClass::ALL.iter().map(|c| c.name()).collect();
        assert_eq!(
            names,
            [
                "VdroneError",
                "ConfigError",
                "ConfigTypeError",
                "InputError",
                "LogError"
            ]
        );
    }
}
