//! The planner's parameters: one table of keys, defaults, ranges and meanings, with
//! validation, TOML load and save, and `KEY=VALUE` overrides.

use serde::{Deserialize, Serialize};
use std::fmt;

/// Which part of the method a parameter tunes (the app groups its sliders by this).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ParamGroup {
    Horizontal,
    Vertical,
    Drag,
    Occupancy,
    Geometry,
    Gripper,
    Timing,
}

impl ParamGroup {
    pub fn title(self) -> &'static str {
        match self {
            ParamGroup::Horizontal => "stage 1: horizontal push (layer 4)",
            ParamGroup::Vertical => "stage 2: vertical rise (layers 2-3)",
            ParamGroup::Drag => "stage 3: drag and push back (layer 1)",
            ParamGroup::Occupancy => "occupancy",
            ParamGroup::Geometry => "geometry of the region of interest",
            ParamGroup::Gripper => "gripper (drawn in recordings)",
            ParamGroup::Timing => "timing",
        }
    }
}

/// The kind and valid range of a parameter's value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamKind {
    /// A whole number in `min..=max`.
    Count { min: u32, max: u32 },
    /// A real number in `(0, max]`, stored in `unit` (metres, or metres a second).
    Positive { max: f64, unit: &'static str },
}

/// One parameter's value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamValue {
    Count(u32),
    Positive(f64),
}

impl From<u32> for ParamValue {
    fn from(value: u32) -> Self {
        ParamValue::Count(value)
    }
}

impl From<f64> for ParamValue {
    fn from(value: f64) -> Self {
        ParamValue::Positive(value)
    }
}

impl fmt::Display for ParamValue {
    /// TOML syntax: counts as integers, reals always with a decimal point.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            ParamValue::Count(value) => write!(f, "{value}"),
            ParamValue::Positive(value) if value.is_finite() && value.fract() == 0.0 => {
                write!(f, "{value:.1}")
            }
            ParamValue::Positive(value) => write!(f, "{value}"),
        }
    }
}

/// A parameter's entry in [`PARAM_SPECS`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamSpec {
    pub key: ParamKey,
    pub kind: ParamKind,
    pub group: ParamGroup,
    pub meaning: &'static str,
}

impl ParamSpec {
    /// The spec of a key given by name (`"t_h"`), or `None` for an unknown one.
    pub fn find(name: &str) -> Option<&'static ParamSpec> {
        ParamKey::from_name(name).map(ParamKey::spec)
    }

    /// The key's name, as in TOML files and `--set`.
    pub fn name(&self) -> &'static str {
        self.key.name()
    }

    /// A value of this parameter's kind from its text form (`"4"`, `"0.02"`), unchecked.
    pub fn value_from_text(&self, text: &str) -> Result<ParamValue, ParamError> {
        let text = text.trim();
        let parsed = match self.kind {
            ParamKind::Count { .. } => text.parse().ok().map(ParamValue::Count),
            ParamKind::Positive { .. } => text.parse().ok().map(ParamValue::Positive),
        };
        parsed.ok_or_else(|| self.not_a_number(text))
    }

    /// The error for a value that is not of this parameter's kind.
    pub fn not_a_number(&self, text: &str) -> ParamError {
        ParamError::NotANumber {
            key: self.name(),
            text: text.to_owned(),
            expected: match self.kind {
                ParamKind::Count { .. } => "a whole number",
                ParamKind::Positive { .. } => "a number",
            },
        }
    }

    fn check(&self, value: ParamValue) -> Result<(), ParamError> {
        let in_range = match (self.kind, value) {
            (ParamKind::Count { min, max }, ParamValue::Count(value)) => {
                (min..=max).contains(&value)
            }
            (ParamKind::Positive { max, .. }, ParamValue::Positive(value)) => {
                value.is_finite() && value > 0.0 && value <= max
            }
            _ => false,
        };
        if in_range {
            Ok(())
        } else {
            Err(ParamError::OutOfRange {
                key: self.name(),
                value: value.to_string(),
                range: self.range_text(),
            })
        }
    }

    /// The valid range in words, e.g. `0..=8` or `> 0 and <= 1 m`.
    pub fn range_text(&self) -> String {
        match self.kind {
            ParamKind::Count { min, max } => format!("{min}..={max}"),
            ParamKind::Positive { max, unit } => format!("> 0 and <= {max} {unit}"),
        }
    }
}

/// A parameter file, key or value that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    #[error("unknown parameter `{0}` (known: {known})", known = known_keys())]
    UnknownKey(String),
    #[error("`{0}` is not KEY=VALUE")]
    NotKeyValue(String),
    #[error("{key}: `{text}` is not {expected}")]
    NotANumber {
        key: &'static str,
        text: String,
        expected: &'static str,
    },
    #[error("{key} = {value} is out of range ({range})")]
    OutOfRange {
        key: &'static str,
        value: String,
        range: String,
    },
    #[error("{0}")]
    Toml(String),
}

