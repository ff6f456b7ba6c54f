//! The frame log written on a thread of its own.
//!
//! Logging a Sintel frame (encoding 4.4 MB of state, LZ4, checksums, the
//! write) is serial work. Done in the frame loop it leaves one of two cores
//! idle while the other logs; handed to a writer thread it overlaps the next
//! frame's steps, so the run pays for it once spread over both cores instead
//! of once on a single one. The loop keeps only the copy of the frame's state
//! and the hand-over.
//!
//! The records reach [`FrameLogWriter::write_record`] in the order they were
//! sent, so the file is byte for byte the one a synchronous loop writes. At
//! most one frame waits while another is written; a frame's position and
//! velocity buffers come back to the loop for the next frame.

use std::sync::mpsc::{Receiver, Sender, SyncSender, channel, sync_channel};
use std::time::Instant;

use anyhow::{Result, anyhow};
use hair_core::Vec3;
use hair_io::log::HeadPose;
use hair_io::log::{FrameLogWriter, FrameRecord};
use hair_sim::{SimState, Simulation, checkpoint};

use crate::viz::head_pose;

/// One frame, owned, on its way to the writer.
struct Outgoing {
    frame: u64,
    time_s: f64,
    positions: Vec<Vec3>,
    velocities: Vec<Vec3>,
    stats: Vec<(&'static str, f64)>,
    timing: Vec<(String, f64)>,
    /// The exact state, encoded by the writer ([`checkpoint::encode`]).
    checkpoint: Option<SimState>,
    /// The head's pose at `time_s` (logged when Foxglove channels are on).
    head: HeadPose,
}

/// What the writer did, once the log is finished.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Written {
    /// Checkpoints written, and their total bytes.
    pub checkpoints: (u64, u64),
    /// Seconds the writer spent encoding and writing (overlapped with the
    /// steps).
    pub busy_s: f64,
    /// Seconds the loop waited, once done, for the writer to finish the log.
    pub drain_s: f64,
}

/// The frame loop's end of the writer: hands frames over.
pub(crate) struct LogSender {
    to_writer: SyncSender<Outgoing>,
    spare: Receiver<(Vec<Vec3>, Vec<Vec3>)>,
}

/// The writer has stopped: its error is returned by [`with_log_thread`].
#[derive(Debug)]
pub(crate) struct WriterStopped;

impl LogSender {
    /// Hands `sim`'s current frame over: its `f32` positions and velocities,
    /// the head pose, the statistics, and with `checkpoint` its exact state. Waits while the
    /// writer still has a frame queued.
    pub(crate) fn send(
        &self,
        frame: u64,
        time_s: f64,
        sim: &Simulation,
        stats: Vec<(&'static str, f64)>,
        timing: Vec<(String, f64)>,
        checkpoint: bool,
    ) -> Result<(), WriterStopped> {
        // Buffers of a frame already written, or new ones for the first two.
        let (mut positions, mut velocities) = self.spare.try_recv().unwrap_or_default();
        positions.clear();
        positions.extend_from_slice(sim.positions());
        velocities.clear();
        velocities.extend_from_slice(sim.velocities());
        let out = Outgoing {
            frame,
            time_s,
            positions,
            velocities,
            stats,
            timing,
            checkpoint: checkpoint.then(|| sim.state()),
            head: head_pose(&sim.head_at(time_s)),
        };
        self.to_writer.send(out).map_err(|_| WriterStopped)
    }
}

/// Runs `body` with a sender to a writer thread that owns `log`, then
/// finishes the log. Returns `body`'s result and the writer's: the first
/// write error, or what it wrote. A failed write stops the writer; `body`
/// sees [`WriterStopped`] from its next send.
pub(crate) fn with_log_thread<R>(
    log: FrameLogWriter,
    body: impl FnOnce(&LogSender) -> R,
) -> (R, Result<Written>) {
    let (to_writer, from_loop) = sync_channel::<Outgoing>(1);
    let (back, spare) = channel();
    std::thread::scope(|scope| {
        let writer = scope.spawn(move || write_all(log, from_loop, back));
        let sender = LogSender { to_writer, spare };
        let r = body(&sender);
        let t = Instant::now();
        drop(sender);
        let written = match writer.join() {
            Ok(w) => w.map(|w| Written {
                drain_s: t.elapsed().as_secs_f64(),
                ..w
            }),
            Err(panic) => std::panic::resume_unwind(panic),
        };
        (r, written)
    })
}

/// The writer thread: every frame in order, then the log's summary.
fn write_all(
    mut log: FrameLogWriter,
    frames: Receiver<Outgoing>,
    back: Sender<(Vec<Vec3>, Vec<Vec3>)>,
) -> Result<Written> {
    let mut w = Written::default();
    for f in frames {
        let t = Instant::now();
        let ckpt = f.checkpoint.as_ref().map(checkpoint::encode);
        if let Some(c) = &ckpt {
            w.checkpoints.0 += 1;
            w.checkpoints.1 += c.len() as u64;
        }
        let timing: Vec<(&str, f64)> = f.timing.iter().map(|(k, v)| (k.as_str(), *v)).collect();
        log.write_record(&FrameRecord {
            stats: &f.stats,
            timing: &timing,
            checkpoint: ckpt.as_deref(),
            head: Some(f.head),
            ..FrameRecord::new(f.frame, f.time_s, &f.positions, &f.velocities)
        })?;
        w.busy_s += t.elapsed().as_secs_f64();
        // The loop may have finished already; then the buffers are dropped.
        let _ = back.send((f.positions, f.velocities));
    }
    let t = Instant::now();
    log.finish().map_err(|e| anyhow!(e))?;
    w.busy_s += t.elapsed().as_secs_f64();
    Ok(w)
}
