//! Recordings for the node and replay tests: pointing movements solved by our own DOC (so
//! that the identification has something exact to find), with rests between them and
//! minimum-jerk returns to the start, sampled at 100 Hz and written as a rosbag2 MCAP.
#![allow(dead_code)]

use rioc::arm::{ArmConfig, ArmDoc, DocSpec, NUM_COSTS};
use rioc::bag::{BagWriter, Qos};
use rioc::ipm::{IpmSettings, SolveStatus, Workspace};
use rioc::msgs::{Header, JointState, Time};
use std::path::{Path, PathBuf};

pub const BAR_X: f64 = 0.55;
pub const RATE: f64 = 100.0;

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn config() -> ArmConfig {
    ArmConfig::load(&repo().join("config/arm.yaml")).expect("config/arm.yaml loads")
}

/// A scratch folder for one test.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rioc_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

/// The DOC optimum from `q_init` to the bar, on its grid: (dt, q).
pub fn doc_movement(
    cfg: &ArmConfig,
    q_init: [f64; 2],
    duration: f64,
    weights: [f64; NUM_COSTS],
) -> (f64, Vec<[f64; 2]>) {
    let spec = DocSpec {
        q_init,
        bar_x: BAR_X,
        duration,
        nodes: 50,
        weights,
        final_rest: true,
    };
    let doc = ArmDoc::new(cfg, &spec).expect("valid DOC");
    let mut ws = Workspace::new(&doc, &IpmSettings::default()).expect("workspace");
    let sol = ws.solve(&doc, None);
    assert_eq!(sol.status, SolveStatus::Solved, "generating DOC");
    let traj = doc.trajectory(&sol.x);
    (traj.dt, traj.q)
}

fn interpolate(dt: f64, q: &[[f64; 2]], t: f64) -> [f64; 2] {
    let x = (t / dt).clamp(0.0, (q.len() - 1) as f64);
    let i = (x.floor() as usize).min(q.len() - 2);
    let a = x - i as f64;
    [
        q[i][0] + a * (q[i + 1][0] - q[i][0]),
        q[i][1] + a * (q[i + 1][1] - q[i][1]),
    ]
}

/// The weights of the k-th pointing movement of a session: `WEIGHTS[k % 3]` (in the order
/// of `CostTerm::ALL`).
pub const WEIGHTS: [[f64; NUM_COSTS]; 3] = [
    [0.05, 0.3, 0.05, 0.1, 0.2, 0.2, 0.1],
    [0.2, 0.1, 0.1, 0.2, 0.1, 0.2, 0.1],
    [0.1, 0.2, 0.05, 0.05, 0.3, 0.2, 0.1],
];

/// A recorded session: samples and, per movement, (start, end, ends on the bar).
pub struct Session {
    pub t: Vec<f64>,
    pub q: Vec<[f64; 2]>,
    pub movements: Vec<(f64, f64, bool)>,
}

/// `starts.len()` DOC pointing movements (1 s, 1.2 s, ...), each from its start posture
/// after 0.8 s of rest, followed by 0.8 s on the bar and a 0.9 s minimum-jerk return to the
/// next start posture (the last one returns to its own).
pub fn session(cfg: &ArmConfig, starts: &[[f64; 2]], t0: f64) -> Session {
    let mut s = Session {
        t: Vec::new(),
        q: Vec::new(),
        movements: Vec::new(),
    };
    let mut t = 0.0;
    let dt_s = 1.0 / RATE;
    let push = |s: &mut Session, t: &mut f64, q: [f64; 2]| {
        s.t.push(t0 + *t);
        s.q.push(q);
        *t += dt_s;
    };
    for (k, &start) in starts.iter().enumerate() {
        let duration = 1.0 + 0.2 * k as f64;
        let (dt, q) = doc_movement(cfg, start, duration, WEIGHTS[k % WEIGHTS.len()]);
        let end = q[q.len() - 1];
        for _ in 0..80 {
            push(&mut s, &mut t, start);
        }
        let m0 = t;
        let n = (duration * RATE).round() as usize;
        for i in 0..n {
            push(&mut s, &mut t, interpolate(dt, &q, i as f64 * dt_s));
        }
        s.movements.push((t0 + m0, t0 + m0 + duration, true));
        for _ in 0..80 {
            push(&mut s, &mut t, end);
        }
        let r0 = t;
        let back = 0.9;
        let start = starts.get(k + 1).copied().unwrap_or(start);
        let nb = (back * RATE).round() as usize;
        for i in 0..nb {
            let tau = i as f64 * dt_s / back;
            let p = tau.powi(3) * (10.0 - 15.0 * tau + 6.0 * tau * tau);
            push(
                &mut s,
                &mut t,
                [
                    end[0] + p * (start[0] - end[0]),
                    end[1] + p * (start[1] - end[1]),
                ],
            );
        }
        s.movements.push((t0 + r0, t0 + r0 + back, false));
    }
    for _ in 0..80 {
        push(&mut s, &mut t, starts[starts.len() - 1]);
    }
    s
}

/// JointState messages of a session: joints reversed, with an extra joint.
pub fn joint_states(s: &Session) -> Vec<(u64, JointState)> {
    s.t.iter()
        .zip(&s.q)
        .map(|(&t, q)| {
            let stamp = Time::from_secs_f64(t).expect("time");
            (
                stamp.to_nanos() as u64,
                JointState {
                    header: Header::new(stamp, "base"),
                    name: vec!["elbow".into(), "wrist".into(), "shoulder".into()],
                    position: vec![q[1], 0.1, q[0]],
                    velocity: vec![],
                    effort: vec![],
                },
            )
        })
        .collect()
}

/// Writes the session's joint states as `/joint_states` into a new MCAP file.
pub fn write_bag(path: &Path, s: &Session) {
    let mut w = BagWriter::create(path).expect("create bag");
    let ch = w
        .add_channel_with_qos::<JointState>("/joint_states", Qos::sensor_data(10))
        .expect("channel");
    for (ns, m) in joint_states(s) {
        w.write(ch, ns, &m).expect("write");
    }
    w.finish().expect("finish");
}
