//! A client of a `pushdrag node`'s parameter services (feature `live`), as `ros2 param`
//! calls them over rmw_cyclonedds: its own participant on the robot's domain, a request
//! writer and a reply reader per service, each request numbered under this client's id and
//! its reply taken by that number. A request is sent once the node's request reader is
//! matched; a get is sent again when its reply is late, a set never (sent again, it could undo
//! what another client set in between).

use super::dds::{DdsError, RawCdr, RawPayload};
use super::publish::{CdrBody, CdrBodyOut, body_of_payload, node_qos};
use crate::formats::node_msgs::parameters::{
    Parameter, ParameterRequest, ParameterResponse, ParameterService, ParameterValue,
    RequestHeader, SetResult, decode_response, encode_request,
};
use crate::model::{PARAM_SPECS, ParamValue, Params};
use rustdds::no_key::{DataWriter, SimpleDataReader};
use rustdds::{
    DataWriterStatus, DomainParticipant, DomainParticipantBuilder, QosPolicyBuilder, StatusEvented,
    TopicKind,
};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// How long a request waits for its reply before it is sent again.
const RESEND_AFTER: Duration = Duration::from_millis(1500);

struct ServiceClient {
    service: ParameterService,
    requests: DataWriter<CdrBody, CdrBodyOut>,
    replies: SimpleDataReader<RawPayload, RawCdr>,
    /// The node's request readers the writer is matched with, as its status events tell.
    matched: i32,
}

impl ServiceClient {
    /// Whether the node's request reader is matched (the writer's events taken first).
    fn is_matched(&mut self) -> bool {
        while let Some(status) = self.requests.try_recv_status() {
            if let DataWriterStatus::PublicationMatched { current, .. } = status {
                self.matched = current.count();
            }
        }
        self.matched > 0
    }
}

/// A client of one node's parameters.
pub struct ParamClient {
    node: String,
    client: u64,
    sequence: i64,
    get: ServiceClient,
    set_atomically: ServiceClient,
    // Kept last: the endpoints above belong to it.
    _participant: DomainParticipant,
}

impl ParamClient {
    /// A client of node `node` (its full name, `/NS/NAME`) on domain `domain`.
    pub fn join(domain: u16, node: &str) -> Result<ParamClient, DdsError> {
        let participant = DomainParticipantBuilder::new(domain)
            .build()
            .map_err(|error| DdsError::Join {
                domain,
                message: error.to_string(),
            })?;
        let node = format!("/{}", node.trim_matches('/'));
        let service_client = |service: ParameterService| -> Result<ServiceClient, DdsError> {
            let qos = node_qos();
            let (request_type, reply_type) = service.dds_types();
            let name = format!("{node}/{}", service.name());
            let fail = |message: String| DdsError::Subscribe {
                topic: format!("{name} (a service)"),
                message,
            };
            let publisher = participant
                .create_publisher(&qos)
                .map_err(|e| fail(e.to_string()))?;
            let subscriber = participant
                .create_subscriber(&QosPolicyBuilder::new().build())
                .map_err(|e| fail(e.to_string()))?;
            let request_topic = participant
                .create_topic(
                    format!("rq{name}Request"),
                    request_type,
                    &qos,
                    TopicKind::NoKey,
                )
                .map_err(|e| fail(e.to_string()))?;
            let reply_topic = participant
                .create_topic(format!("rr{name}Reply"), reply_type, &qos, TopicKind::NoKey)
                .map_err(|e| fail(e.to_string()))?;
            Ok(ServiceClient {
                service,
                requests: publisher
                    .create_datawriter_no_key::<CdrBody, CdrBodyOut>(
                        &request_topic,
                        Some(qos.clone()),
                    )
                    .map_err(|e| fail(e.to_string()))?,
                replies: subscriber
                    .create_simple_datareader_no_key::<RawPayload, RawCdr>(&reply_topic, Some(qos))
                    .map_err(|e| fail(e.to_string()))?,
                matched: 0,
            })
        };
        let get = service_client(ParameterService::Get)?;
        let set_atomically = service_client(ParameterService::SetAtomically)?;
        let client = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(1, |since| since.as_nanos() as u64)
            ^ u64::from(std::process::id()).rotate_left(32);
        Ok(ParamClient {
            node,
            client,
            sequence: 0,
            get,
            set_atomically,
            _participant: participant,
        })
    }

    /// The node's full name.
    pub fn node(&self) -> &str {
        &self.node
    }

