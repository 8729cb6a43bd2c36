//! `rioc play`: publishes a recorded `JointState` topic onto DDS at its recorded timing.

use crate::bag;
use crate::msgs::{JointState, RosMessage};
use crate::ros::NodeError;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::{Context, ContextOptions, Name, NodeName, NodeOptions, QosProfile};
use std::path::Path;
use std::time::{Duration, Instant};

/// What was played.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaySummary {
    pub published: u64,
    pub failed: u64,
    pub duration_s: f64,
}

/// Publishes `topic` of `bag_path` on `domain_id` at `rate` times the recorded speed,
/// after waiting up to `wait` for a subscriber. Header stamps are kept as recorded.
pub fn play(
    bag_path: &Path,
    topic: &str,
    rate: f64,
    domain_id: u16,
    wait: Duration,
) -> Result<PlaySummary, NodeError> {
    if !(rate.is_finite() && rate > 0.0) {
        return Err(NodeError::Settings(format!(
            "--rate {rate}: must be a finite number > 0"
        )));
    }
    let read = bag::read_joint_states(bag_path, topic)
        .map_err(|e| NodeError::Settings(format!("reading the bag: {e}")))?;
    if let Some(d) = &read.damage {
        eprintln!("warning: the bag is damaged ({d}); playing the messages before the damage");
    }
    let name = Name::parse(topic).map_err(|e| NodeError::Name {
        name: topic.to_string(),
        problem: e.to_string(),
    })?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()?;
    rt.block_on(async move {
        let context = Context::with_options(ContextOptions::new().domain_id(domain_id))
            .map_err(|e| NodeError::Dds(format!("creating the DDS participant: {e:?}")))?;
        let node_name = NodeName::new("/", "rioc_play").map_err(|e| NodeError::Name {
            name: "rioc_play".into(),
            problem: e.to_string(),
        })?;
        let mut node = context
            .new_node(node_name, NodeOptions::new().enable_rosout(false))
            .map_err(|e| NodeError::Dds(format!("creating the node: {e:?}")))?;
        let qos = QosProfile::publisher_default()
            .reliability(Reliability::Reliable {
                when_full: WhenFull::DEFAULT,
            })
            .durability(Durability::Volatile)
            .history(History::KeepLast { depth: 100 });
        let t = node
            .create_topic(&name, JointState::ros2_type_name(), &qos)
            .map_err(|e| NodeError::Dds(format!("topic: {e:?}")))?;
        let publisher = node
            .create_publisher::<JointState>(&t, Some(qos))
            .map_err(|e| NodeError::Dds(format!("publisher: {e:?}")))?;
        let spinner = node
            .spinner()
            .map_err(|e| NodeError::Dds(format!("spinner: {e:?}")))?;
        tokio::spawn(spinner.spin());
        let waiting = publisher.wait_for_subscription(&node);
        if tokio::time::timeout(wait, waiting).await.is_err() {
            eprintln!(
                "no subscriber on {topic} after {:.1} s; publishing anyway",
                wait.as_secs_f64()
            );
        }
        let first = read.messages.first().map_or(0, |m| m.0);
        let start = Instant::now();
        let (mut published, mut failed) = (0u64, 0u64);
        for (log_time, msg) in read.messages {
            let due = Duration::from_secs_f64((log_time - first) as f64 * 1e-9 / rate);
            if let Some(left) = due.checked_sub(start.elapsed()) {
                tokio::time::sleep(left).await;
            }
            match publisher.async_publish(msg).await {
                Ok(()) => published += 1,
                Err(_) => failed += 1,
            }
        }
        // Let reliable readers catch up before the writer goes away.
        tokio::time::sleep(Duration::from_millis(300)).await;
        node.stop_spinner();
        Ok(PlaySummary {
            published,
            failed,
            duration_s: start.elapsed().as_secs_f64(),
        })
    })
}
