//! TOML in and out for every config section of vd-sim, and the key-path errors: [`Key`] names a
//! failed [`vd_core::check`] with its TOML key path ([`SimError::InvalidConfig`]), [`parse_toml`]
//! reads any section with errors naming the key (and the line), [`check_shape`] refuses arrays
//! of the wrong length and tables given by position, [`to_toml_string`] writes one.
//!
//! A leaf module: the plant's sections (`crate::plant::config`), the controller's, the
//! scenario's and the whole document (`crate::config`) all use it.

use serde::Serialize;
use vd_core::check::Checked;

use crate::error::{Result, SimError};

/// Names a failed [`vd_core::check`] with its TOML key path, as [`SimError::InvalidConfig`].
pub trait Key {
    /// `Ok(())`, or the config error for the key `path` (e.g. `battery.rc_branches[0].r`).
    fn key(self, path: &str) -> Result<()>;
}

impl Key for Checked {
    fn key(self, path: &str) -> Result<()> {
        self.map_err(|v| SimError::invalid_config(path, v.value, v.expected.to_string()))
    }
}

/// Every component of the 3-vector at `path` is finite (errors name `path[i]`).
pub(crate) fn finite_vec3(path: &str, v: &[f64; 3]) -> Result<()> {
    for (i, x) in v.iter().enumerate() {
        vd_core::check::finite(*x).key(&format!("{path}[{i}]"))?;
    }
    Ok(())
}

/// Deserialises any config type from TOML with errors that name the key path
/// (unknown keys are reported as `section.key`). Does not validate.
///
/// Shapes are exact ([`check_shape`]): an array longer than its field (`step = [1, 0, 0, 9]`
/// for a 3-vector) or a table given as an array (`battery = [1, 2.0]`) is an error naming the key,
/// never truncated or filled by position.
pub fn parse_toml<T: serde::de::DeserializeOwned + Serialize>(text: &str) -> Result<T> {
    let de = toml::Deserializer::parse(text).map_err(|e| toml_error(text, &e))?;
    let value: T = serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let message = one_line(inner.message());
        let message = match inner.span() {
            Some(span) => format!("{message} (line {})", line_of(text, span.start)),
            None => message,
        };
        SimError::ParseConfig { path, message }
    })?;
    let document: toml::Table = text.parse().map_err(|e| toml_error(text, &e))?;
    let document = serde_json::to_value(document).map_err(|e| SimError::ParseConfig {
        path: ".".into(),
        message: one_line(&e.to_string()),
    })?;
    check_shape(&document, &value)?;
    Ok(value)
}

/// Checks that a config document as given (`document`, a TOML or JSON tree) has the shape of the
/// config it deserialised to (`parsed`, serialised back): every array as long as the field it
/// fills (serde fills a fixed-size array from the first elements and ignores the rest) and every
/// table given as a table (serde fills a struct from an array by position). Keys absent from
/// `parsed` (an unknown key is already an error) and scalars are not compared.
///
/// Errors are [`SimError::ParseConfig`] naming the key path (`scenario.step`,
/// `battery.ocv_table[2]`) and the length or type found.
pub fn check_shape<T: Serialize>(document: &serde_json::Value, parsed: &T) -> Result<()> {
    let parsed = serde_json::to_value(parsed).map_err(|e| SimError::SerializeConfig {
        message: one_line(&e.to_string()),
    })?;
    shape_at(document, &parsed, &mut String::new())
}

