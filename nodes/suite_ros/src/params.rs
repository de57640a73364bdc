//! ROS 2 parameter files (`node: ros__parameters: {...}`, with `/**` and `/**/name` wildcards
//! and namespaced keys), `-p` overrides, and typed, validated access that names the parameter
//! in every error. Nested maps become dotted names, as rclcpp flattens them.

use std::collections::BTreeMap;
use std::fmt;

use ros2_client::ParameterValue;
use serde_yaml::Value;

#[derive(Debug, Clone, PartialEq)]
pub struct ParamError(pub String);

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ParamError {}

/// A parameter of three finite values (x, y, z) as a vector, or the error naming it.
pub fn vector3(name: &str, v: &[f64]) -> Result<nalgebra::Vector3<f64>, ParamError> {
    match v {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok(nalgebra::Vector3::new(*x, *y, *z)),
        _ => Err(ParamError(format!("parameter '{name}' needs 3 finite values, got {v:?}"))),
    }
}

/// The parameters of one node, and the record of what the node read (declared to ROS).
#[derive(Debug, Clone, Default)]
pub struct Params {
    values: BTreeMap<String, ParameterValue>,
    declared: BTreeMap<String, ParameterValue>,
}

fn from_yaml(v: &Value) -> Option<ParameterValue> {
    Some(match v {
        Value::Bool(b) => ParameterValue::Boolean(*b),
        Value::Number(n) if n.is_i64() => ParameterValue::Integer(n.as_i64()?),
        Value::Number(n) => ParameterValue::Double(n.as_f64()?),
        Value::String(s) => ParameterValue::String(s.clone()),
        Value::Sequence(items) if items.is_empty() => ParameterValue::StringArray(vec![]),
        Value::Sequence(items) => {
            if items.iter().all(|i| i.is_bool()) {
                ParameterValue::BooleanArray(items.iter().filter_map(Value::as_bool).collect())
            } else if items.iter().all(|i| i.as_i64().is_some()) {
                ParameterValue::IntegerArray(items.iter().filter_map(Value::as_i64).collect())
            } else if items.iter().all(|i| i.as_f64().is_some()) {
                ParameterValue::DoubleArray(items.iter().filter_map(Value::as_f64).collect())
            } else if items.iter().all(|i| i.is_string()) {
                ParameterValue::StringArray(items.iter().filter_map(|i| i.as_str().map(String::from)).collect())
            } else {
                return None;
            }
        }
        _ => return None,
    })
}

fn flatten(prefix: &str, v: &Value, out: &mut BTreeMap<String, ParameterValue>, file: &str) -> Result<(), ParamError> {
    match v {
        Value::Mapping(m) => {
            for (k, v) in m {
                let k = k.as_str().ok_or_else(|| ParamError(format!("{file}: parameter names must be strings")))?;
                let name = if prefix.is_empty() { k.to_string() } else { format!("{prefix}.{k}") };
                flatten(&name, v, out, file)?;
            }
            Ok(())
        }
        other => {
            let pv = from_yaml(other).ok_or_else(|| {
                ParamError(format!("{file}: parameter '{prefix}' has an unsupported value {other:?}"))
            })?;
            out.insert(prefix.to_string(), pv);
            Ok(())
        }
    }
}

/// Does a parameter-file key select the node `fqn` (e.g. `/arm/kinematic_controller`)?
fn key_matches(key: &str, fqn: &str, base: &str) -> bool {
    let key = key.trim_end_matches('/');
    key == "/**"
        || key == "**"
        || key == fqn
        || key == fqn.trim_start_matches('/')
        || key == base
        || key.strip_prefix("/**/").is_some_and(|k| k == base)
        || key.strip_prefix("**/").is_some_and(|k| k == base)
}

