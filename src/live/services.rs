//! The node's parameter services on DDS (feature `live`): for each of the six, a reader of
//! its requests (`rq/NODE/SERVICERequest`) and a writer of its replies
//! (`rr/NODE/SERVICEReply`), with ROS 2's service QoS and the request header
//! `rmw_cyclonedds` uses. Each turn takes what requests have come (a bounded number), answers
//! them on the node's parameters, and publishes a `/parameter_events` message for what a set
//! changed. A reply waits (2 s at most) until the reply writer has matched as many readers as
//! the request reader has writers: a new client's reader can be matched after its first
//! request arrived, and a reply written before would be lost to it.

use super::dds::{DdsError, RawCdr, RawPayload};
use super::node_params::{Answer, answer};
use super::publish::{CdrBody, CdrBodyOut, NodeOutputs, dds_writer, node_qos};
use crate::formats::node_msgs::parameters::{
    ParameterService, decode_request, encode_parameter_event, encode_response,
};
use crate::model::Params;
use rustdds::no_key::{DataWriter, SimpleDataReader};
use rustdds::{
    DataReaderStatus, DataWriterStatus, DomainParticipant, QosPolicyBuilder, RTPSEntity,
    StatusEvented, TopicKind,
};
use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// The most requests one service answers in a turn (the rest wait in its reader).
const MOST_REQUESTS_A_TURN: usize = 16;

/// The most refusals of one request named (on stderr and `/rosout`); the rest are counted.
const MOST_NOTES_A_REQUEST: usize = 8;

/// The most replies held for a client's reader to be matched, and for how long at most.
const MOST_HELD_REPLIES: usize = 16;
const HOLD_REPLIES_AT_MOST: Duration = Duration::from_secs(2);

struct Endpoint {
    service: ParameterService,
    requests: SimpleDataReader<RawPayload, RawCdr>,
    replies: DataWriter<CdrBody, CdrBodyOut>,
    /// The clients' request writers and reply readers matched, as the status events tell.
    request_writers: i32,
    reply_readers: i32,
    /// Replies held until the reply writer has matched as many readers as there are
    /// clients (a new client's reply reader can be matched after its request came), each
    /// with the time it is sent anyway.
    held: VecDeque<(Vec<u8>, Instant)>,
}

impl Endpoint {
    /// Takes the match counts' changes from the status events.
    fn count_matches(&mut self) {
        while let Some(status) = self.requests.try_recv_status() {
            if let DataReaderStatus::SubscriptionMatched { current, .. } = status {
                self.request_writers = current.count();
            }
        }
        while let Some(status) = self.replies.try_recv_status() {
            if let DataWriterStatus::PublicationMatched { current, .. } = status {
                self.reply_readers = current.count();
            }
        }
    }

    /// Whether every client's reply reader is matched (a reply now reaches them all).
    fn clients_ready(&self) -> bool {
        self.reply_readers >= self.request_writers
    }

    /// Sends `reply`, or holds it until the clients' readers are matched.
    fn reply(&mut self, reply: Vec<u8>, notes: &mut Vec<String>) {
        let now = self.clients_ready() && self.held.is_empty();
        if now || self.held.len() >= MOST_HELD_REPLIES {
            self.send(&reply, notes);
        } else {
            self.held
                .push_back((reply, Instant::now() + HOLD_REPLIES_AT_MOST));
        }
    }

    /// Sends the held replies that may go now.
    fn send_held(&mut self, notes: &mut Vec<String>) {
        while let Some((_, due)) = self.held.front() {
            if !self.clients_ready() && Instant::now() < *due {
                break;
            }
            if let Some((reply, _)) = self.held.pop_front() {
                self.send(&reply, notes);
            }
        }
    }

    fn send(&self, reply: &[u8], notes: &mut Vec<String>) {
        if let Err(error) = self
            .replies
            .write(CdrBody(super::publish::body_of_payload(reply)), None)
        {
            notes.push(format!(
                "~/{}: the reply cannot be sent: {error}",
                self.service.name()
            ));
        }
    }
}

/// The node's six parameter services.
pub struct ParameterServer {
    endpoints: Vec<Endpoint>,
}

/// What a turn of the services did.
#[derive(Default)]
pub struct Served {
    /// One line per change and per refused request (for `/rosout` and stderr).
    pub notes: Vec<String>,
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
                request_writers: 0,
                reply_readers: 0,
                held: VecDeque::new(),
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
    pub fn serve(&mut self, params: &mut Params, outputs: &NodeOutputs, now_ns: u64) -> Served {
        let mut served = Served::default();
        for endpoint in &mut self.endpoints {
            endpoint.count_matches();
            endpoint.send_held(&mut served.notes);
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
                endpoint.reply(encode_response(header, &response), &mut served.notes);
                let refused = refusals(&response);
                for refusal in refused.iter().take(MOST_NOTES_A_REQUEST) {
                    served
                        .notes
                        .push(format!("~/{}: refused: {refusal}", endpoint.service.name()));
                }
                if refused.len() > MOST_NOTES_A_REQUEST {
                    served.notes.push(format!(
                        "~/{}: refused {} more in that request",
                        endpoint.service.name(),
                        refused.len() - MOST_NOTES_A_REQUEST
                    ));
                }
                if !changed.is_empty() {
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
