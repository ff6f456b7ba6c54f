//! Recovering a log cut short (no readable summary): a linear walk that
//! keeps every complete chunk whose CRC checks out.

use std::collections::BTreeMap;

use mcap::records::{Record, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::chunk::{Registry, chunk_compression, decode_chunk, record_limit};
use super::{ChannelInfo, CheckpointChunk, ChunkRef, FrameLogReader, MAGIC, Recovery, read_up_to};
use crate::log::payload::{Topology, decode_topology};
use crate::log::records::parse_checked;
use crate::log::{CHECKPOINT_TOPIC, STATE_TOPIC, STATS_TOPIC, TIMING_TOPIC, TOPOLOGY_TOPIC};
use crate::{IoError, Location};

impl FrameLogReader {
    /// Walks the file record by record, keeping every complete chunk.
    pub(super) fn recover(&mut self, why: String) -> Result<(), IoError> {
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_emit_chunks(true)
                .with_record_length_limit(self.len as usize),
        );
        let mut reg = Registry::default();
        let mut counts: BTreeMap<u16, u64> = BTreeMap::new();
        let mut offset = 0u64; // of the next record (after the magic)
        let mut pos = 0u64; // bytes fed to the reader
        let mut valid = MAGIC.len() as u64;
        let mut topology = None;
        let mut frames = 0u64;
        let mut times = (None, None);
        let mut compression = Vec::new();
        let mut pending: Vec<(u64, Vec<u8>)> = Vec::new();
        let stop: String;
        'walk: loop {
            let event = match reader.next_event() {
                None => {
                    stop = "end of file".into();
                    break;
                }
                Some(e) => e,
            };
            match event {
                Ok(LinearReadEvent::ReadRequest(n)) => {
                    let n = n.min((self.len - pos.min(self.len)) as usize).max(1);
                    let buf = reader.insert(n);
                    let got = match read_up_to(&mut self.src, pos, buf) {
                        Ok(g) => g,
                        Err(e) => {
                            stop = format!("read error: {e}");
                            break;
                        }
                    };
                    pos += got as u64;
                    reader.notify_read(got);
                }
                Ok(LinearReadEvent::Record { data, opcode }) => {
                    let at = if offset == 0 { MAGIC.len() as u64 } else { offset };
                    let end = at + 9 + data.len() as u64;
                    offset = end;
                    match opcode {
                        op::SCHEMA | op::CHANNEL | op::METADATA => match parse_checked(opcode, data) {
                            Ok(Record::Metadata(m)) => self.add_metadata(m.name, m.metadata),
                            Ok(r) => reg.add(&r),
                            Err(e) => {
                                stop = format!("record at byte {at}: {e}");
                                break;
                            }
                        },
                        op::CHUNK => pending.push((at, data.to_vec())),
                        op::DATA_END | op::FOOTER => {
                            stop = "end of the data section".into();
                            break;
                        }
                        _ => {}
                    }
                    // Decode chunks outside the borrow of `reader`.
                    for (at, body) in pending.drain(..) {
                        let limit = topology
                            .as_ref()
                            .map(|t: &Topology| record_limit(t.vertex_count()));
                        let msgs = match decode_chunk(&body, &mut reg, |_, _| true, limit) {
                            Ok(m) => m,
                            Err(e) => {
                                stop = format!("chunk at byte {at}: {e}");
                                break 'walk;
                            }
                        };
                        let mut chunk_frames = 0u64;
                        let state = reg.channel(STATE_TOPIC);
                        if topology.is_none()
                            && let Some(topo) = reg.channel(TOPOLOGY_TOPIC)
                            && let Some(m) = msgs.iter().find(|m| m.channel == topo)
                        {
                            topology = Some(
                                decode_topology(&m.data).map_err(|e| self.log_err(Location::Byte(at), e))?,
                            );
                        }
                        for m in &msgs {
                            *counts.entry(m.channel).or_default() += 1;
                            if Some(m.channel) == state {
                                let time = decode_time(&m.data);
                                times.0.get_or_insert(time);
                                times.1 = Some(time);
                                chunk_frames += 1;
                            }
                        }
                        compression.push(chunk_compression(&body));
                        if chunk_frames > 0 {
                            self.chunks.push(ChunkRef {
                                offset: at,
                                length: 9 + body.len() as u64,
                                first: frames,
                                count: chunk_frames,
                            });
                            frames += chunk_frames;
                        }
                        let ck = reg.channel(CHECKPOINT_TOPIC);
                        if msgs.iter().any(|m| Some(m.channel) == ck) {
                            self.checkpoint_chunks.push(CheckpointChunk::new(
                                at,
                                9 + body.len() as u64,
                                &self.chunks,
                            ));
                        }
                        valid = at + 9 + body.len() as u64;
                    }
                    if opcode != op::CHUNK {
                        valid = valid.max(end);
                    }
                }
                Err(e) => {
                    stop = match e {
                        mcap::McapError::UnexpectedEof => "the file ends in the middle of a record".into(),
                        e => format!("{e} after byte {valid}"),
                    };
                    break;
                }
            }
        }
        self.state_channel = reg.channel(STATE_TOPIC).ok_or_else(|| {
            self.log_err(
                Location::File,
                format!("{why}; no {STATE_TOPIC} channel recovered ({stop})"),
            )
        })?;
        self.stats_channel = reg.channel(STATS_TOPIC);
        self.checkpoint_channel = reg.channel(CHECKPOINT_TOPIC);
        self.timing_channel = reg.channel(TIMING_TOPIC);
        self.topology = topology
            .ok_or_else(|| self.log_err(Location::File, format!("{why}; no topology recovered ({stop})")))?;
        self.summary.channels = reg
            .channels
            .iter()
            .map(|(&id, (topic, schema, enc))| ChannelInfo {
                id,
                topic: topic.clone(),
                schema: reg.schemas.get(schema).cloned(),
                message_encoding: enc.clone(),
                message_count: counts.get(&id).copied().unwrap_or(0),
            })
            .collect();
        compression.sort();
        compression.dedup();
        self.summary.compression = compression;
        self.summary.recovered = Some(Recovery {
            frames_recovered: frames,
            valid_bytes: valid,
            reason: format!("{why}; stopped at {stop}"),
        });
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
