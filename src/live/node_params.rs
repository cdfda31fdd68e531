//! The node's parameters as ROS 2 parameters: every key of pushdrag's table declared with
//! its type (a count an integer, a length a double), range and meaning, and the six parameter
//! services answered as `rclcpp` answers them: a value of another type, out of its range or
//! of an undeclared name is refused with the reason, and changes nothing.

use crate::formats::node_msgs::parameters::{
    Descriptor, Parameter, ParameterRequest, ParameterResponse, ParameterValue, SetResult,
    parameter_type,
};
use crate::model::{PARAM_SPECS, ParamKind, ParamSpec, ParamValue, Params};

/// The ROS 2 type of a key.
fn kind_of(spec: &ParamSpec) -> u8 {
    match spec.kind {
        ParamKind::Count { .. } => parameter_type::INTEGER,
        ParamKind::Positive { .. } => parameter_type::DOUBLE,
    }
}

/// A key's value as a ROS 2 value.
fn ros_value(value: ParamValue) -> ParameterValue {
    match value {
        ParamValue::Count(count) => ParameterValue::Integer(i64::from(count)),
        ParamValue::Positive(real) => ParameterValue::Double(real),
    }
}

/// Every key's descriptor.
pub fn descriptor(spec: &ParamSpec) -> Descriptor {
    let (floating_point_range, integer_range, additional_constraints) = match spec.kind {
        ParamKind::Count { min, max } => (
            None,
            Some((i64::from(min), i64::from(max), 1)),
            String::new(),
        ),
        ParamKind::Positive { max, unit } => (
            Some((0.0, max, 0.0)),
            None,
            format!("above 0 (0 itself is refused), in {unit}"),
        ),
    };
    Descriptor {
        name: spec.name().to_owned(),
        kind: kind_of(spec),
        description: spec.meaning.to_owned(),
        additional_constraints,
        read_only: false,
        floating_point_range,
        integer_range,
    }
}

/// Every key with its value.
pub fn all_parameters(params: &Params) -> Vec<Parameter> {
    PARAM_SPECS
        .iter()
        .map(|spec| Parameter {
            name: spec.name().to_owned(),
            value: ros_value(params.value(spec.key)),
        })
        .collect()
}

/// `parameter` set on `params`, or why not (then `params` is as it was).
fn set_one(params: &mut Params, parameter: &Parameter) -> Result<(), String> {
    let spec = ParamSpec::find(&parameter.name)
        .ok_or_else(|| format!("parameter '{}' is not declared", parameter.name))?;
    let value = match (spec.kind, parameter.value.clone()) {
        (ParamKind::Count { .. }, ParameterValue::Integer(integer)) => {
            let count = u32::try_from(integer).map_err(|_| {
                format!(
                    "{} = {integer} is out of range ({})",
                    spec.name(),
                    spec.range_text()
                )
            })?;
            ParamValue::Count(count)
        }
        (ParamKind::Positive { .. }, ParameterValue::Double(real)) => ParamValue::Positive(real),
        (_, other) => {
            return Err(format!(
                "parameter '{}' is of type {}, not {}",
                spec.name(),
                parameter_type::name(kind_of(spec)),
                parameter_type::name(other.kind())
            ));
        }
    };
    params.set_value(spec.key, value).map_err(|e| e.to_string())
}

/// What a request did: the reply, and the parameters it changed (for `/parameter_events`).
pub struct Answer {
    pub response: ParameterResponse,
    pub changed: Vec<Parameter>,
}

