//! Parameters declared once, as generate_parameter_library does for rclcpp: a typed struct
//! whose fields carry the ROS name, the default, the description (the field's doc comment) and
//! the valid range. From the one declaration come the reading and checking of parameter files
//! and `-p` overrides, `--list-parameters`, the parameter tables of docs/parameters.md (tests/docs.rs), and
//! the values declared to ROS. Rules across fields go in a `validate` method beside it.
//!
//! ```ignore
//! suite_ros::parameters! {
//!     pub struct Example {
//!         /// Loop rate (Hz).
//!         rate_hz: f64 = 1000.0, "rate_hz", "in (0, 10000]", |v| v > 0.0 && v <= 10000.0;
//!         /// Joint gains, one value for all joints or one each.
//!         gain: PerJoint = 1.0, "control.gain";
//!     }
//! }
//! ```

pub use ros2_client::ParameterValue;
use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::params::{describe, ParamError, Params};

/// A declared parameter struct (written by [`parameters!`](crate::parameters)).
pub trait Declared: Sized + Default + 'static {
    /// Every parameter of the struct, in declaration order.
    fn declarations() -> Vec<Declaration>;
    /// Reads every field from the parameter store, checking each against its range.
    fn read(p: &mut Params) -> Result<Self, ParamError>;
    /// Sets field `name` from a value set at run time, with the same checks as at start-up;
    /// `Ok(false)` when the struct has no such parameter. Read-only fields are refused.
    fn apply(&mut self, name: &str, value: &ParameterValue) -> Result<bool, ParamError>;

    /// Applies the values set at run time (already accepted by the node's validator), logging
    /// each; true when one of them is this struct's, so the node reconfigures its logic.
    fn apply_changes(&mut self, changes: Vec<(String, ParameterValue)>) -> bool {
        let mut applied = false;
        for (name, value) in changes {
            match self.apply(&name, &value) {
                Ok(true) => {
                    log::info!("parameter '{name}' set to {value:?}");
                    applied = true;
                }
                Ok(false) => {}
                Err(e) => log::error!("{e}"),
            }
        }
        applied
    }
}

/// A parameter that may change while the node runs (`ros2 param set`): the node takes the new
/// value on its next cycle. Every other parameter is read-only after start-up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Live<T>(pub T);

impl From<f64> for Live<f64> {
    fn from(v: f64) -> Live<f64> {
        Live(v)
    }
}

impl From<Vec<f64>> for Live<Vec<f64>> {
    fn from(v: Vec<f64>) -> Live<Vec<f64>> {
        Live(v)
    }
}

impl From<bool> for Live<bool> {
    fn from(v: bool) -> Live<bool> {
        Live(v)
    }
}

impl<T: ParamType> ParamType for Live<T> {
    const ROS_TYPE: &'static str = T::ROS_TYPE;
    const LIVE: bool = true;
    fn read(p: &mut Params, name: &str, default: &Self) -> Result<Self, ParamError> {
        T::read(p, name, &default.0).map(Live)
    }
    fn value(&self) -> ParameterValue {
        self.0.value()
    }
    fn numbers(&self) -> Vec<f64> {
        self.0.numbers()
    }
}

/// Reads one value set at run time as type `T`, with the start-up checks of `range`.
pub fn read_one<T: ParamType>(
    name: &str,
    value: &ParameterValue,
    default: &T,
    check: impl FnOnce(&T) -> Result<(), ParamError>,
) -> Result<T, ParamError> {
    if !T::LIVE {
        return Err(ParamError(format!("parameter '{name}' is read-only: it is taken at start-up only")));
    }
    let mut p = Params::from_values([(name.to_string(), value.clone())]);
    let v = T::read(&mut p, name, default)?;
    check(&v)?;
    Ok(v)
}

/// What one parameter is, for `--list-parameters`, the docs' tables and ROS.
#[derive(Debug, Clone, PartialEq)]
pub struct Declaration {
    /// The ROS name (dotted for nested YAML maps, as rclcpp flattens them).
    pub name: &'static str,
    pub ros_type: &'static str,
    /// The default, as the node prints it.
    pub default: String,
    pub description: String,
    /// The valid range in words ("> 0 (s)"), empty when any value of the type is valid.
    pub range: &'static str,
    /// Taken at start-up only (not [`Live`]).
    pub read_only: bool,
}

