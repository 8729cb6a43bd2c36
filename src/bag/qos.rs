//! The QoS profile of a recorded topic, in rosbag2's `offered_qos_profiles` YAML.
//!
//! rosbag2 stores, per channel, the list of QoS profiles the publishers offered. Jazzy
//! (metadata version 9) writes policy names (`reliable`, `transient_local`); older versions
//! wrote the rmw enum integers. Both are read; names are written.

use serde_yaml::Value;

/// The QoS policies that decide compatibility and replay behaviour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// Reliable (true) or best effort.
    pub reliable: bool,
    /// Transient local (late joiners get the last `depth` samples) or volatile.
    pub transient_local: bool,
    /// Keep-last depth; 0 means keep all.
    pub depth: u32,
}

impl Default for Qos {
    /// Reliable, volatile, keep last 10: the `rclcpp`/`rclpy` default.
    fn default() -> Self {
        Self {
            reliable: true,
            transient_local: false,
            depth: 10,
        }
    }
}

/// rmw's "infinite" duration, as rosbag2 writes it.
const INFINITE_SEC: u64 = 9_223_372_036;
const INFINITE_NSEC: u64 = 854_775_807;

impl Qos {
    /// Reliable, transient local, keep last `depth` (latched outputs such as cost weights).
    pub fn latched(depth: u32) -> Self {
        Self {
            reliable: true,
            transient_local: true,
            depth,
        }
    }

    /// Best effort, volatile, keep last `depth` (sensor streams).
    pub fn sensor_data(depth: u32) -> Self {
        Self {
            reliable: false,
            transient_local: false,
            depth,
        }
    }

    /// The YAML string rosbag2 (metadata version 9) stores in `offered_qos_profiles`.
    pub fn to_rosbag2_yaml(profiles: &[Qos]) -> String {
        let mut out = String::new();
        let infinite = format!("\n    sec: {INFINITE_SEC}\n    nsec: {INFINITE_NSEC}");
        for q in profiles {
            let history = if q.depth == 0 {
                "keep_all"
            } else {
                "keep_last"
            };
            let reliability = if q.reliable {
                "reliable"
            } else {
                "best_effort"
            };
            let durability = if q.transient_local {
                "transient_local"
            } else {
                "volatile"
            };
            out.push_str(&format!(
                "- history: {history}\n  depth: {}\n  reliability: {reliability}\n  \
                 durability: {durability}\n  deadline:{infinite}\n  lifespan:{infinite}\n  \
                 liveliness: automatic\n  liveliness_lease_duration:{infinite}\n  \
                 avoid_ros_namespace_conventions: false\n",
                q.depth
            ));
        }
        out
    }

    /// Parses an `offered_qos_profiles` value (names or rmw integers). An empty string is an
    /// empty list.
    pub fn from_rosbag2_yaml(text: &str) -> Result<Vec<Qos>, String> {
        if text.trim().is_empty() {
            return Ok(Vec::new());
        }
        let value: Value =
            serde_yaml::from_str(text).map_err(|e| format!("offered_qos_profiles: {e}"))?;
        let Value::Sequence(items) = value else {
            return Err("offered_qos_profiles: not a list of profiles".into());
        };
        items
            .iter()
            .enumerate()
            .map(|(i, item)| {
                parse_profile(item).map_err(|e| format!("offered_qos_profiles[{i}]: {e}"))
            })
            .collect()
    }
}

/// A policy given as a name or as its rmw enum integer.
fn policy(item: &Value, key: &str, names: &[(&str, u64)]) -> Result<Option<u64>, String> {
    match item.get(key) {
        None => Ok(None),
        Some(Value::Number(n)) => n
            .as_u64()
            .map(Some)
            .ok_or_else(|| format!("{key}: {n} is not a policy number")),
        Some(Value::String(s)) => names
            .iter()
            .find(|(name, _)| name.eq_ignore_ascii_case(s))
            .map(|(_, v)| Some(*v))
            .ok_or_else(|| format!("{key}: unknown policy '{s}'")),
        Some(other) => Err(format!("{key}: unexpected value {other:?}")),
    }
}

fn parse_profile(item: &Value) -> Result<Qos, String> {
    if !item.is_mapping() {
        return Err("not a mapping".into());
    }
    // rmw enums: reliability 1 reliable / 2 best effort; durability 1 transient local /
    // 2 volatile; history 1 keep last / 2 keep all; 0 is "system default".
    let reliability = policy(
        item,
        "reliability",
        &[
            ("system_default", 0),
            ("reliable", 1),
            ("best_effort", 2),
            ("unknown", 3),
            ("best_available", 4),
        ],
    )?;
    let durability = policy(
        item,
        "durability",
        &[
            ("system_default", 0),
            ("transient_local", 1),
            ("volatile", 2),
            ("unknown", 3),
            ("best_available", 4),
        ],
    )?;
    let history = policy(
        item,
        "history",
        &[
            ("system_default", 0),
            ("keep_last", 1),
            ("keep_all", 2),
            ("unknown", 3),
        ],
    )?;
    let depth = match item.get("depth") {
        None => 10,
        Some(Value::Number(n)) => n
            .as_u64()
            .and_then(|d| u32::try_from(d).ok())
            .ok_or_else(|| format!("depth: {n} is not a queue depth"))?,
        Some(other) => return Err(format!("depth: unexpected value {other:?}")),
    };
    Ok(Qos {
        reliable: reliability != Some(2),
        transient_local: durability == Some(1),
        depth: if history == Some(2) { 0 } else { depth },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaml_round_trip() {
        let profiles = [
            Qos::default(),
            Qos::latched(1),
            Qos::sensor_data(5),
            Qos {
                depth: 0,
                ..Qos::default()
            },
        ];
        let text = Qos::to_rosbag2_yaml(&profiles);
        assert_eq!(Qos::from_rosbag2_yaml(&text), Ok(profiles.to_vec()));
        assert!(text.starts_with("- history: keep_last\n  depth: 10\n  reliability: reliable\n"));
    }

    #[test]
    fn integer_policies_of_older_rosbag2() {
        let text = "- history: 3\n  depth: 0\n  reliability: 2\n  durability: 1\n  deadline:\n    sec: 0\n    nsec: 0\n";
        let q = Qos::from_rosbag2_yaml(text).expect("valid");
        assert_eq!(
            q,
            vec![Qos {
                reliable: false,
                transient_local: true,
                depth: 0
            }]
        );
        assert_eq!(Qos::from_rosbag2_yaml(""), Ok(vec![]));
    }

    #[test]
    fn bad_yaml_is_named() {
        let err = Qos::from_rosbag2_yaml("- reliability: sometimes\n").expect_err("bad");
        assert_eq!(
            err,
            "offered_qos_profiles[0]: reliability: unknown policy 'sometimes'"
        );
        assert!(Qos::from_rosbag2_yaml("reliability: 1").is_err());
    }
}
