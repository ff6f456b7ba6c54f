//! Recovering a log cut short (no readable summary): a linear walk that
//! keeps every complete chunk whose CRC checks out.

use std::collections::BTreeMap;

use mcap::records::{Record, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::chunk::{Registry, chunk_compression, decode_chunk, record_limit};
use super::{CheckpointChunk, ChunkRef, FrameLogReader, MAGIC, Recovery, read_up_to};
use crate::log::payload::{Topology, decode_topology};
use crate::log::records::parse_checked;
use crate::log::{CHECKPOINT_TOPIC, STATE_TOPIC, TOPOLOGY_TOPIC};
use crate::{IoError, Location};

/// What the walk has gathered besides the chunks (which go straight into
/// the reader's index) and the metadata (into its summary).
struct Scan {
    reg: Registry,
    /// Messages per channel in the chunks kept.
    counts: BTreeMap<u16, u64>,
    /// Offset of the next record (0 before the first, which follows the
    /// magic).
    offset: u64,
    /// Bytes fed to the record reader.
    pos: u64,
    /// Bytes from the start of the file that hold the records kept.
    valid: u64,
    topology: Option<Topology>,
    frames: u64,
    /// Simulated time of the first and last frame kept.
    times: (Option<f64>, Option<f64>),
    compression: Vec<String>,
}

impl FrameLogReader {
    /// Walks the file record by record, keeping every complete chunk.
    pub(super) fn recover(&mut self, why: String) -> Result<(), IoError> {
        let mut scan = Scan {
            reg: Registry::default(),
            counts: BTreeMap::new(),
            offset: 0,
            pos: 0,
            valid: MAGIC.len() as u64,
            topology: None,
            frames: 0,
            times: (None, None),
            compression: Vec::new(),
        };
        let stop = self.walk(&mut scan)?;
        self.adopt_recovered(scan, &why, &stop)
    }

    /// Feeds the file to a record reader until the records end or one is
    /// damaged; returns why it stopped. Only an unreadable topology is an
    /// error: without it no frame can be checked.
    fn walk(&mut self, scan: &mut Scan) -> Result<String, IoError> {
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_emit_chunks(true)
                .with_record_length_limit(self.len as usize),
        );
        loop {
            let Some(event) = reader.next_event() else {
                return Ok("end of file".into());
            };
            let stop = match event {
                Ok(LinearReadEvent::ReadRequest(n)) => {
                    let n = n.min((self.len - scan.pos.min(self.len)) as usize).max(1);
                    let buf = reader.insert(n);
                    match read_up_to(&mut self.src, scan.pos, buf) {
                        Ok(got) => {
                            scan.pos += got as u64;
                            reader.notify_read(got);
                            None
                        }
                        Err(e) => Some(format!("read error: {e}")),
                    }
                }
                Ok(LinearReadEvent::Record { data, opcode }) => self.scan_record(scan, opcode, data)?,
                Err(mcap::McapError::UnexpectedEof) => Some("the file ends in the middle of a record".into()),
                Err(e) => Some(format!("{e} after byte {}", scan.valid)),
            };
            if let Some(stop) = stop {
                return Ok(stop);
            }
        }
    }

    /// Takes in one record of the data section: schemas, channels and
    /// metadata as they come, chunks whole; `Some(why)` ends the walk.
    fn scan_record(&mut self, scan: &mut Scan, opcode: u8, data: &[u8]) -> Result<Option<String>, IoError> {
        let at = if scan.offset == 0 {
            MAGIC.len() as u64
        } else {
            scan.offset
        };
        let end = at + 9 + data.len() as u64;
        scan.offset = end;
        match opcode {
            op::SCHEMA | op::CHANNEL | op::METADATA => match parse_checked(opcode, data) {
                Ok(Record::Metadata(m)) => self.add_metadata(m.name, m.metadata),
                Ok(r) => scan.reg.add(&r),
                Err(e) => return Ok(Some(format!("record at byte {at}: {e}"))),
            },
            op::CHUNK => return self.scan_chunk(scan, at, data),
            op::DATA_END | op::FOOTER => return Ok(Some("end of the data section".into())),
            // No record has opcode 0: it is what a zero-filled tail (space a
            // crash left allocated, a sparse file) reads as. Stopping here
            // keeps the walk from crawling through it 9 bytes at a time.
            0 => return Ok(Some(format!("zero bytes from byte {at}, not a record"))),
            _ => {}
        }
        scan.valid = scan.valid.max(end);
        Ok(None)
    }

    /// Decodes the chunk record `body` at `at` and indexes its frames and
    /// checkpoints; a chunk that does not decode (cut short, CRC mismatch)
    /// ends the walk.
    fn scan_chunk(&mut self, scan: &mut Scan, at: u64, body: &[u8]) -> Result<Option<String>, IoError> {
        let limit = scan.topology.as_ref().map(|t| record_limit(t.vertex_count()));
        let msgs = match decode_chunk(body, &mut scan.reg, |_, _| true, limit) {
            Ok(m) => m,
            Err(e) => return Ok(Some(format!("chunk at byte {at}: {e}"))),
        };
        let length = 9 + body.len() as u64;
        let state = scan.reg.channel(STATE_TOPIC);
        if scan.topology.is_none()
            && let Some(topo) = scan.reg.channel(TOPOLOGY_TOPIC)
            && let Some(m) = msgs.iter().find(|m| m.channel == topo)
        {
            scan.topology = Some(decode_topology(&m.data).map_err(|e| self.log_err(Location::Byte(at), e))?);
        }
        let mut chunk_frames = 0u64;
        for m in &msgs {
            *scan.counts.entry(m.channel).or_default() += 1;
            if Some(m.channel) == state {
                let time = decode_time(&m.data);
                scan.times.0.get_or_insert(time);
                scan.times.1 = Some(time);
                chunk_frames += 1;
            }
        }
        scan.compression.push(chunk_compression(body));
        if chunk_frames > 0 {
            self.chunks.push(ChunkRef {
                offset: at,
                length,
                first: scan.frames,
                count: chunk_frames,
            });
            scan.frames += chunk_frames;
        }
        let ck = scan.reg.channel(CHECKPOINT_TOPIC);
        if msgs.iter().any(|m| Some(m.channel) == ck) {
            self.checkpoint_chunks
                .push(CheckpointChunk::new(at, length, &self.chunks));
        }
        scan.valid = at + length;
        Ok(None)
    }

    /// Makes what the walk found the log's channels, topology and summary;
    /// a walk that found no state channel or no topology recovered nothing.
    fn adopt_recovered(&mut self, scan: Scan, why: &str, stop: &str) -> Result<(), IoError> {
        self.state_channel = scan.reg.channel(STATE_TOPIC).ok_or_else(|| {
            self.log_err(
                Location::File,
                format!("{why}; no {STATE_TOPIC} channel recovered ({stop})"),
            )
        })?;
        self.adopt_optional_channels(&scan.reg);
        self.topology = scan
            .topology
            .ok_or_else(|| self.log_err(Location::File, format!("{why}; no topology recovered ({stop})")))?;
        self.describe_channels(&scan.reg, &scan.counts, scan.compression);
        self.summary.recovered = Some(Recovery {
            frames_recovered: scan.frames,
            valid_bytes: scan.valid,
            reason: format!("{why}; stopped at {stop}"),
        });
        let times = scan.times;
        self.finish_summary((
            times.0.map(|t| (t * 1e9) as u64),
            times.1.map(|t| (t * 1e9) as u64),
        ))?;
        if let (Some(first), Some(last)) = times {
            self.summary.time_range_s = Some((first, last));
        }
        Ok(())
    }
}

fn decode_time(state: &[u8]) -> f64 {
    state
        .get(8..16)
        .and_then(|b| b.try_into().ok())
        .map_or(f64::NAN, |b| f64::from_bits(u64::from_le_bytes(b)))
}