impl Declaration {
    /// One line of `--list-parameters`: name, type, default, range, description, and `live`
    /// or `read-only` (tab-separated).
    pub fn line(&self) -> String {
        let access = if self.read_only { "read-only" } else { "live" };
        format!("{}\t{}\t{}\t{}\t{}\t{access}", self.name, self.ros_type, self.default, self.range, self.description)
    }
}

/// A parameter's Rust type: how it is read from the parameter store and shown.
pub trait ParamType: Sized {
    /// ROS 2's name of the type (what `ros2 param describe` shows).
    const ROS_TYPE: &'static str;
    /// May change at run time ([`Live`]).
    const LIVE: bool = false;
    fn read(p: &mut Params, name: &str, default: &Self) -> Result<Self, ParamError>;
    fn value(&self) -> ParameterValue;
    /// The numbers a range check applies to (none for strings, booleans and choices).
    fn numbers(&self) -> Vec<f64> {
        Vec::new()
    }
}

impl ParamType for f64 {
    const ROS_TYPE: &'static str = "double";
    fn read(p: &mut Params, name: &str, default: &Self) -> Result<Self, ParamError> {
        p.f64(name, *default)
    }
    fn value(&self) -> ParameterValue {
        ParameterValue::Double(*self)
    }
    fn numbers(&self) -> Vec<f64> {
        vec![*self]
    }
}

impl ParamType for bool {
    const ROS_TYPE: &'static str = "bool";
    fn read(p: &mut Params, name: &str, default: &Self) -> Result<Self, ParamError> {
        p.bool(name, *default)
    }
    fn value(&self) -> ParameterValue {
        ParameterValue::Boolean(*self)
    }
}

impl ParamType for String {
    const ROS_TYPE: &'static str = "string";
    fn read(p: &mut Params, name: &str, default: &Self) -> Result<Self, ParamError> {
        p.string(name, default)
    }
    fn value(&self) -> ParameterValue {
        ParameterValue::String(self.clone())
    }
}

impl ParamType for Vec<f64> {
    const ROS_TYPE: &'static str = "double[]";
    fn read(p: &mut Params, name: &str, default: &Self) -> Result<Self, ParamError> {
        p.f64_array(name, default)
    }
    fn value(&self) -> ParameterValue {
        ParameterValue::DoubleArray(self.clone())
    }
    fn numbers(&self) -> Vec<f64> {
        self.clone()
    }
}

/// A per-joint number: one value for every joint, or a list with one per joint (the length
/// is checked against the model by [`PerJoint::resolve`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PerJoint(pub Vec<f64>);

impl From<f64> for PerJoint {
    fn from(v: f64) -> PerJoint {
        PerJoint(vec![v])
    }
}

impl PerJoint {
    /// One value per joint of an `n`-joint model.
    pub fn resolve(&self, name: &str, n: usize) -> Result<Vec<f64>, ParamError> {
        match self.0.len() {
            1 => Ok(vec![self.0[0]; n]),
            k if k == n => Ok(self.0.clone()),
            k => Err(ParamError(format!("parameter '{name}' needs 1 or {n} values, got {k}"))),
        }
    }
}

impl ParamType for PerJoint {
    const ROS_TYPE: &'static str = "double or double[]";
    fn read(p: &mut Params, name: &str, default: &Self) -> Result<Self, ParamError> {
        Ok(PerJoint(p.f64_or_array(name, default.0[0])?))
    }
    fn value(&self) -> ParameterValue {
        if self.0.len() == 1 {
            ParameterValue::Double(self.0[0])
        } else {
            ParameterValue::DoubleArray(self.0.clone())
        }
    }
    fn numbers(&self) -> Vec<f64> {
        self.0.clone()
    }
}

/// A choice among an enum's snake_case names, read through the enum's own serde
/// `Deserialize` (so the names are written once, on the enum).
pub trait Choice: Serialize + DeserializeOwned {}

