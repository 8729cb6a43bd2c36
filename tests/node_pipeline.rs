//! The pipeline shared by node and replay, with a test double standing in for the IOC.

mod segment_support;

use rioc::msgs::{Header, JointState, Time};
use rioc::pipeline::dispatch::Sink;
use rioc::pipeline::outputs::{cost_weights, diagnostics, trajectory, Health};
use rioc::pipeline::{
    Dispatcher, Identified, Pipeline, Reconstructed, SegmentIdentifier, SegmentResult, Tally, Work,
};
use rioc::report::{Method, SegmentReport, SegmentSpan, SegmentStatus};
use rioc::segment::{PointingTarget, Segment, SegmenterSettings, Verdict};
use segment_support::*;
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

/// Returns fixed weights and the observation itself (times from its onset) as
/// "reconstruction", in a report with the span it is given; optionally slow.
struct Double {
    delay: std::time::Duration,
}

impl SegmentIdentifier for Double {
    fn method(&self) -> Method {
        Method::Rioc
    }
    fn identify(&self, segment: &Segment, span: SegmentSpan) -> Identified {
        std::thread::sleep(self.delay);
        let mut weights = BTreeMap::new();
        weights.insert("torque".to_string(), 0.75);
        weights.insert("joint_velocity".to_string(), 0.25);
        Identified {
            report: SegmentReport {
                id: span.id,
                start: span.start,
                end: span.end,
                status: SegmentStatus::Converged,
                reason: String::new(),
                weight_std: weights.keys().map(|k| (k.clone(), 0.01)).collect(),
                weights,
                rmse_deg: Some(0.1),
                solve_time_s: 0.05,
                doc_solves: 12,
                method: Method::Rioc,
                singular_values: vec![2.0, 1.0],
                continues: None,
                fit: Default::default(),
            },
            reconstruction: Some(Reconstructed {
                t: segment.t.iter().map(|t| t - segment.t[0]).collect(),
                q: segment.q.clone(),
                dq: vec![[0.0, 0.0]; segment.q.len()],
            }),
        }
    }
}

fn pipeline() -> Pipeline {
    Pipeline::new(
        SegmenterSettings::default(),
        PointingTarget {
            l1: L1,
            l2: L2,
            bar_x: BAR_X,
        },
        Method::Rioc,
    )
    .expect("valid")
}

fn messages(s: &Stream) -> Vec<JointState> {
    s.t.iter()
        .zip(&s.q)
        .map(|(&t, q)| JointState {
            header: Header::new(Time::from_secs_f64(t).expect("time"), "base"),
            name: vec!["elbow".into(), "shoulder".into()],
            position: vec![q[1], q[0]],
            velocity: vec![],
            effort: vec![],
        })
        .collect()
}

#[test]
fn session_gives_one_result_per_segment_in_order() {
    let s = session();
    let mut p = pipeline();
    let id = Double {
        delay: std::time::Duration::ZERO,
    };
    let mut results: Vec<SegmentResult> = Vec::new();
    let mut tally = Tally::default();
    let mut run = |p: &Pipeline, work: Vec<Work>| {
        for w in work {
            let r = match w {
                Work::Done(r) => r,
                Work::Identify(seg) => {
                    assert_eq!(seg.verdict, Verdict::Pointing);
                    p.complete(&seg, id.identify(&seg, p.span(&seg)))
                }
            };
            tally.record(&r);
            results.push(r);
        }
    };
    for m in messages(&s) {
        let (ok, work) = p.push_joint_state(&m, 0.0);
        assert!(ok.is_ok());
        run(&p, work);
    }
    let work = p.finish();
    run(&p, work);
    assert_eq!(results.len(), s.truth.len());
    assert_eq!(tally.converged, 3);
    assert_eq!(tally.rejected, 5);
    assert_eq!(tally.identified(), 3);
    assert_eq!(tally.last_solve_time_s, Some(0.05));
    let origin = p.origin().expect("origin");
    assert_eq!(origin, s.t[0]);
    for (k, (r, tr)) in results.iter().zip(&s.truth).enumerate() {
        assert_eq!(r.report.id, k as u32);
        assert_eq!(r.report.status == SegmentStatus::Converged, tr.to_bar);
        assert!((r.report.start - (tr.start - origin)).abs() < 0.05);
        assert!((r.report.end - (tr.end - origin)).abs() < 0.05);
        assert!((r.start - tr.start).abs() < 0.05);
        let msg = cost_weights(r, "base");
        assert_eq!(msg.segment_id, k as u32);
        assert_eq!(msg.status, r.report.status.code());
        assert!((msg.segment_start.as_secs_f64() - r.start).abs() < 1e-6);
        assert!((msg.segment_end.as_secs_f64() - r.end).abs() < 1e-6);
        assert_eq!(msg.header.stamp, msg.segment_end);
        if tr.to_bar {
            assert_eq!(msg.cost_names, ["joint_velocity", "torque"]);
            assert_eq!(msg.weights, [0.25, 0.75]);
            let traj = trajectory(r, p.joint_names(), "base").expect("reconstruction");
            assert_eq!(traj.joint_names, ["shoulder", "elbow"]);
            assert_eq!(
                traj.points.len(),
                r.reconstruction.as_ref().unwrap().t.len()
            );
            assert_eq!(traj.points[0].time_from_start.sec, 0);
            let last = traj.points.last().unwrap().time_from_start;
            assert!((last.as_secs_f64() - (r.end - r.start)).abs() < 1e-6);
            assert_eq!(traj.header.stamp, msg.segment_start);
        } else {
            assert!(msg.reason.contains("from the bar"), "{}", msg.reason);
            assert!(msg.weights.is_empty());
            assert!(msg.rmse_deg.is_nan());
            assert!(trajectory(r, p.joint_names(), "base").is_none());
        }
    }
}

