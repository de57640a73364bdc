//! The node's parameter services (rcl_interfaces: list, get, get types, set, set atomically,
//! describe), served here instead of by ros2-client so that `describe_parameters` gives each
//! parameter its declared description, range and read-only flag (ros2-client 0.12 answers
//! "(description missing, not implemented)"). Values, checks and `/parameter_events` stay
//! ros2-client's parameter store's: a set goes through `Node::set_parameter`, which runs the
//! node's validator and set action and publishes the event.
//!
//! Polled from the node's loop without blocking ([`ParameterServices::serve`]); a request waits
//! at most one poll interval.

use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces as rcl;
use ros2_client::service::{Server, ServiceMapping};
use ros2_client::{Message, Name, Node, ParameterValue, ServiceTypeName};

use crate::declare::Declaration;

pub struct ParameterServices {
    list: Server<rcl::ListParametersRequest, rcl::ListParametersResponse>,
    get: Server<rcl::GetParametersRequest, rcl::GetParametersResponse>,
    types: Server<rcl::GetParameterTypesRequest, rcl::GetParameterTypesResponse>,
    set: Server<rcl::SetParametersRequest, rcl::SetParametersResponse>,
    set_atomically: Server<rcl::SetParametersRequest, rcl::SetParametersAtomicallyResponse>,
    describe: Server<rcl::DescribeParametersRequest, rcl::DescribeParametersResponse>,
    declarations: Vec<Declaration>,
}

impl ParameterServices {
    /// The six servers under the node's fully qualified name `fqn`.
    pub fn new(node: &mut Node, fqn: &str, declarations: Vec<Declaration>) -> Result<ParameterServices, String> {
        macro_rules! server {
            ($name:literal, $ty:literal) => {
                private_server(node, fqn, $name, &ServiceTypeName::new("rcl_interfaces", $ty))?
            };
        }
        Ok(ParameterServices {
            list: server!("list_parameters", "ListParameters"),
            get: server!("get_parameters", "GetParameters"),
            types: server!("get_parameter_types", "GetParameterTypes"),
            set: server!("set_parameters", "SetParameters"),
            set_atomically: server!("set_parameters_atomically", "SetParametersAtomically"),
            describe: server!("describe_parameters", "DescribeParameters"),
            declarations,
        })
    }

    /// Answers every request waiting.
    pub fn serve(&self, node: &Node) {
        while let Ok(Some((id, req))) = self.list.receive_request() {
            let result = list(&node.list_parameters(), &req.prefixes, req.depth);
            let _ = self.list.send_response(id, rcl::ListParametersResponse { result });
        }
        while let Ok(Some((id, req))) = self.get.receive_request() {
            let values = req.names.iter().map(|n| raw::ParameterValue::from(value_of(node, n))).collect();
            let _ = self.get.send_response(id, rcl::GetParametersResponse { values });
        }
        while let Ok(Some((id, req))) = self.types.receive_request() {
            let values = req.names.iter().map(|n| ParameterValue::to_parameter_type_raw(&value_of(node, n))).collect();
            let _ = self.types.send_response(id, rcl::GetParameterTypesResponse { values });
        }
        while let Ok(Some((id, req))) = self.set.receive_request() {
            let results = req
                .parameter
                .into_iter()
                .map(|p| {
                    let p = ros2_client::Parameter::from(p);
                    raw::SetParametersResult::from(set_one(node, &p.name, p.value))
                })
                .collect();
            let _ = self.set.send_response(id, rcl::SetParametersResponse { results });
        }
        while let Ok(Some((id, req))) = self.set_atomically.receive_request() {
            let result = raw::SetParametersResult::from(set_all(node, req.parameter));
            let _ = self.set_atomically.send_response(id, rcl::SetParametersAtomicallyResponse { result });
        }
        while let Ok(Some((id, req))) = self.describe.receive_request() {
            let values = req.names.iter().map(|n| self.descriptor(node, n)).collect();
            let _ = self.describe.send_response(id, rcl::DescribeParametersResponse { values });
        }
    }

    /// The declared description, constraints and access of `name` (a parameter no struct
    /// declares, such as the goal of send_goal's parameter file, gets its type only).
    fn descriptor(&self, node: &Node, name: &str) -> raw::ParameterDescriptor {
        let value = node.get_parameter(name);
        let d = self.declarations.iter().find(|d| d.name == name);
        raw::ParameterDescriptor {
            name: name.to_string(),
            r#type: value.as_ref().map_or(0, ParameterValue::to_parameter_type_raw),
            description: d.map_or(String::new(), |d| d.description.clone()),
            additional_constraints: d.map_or(String::new(), |d| d.range.to_string()),
            read_only: d.is_some_and(|d| d.read_only),
            dynamic_typing: false,
            floating_point_range: Vec::new(),
            integer_range: Vec::new(),
        }
    }
}

