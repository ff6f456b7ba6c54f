//! Simulating a loaded scene frame by frame into an MCAP log, and resuming
//! a log whose run was killed from its newest checkpoint.

use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use hair_io::log::{FrameLogReader, FrameLogWriter, FrameRecord, LogOptions, diff_scenes};
use hair_sim::{FrameStats, SimError, Simulation, StageTimes, checkpoint};

use crate::load::{LoadedScene, SOURCE_METADATA};
use crate::log_thread::with_log_thread;
use crate::viz::{head_pose, with_colliders};

/// What a resumed run recovered and kept.
#[derive(Debug, Clone, PartialEq)]
pub struct ResumeInfo {
    /// Complete frames read back from the log (all of them for a finished log).
    pub frames_read: u64,
    /// Why the log had to be recovered (no summary: the run was killed), if it did.
    pub recovered: Option<String>,
    /// The frame of the checkpoint the run continued from; frames after it
    /// were simulated again.
    pub checkpoint_frame: u64,
    /// Newer checkpoints that were damaged and passed over, and why.
    pub skipped_checkpoints: Vec<String>,
}

/// What a run did.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// Frames simulated (the log holds one more: the rest pose as frame 0).
    pub frames: u64,
    /// Vertices stepped.
    pub vertices: usize,
    /// Steps per frame.
    pub steps_per_frame: u32,
    /// Stage times summed over the run.
    pub times: StageTimes,
    /// Wall-clock seconds the frame loop spent on the log: writing the rest
    /// pose (and, resuming, reopening the log), then handing each frame to
    /// the writer thread (copying its state, waiting while the writer is a
    /// frame behind) and waiting for the summary at the end.
    pub logging_s: f64,
    /// Seconds the writer thread spent encoding and writing frames,
    /// overlapped with the steps (the log is written on a thread of its own).
    pub log_writer_s: f64,
    /// Wall-clock seconds of the frame loop: stepping every frame, logging
    /// it, and finishing the log (loading, set-up and the rest pose not
    /// included).
    pub loop_s: f64,
    /// Wall-clock seconds of the whole run.
    pub wall_s: f64,
    /// Names of the stages that ran, in order.
    pub stages: Vec<&'static str>,
    /// Names of the effects in the scene.
    pub effects: Vec<&'static str>,
    /// Statistics of the last frame.
    pub last: Option<FrameStats>,
    /// Density-target energy `E` after the first frame (with a target).
    pub first_target_energy: Option<f64>,
    /// The blow-up or other simulation error that stopped the run early; the
    /// log holds every frame before it.
    pub stopped_by: Option<SimError>,
    /// The caller stopped the run (its progress callback returned
    /// [`ControlFlow::Break`], say on Ctrl-C) after frame `frames`: the log is
    /// finished with every frame up to it, and `--resume` continues it.
    pub interrupted: bool,
    /// Set for a run resumed with [`resume_log`].
    pub resumed: Option<ResumeInfo>,
    /// Checkpoints written, and their total bytes.
    pub checkpoints: (u64, u64),
}

/// Log metadata record of the run's plan: `frames` (the last frame number),
/// `checkpoint_every` and, when the Foxglove channels are on,
/// `foxglove_every`, which a resume follows.
pub const RUN_METADATA: &str = "hair.run";

/// The simulation of `loaded`, with its density target set.
fn new_simulation(loaded: &LoadedScene) -> Result<Simulation> {
    let mut sim = Simulation::new(&loaded.scene, &loaded.groom, &loaded.meshes)?;
    if let Some(points) = &loaded.target_points {
        sim.set_density_target(points)?;
    }
    Ok(sim)
}