#[test]
fn zero_stamps_fall_back_to_the_given_time_and_bad_stamps_are_dropped() {
    let s = session();
    let mut p = pipeline();
    let mut n = 0;
    for (i, mut m) in messages(&s).into_iter().enumerate() {
        m.header.stamp = Time::default();
        let (ok, work) = p.push_joint_state(&m, s.t[i]);
        assert!(ok.is_ok());
        n += work.len();
    }
    n += p.finish().len();
    assert_eq!(n, s.truth.len());
    let mut bad = messages(&s)[0].clone();
    bad.header.stamp = Time {
        sec: 2_000_000_000,
        nanosec: 1_500_000_000,
    };
    let (err, _) = p.push_joint_state(&bad, 0.0);
    assert!(err.unwrap_err().to_string().contains("not a finite number"));
}

fn pointing_segment(id: u32, t0: f64) -> Segment {
    let t: Vec<f64> = (0..50).map(|i| t0 + i as f64 * 0.02).collect();
    Segment {
        id,
        start: t[0],
        end: t[t.len() - 1],
        q: t.iter().map(|&x| [x, 0.0]).collect(),
        t,
        peak_speed: 1.0,
        x_end: BAR_X,
        verdict: Verdict::Pointing,
        ..Segment::default()
    }
}

/// A two-thread tokio runtime for the dispatcher tests.
fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("runtime")
}

/// A dispatcher sink that keeps every result, and the list it keeps them in.
fn collecting_sink() -> (Arc<Mutex<Vec<SegmentResult>>>, Sink) {
    let results = Arc::new(Mutex::new(Vec::<SegmentResult>::new()));
    let kept = results.clone();
    let sink: Sink = Arc::new(move |r: SegmentResult| kept.lock().unwrap().push(r));
    (results, sink)
}

#[test]
fn full_queue_rejects_and_every_segment_gets_exactly_one_result() {
    runtime().block_on(async {
        let (results, sink) = collecting_sink();
        let id = Arc::new(Double {
            delay: std::time::Duration::from_millis(300),
        });
        let d = Dispatcher::start(id, 2, sink);
        assert_eq!(d.capacity(), 2);
        // One goes in flight once the worker takes it; give it the time to.
        d.submit(Some(0.0), Work::Identify(pointing_segment(0, 1.0)));
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
        for k in 1..6 {
            d.submit(
                Some(0.0),
                Work::Identify(pointing_segment(k, 1.0 + k as f64)),
            );
        }
        assert_eq!(d.queue_len(), 2);
        assert_eq!(d.overflows(), 3);
        let summary = d.shutdown(std::time::Duration::from_secs(5)).await;
        assert_eq!(summary.finished, 3);
        assert_eq!(summary.abandoned, 0);
        let mut r = results.lock().unwrap().clone();
        r.sort_by_key(|r| r.report.id);
        assert_eq!(r.len(), 6);
        for (k, r) in r.iter().enumerate() {
            assert_eq!(r.report.id, k as u32);
            assert!((r.report.start - (1.0 + k as f64)).abs() < 1e-12);
        }
        let statuses: Vec<SegmentStatus> = r.iter().map(|r| r.report.status).collect();
        use SegmentStatus::*;
        assert_eq!(
            statuses,
            [Converged, Converged, Converged, Rejected, Rejected, Rejected]
        );
        assert!(r[3]
            .report
            .reason
            .contains("queue full (2 segments waiting)"));
    });
}