/// A server of `ty` at `~/name` of the node `fqn` (a node's own services, as rclcpp names them),
/// with the services' QoS.
pub fn private_server<Req: Message + Clone + 'static, Resp: Message + 'static>(
    node: &mut Node,
    fqn: &str,
    name: &str,
    ty: &ServiceTypeName,
) -> Result<Server<Req, Resp>, String> {
    let qos = crate::qos::service_qos();
    let full = Name::new(fqn, name).map_err(|e| format!("service name {fqn}/{name}: {e:?}"))?;
    node.create_server(ServiceMapping::Enhanced, &full, ty, qos.clone(), qos)
        .map_err(|e| format!("cannot serve {fqn}/{name}: {e:?}"))
}

fn value_of(node: &Node, name: &str) -> ParameterValue {
    node.get_parameter(name).unwrap_or(ParameterValue::NotSet)
}

/// One set through the node's store. ros2-client's store takes any Boolean for its built-in
/// `use_sim_time` without asking our validator; the suite reads it at start-up only (a clock
/// switched mid-motion would be a jump of every watchdog's time), so a change is refused here.
fn set_one(node: &Node, name: &str, value: ParameterValue) -> Result<(), String> {
    if name == "use_sim_time" && node.get_parameter(name).as_ref() != Some(&value) {
        return Err(format!("parameter '{name}' is read-only: it is taken at start-up only"));
    }
    node.set_parameter(name, value)
}

/// All of `params` or none: each is set in turn, and on the first refusal the ones already set
/// get their old values back (their events then show the change and its undoing).
fn set_all(node: &Node, params: Vec<raw::Parameter>) -> Result<(), String> {
    let mut done: Vec<(String, ParameterValue)> = Vec::new();
    for p in params {
        let p = ros2_client::Parameter::from(p);
        let old = value_of(node, &p.name);
        if let Err(e) = set_one(node, &p.name, p.value) {
            for (name, v) in done.into_iter().rev() {
                let _ = node.set_parameter(&name, v);
            }
            return Err(e);
        }
        done.push((p.name, old));
    }
    Ok(())
}

/// rclcpp's ListParameters: with no prefixes the names with fewer than `depth` dots (0: all);
/// otherwise the names equal to a prefix or under `prefix.` with fewer than `depth` dots after
/// the prefix; and the namespaces (up to the last dot) of what is listed.
fn list(names: &[String], prefixes: &[String], depth: u64) -> rcl::ListParametersResult {
    let within = |s: &str| depth == 0 || (s.matches('.').count() as u64) < depth;
    let mut out = rcl::ListParametersResult { names: Vec::new(), prefixes: Vec::new() };
    for name in names {
        // rclcpp counts the separators of the rest with its leading one.
        let under = |p: &String| {
            name == p
                || name
                    .strip_prefix(p.as_str())
                    .and_then(|r| r.strip_prefix('.'))
                    .is_some_and(|r| depth == 0 || 1 + r.matches('.').count() < depth as usize)
        };
        if (prefixes.is_empty() && within(name)) || prefixes.iter().any(under) {
            out.names.push(name.clone());
            if let Some((ns, _)) = name.rsplit_once('.') {
                if !out.prefixes.iter().any(|p| p == ns) {
                    out.prefixes.push(ns.to_string());
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::list;

    #[test]
    fn listing_follows_rclcpp() {
        let names: Vec<String> =
            ["rate_hz", "regularisation.delta0", "regularisation.w0", "a.b.c"].map(String::from).to_vec();
        let all = list(&names, &[], 0);
        assert_eq!(all.names.len(), 4);
        assert_eq!(all.prefixes, vec!["regularisation".to_string(), "a.b".to_string()]);
        assert_eq!(list(&names, &[], 1).names, vec!["rate_hz".to_string()]);
        let reg = list(&names, &["regularisation".into()], 0);
        assert_eq!(reg.names, vec!["regularisation.delta0".to_string(), "regularisation.w0".to_string()]);
        assert_eq!(list(&names, &["a".into()], 2).names, Vec::<String>::new());
        assert_eq!(list(&names, &["a".into()], 3).names, vec!["a.b.c".to_string()]);
        assert_eq!(list(&names, &["regularisation".into()], 2).names.len(), 2);
    }
}
