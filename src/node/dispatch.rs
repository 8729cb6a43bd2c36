//! Identification off the async threads: a bounded queue drained by one worker that runs
//! each identification on tokio's blocking pool.
//!
//! Every submitted segment produces exactly one result through the sink: its
//! identification, or a rejection when the queue is full or the node is shutting down.

use super::pipeline::{complete, Identified, SegmentIdentifier, SegmentResult, Work};
use crate::report::{Method, SegmentReport, SegmentStatus};
use crate::segment::Segment;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use tokio::sync::mpsc;
use tokio::task::JoinHandle;

/// Receives every result (called from the submitting task or the worker).
pub type Sink = Arc<dyn Fn(SegmentResult) + Send + Sync>;

struct Job {
    segment: Segment,
    origin: Option<f64>,
}

/// How a shutdown went.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ShutdownSummary {
    /// Queued segments identified during the grace period.
    pub finished: u64,
    /// Queued segments reported as rejected because the grace period ran out.
    pub abandoned: u64,
}

/// The bounded identification queue and its worker.
pub struct Dispatcher {
    tx: mpsc::Sender<Job>,
    capacity: usize,
    method: Method,
    sink: Sink,
    stop: Arc<AtomicBool>,
    overflows: AtomicU64,
    finished: Arc<AtomicU64>,
    abandoned: Arc<AtomicU64>,
    worker: JoinHandle<()>,
}

fn rejected(
    method: Method,
    origin: Option<f64>,
    segment: &Segment,
    reason: String,
) -> SegmentResult {
    let report = SegmentReport {
        id: 0,
        start: 0.0,
        end: 0.0,
        status: SegmentStatus::Rejected,
        reason,
        weights: BTreeMap::new(),
        weight_std: BTreeMap::new(),
        rmse_deg: None,
        solve_time_s: 0.0,
        doc_solves: 0,
        method,
        singular_values: Vec::new(),
        fit: Default::default(),
    };
    complete(
        origin,
        segment,
        Identified {
            report,
            reconstruction: None,
        },
    )
}

impl Dispatcher {
    /// Starts the worker on the current tokio runtime. `capacity` (>= 1) bounds the
    /// segments waiting for identification.
    pub fn start(identifier: Arc<dyn SegmentIdentifier>, capacity: usize, sink: Sink) -> Self {
        let capacity = capacity.max(1);
        let (tx, mut rx) = mpsc::channel::<Job>(capacity);
        let stop = Arc::new(AtomicBool::new(false));
        let finished = Arc::new(AtomicU64::new(0));
        let abandoned = Arc::new(AtomicU64::new(0));
        let method = identifier.method();
        let worker = {
            let (sink, stop) = (sink.clone(), stop.clone());
            let (finished, abandoned) = (finished.clone(), abandoned.clone());
            tokio::spawn(async move {
                while let Some(job) = rx.recv().await {
                    if stop.load(Ordering::SeqCst) {
                        abandoned.fetch_add(1, Ordering::SeqCst);
                        sink(rejected(
                            method,
                            job.origin,
                            &job.segment,
                            "not identified: the node shut down first".to_string(),
                        ));
                        continue;
                    }
                    let id = identifier.clone();
                    let job = Arc::new(job);
                    let j = job.clone();
                    let result = tokio::task::spawn_blocking(move || {
                        let identified = id.identify(&j.segment);
                        complete(j.origin, &j.segment, identified)
                    })
                    .await;
                    let result = result.unwrap_or_else(|e| {
                        let mut r = rejected(
                            method,
                            job.origin,
                            &job.segment,
                            format!("identification crashed: {e}"),
                        );
                        r.report.status = SegmentStatus::Failed;
                        r
                    });
                    finished.fetch_add(1, Ordering::SeqCst);
                    sink(result);
                }
            })
        };
        Self {
            tx,
            capacity,
            method,
            sink,
            stop,
            overflows: AtomicU64::new(0),
            finished,
            abandoned,
            worker,
        }
    }

    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Segments waiting (not counting the one being identified).
    pub fn queue_len(&self) -> usize {
        self.capacity - self.tx.capacity()
    }

    /// Segments rejected so far because the queue was full.
    pub fn overflows(&self) -> u64 {
        self.overflows.load(Ordering::SeqCst)
    }

    /// Hands one piece of work over; never blocks. Finished work goes straight to the sink.
    pub fn submit(&self, origin: Option<f64>, work: Work) {
        match work {
            Work::Done(result) => (self.sink)(result),
            Work::Identify(segment) => {
                if let Err(e) = self.tx.try_send(Job { segment, origin }) {
                    let (job, reason) = match e {
                        mpsc::error::TrySendError::Full(job) => {
                            self.overflows.fetch_add(1, Ordering::SeqCst);
                            (
                                job,
                                format!(
                                    "identification queue full ({} segments waiting)",
                                    self.capacity
                                ),
                            )
                        }
                        mpsc::error::TrySendError::Closed(job) => {
                            (job, "not identified: the node is shutting down".to_string())
                        }
                    };
                    (self.sink)(rejected(self.method, job.origin, &job.segment, reason));
                }
            }
        }
    }

    /// Closes the queue and lets the worker finish the queued segments for up to `grace`;
    /// what is still queued then is reported as rejected. Waits for the segment in flight.
    pub async fn shutdown(self, grace: std::time::Duration) -> ShutdownSummary {
        let done_before = self.finished.load(Ordering::SeqCst);
        let Dispatcher {
            tx, stop, worker, ..
        } = self;
        drop(tx);
        let mut worker = worker;
        if tokio::time::timeout(grace, &mut worker).await.is_err() {
            stop.store(true, Ordering::SeqCst);
            let _ = worker.await;
        }
        ShutdownSummary {
            finished: self.finished.load(Ordering::SeqCst) - done_before,
            abandoned: self.abandoned.load(Ordering::SeqCst),
        }
    }
}