/// Answers `request` on `params` (changed only by a set that succeeds).
pub fn answer(params: &mut Params, request: &ParameterRequest) -> Answer {
    let before = params.clone();
    let changed_since = |params: &Params| -> Vec<Parameter> {
        params
            .changed_from(&before)
            .into_iter()
            .map(|key| Parameter {
                name: key.name().to_owned(),
                value: ros_value(params.value(key)),
            })
            .collect()
    };
    let lookup = |name: &str| ParamSpec::find(name);
    let response = match request {
        // As rclcpp: a get or describe naming an undeclared parameter is answered with none.
        ParameterRequest::Get { names } => ParameterResponse::Get(
            names
                .iter()
                .map(|name| lookup(name).map(|spec| ros_value(params.value(spec.key))))
                .collect::<Option<Vec<_>>>()
                .unwrap_or_default(),
        ),
        ParameterRequest::GetTypes { names } => ParameterResponse::GetTypes(
            names
                .iter()
                .map(|name| lookup(name).map_or(parameter_type::NOT_SET, kind_of))
                .collect(),
        ),
        ParameterRequest::Describe { names } => ParameterResponse::Describe(
            names
                .iter()
                .map(|name| lookup(name).map(descriptor))
                .collect::<Option<Vec<_>>>()
                .unwrap_or_default(),
        ),
        ParameterRequest::List { prefixes, .. } => ParameterResponse::List {
            names: PARAM_SPECS
                .iter()
                .map(|spec| spec.name())
                .filter(|name| {
                    prefixes.is_empty()
                        || prefixes
                            .iter()
                            .any(|prefix| name == prefix || name.starts_with(&format!("{prefix}.")))
                })
                .map(str::to_owned)
                .collect(),
            prefixes: Vec::new(),
        },
        ParameterRequest::Set { parameters } => ParameterResponse::Set(
            parameters
                .iter()
                .map(|parameter| match set_one(params, parameter) {
                    Ok(()) => SetResult {
                        successful: true,
                        reason: String::new(),
                    },
                    Err(reason) => SetResult {
                        successful: false,
                        reason,
                    },
                })
                .collect(),
        ),
        ParameterRequest::SetAtomically { parameters } => {
            let mut trial = params.clone();
            let outcome = parameters
                .iter()
                .try_for_each(|parameter| set_one(&mut trial, parameter));
            ParameterResponse::SetAtomically(match outcome {
                Ok(()) => {
                    *params = trial;
                    SetResult {
                        successful: true,
                        reason: String::new(),
                    }
                }
                Err(reason) => SetResult {
                    successful: false,
                    reason,
                },
            })
        }
    };
    Answer {
        response,
        changed: changed_since(params),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(name: &str, value: ParameterValue) -> Parameter {
        Parameter {
            name: name.to_owned(),
            value,
        }
    }

    #[test]
    fn a_value_in_range_is_set_and_reported_changed() {
        let mut params = Params::default();
        let answer = answer(
            &mut params,
            &ParameterRequest::Set {
                parameters: vec![set("t_h", ParameterValue::Integer(2))],
            },
        );
        assert_eq!(params.t_h, 2);
        assert_eq!(
            answer.response,
            ParameterResponse::Set(vec![SetResult {
                successful: true,
                reason: String::new()
            }])
        );
        assert_eq!(answer.changed, vec![set("t_h", ParameterValue::Integer(2))]);
    }

    #[test]
    fn out_of_range_wrong_type_and_undeclared_are_refused_with_reasons_and_change_nothing() {
        let mut params = Params::default();
        let answer = answer(
            &mut params,
            &ParameterRequest::Set {
                parameters: vec![
                    set("t_h", ParameterValue::Integer(99)),
                    set("t_h", ParameterValue::Integer(-1)),
                    set("a_h", ParameterValue::Integer(1)),
                    set("a_h", ParameterValue::Double(0.0)),
                    set("nope", ParameterValue::Double(1.0)),
                ],
            },
        );
        assert_eq!(params, Params::default());
        assert!(answer.changed.is_empty());
        let ParameterResponse::Set(results) = answer.response else {
            panic!("a set reply")
        };
        let reasons: Vec<&str> = results.iter().map(|r| r.reason.as_str()).collect();
        assert!(results.iter().all(|r| !r.successful));
        assert_eq!(reasons[0], "t_h = 99 is out of range (0..=8)");
        assert_eq!(reasons[1], "t_h = -1 is out of range (0..=8)");
        assert_eq!(reasons[2], "parameter 'a_h' is of type double, not integer");
        assert!(reasons[3].starts_with("a_h = 0"), "{}", reasons[3]);
        assert_eq!(reasons[4], "parameter 'nope' is not declared");
    }

    #[test]
    fn an_atomic_set_with_one_bad_value_sets_none() {
        let mut params = Params::default();
        let request = ParameterRequest::SetAtomically {
            parameters: vec![
                set("t_h", ParameterValue::Integer(1)),
                set("r", ParameterValue::Double(7.0)),
            ],
        };
        let answer = answer(&mut params, &request);
        assert_eq!(params, Params::default());
        let ParameterResponse::SetAtomically(result) = answer.response else {
            panic!("an atomic reply")
        };
        assert!(!result.successful);
        assert!(result.reason.starts_with("r = 7"), "{}", result.reason);
    }

    #[test]
    fn get_list_types_and_describe_cover_every_key() {
        let mut params = Params::default();
        let names: Vec<String> = PARAM_SPECS.iter().map(|s| s.name().to_owned()).collect();
        let listed = answer(
            &mut params,
            &ParameterRequest::List {
                prefixes: Vec::new(),
                depth: 0,
            },
        );
        assert_eq!(
            listed.response,
            ParameterResponse::List {
                names: names.clone(),
                prefixes: Vec::new()
            }
        );
        let got = answer(
            &mut params,
            &ParameterRequest::Get {
                names: vec!["t_h".to_owned(), "a_h".to_owned()],
            },
        );
        assert_eq!(
            got.response,
            ParameterResponse::Get(vec![
                ParameterValue::Integer(4),
                ParameterValue::Double(0.02)
            ])
        );
        // An undeclared name: no values at all, as rclcpp answers; its type is not set.
        let names = vec!["t_h".to_owned(), "missing".to_owned()];
        let got = answer(
            &mut params,
            &ParameterRequest::Get {
                names: names.clone(),
            },
        );
        assert_eq!(got.response, ParameterResponse::Get(Vec::new()));
        let types = answer(&mut params, &ParameterRequest::GetTypes { names });
        assert_eq!(
            types.response,
            ParameterResponse::GetTypes(vec![parameter_type::INTEGER, parameter_type::NOT_SET])
        );
        let ParameterResponse::Describe(descriptors) = answer(
            &mut params,
            &ParameterRequest::Describe {
                names: vec!["t_h".to_owned(), "speed".to_owned()],
            },
        )
        .response
        else {
            panic!("a describe reply")
        };
        assert_eq!(descriptors[0].integer_range, Some((0, 8, 1)));
        assert_eq!(descriptors[1].floating_point_range, Some((0.0, 5.0, 0.0)));
        assert_eq!(descriptors[1].kind, parameter_type::DOUBLE);
    }
}