/// Simulates `frames` frames of `loaded` and logs them to `out`; calls
/// `progress(frame_done)` after each frame, which stops the run by returning
/// [`ControlFlow::Break`]. A simulation that blows up stops the run too: the
/// log is finished with every good frame and the error is returned in the
/// report, not as `Err`.
///
/// Every [`LogOptions::checkpoint_every`]-th frame and the last carry the
/// exact simulation state ([`hair_sim::checkpoint`]), from which
/// [`resume_log`] continues a killed run.
pub fn simulate_to_log(
    loaded: &LoadedScene,
    frames: u64,
    out: &Path,
    options: &LogOptions,
    progress: impl FnMut(u64) -> ControlFlow<()>,
) -> Result<RunReport> {
    let wall = Instant::now();
    let sim = new_simulation(loaded)?;
    let options = &with_colliders(options, loaded);
    let mut log = FrameLogWriter::create(out, options, &loaded.text, &loaded.groom)?;
    let effects = sim.effect_names();
    let mut stage_map = BTreeMap::new();
    stage_map.insert("effects".to_string(), effects.join(","));
    stage_map.insert("solver".to_string(), format!("{:?}", sim.solver_kind()));
    log.write_stages(&stage_map)?;
    if let Some(dir) = loaded.path.as_deref().and_then(Path::parent) {
        // Where the scene's relative paths (meshes for drawing) resolve from.
        let dir = std::fs::canonicalize(if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        })
        .unwrap_or_else(|_| dir.to_path_buf());
        let source = BTreeMap::from([("scene_dir".to_string(), dir.display().to_string())]);
        log.write_metadata(SOURCE_METADATA, &source)?;
    }
    let mut plan = BTreeMap::from([
        ("frames".to_string(), frames.to_string()),
        (
            "checkpoint_every".to_string(),
            options.checkpoint_every.to_string(),
        ),
    ]);
    if options.foxglove_every > 0 {
        // Only when on: a log without the Foxglove channels keeps its bytes.
        plan.insert("foxglove_every".to_string(), options.foxglove_every.to_string());
    }
    log.write_metadata(RUN_METADATA, &plan)?;
    let mut run = Run::new(&sim, options, frames);
    let t = Instant::now();
    let ckpt = options
        .checkpoint_due(0, frames)
        .then(|| checkpoint::encode(&sim.state()));
    if let Some(c) = &ckpt {
        run.checkpoints.0 += 1;
        run.checkpoints.1 += c.len() as u64;
    }
    log.write_record(&FrameRecord {
        checkpoint: ckpt.as_deref(),
        head: Some(head_pose(&sim.head_at(0.0))),
        ..FrameRecord::new(0, 0.0, sim.positions(), sim.velocities())
    })?;
    run.logging_s += t.elapsed().as_secs_f64();
    run.finish(sim, log, wall, effects, None, progress)
}

/// Continues the run logged in `log` (typically killed mid-way, then a file
/// with no summary) up to frame `frames` (default: the plan recorded in the
/// log, else the scene's `frames`): the newest checkpoint at or before the
/// last complete frame is restored, the log is kept up to that frame and
/// the rest is simulated again, so the finished log is the one an
/// uninterrupted run writes (byte for byte with the same options).
///
/// A damaged newest checkpoint is passed over for the newest good one (the
/// report says which were skipped). Refuses a log written from another
/// scene text, one without a usable checkpoint, and a `frames` short of the
/// frames the log already holds (that would drop completed frames), naming
/// the file.
pub fn resume_log(
    loaded: &LoadedScene,
    frames: Option<u64>,
    log_path: &Path,
    options: &LogOptions,
    progress: impl FnMut(u64) -> ControlFlow<()>,
) -> Result<RunReport> {
    let wall = Instant::now();
    let name = log_path.display();
    let mut reader = FrameLogReader::open(log_path)?;
    let summary = reader.summary().clone();
    match summary.scene_toml.as_deref() {
        None => bail!("{name}: the log holds no scene, so it cannot be resumed"),
        Some(text) if text != loaded.text => {
            let keys: Vec<String> = diff_scenes(text, &loaded.text)
                .into_iter()
                .map(|d| d.key)
                .collect();
            bail!(
                "{name} was written from a different scene text (differs at: {}); resume with the scene it was run from",
                if keys.is_empty() {
                    "formatting or comments".to_string()
                } else {
                    keys.join(", ")
                }
            );
        }
        Some(_) => {}
    }
    let plan = summary.metadata.get(RUN_METADATA);
    let planned = |key: &str| plan.and_then(|m| m.get(key)).and_then(|v| v.parse::<u64>().ok());
    let frames = frames
        .or_else(|| planned("frames"))
        .unwrap_or(loaded.scene.frames);
    let mut options = options.clone();
    if let Some(k) = planned("checkpoint_every").and_then(|k| u32::try_from(k).ok()) {
        options.checkpoint_every = k;
    }
    // The Foxglove channels go on as the log has them (none when its plan
    // does not say), so the finished file is the uninterrupted run's.
    options.foxglove_every = planned("foxglove_every")
        .and_then(|k| u32::try_from(k).ok())
        .unwrap_or(0);
    let mut options = with_colliders(&options, loaded);
    // The chunks go on in the log's compression, so the finished file is
    // the uninterrupted run's.
    if let [one] = summary.compression.as_slice()
        && let Ok(c) = one.parse()
    {
        options.compression = c;
    }
    let Some(first) = summary.first_frame else {
        bail!("{name}: no complete frame could be read back; run again without --resume");
    };
    let last = first + summary.frames - 1;
    if frames < last {
        bail!(
            "{name} holds frames up to {last}: resuming to frame {frames} would drop the completed frames {}..={last}; resume with --frames {last} or more",
            frames + 1
        );
    }
    let vertices = loaded.groom.vertex_count();
    let (found, skipped) = reader.latest_good_checkpoint(last, |frame, bytes| {
        let state = checkpoint::decode(bytes, vertices).map_err(|e| e.to_string())?;
        if state.frame == frame {
            Ok(state)
        } else {
            Err(format!("it holds the state after frame {}", state.frame))
        }
    });
    drop(reader);
    let skipped: Vec<String> = skipped
        .into_iter()
        .map(|d| match d.frame {
            Some(f) => format!("the checkpoint of frame {f} (byte {}): {}", d.offset, d.reason),
            None => format!("the checkpoint chunk at byte {}: {}", d.offset, d.reason),
        })
        .collect();
    let Some((ck_frame, state)) = found else {
        bail!(
            "{name}: no usable checkpoint at or before frame {last} (the run was logged with checkpoints off, or by an older hair{}); run again without --resume",
            if skipped.is_empty() {
                String::new()
            } else {
                format!("; damaged: {}", skipped.join("; "))
            }
        );
    };
    let mut sim = new_simulation(loaded)?;
    sim.restore(&state)
        .with_context(|| format!("{name}: checkpoint of frame {ck_frame}"))?;
    let t = Instant::now();
    let (log, _) = FrameLogWriter::resume_through(log_path, &options, Some(ck_frame))?;
    let effects = sim.effect_names();
    let mut run = Run::new(&sim, &options, frames);
    run.logging_s += t.elapsed().as_secs_f64();
    let info = ResumeInfo {
        frames_read: summary.frames,
        recovered: summary.recovered.map(|r| r.reason),
        checkpoint_frame: ck_frame,
        skipped_checkpoints: skipped,
    };
    run.finish(sim, log, wall, effects, Some(info), progress)
}