#[test]
fn shutdown_grace_reports_what_is_still_queued() {
    runtime().block_on(async {
        let (results, sink) = collecting_sink();
        let id = Arc::new(Double {
            delay: std::time::Duration::from_millis(400),
        });
        let d = Dispatcher::start(id, 4, sink);
        for k in 0..4 {
            d.submit(Some(0.0), Work::Identify(pointing_segment(k, k as f64)));
        }
        let summary = d.shutdown(std::time::Duration::from_millis(100)).await;
        let r = results.lock().unwrap().clone();
        assert_eq!(r.len(), 4);
        assert_eq!(summary.finished + summary.abandoned, 4);
        assert!(
            summary.finished >= 1 && summary.abandoned >= 2,
            "{summary:?}"
        );
        let abandoned = r
            .iter()
            .filter(|r| r.report.reason.contains("shut down first"))
            .count();
        assert_eq!(abandoned as u64, summary.abandoned);
    });
}

#[test]
fn diagnostics_carry_the_counters() {
    let mut health = Health {
        queue_length: 1,
        queue_capacity: 4,
        messages: 120,
        ..Health::default()
    };
    health.tally.converged = 2;
    health.tally.rejected = 3;
    health.tally.last_solve_time_s = Some(0.123456);
    health.segmenter.segments = 6;
    health.segmenter.accepted = 110;
    health
        .segmenter
        .dropped
        .insert(rioc::segment::DropKind::NonFinite, 10);
    health.last_drop = Some("position of joint 'elbow' is NaN (not finite)".into());
    let d = diagnostics(&health, "rioc", 12.5);
    let st = &d.status[0];
    assert_eq!(st.name, "rioc: identification");
    assert_eq!(st.level, 0);
    let get = |k: &str| {
        st.values
            .iter()
            .find(|v| v.key == k)
            .map(|v| v.value.clone())
            .unwrap_or_else(|| panic!("no key {k}"))
    };
    assert_eq!(get("queue_length"), "1");
    assert_eq!(get("segments_seen"), "6");
    assert_eq!(get("identified"), "2");
    assert_eq!(get("rejected"), "3");
    assert_eq!(get("failed"), "0");
    assert_eq!(get("last_solve_time_s"), "0.1235");
    assert_eq!(get("messages_dropped"), "10");
    assert_eq!(get("dropped_non_finite"), "10");
    assert!(get("last_drop_reason").contains("NaN"));
    health.tally.failed = 1;
    assert_eq!(diagnostics(&health, "rioc", 0.0).status[0].level, 2);
}

/// [`Double`] with a delay that shrinks with the segment id (later segments finish
/// first), recording how many identifications ran at once.
struct Staggered {
    active: std::sync::atomic::AtomicUsize,
    most: std::sync::atomic::AtomicUsize,
}

impl SegmentIdentifier for Staggered {
    fn method(&self) -> Method {
        Method::Rioc
    }
    fn identify(&self, segment: &Segment, span: SegmentSpan) -> Identified {
        use std::sync::atomic::Ordering::SeqCst;
        let now = self.active.fetch_add(1, SeqCst) + 1;
        self.most.fetch_max(now, SeqCst);
        let delay = std::time::Duration::from_millis(40 * (6 - u64::from(span.id.min(5))));
        let id = Double { delay }.identify(segment, span);
        self.active.fetch_sub(1, SeqCst);
        id
    }
}

#[test]
fn parallel_workers_publish_in_submission_order() {
    runtime().block_on(async {
        let (results, sink) = collecting_sink();
        let id = Arc::new(Staggered {
            active: 0.into(),
            most: 0.into(),
        });
        let d = Dispatcher::start_with_workers(id.clone(), 8, 3, sink);
        for k in 0..6 {
            d.submit(Some(0.0), Work::Identify(pointing_segment(k, k as f64)));
        }
        let summary = d.shutdown(std::time::Duration::from_secs(10)).await;
        assert_eq!(summary.finished, 6);
        let ids: Vec<u32> = results
            .lock()
            .unwrap()
            .iter()
            .map(|r| r.report.id)
            .collect();
        assert_eq!(ids, [0, 1, 2, 3, 4, 5]);
        let most = id.most.load(std::sync::atomic::Ordering::SeqCst);
        assert!((2..=3).contains(&most), "{most} identifications at once");
    });
    assert!(rioc::pipeline::dispatch::worker_count(0) >= 1);
    assert_eq!(rioc::pipeline::dispatch::worker_count(3), 3);
}