impl Params {
    /// Loads every file in order (later files and then `-p` overrides win) for node `fqn`.
    pub fn load(files: &[String], overrides: &[(String, String)], fqn: &str) -> Result<Params, ParamError> {
        let base = fqn.rsplit('/').next().unwrap_or(fqn);
        let mut values = BTreeMap::new();
        for file in files {
            let text = std::fs::read_to_string(file)
                .map_err(|e| ParamError(format!("cannot read parameter file {file}: {e}")))?;
            let doc: Value = serde_yaml::from_str(&text)
                .map_err(|e| ParamError(format!("parameter file {file} is not valid YAML: {e}")))?;
            let Value::Mapping(top) = doc else {
                return Err(ParamError(format!("parameter file {file}: expected a mapping of node names")));
            };
            // Wildcards first, then the exact node entry, so the specific one wins.
            let mut entries: Vec<(&str, &Value)> = top
                .iter()
                .filter_map(|(k, v)| k.as_str().map(|k| (k, v)))
                .filter(|(k, _)| key_matches(k, fqn, base))
                .collect();
            entries.sort_by_key(|(k, _)| !k.contains("**"));
            for (k, v) in entries {
                let params = v
                    .get("ros__parameters")
                    .ok_or_else(|| ParamError(format!("parameter file {file}: '{k}' has no ros__parameters")))?;
                flatten("", params, &mut values, file)?;
            }
        }
        for (name, raw) in overrides {
            let v: Value = serde_yaml::from_str(raw).map_err(|e| ParamError(format!("-p {name}:={raw}: {e}")))?;
            let pv = from_yaml(&v).ok_or_else(|| ParamError(format!("-p {name}:={raw}: unsupported value")))?;
            values.insert(name.clone(), pv);
        }
        Ok(Params { values, declared: BTreeMap::new() })
    }

    pub fn from_values(values: impl IntoIterator<Item = (String, ParameterValue)>) -> Params {
        Params { values: values.into_iter().collect(), declared: BTreeMap::new() }
    }

    /// Every parameter the node read, with its effective value, for declaring to ROS.
    pub fn declared(&self) -> &BTreeMap<String, ParameterValue> {
        &self.declared
    }

    /// Names given in files or `-p` that the node never read (likely typos).
    pub fn unused(&self) -> Vec<&str> {
        self.values.keys().filter(|k| !self.declared.contains_key(*k)).map(String::as_str).collect()
    }

    /// Forgets `name` if it was given: a parameter under `/**` meant for other nodes of the
    /// suite, neither used nor a typo here.
    pub fn forget(&mut self, name: &str) {
        self.values.remove(name);
    }

    /// Forgets every given parameter under `prefix` (e.g. "goal."); returns their names.
    pub fn forget_under(&mut self, prefix: &str) -> Vec<String> {
        let mut names: Vec<String> = self.values.keys().filter(|k| k.starts_with(prefix)).cloned().collect();
        names.sort();
        for n in &names {
            self.values.remove(n);
        }
        names
    }

    fn take(&mut self, name: &str, default: ParameterValue) -> ParameterValue {
        let v = self.values.get(name).cloned().unwrap_or(default);
        self.declared.insert(name.to_string(), v.clone());
        v
    }

    pub fn f64(&mut self, name: &str, default: f64) -> Result<f64, ParamError> {
        match self.take(name, ParameterValue::Double(default)) {
            ParameterValue::Double(v) if v.is_finite() => Ok(v),
            ParameterValue::Integer(i) => {
                self.declared.insert(name.to_string(), ParameterValue::Double(i as f64));
                Ok(i as f64)
            }
            other => Err(ParamError(format!("parameter '{name}' must be a finite number, got {other:?}"))),
        }
    }

    /// A number with `check` (a description of the valid range and its predicate).
    pub fn f64_where(
        &mut self,
        name: &str,
        default: f64,
        what: &str,
        ok: impl Fn(f64) -> bool,
    ) -> Result<f64, ParamError> {
        let v = self.f64(name, default)?;
        if ok(v) {
            Ok(v)
        } else {
            Err(ParamError(format!("parameter '{name}' must be {what}, got {v}")))
        }
    }

    pub fn bool(&mut self, name: &str, default: bool) -> Result<bool, ParamError> {
        match self.take(name, ParameterValue::Boolean(default)) {
            ParameterValue::Boolean(b) => Ok(b),
            other => Err(ParamError(format!("parameter '{name}' must be true or false, got {other:?}"))),
        }
    }

    pub fn string(&mut self, name: &str, default: &str) -> Result<String, ParamError> {
        match self.take(name, ParameterValue::String(default.to_string())) {
            ParameterValue::String(s) => Ok(s),
            other => Err(ParamError(format!("parameter '{name}' must be a string, got {other:?}"))),
        }
    }