    /// Calls `request` on `which` within `timeout` (`cancelled` is asked as it waits).
    fn call(
        &mut self,
        which: ParameterService,
        request: &ParameterRequest,
        timeout: Duration,
        cancelled: &dyn Fn() -> bool,
    ) -> Result<ParameterResponse, String> {
        let resend = which != ParameterService::SetAtomically;
        self.sequence += 1;
        let header = RequestHeader {
            client: self.client,
            sequence: self.sequence,
        };
        let node = self.node.clone();
        let endpoint = match which {
            ParameterService::SetAtomically => &mut self.set_atomically,
            _ => &mut self.get,
        };
        let payload = encode_request(header, request);
        let started = Instant::now();
        let mut sent_at: Option<Instant> = None;
        while started.elapsed() < timeout {
            if cancelled() {
                return Err("cancelled".to_owned());
            }
            let matched = endpoint.is_matched();
            let due = match sent_at {
                None => true,
                Some(at) => resend && at.elapsed() >= RESEND_AFTER,
            };
            if matched && due {
                endpoint
                    .requests
                    .write(CdrBody(body_of_payload(&payload)), None)
                    .map_err(|e| format!("{node}: the request cannot be sent: {e}"))?;
                sent_at = Some(Instant::now());
            }
            while let Ok(Some(sample)) = endpoint.replies.try_take_one() {
                let reply = sample.into_value().0;
                if let Ok((reply_header, response)) = decode_response(endpoint.service, &reply)
                    && reply_header == header
                {
                    return Ok(response);
                }
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        Err(match sent_at {
            None => format!(
                "no node {node} answers ~/{} on this domain (waited {:.0} s)",
                endpoint.service.name(),
                timeout.as_secs_f64()
            ),
            Some(_) => format!(
                "{node} did not answer ~/{} within {:.0} s",
                endpoint.service.name(),
                timeout.as_secs_f64()
            ),
        })
    }

    /// The node's parameters (every key of pushdrag's table).
    pub fn fetch(
        &mut self,
        timeout: Duration,
        cancelled: &dyn Fn() -> bool,
    ) -> Result<Params, String> {
        let names: Vec<String> = PARAM_SPECS.iter().map(|s| s.name().to_owned()).collect();
        let response = self.call(
            ParameterService::Get,
            &ParameterRequest::Get {
                names: names.clone(),
            },
            timeout,
            cancelled,
        )?;
        let ParameterResponse::Get(values) = response else {
            return Err(format!(
                "{}: get_parameters answered another service",
                self.node
            ));
        };
        if values.len() != PARAM_SPECS.len() {
            return Err(format!(
                "{}: {} values for {} parameters",
                self.node,
                values.len(),
                PARAM_SPECS.len()
            ));
        }
        let mut params = Params::default();
        for (spec, value) in PARAM_SPECS.iter().zip(values) {
            let value =
                match value {
                    ParameterValue::Integer(integer) => u32::try_from(integer)
                        .map(ParamValue::Count)
                        .map_err(|_| format!("{}: {} = {integer}", self.node, spec.name()))?,
                    ParameterValue::Double(real) => ParamValue::Positive(real),
                    ParameterValue::NotSet => {
                        return Err(format!(
                            "{} has no parameter {} (is it a pushdrag node?)",
                            self.node,
                            spec.name()
                        ));
                    }
                    other => {
                        return Err(format!(
                            "{}: {} is {other:?}, not a number",
                            self.node,
                            spec.name()
                        ));
                    }
                };
            params
                .set_value(spec.key, value)
                .map_err(|e| format!("{}: {e}", self.node))?;
        }
        Ok(params)
    }

    /// Sets every parameter to `params`' in one `set_parameters_atomically`: the node's answer.
    pub fn apply(
        &mut self,
        params: &Params,
        timeout: Duration,
        cancelled: &dyn Fn() -> bool,
    ) -> Result<SetResult, String> {
        let parameters = PARAM_SPECS
            .iter()
            .map(|spec| Parameter {
                name: spec.name().to_owned(),
                value: match params.value(spec.key) {
                    ParamValue::Count(count) => ParameterValue::Integer(i64::from(count)),
                    ParamValue::Positive(real) => ParameterValue::Double(real),
                },
            })
            .collect();
        match self.call(
            ParameterService::SetAtomically,
            &ParameterRequest::SetAtomically { parameters },
            timeout,
            cancelled,
        )? {
            ParameterResponse::SetAtomically(result) => Ok(result),
            _ => Err(format!(
                "{}: set_parameters_atomically answered another service",
                self.node
            )),
        }
    }
}
