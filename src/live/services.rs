//! The node's parameter services on DDS (feature `live`): for each of the six, a reader of
//! its requests (`rq/NODE/SERVICERequest`) and a writer of its replies
//! (`rr/NODE/SERVICEReply`), with ROS 2's service QoS and the request header
//! `rmw_cyclonedds` uses. Each turn takes what requests have come (a bounded number), answers
//! them on the node's parameters, and publishes a `/parameter_events` message for what a set
//! changed.

use super::dds::{DdsError, RawCdr, RawPayload};
use super::node_params::{Answer, answer};
use super::publish::{CdrBody, CdrBodyOut, NodeOutputs, dds_writer, node_qos};
use crate::formats::node_msgs::parameters::{
    ParameterService, decode_request, encode_parameter_event, encode_response,
};
use crate::model::Params;
use rustdds::no_key::{DataWriter, SimpleDataReader};
use rustdds::{DomainParticipant, QosPolicyBuilder, RTPSEntity, TopicKind};

/// The most requests one service answers in a turn (the rest wait in its reader).
const MOST_REQUESTS_A_TURN: usize = 16;

struct Endpoint {
    service: ParameterService,
    requests: SimpleDataReader<RawPayload, RawCdr>,
    replies: DataWriter<CdrBody, CdrBodyOut>,
}

/// The node's six parameter services.
pub struct ParameterServer {
    endpoints: Vec<Endpoint>,
}

/// What a turn of the services did.
#[derive(Default)]
pub struct Served {
    /// The requests answered.
    pub answered: usize,
    /// One line per change and per refused request (for `/rosout` and stderr).
    pub notes: Vec<String>,
    /// Whether the parameters changed.
    pub changed: bool,
}

impl ParameterServer {
    /// The services of node `full_name` (`/NAMESPACE/NAME`).
    pub fn new(
        participant: &DomainParticipant,
        outputs: &NodeOutputs,
        full_name: &str,
    ) -> Result<ParameterServer, DdsError> {
        let qos = node_qos();
        let subscriber = participant
            .create_subscriber(&QosPolicyBuilder::new().build())
            .map_err(|e| DdsError::Subscribe {
                topic: "the node's services".to_owned(),
                message: e.to_string(),
            })?;
        let mut endpoints = Vec::new();
        for service in ParameterService::ALL {
            let (request_type, reply_type) = service.dds_types();
            let name = format!("{}/{}", full_name.trim_end_matches('/'), service.name());
            let request_topic = format!("rq{name}Request");
            let reply_topic = format!("rr{name}Reply");
            let subscribe_failed = |message: String| DdsError::Subscribe {
                topic: request_topic.clone(),
                message,
            };
            let topic = participant
                .create_topic(request_topic.clone(), request_type, &qos, TopicKind::NoKey)
                .map_err(|e| subscribe_failed(e.to_string()))?;
            let requests = subscriber
                .create_simple_datareader_no_key::<RawPayload, RawCdr>(&topic, Some(qos.clone()))
                .map_err(|e| subscribe_failed(e.to_string()))?;
            let replies = dds_writer(
                participant,
                outputs.publisher(),
                &reply_topic,
                &reply_type,
                qos.clone(),
            )
            .map_err(|message| DdsError::Publish {
                topic: reply_topic.clone(),
                message,
            })?;
            endpoints.push(Endpoint {
                service,
                requests,
                replies,
            });
        }
        Ok(ParameterServer { endpoints })
    }

    /// The GUIDs of the services' readers and writers (for the node's graph entry).
    pub fn endpoint_guids(&self) -> (Vec<[u8; 16]>, Vec<[u8; 16]>) {
        self.endpoints
            .iter()
            .map(|e| (e.requests.guid().to_bytes(), e.replies.guid().to_bytes()))
            .unzip()
    }

    /// Answers the requests that came, on `params`; a set's changes are published on
    /// `/parameter_events` through `outputs`.
    pub fn serve(&self, params: &mut Params, outputs: &NodeOutputs, now_ns: u64) -> Served {
        let mut served = Served::default();
        for endpoint in &self.endpoints {
            for _ in 0..MOST_REQUESTS_A_TURN {
                let payload = match endpoint.requests.try_take_one() {
                    Ok(Some(sample)) => sample.into_value().0,
                    Ok(None) => break,
                    Err(error) => {
                        served.notes.push(format!(
                            "~/{}: a request refused: {error}",
                            endpoint.service.name()
                        ));
                        continue;
                    }
                };
                let (header, request) = match decode_request(endpoint.service, &payload) {
                    Ok(decoded) => decoded,
                    Err(error) => {
                        // A request that is not one gets no reply: its header may be garbage.
                        served.notes.push(format!(
                            "~/{}: a request of {} bytes is not one: {error}",
                            endpoint.service.name(),
                            payload.len()
                        ));
                        continue;
                    }
                };
                let Answer { response, changed } = answer(params, &request);
                served.answered += 1;
                let reply = encode_response(header, &response);
                if let Err(error) = endpoint
                    .replies
                    .write(CdrBody(super::publish::body_of_payload(&reply)), None)
                {
                    served.notes.push(format!(
                        "~/{}: the reply cannot be sent: {error}",
                        endpoint.service.name()
                    ));
                }
                for refusal in refusals(&response) {
                    served
                        .notes
                        .push(format!("~/{}: refused: {refusal}", endpoint.service.name()));
                }
                if !changed.is_empty() {
                    served.changed = true;
                    served.notes.push(format!(
                        "parameters set: {}",
                        changed
                            .iter()
                            .map(|p| format!("{}={}", p.name, value_text(&p.value)))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ));
                    let event = encode_parameter_event(now_ns, &outputs.full_name(), &[], &changed);
                    if let Err(error) = outputs.publish_parameter_event(&event) {
                        served.notes.push(error.to_string());
                    }
                }
            }
        }
        served
    }
}

/// The reasons a reply gives for what it refused.
fn refusals(response: &crate::formats::node_msgs::parameters::ParameterResponse) -> Vec<String> {
    use crate::formats::node_msgs::parameters::ParameterResponse;
    match response {
        ParameterResponse::Set(results) => results
            .iter()
            .filter(|r| !r.successful)
            .map(|r| r.reason.clone())
            .collect(),
        ParameterResponse::SetAtomically(result) if !result.successful => {
            vec![result.reason.clone()]
        }
        _ => Vec::new(),
    }
}

fn value_text(value: &crate::formats::node_msgs::parameters::ParameterValue) -> String {
    use crate::formats::node_msgs::parameters::ParameterValue;
    match value {
        ParameterValue::Integer(integer) => integer.to_string(),
        ParameterValue::Double(real) => real.to_string(),
        other => format!("{other:?}"),
    }
}