fn shape_at(
    given: &serde_json::Value,
    parsed: &serde_json::Value,
    path: &mut String,
) -> Result<()> {
    use serde_json::Value;
    let error = |path: &str, message: String| SimError::ParseConfig {
        path: if path.is_empty() {
            ".".into()
        } else {
            path.to_string()
        },
        message,
    };
    match (given, parsed) {
        (Value::Object(g), Value::Object(p)) => {
            for (key, value) in g {
                if let Some(expected) = p.get(key) {
                    let len = path.len();
                    if !path.is_empty() {
                        path.push('.');
                    }
                    path.push_str(key);
                    shape_at(value, expected, path)?;
                    path.truncate(len);
                }
            }
            Ok(())
        }
        (Value::Array(g), Value::Object(_)) => Err(error(
            path,
            format!(
                "expected a table, found an array of {} value(s) (tables are never filled by position)",
                g.len()
            ),
        )),
        (Value::Array(g), Value::Array(p)) => {
            if g.len() != p.len() {
                return Err(error(
                    path,
                    format!(
                        "expected an array of exactly {} value(s), found {}",
                        p.len(),
                        g.len()
                    ),
                ));
            }
            for (i, (value, expected)) in g.iter().zip(p).enumerate() {
                let len = path.len();
                path.push_str(&format!("[{i}]"));
                shape_at(value, expected, path)?;
                path.truncate(len);
            }
            Ok(())
        }
        _ => Ok(()),
    }
}

/// Largest config file [`read_config_file`] reads (bytes): a config is a few kB; anything bigger
/// is a mistake.
pub const MAX_CONFIG_BYTES: u64 = 1 << 20;

/// The text of the config file `path`, by the one rule of `vd-sim --config` and of
/// `vdrone.Config.from_file`: a regular file (a FIFO or a device would block or never end; its
/// type is checked before it is opened) of at most [`MAX_CONFIG_BYTES`], with at least one key (an
/// empty file, or one of comments only, would otherwise silently fly the defaults, e.g. after a
/// failed `vd-sim preset paper > file`). Errors name the file: [`SimError::Io`] if it cannot be
/// read, [`SimError::ParseConfig`] (path `.`) for the rest.
pub fn read_config_file(path: &std::path::Path) -> Result<String> {
    let shown = path.display();
    let refuse = |message: String| SimError::ParseConfig {
        path: ".".into(),
        message,
    };
    let io = |e: std::io::Error| {
        SimError::Io(std::io::Error::new(
            e.kind(),
            format!("cannot read config file `{shown}`: {e}"),
        ))
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_file() {
        return Err(refuse(format!(
            "config file `{shown}` is not a regular file"
        )));
    }
    if meta.len() > MAX_CONFIG_BYTES {
        return Err(refuse(format!(
            "config file `{shown}` is {} bytes (expected at most {MAX_CONFIG_BYTES})",
            meta.len()
        )));
    }
    let text = std::fs::read_to_string(path).map_err(io)?;
    let keys = text.parse::<toml::Table>().map_or(1, |table| table.len());
    if keys == 0 {
        return Err(refuse(format!(
            "config file `{shown}` is empty (no keys); use a preset for a built-in config"
        )));
    }
    Ok(text)
}

/// Serialises any config type as pretty TOML.
pub fn to_toml_string<T: Serialize>(value: &T) -> Result<String> {
    toml::to_string(value).map_err(|e| SimError::SerializeConfig {
        message: one_line(&e.to_string()),
    })
}

/// A TOML syntax error (a duplicate key, a bad value): the message with the text it points at
/// (the key, for a duplicate) and its line.
fn toml_error(text: &str, e: &toml::de::Error) -> SimError {
    let mut message = one_line(e.message());
    if let Some(span) = e.span() {
        let found = text
            .get(span.clone())
            .map(|s| one_line(s.lines().next().unwrap_or("")))
            .unwrap_or_default();
        if !found.is_empty() && !message.contains(&found) {
            let shown: String = found.chars().take(60).collect();
            message = format!("{message}: `{shown}`");
        }
        message = format!("{message} (line {})", line_of(text, span.start));
    }
    SimError::ParseConfig {
        path: ".".into(),
        message,
    }
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn line_of(text: &str, offset: usize) -> usize {
    text.get(..offset)
        .map(|s| s.matches('\n').count() + 1)
        .unwrap_or(0)
}