fn known_keys() -> String {
    PARAM_SPECS
        .iter()
        .map(ParamSpec::name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// A parameter's Rust type, taken out of a [`ParamValue`] of its kind.
trait FromParamValue: Sized {
    fn from_param_value(value: ParamValue) -> Option<Self>;
}

impl FromParamValue for u32 {
    fn from_param_value(value: ParamValue) -> Option<Self> {
        match value {
            ParamValue::Count(count) => Some(count),
            ParamValue::Positive(_) => None,
        }
    }
}

impl FromParamValue for f64 {
    fn from_param_value(value: ParamValue) -> Option<Self> {
        match value {
            ParamValue::Positive(real) => Some(real),
            // A whole number is a real number too (`r = 1` in TOML).
            ParamValue::Count(count) => Some(f64::from(count)),
        }
    }
}

const METRES: &str = "m";
const LENGTH: ParamKind = ParamKind::Positive {
    max: 1.0,
    unit: METRES,
};
const SEGMENTS: ParamKind = ParamKind::Count { min: 1, max: 50 };

/// Declares [`Params`], its defaults, [`ParamKey`] and [`PARAM_SPECS`] from one table.
macro_rules! declare_params {
    ($( $variant:ident $key:ident : $ty:ty = $default:expr, $kind:expr, $group:ident, $meaning:literal; )*) => {
        /// Every tunable of the method, in metres and counts (see `docs/method.md`).
        #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
        #[serde(deny_unknown_fields, default)]
        pub struct Params {
            $( #[doc = $meaning] pub $key: $ty, )*
        }

        impl Default for Params {
            fn default() -> Self {
                Params { $( $key: $default, )* }
            }
        }

        /// A parameter, by its key.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum ParamKey {
            $( #[doc = $meaning] $variant, )*
        }

        impl ParamKey {
            /// Every key in display order (the order of [`PARAM_SPECS`]).
            pub const ALL: &'static [ParamKey] = &[ $( ParamKey::$variant, )* ];

            /// The key's name in TOML files and `--set` (`t_h`).
            pub fn name(self) -> &'static str {
                match self {
                    $( ParamKey::$variant => stringify!($key), )*
                }
            }

            /// The key of a name, or `None` for an unknown one.
            pub fn from_name(name: &str) -> Option<ParamKey> {
                match name {
                    $( stringify!($key) => Some(ParamKey::$variant), )*
                    _ => None,
                }
            }
        }

        /// Every parameter key in display order, with its kind, range, group and meaning.
        pub const PARAM_SPECS: &[ParamSpec] = &[
            $( ParamSpec {
                key: ParamKey::$variant,
                kind: $kind,
                group: ParamGroup::$group,
                meaning: $meaning,
            }, )*
        ];

        impl Params {
            /// The value of `key`.
            pub fn value(&self, key: ParamKey) -> ParamValue {
                match key {
                    $( ParamKey::$variant => ParamValue::from(self.$key), )*
                }
            }

            /// Sets `key` without range checks (see [`Params::set_value`]).
            fn set_value_unchecked(&mut self, key: ParamKey, value: ParamValue) -> Result<(), ParamError> {
                match key {
                    $( ParamKey::$variant => {
                        self.$key = <$ty as FromParamValue>::from_param_value(value)
                            .ok_or_else(|| key.spec().not_a_number(&value.to_string()))?;
                    } )*
                }
                Ok(())
            }
        }
    };
}

declare_params! {
    ThresholdH t_h: u32 = 4, ParamKind::Count { min: 0, max: 8 }, Horizontal,
        "single push when the largest free group n_h >= t_h";
    PushNorm r: f64 = 0.050, LENGTH, Horizontal, "norm of D_single and D_zigzag";
    AmplitudeH a_h: f64 = 0.020, LENGTH, Horizontal, "horizontal zig-zag amplitude";
    SegmentsH n_hp: u32 = 5, SEGMENTS, Horizontal, "horizontal zig-zag segments";
    AmplitudeV a_v: f64 = 0.010, LENGTH, Vertical, "vertical zig-zag amplitude";
    SegmentsV n_vp: u32 = 4, SEGMENTS, Vertical, "vertical zig-zag segments";
    DragNorm l: f64 = 0.050, LENGTH, Drag, "norm of D_drag";
    HDrag h_drag: f64 = 0.015, LENGTH, Drag, "rise of each of the drag and the push back";
    MinPoints min_points: u32 = 10, ParamKind::Count { min: 1, max: 1_000_000 }, Occupancy,
        "points that make a block occupied";
    BlockMargin block_margin: f64 = 0.005, LENGTH, Geometry, "added to each side of the fruit footprint";
    Layer1Height layer1_height: f64 = 0.030, LENGTH, Geometry, "height of layer 1, above the fruit";
    Layer4Height layer4_height: f64 = 0.030, LENGTH, Geometry, "height of layer 4, below the fruit";
    FingerRadius finger_radius: f64 = 0.004, LENGTH, Gripper, "radius of each of the three fingers";
    FingerLength finger_length: f64 = 0.060, LENGTH, Gripper, "length of the fingers below their tips";
    GripperRadius gripper_radius: f64 = 0.025, LENGTH, Gripper,
        "radius of the circle the open fingers stand on";
    Speed speed: f64 = 0.100, ParamKind::Positive { max: 5.0, unit: "m/s" }, Timing,
        "gripper speed for the waypoint times";
}

impl ParamKey {
    /// The key's entry in [`PARAM_SPECS`].
    pub fn spec(self) -> &'static ParamSpec {
        // The table and the enum come from one macro, in one order.
        &PARAM_SPECS[self as usize]
    }
}

impl fmt::Display for ParamKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for ParamKey {
    type Err = ParamError;
    fn from_str(name: &str) -> Result<ParamKey, ParamError> {
        ParamKey::from_name(name).ok_or_else(|| ParamError::UnknownKey(name.to_owned()))
    }
}

impl Params {
    /// Checks every value against its range.
    pub fn validate(&self) -> Result<(), ParamError> {
        for spec in PARAM_SPECS {
            spec.check(self.value(spec.key))?;
        }
        Ok(())
    }

    /// Sets one parameter and checks its kind and range; on error the parameters are left as
    /// they were.
    pub fn set_value(&mut self, key: ParamKey, value: ParamValue) -> Result<(), ParamError> {
        let mut changed = self.clone();
        changed.set_value_unchecked(key, value)?;
        key.spec().check(changed.value(key))?;
        *self = changed;
        Ok(())
    }

    /// Sets one parameter from its text form (`"4"`, `"0.02"`), as typed after `--set`.
    pub fn set_from_text(&mut self, key: ParamKey, text: &str) -> Result<(), ParamError> {
        let value = key.spec().value_from_text(text)?;
        self.set_value(key, value)
    }

    /// The keys whose value differs from `other`'s, in display order.
    pub fn changed_from(&self, other: &Params) -> Vec<ParamKey> {
        ParamKey::ALL
            .iter()
            .copied()
            .filter(|&key| self.value(key) != other.value(key))
            .collect()
    }

    /// Applies a `KEY=VALUE` override, as given to `--set`.
    pub fn apply_override(&mut self, assignment: &str) -> Result<(), ParamError> {
        let (name, text) = assignment
            .split_once('=')
            .ok_or_else(|| ParamError::NotKeyValue(assignment.to_owned()))?;
        self.set_from_text(name.trim().parse()?, text)
    }

    /// Parameters from a TOML file's text: any subset of the keys, the rest at their defaults.
    pub fn from_toml_str(text: &str) -> Result<Params, ParamError> {
        let params: Params = toml::from_str(text).map_err(|error| {
            let message = error.message().trim().to_owned();
            match error.span() {
                Some(span) => {
                    let line = 1 + text[..span.start.min(text.len())].matches('\n').count();
                    ParamError::Toml(format!("line {line}: {message}"))
                }
                None => ParamError::Toml(message),
            }
        })?;
        params.validate()?;
        Ok(params)
    }

    /// Every parameter as TOML, grouped, each with its meaning and unit as a comment.
    /// [`Params::from_toml_str`] reads it back.
    /// The parameters as a ROS 2 parameter file for node `node` (`NODE: ros__parameters:
    /// {...}`, every key, grouped and commented as in [`Params::to_toml_string`]): counts as
    /// integers, lengths as doubles with a decimal point, as `rclcpp` types them.
    pub fn to_ros2_yaml(&self, node: &str) -> String {
        let mut text = format!(
            "# pushdrag {} parameters (ros2 run ... --ros-args --params-file FILE)\n{node}:\n  \
             ros__parameters:\n",
            env!("CARGO_PKG_VERSION")
        );
        let mut current_group = None;
        for spec in PARAM_SPECS {
            if current_group != Some(spec.group) {
                text.push_str(&format!("    # {}\n", spec.group.title()));
                current_group = Some(spec.group);
            }
            let unit = match spec.kind {
                ParamKind::Count { .. } => String::new(),
                ParamKind::Positive { unit, .. } => format!(" [{unit}]"),
            };
            let assignment = format!("{}: {}", spec.name(), self.value(spec.key));
            text.push_str(&format!("    {assignment:<22} # {}{unit}\n", spec.meaning));
        }
        text
    }

    pub fn to_toml_string(&self) -> String {
        let mut text = String::new();
        let mut current_group = None;
        for spec in PARAM_SPECS {
            if current_group != Some(spec.group) {
                if current_group.is_some() {
                    text.push('\n');
                }
                text.push_str(&format!("# {}\n", spec.group.title()));
                current_group = Some(spec.group);
            }
            let value = self.value(spec.key);
            let unit = match spec.kind {
                ParamKind::Count { .. } => String::new(),
                ParamKind::Positive { unit, .. } => format!(" [{unit}]"),
            };
            let assignment = format!("{} = {value}", spec.name());
            text.push_str(&format!("{assignment:<22} # {}{unit}\n", spec.meaning));
        }
        text
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_design_table() {
        let params = Params::default();
        assert_eq!(params.t_h, 4);
        assert_eq!(params.r, 0.050);
        assert_eq!(params.a_h, 0.020);
        assert_eq!(params.n_hp, 5);
        assert_eq!(params.l, 0.050);
        assert_eq!(params.a_v, 0.010);
        assert_eq!(params.n_vp, 4);
        assert_eq!(params.h_drag, 0.015);
        assert_eq!(params.min_points, 10);
        assert_eq!(params.block_margin, 0.005);
        assert_eq!(params.layer1_height, 0.030);
        assert_eq!(params.layer4_height, 0.030);
        assert_eq!(params.speed, 0.100);
        assert_eq!(params.validate(), Ok(()));
        assert_eq!((params.finger_radius, params.finger_length), (0.004, 0.060));
        assert_eq!(params.gripper_radius, 0.025);
        assert_eq!(PARAM_SPECS.len(), 16);
        for &key in ParamKey::ALL {
            assert_eq!(key.spec().key, key, "{key}: the table and the enum agree");
            assert_eq!(ParamKey::from_name(key.name()), Some(key));
        }
    }

    #[test]
    fn overrides_set_values_and_reject_bad_ones() {
        let mut params = Params::default();
        params.apply_override("t_h=6").expect("t_h=6 is valid");
        params
            .apply_override("a_h = 0.03")
            .expect("a_h=0.03 is valid");
        assert_eq!((params.t_h, params.a_h), (6, 0.03));

        let before = params.clone();
        for bad in [
            "t_h=9",
            "t_h=-1",
            "t_h=4.5",
            "r=-0.05",
            "r=0",
            "r=nan",
            "r=inf",
            "r=2",
            "n_hp=0",
            "min_points=0",
            "speed=abc",
            "nokey=1",
            "t_h",
        ] {
            assert!(
                params.apply_override(bad).is_err(),
                "{bad} must be rejected"
            );
        }
        assert_eq!(params, before, "a rejected override changes nothing");
    }

    #[test]
    fn error_messages_name_key_and_range() {
        let mut params = Params::default();
        let message = params
            .apply_override("t_h=9")
            .expect_err("out of range")
            .to_string();
        assert_eq!(message, "t_h = 9 is out of range (0..=8)");
        let message = params
            .apply_override("bogus=1")
            .expect_err("unknown")
            .to_string();
        assert!(
            message.starts_with("unknown parameter `bogus` (known: t_h, r, "),
            "{message}"
        );
    }

    #[test]
    fn toml_round_trip_and_partial_files() {
        let params = Params {
            t_h: 2,
            a_v: 0.0125,
            speed: 1.0,
            ..Params::default()
        };
        let text = params.to_toml_string();
        assert!(text.contains("t_h = 2"), "{text}");
        assert!(text.contains("speed = 1.0"), "{text}");
        assert_eq!(Params::from_toml_str(&text), Ok(params));

        let partial = Params::from_toml_str("n_vp = 6\nr = 0.04\n").expect("partial file");
        assert_eq!((partial.n_vp, partial.r, partial.t_h), (6, 0.04, 4));
        let whole_metres = Params::from_toml_str("speed = 1").expect("an integer for a real");
        assert_eq!(whole_metres.speed, 1.0);
    }

    #[test]
    fn toml_errors_give_the_line() {
        let error = Params::from_toml_str("t_h = 4\n\nbogus = 1\n").expect_err("unknown key");
        let message = error.to_string();
        assert!(
            message.starts_with("line 3: unknown field `bogus`"),
            "{message}"
        );
        assert!(!message.contains('\n'), "one line: {message}");
        let error = Params::from_toml_str("r = -1.0").expect_err("negative r");
        assert_eq!(
            error.to_string(),
            "r = -1.0 is out of range (> 0 and <= 1 m)"
        );
        assert!(Params::from_toml_str("t_h = \"four\"").is_err());
        assert!(Params::from_toml_str("t_h = [").is_err());
    }
}