/// The frame loop shared by a fresh and a resumed run.
struct Run {
    options: LogOptions,
    frames: u64,
    vertices: usize,
    logging_s: f64,
    checkpoints: (u64, u64),
}

impl Run {
    fn new(sim: &Simulation, options: &LogOptions, frames: u64) -> Self {
        Self {
            options: options.clone(),
            frames,
            vertices: sim.positions().len(),
            logging_s: 0.0,
            checkpoints: (0, 0),
        }
    }

    /// Steps `sim` from its current frame to `self.frames`, logging each
    /// frame, then finishes the log.
    fn finish(
        mut self,
        mut sim: Simulation,
        log: FrameLogWriter,
        wall: Instant,
        effects: Vec<&'static str>,
        resumed: Option<ResumeInfo>,
        mut progress: impl FnMut(u64) -> ControlFlow<()>,
    ) -> Result<RunReport> {
        let mut times = StageTimes::default();
        let mut stages: Vec<&'static str> = Vec::new();
        let mut last: Option<FrameStats> = None;
        let mut first_target_energy = None;
        let mut stopped_by = None;
        let mut interrupted = false;
        let start = sim.frame();
        let (frames, options) = (self.frames, &self.options);
        let mut handing_over_s = 0.0;
        let frame_loop = Instant::now();
        let ((), written) = with_log_thread(log, |writer| {
            for _ in start..frames {
                let stats = match sim.step_frame() {
                    Ok(s) => s,
                    Err(e) => {
                        stopped_by = Some(e);
                        return;
                    }
                };
                times += &stats.times;
                for s in &stats.stages {
                    if !stages.contains(&s.name()) {
                        stages.push(s.name());
                    }
                }
                let t = Instant::now();
                // Reproducible statistics go to the stats channel; wall-clock
                // ones to the timing channel only (never digested; written
                // with LogOptions::timing).
                let frame = stats.frame + 1;
                let sent = writer.send(
                    frame,
                    stats.time_s,
                    &sim,
                    stats.reproducible_values(),
                    stats.wall_clock_values(),
                    options.checkpoint_due(frame, frames),
                );
                handing_over_s += t.elapsed().as_secs_f64();
                if sent.is_err() {
                    // The writer's error is returned below.
                    return;
                }
                if last.is_none() {
                    first_target_energy = stats.density_target_energy;
                }
                last = Some(stats);
                if progress(frame).is_break() {
                    interrupted = frame < frames;
                    return;
                }
            }
        });
        let loop_s = frame_loop.elapsed().as_secs_f64();
        // The writer's error, if it stopped (it says why).
        let written = written?;
        self.logging_s += handing_over_s + written.drain_s;
        self.checkpoints.0 += written.checkpoints.0;
        self.checkpoints.1 += written.checkpoints.1;
        Ok(RunReport {
            frames: last.as_ref().map_or(start, |s| s.frame + 1),
            vertices: self.vertices,
            steps_per_frame: last.as_ref().map_or(0, |s| s.steps),
            times,
            logging_s: self.logging_s,
            log_writer_s: written.busy_s,
            loop_s,
            wall_s: wall.elapsed().as_secs_f64(),
            stages,
            effects,
            last,
            first_target_energy,
            stopped_by,
            interrupted,
            resumed,
            checkpoints: self.checkpoints,
        })
    }
}