    /// One of `choices`.
    pub fn choice(&mut self, name: &str, default: &str, choices: &[&str]) -> Result<String, ParamError> {
        let s = self.string(name, default)?;
        if choices.contains(&s.as_str()) {
            Ok(s)
        } else {
            Err(ParamError(format!("parameter '{name}' must be one of {choices:?}, got '{s}'")))
        }
    }

    pub fn f64_array(&mut self, name: &str, default: &[f64]) -> Result<Vec<f64>, ParamError> {
        let v = match self.take(name, ParameterValue::DoubleArray(default.to_vec())) {
            ParameterValue::DoubleArray(v) => v,
            ParameterValue::IntegerArray(v) => v.into_iter().map(|i| i as f64).collect(),
            ParameterValue::StringArray(v) if v.is_empty() => vec![],
            other => return Err(ParamError(format!("parameter '{name}' must be a list of numbers, got {other:?}"))),
        };
        if v.iter().any(|x| !x.is_finite()) {
            return Err(ParamError(format!("parameter '{name}' has a non-finite entry")));
        }
        self.declared.insert(name.to_string(), ParameterValue::DoubleArray(v.clone()));
        Ok(v)
    }
}

impl Params {
    /// A single number or a list of numbers (a per-joint value before its length is known).
    pub fn f64_or_array(&mut self, name: &str, default: f64) -> Result<Vec<f64>, ParamError> {
        match self.values.get(name) {
            Some(ParameterValue::DoubleArray(_)) | Some(ParameterValue::IntegerArray(_)) => self.f64_array(name, &[]),
            _ => Ok(vec![self.f64(name, default)?]),
        }
    }
}

/// `type<TAB>value` of a parameter value, in ROS 2's type names.
pub fn describe(v: &ParameterValue) -> String {
    match v {
        ParameterValue::Boolean(b) => format!("bool\t{b}"),
        ParameterValue::Integer(i) => format!("integer\t{i}"),
        ParameterValue::Double(d) => format!("double\t{d}"),
        ParameterValue::String(s) => format!("string\t{s}"),
        ParameterValue::DoubleArray(a) => format!("double[]\t{a:?}"),
        ParameterValue::IntegerArray(a) => format!("integer[]\t{a:?}"),
        ParameterValue::StringArray(a) => format!("string[]\t{a:?}"),
        other => format!("other\t{other:?}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_wildcards_overrides_and_errors() {
        let dir = std::env::temp_dir().join(format!("params-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("p.yaml");
        std::fs::write(&f, "/**:\n  ros__parameters:\n    robot: panda\n    rate_hz: 1000\n    gain: 1.5\n/arm/ctl:\n  ros__parameters:\n    gain: 2.0\n    criterion:\n      manipulability: 20.0\n    target: [1, 2.5]\nother:\n  ros__parameters:\n    gain: 9.0\n").unwrap();
        let files = vec![f.to_string_lossy().to_string()];
        let mut p = Params::load(&files, &[("rate_hz".into(), "500".into())], "/arm/ctl").unwrap();
        assert_eq!(p.string("robot", "x").unwrap(), "panda");
        assert_eq!(p.f64("gain", 0.0).unwrap(), 2.0);
        assert_eq!(p.f64("rate_hz", 0.0).unwrap(), 500.0);
        assert_eq!(p.f64("criterion.manipulability", 0.0).unwrap(), 20.0);
        assert_eq!(p.f64_array("target", &[]).unwrap(), vec![1.0, 2.5]);
        assert_eq!(p.f64("absent", 3.0).unwrap(), 3.0);
        assert!(p.f64_where("gain", 0.0, "< 1", |v| v < 1.0).unwrap_err().to_string().contains("'gain'"));
        assert!(p.bool("robot", false).unwrap_err().to_string().contains("'robot'"));
        std::fs::write(&f, "/**: [unclosed").unwrap();
        assert!(Params::load(&files, &[], "/ctl").unwrap_err().to_string().contains("not valid YAML"));
        assert!(Params::load(&["/no/such.yaml".into()], &[], "/ctl")
            .unwrap_err()
            .to_string()
            .contains("/no/such.yaml"));
    }
}