/// The name of a choice value.
pub fn choice_name<T: Choice>(v: &T) -> String {
    match serde_yaml::to_value(v) {
        Ok(serde_yaml::Value::String(s)) => s,
        _ => String::new(),
    }
}

pub fn read_choice<T: Choice>(p: &mut Params, name: &str, default: &T) -> Result<T, ParamError> {
    let s = p.string(name, &choice_name(default))?;
    serde_yaml::from_value(serde_yaml::Value::String(s.clone()))
        .map_err(|e| ParamError(format!("parameter '{name}' is '{s}': {e}")))
}

/// Implements [`ParamType`] for enums that are [`Choice`]s.
#[macro_export]
macro_rules! choice_parameter {
    ($($t:ty),* $(,)?) => {$(
        impl $crate::declare::Choice for $t {}
        impl $crate::declare::ParamType for $t {
            const ROS_TYPE: &'static str = "string";
            fn read(p: &mut $crate::Params, name: &str, default: &Self) -> Result<Self, $crate::ParamError> {
                $crate::declare::read_choice(p, name, default)
            }
            fn value(&self) -> $crate::declare::ParameterValue {
                $crate::declare::ParameterValue::String($crate::declare::choice_name(self))
            }
        }
    )*};
}

/// Checks every number of `v` with `ok`, naming the parameter and its range on failure.
pub fn check<T: ParamType>(v: &T, name: &str, range: &str, ok: impl Fn(f64) -> bool) -> Result<(), ParamError> {
    match v.numbers().into_iter().find(|x| !ok(*x)) {
        Some(bad) => Err(ParamError(format!("parameter '{name}' must be {range}, got {bad}"))),
        None => Ok(()),
    }
}

/// The default shown for a value.
pub fn shown(v: &ParameterValue) -> String {
    describe(v).split_once('\t').map_or(String::new(), |(_, value)| value.to_string())
}

/// Joins the lines of a doc comment into one description.
pub fn description(lines: &[&str]) -> String {
    lines.iter().map(|l| l.trim()).collect::<Vec<_>>().join(" ")
}

