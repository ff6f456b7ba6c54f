//! Decoding chunk records: decompression, the CRC check, a bound on record
//! sizes, and the schema and channel records a chunk carries.

use std::collections::{BTreeMap, HashMap};

use mcap::records::{Record, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::ErrorKind;
use crate::log::records::{ChannelRecord, SummarySection, parse_checked};

/// Before the vertex count is known (the topology chunk), a record inside a
/// chunk may be at most this many times the compressed chunk, or 16 MiB.
const MAX_CHUNK_RATIO: u64 = 1024;
const MIN_CHUNK_BOUND: u64 = 16 << 20;

/// The largest record inside a chunk of a log of `vertices` vertices: the
/// state (24 bytes per vertex), the Foxglove strands (a 29-byte `Point3`
/// and at most 8 bytes of segment indices: 37) or a checkpoint (the `hair`
/// crate's f64 state: 56), plus room for stats. The colliders' update,
/// whose size does not follow the groom's, is in the topology's chunk,
/// read before the vertex count is known under the looser bound below.
/// Chunks are decoded record by record under this limit, so a corrupt length
/// cannot make the reader allocate far beyond what the log can hold.
pub(super) fn record_limit(vertices: usize) -> u64 {
    (1 << 20) + 64 * vertices as u64
}

/// A message decoded from a chunk.
pub(super) struct Msg {
    pub(super) channel: u16,
    pub(super) data: Vec<u8>,
}

/// Channel and schema records seen, by id.
#[derive(Default)]
pub(super) struct Registry {
    /// Schema names.
    pub(super) schemas: HashMap<u16, String>,
    pub(super) channels: BTreeMap<u16, ChannelRecord>,
}

impl Registry {
    /// The schemas and channels of a summary section.
    pub(super) fn of_summary(summary: &SummarySection) -> Self {
        Self {
            schemas: summary.schemas.iter().cloned().collect(),
            channels: summary.channels.iter().map(|c| (c.id, c.clone())).collect(),
        }
    }

    /// Adds `record` if it is a schema or a channel.
    pub(super) fn add(&mut self, record: &Record<'_>) {
        match record {
            Record::Schema { header, .. } => {
                self.schemas.insert(header.id, header.name.clone());
            }
            Record::Channel(c) => {
                self.channels.insert(c.id, ChannelRecord::of(c));
            }
            _ => {}
        }
    }

    /// The id of the (lowest-numbered) channel on `topic`.
    pub(super) fn channel(&self, topic: &str) -> Option<u16> {
        self.channels
            .iter()
            .find(|(_, c)| c.topic == topic)
            .map(|(&id, _)| id)
    }
}

pub(super) fn compression_name(c: &str) -> String {
    if c.is_empty() { "none".into() } else { c.into() }
}

pub(super) fn chunk_compression(body: &[u8]) -> String {
    match parse_checked(op::CHUNK, body) {
        Ok(Record::Chunk { header, .. }) => compression_name(&header.compression),
        _ => "?".into(),
    }
}

/// Decompresses a chunk (its record body) and returns the messages `keep`
/// selects, after checking its CRC (see [`walk_chunk`]).
pub(super) fn decode_chunk(
    body: &[u8],
    reg: &mut Registry,
    mut keep: impl FnMut(u16, u64) -> bool,
    record_limit: Option<u64>,
) -> Result<Vec<Msg>, ErrorKind> {
    let mut out = Vec::new();
    walk_chunk(body, reg, record_limit, |channel, k, data| {
        if keep(channel, k) {
            out.push(Msg {
                channel,
                data: data.to_vec(),
            });
        }
        Ok(())
    })?;
    Ok(out)
}

/// Decompresses a chunk (its record body), calling `on_message(channel, k,
/// data)` for the `k`-th message of each channel; schema and channel records
/// inside are added to `reg`. Records are limited to `record_limit` bytes
/// (or a bound from the compressed size when `None`). The chunk CRC is
/// checked at its end, so a caller must discard what it gathered when this
/// returns an error.
pub(super) fn walk_chunk(
    body: &[u8],
    reg: &mut Registry,
    record_limit: Option<u64>,
    mut on_message: impl FnMut(u16, u64, &[u8]) -> Result<(), ErrorKind>,
) -> Result<(), ErrorKind> {
    let header = match parse_checked(op::CHUNK, body)? {
        Record::Chunk { header, .. } => header,
        _ => return Err(ErrorKind::Log("not a chunk".into())),
    };
    if header.compressed_size > body.len() as u64 {
        return Err(ErrorKind::Log(format!(
            "chunk claims {} compressed bytes in a record of {}",
            header.compressed_size,
            body.len()
        )));
    }
    let bound = record_limit
        .unwrap_or_else(|| MIN_CHUNK_BOUND.max((body.len() as u64).saturating_mul(MAX_CHUNK_RATIO)))
        .min(usize::MAX as u64);
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_skip_end_magic(true)
            .with_validate_chunk_crcs(true)
            .with_record_length_limit(bound as usize),
    );
    let mut prefix = vec![op::CHUNK];
    prefix.extend_from_slice(&(body.len() as u64).to_le_bytes());
    let mut input: [&[u8]; 2] = [&prefix, body];
    let mut seen: HashMap<u16, u64> = HashMap::new();
    while let Some(event) = reader.next_event() {
        match event? {
            LinearReadEvent::ReadRequest(n) => {
                let part = if input[0].is_empty() { 1 } else { 0 };
                let take = n.min(input[part].len());
                reader.insert(take).copy_from_slice(&input[part][..take]);
                input[part] = &input[part][take..];
                reader.notify_read(take);
            }
            // Only schemas, channels and messages belong in a chunk.
            LinearReadEvent::Record { opcode, .. }
                if ![op::SCHEMA, op::CHANNEL, op::MESSAGE].contains(&opcode) => {}
            LinearReadEvent::Record { data, opcode } => match parse_checked(opcode, data)? {
                Record::Message { header, data } => {
                    let k = seen.entry(header.channel_id).or_default();
                    on_message(header.channel_id, *k, &data)?;
                    *k += 1;
                }
                r => reg.add(&r),
            },
        }
    }
    Ok(())
}