/// Declares a parameter struct; see the module documentation.
#[macro_export]
macro_rules! parameters {
    (
        $(#[doc = $sdoc:literal])*
        $vis:vis struct $name:ident {
            $(
                $(#[doc = $doc:literal])*
                $field:ident : $ty:ty = $default:expr, $ros:literal $(, $range:literal, $ok:expr)? ;
            )*
        }
    ) => {
        $(#[doc = $sdoc])*
        #[derive(Debug, Clone, PartialEq)]
        $vis struct $name {
            $( $(#[doc = $doc])* pub $field: $ty, )*
        }

        impl Default for $name {
            fn default() -> Self {
                $name { $( $field: <$ty>::from($default), )* }
            }
        }

        impl $crate::declare::Declared for $name {
            fn declarations() -> Vec<$crate::declare::Declaration> {
                let d = Self::default();
                vec![$(
                    $crate::declare::Declaration {
                        name: $ros,
                        ros_type: <$ty as $crate::declare::ParamType>::ROS_TYPE,
                        default: $crate::declare::shown(&$crate::declare::ParamType::value(&d.$field)),
                        description: $crate::declare::description(&[$($doc),*]),
                        range: $crate::parameters!(@range $($range)?),
                        read_only: !<$ty as $crate::declare::ParamType>::LIVE,
                    }
                ),*]
            }

            fn apply(&mut self, name: &str, value: &$crate::declare::ParameterValue) -> Result<bool, $crate::ParamError> {
                $(
                    if name == $ros {
                        self.$field = $crate::declare::read_one::<$ty>(name, value, &self.$field, |_v| {
                            $( $crate::declare::check(_v, $ros, $range, $ok)?; )?
                            Ok(())
                        })?;
                        return Ok(true);
                    }
                )*
                Ok(false)
            }

            fn read(p: &mut $crate::Params) -> Result<Self, $crate::ParamError> {
                let d = Self::default();
                Ok($name {
                    $( $field: {
                        let v = <$ty as $crate::declare::ParamType>::read(p, $ros, &d.$field)?;
                        $( $crate::declare::check(&v, $ros, $range, $ok)?; )?
                        v
                    }, )*
                })
            }
        }
    };
    (@range $r:literal) => { $r };
    (@range) => { "" };
}

// The core's and the logic's enums that parameters choose among.
crate::choice_parameter!(
    manipulator_core::task::TaskKind,
    manipulator_core::joint_control::ControlLaw,
    manipulator_core::trajectory::Profile,
    node_logic::kinematic_controller::AccelerationLaw
);

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    #[serde(rename_all = "snake_case")]
    enum Mode {
        Fast,
        SlowAndSteady,
    }
    crate::choice_parameter!(Mode);

    crate::parameters! {
        /// A test struct.
        struct Example {
            /// Loop rate (Hz),
            /// on two lines.
            rate_hz: f64 = 1000.0, "rate_hz", "in (0, 10000]", |v| v > 0.0 && v <= 10000.0;
            /// Gains.
            gain: Live<f64> = 2.0, "control.gain", ">= 0", |v| v >= 0.0;
            /// Mode.
            mode: Mode = Mode::SlowAndSteady, "mode";
            /// Name.
            label: String = "x", "label";
        }
    }

    fn params(pairs: &[(&str, &str)]) -> Params {
        let o: Vec<(String, String)> = pairs.iter().map(|(a, b)| (a.to_string(), b.to_string())).collect();
        Params::load(&[], &o, "/n").unwrap()
    }

    #[test]
    fn declarations_carry_names_types_defaults_ranges_and_descriptions() {
        let d = Example::declarations();
        assert_eq!(d.len(), 4);
        assert_eq!(d[0].line(), "rate_hz\tdouble\t1000\tin (0, 10000]\tLoop rate (Hz), on two lines.\tread-only");
        assert!(!d[1].read_only && d[1].line().ends_with("\tlive"));
        assert_eq!((d[1].name, d[1].ros_type, d[1].default.as_str()), ("control.gain", "double", "2"));
        assert_eq!((d[2].ros_type, d[2].default.as_str(), d[2].range), ("string", "slow_and_steady", ""));
    }

    #[test]
    fn live_values_are_checked_as_at_start_and_read_only_ones_refused() {
        let mut e = Example::default();
        assert_eq!(e.apply("control.gain", &ParameterValue::Double(3.0)), Ok(true));
        assert_eq!(e.gain, Live(3.0));
        let err = e.apply("control.gain", &ParameterValue::Double(-3.0)).unwrap_err().0;
        assert_eq!(err, "parameter 'control.gain' must be >= 0, got -3");
        assert_eq!(e.gain, Live(3.0), "a refused value changes nothing");
        let err = e.apply("control.gain", &ParameterValue::String("x".into())).unwrap_err().0;
        assert!(err.contains("must be a finite number"), "{err}");
        let err = e.apply("rate_hz", &ParameterValue::Double(500.0)).unwrap_err().0;
        assert!(err.contains("read-only"), "{err}");
        assert_eq!(e.apply("nosuch", &ParameterValue::Double(1.0)), Ok(false));
    }

    #[test]
    fn reading_checks_ranges_and_choices_and_keeps_defaults() {
        assert_eq!(Example::read(&mut params(&[])).unwrap(), Example::default());
        let e = Example::read(&mut params(&[("control.gain", "1.5"), ("mode", "fast")])).unwrap();
        assert_eq!((e.gain, e.mode), (Live(1.5), Mode::Fast));
        let joints = PerJoint(vec![1.0, 2.5]);
        assert_eq!(joints.resolve("j", 2).unwrap(), vec![1.0, 2.5]);
        assert!(joints.resolve("j", 3).unwrap_err().0.contains("needs 1 or 3 values, got 2"));
        let err = Example::read(&mut params(&[("rate_hz", "0")])).unwrap_err().0;
        assert_eq!(err, "parameter 'rate_hz' must be in (0, 10000], got 0");
        let err = Example::read(&mut params(&[("control.gain", "-1.0")])).unwrap_err().0;
        assert_eq!(err, "parameter 'control.gain' must be >= 0, got -1");
        let err = Example::read(&mut params(&[("mode", "medium")])).unwrap_err().0;
        assert!(err.contains("'medium'") && err.contains("fast") && err.contains("slow_and_steady"), "{err}");
    }
}
