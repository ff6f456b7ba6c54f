//! Guarded parsing of MCAP records from untrusted bytes.
//!
//! `mcap` 0.26 parses length-prefixed strings and maps with `binrw`, which
//! reserves the announced length before reading it, so a corrupt length
//! allocates up to 4 GiB (found by fuzzing). Every record this crate parses
//! is first walked here, checking that each length prefix fits in the
//! record; only then is it handed to [`mcap::parse_record`]. The summary
//! section is read the same way, after its CRC is checked.

use mcap::records::{ChunkIndex, MetadataIndex, Record, Statistics, op};

use crate::ErrorKind;

#[derive(Clone, Copy)]
enum Field {
    U16,
    U32,
    U64,
    /// `u32` length + bytes.
    Str,
    /// `u32` byte length + (string, string) entries.
    StrMap,
    /// `u32` byte length + fixed-size entries.
    FixedMap(usize),
    /// The rest of the record.
    Rest,
}

fn layout(opcode: u8) -> Option<&'static [Field]> {
    use Field::*;
    Some(match opcode {
        op::SCHEMA => &[U16, Str, Str, Str],
        op::CHANNEL => &[U16, U16, Str, Str, StrMap],
        op::MESSAGE => &[U16, U32, U64, U64, Rest],
        op::CHUNK => &[U64, U64, U64, U32, Str, U64, Rest],
        op::MESSAGE_INDEX => &[U16, FixedMap(16)],
        op::CHUNK_INDEX => &[U64, U64, U64, U64, FixedMap(10), U64, Str, U64, U64],
        op::STATISTICS => &[U64, U16, U32, U32, U32, U32, U64, U64, FixedMap(10)],
        op::METADATA => &[Str, StrMap],
        op::METADATA_INDEX => &[U64, U64, Str],
        _ => return None,
    })
}

fn take<'a>(b: &mut &'a [u8], n: usize) -> Option<&'a [u8]> {
    if b.len() < n {
        return None;
    }
    let (head, tail) = b.split_at(n);
    *b = tail;
    Some(head)
}

fn take_len(b: &mut &[u8]) -> Option<usize> {
    let l = take(b, 4)?;
    Some(u32::from_le_bytes([l[0], l[1], l[2], l[3]]) as usize)
}

/// Whether every length prefix of a record of type `opcode` fits in `body`.
fn lengths_fit(opcode: u8, mut body: &[u8]) -> bool {
    let Some(fields) = layout(opcode) else {
        return false;
    };
    let b = &mut body;
    for f in fields {
        let ok = match f {
            Field::U16 => take(b, 2).is_some(),
            Field::U32 => take(b, 4).is_some(),
            Field::U64 => take(b, 8).is_some(),
            Field::Str => take_len(b).and_then(|n| take(b, n)).is_some(),
            Field::StrMap => match take_len(b).and_then(|n| take(b, n)) {
                Some(mut map) => {
                    let m = &mut map;
                    let mut ok = true;
                    while !m.is_empty() && ok {
                        ok = take_len(m).and_then(|n| take(m, n)).is_some()
                            && take_len(m).and_then(|n| take(m, n)).is_some();
                    }
                    ok
                }
                None => false,
            },
            Field::FixedMap(entry) => take_len(b).is_some_and(|n| n % entry == 0 && take(b, n).is_some()),
            Field::Rest => {
                *b = &[];
                true
            }
        };
        if !ok {
            return false;
        }
    }
    true
}

/// [`mcap::parse_record`] after checking the record's length prefixes.
pub(crate) fn parse_checked(opcode: u8, body: &[u8]) -> Result<Record<'_>, ErrorKind> {
    if !lengths_fit(opcode, body) {
        return Err(ErrorKind::Log(format!(
            "record of type {opcode:#04x} ({} bytes) has a length field past its end",
            body.len()
        )));
    }
    Ok(mcap::parse_record(opcode, body)?)
}

/// The fields of an MCAP channel record this crate uses.
#[derive(Debug, Clone)]
pub(crate) struct ChannelRecord {
    pub id: u16,
    pub schema_id: u16,
    pub topic: String,
    pub message_encoding: String,
}

impl ChannelRecord {
    /// The fields of `c` this crate uses.
    pub fn of(c: &mcap::records::Channel) -> Self {
        Self {
            id: c.id,
            schema_id: c.schema_id,
            topic: c.topic.clone(),
            message_encoding: c.message_encoding.clone(),
        }
    }
}

/// The parts of an MCAP summary section this crate uses.
#[derive(Default)]
pub(crate) struct SummarySection {
    /// Schema (id, name).
    pub schemas: Vec<(u16, String)>,
    pub channels: Vec<ChannelRecord>,
    pub chunk_indexes: Vec<ChunkIndex>,
    pub metadata_indexes: Vec<MetadataIndex>,
    pub stats: Option<Statistics>,
}

/// Length of the footer record and the closing magic.
pub(crate) const FOOTER_AND_MAGIC: usize = 1 + 8 + 20 + 8;

/// Where the summary starts according to the footer at the end of `tail`
/// (the file's last [`FOOTER_AND_MAGIC`] bytes): `Ok(None)` when the file has
/// no summary, an error when the footer is damaged.
pub(crate) fn footer_summary_start(tail: &[u8], magic: &[u8]) -> Result<Option<(u64, u32)>, ErrorKind> {
    if tail.len() != FOOTER_AND_MAGIC || &tail[29..] != magic || tail[0] != op::FOOTER {
        return Err(ErrorKind::Log("no footer at the end of the file".into()));
    }
    let u64_at = |at: usize| u64::from_le_bytes(tail[at..at + 8].try_into().unwrap_or_default());
    if u64_at(1) != 20 {
        return Err(ErrorKind::Log("footer record has the wrong length".into()));
    }
    let start = u64_at(9);
    let crc = u32::from_le_bytes(tail[25..29].try_into().unwrap_or_default());
    Ok((start != 0).then_some((start, crc)))
}

/// Parses the summary section `bytes` (from its start up to, not including,
/// the footer record), every record checked first.
pub(crate) fn parse_summary(mut bytes: &[u8]) -> Result<SummarySection, ErrorKind> {
    let mut s = SummarySection::default();
    while !bytes.is_empty() {
        let head =
            take(&mut bytes, 9).ok_or_else(|| ErrorKind::Log("summary ends inside a record".into()))?;
        let len = u64::from_le_bytes(head[1..9].try_into().unwrap_or_default());
        let body = usize::try_from(len)
            .ok()
            .and_then(|n| take(&mut bytes, n))
            .ok_or_else(|| ErrorKind::Log("summary record runs past the summary".into()))?;
        if layout(head[0]).is_none() {
            continue; // summary offsets, attachment indexes, unknown records
        }
        match parse_checked(head[0], body)? {
            Record::Schema { header, .. } => s.schemas.push((header.id, header.name)),
            Record::Channel(c) => s.channels.push(ChannelRecord::of(&c)),
            Record::ChunkIndex(c) => s.chunk_indexes.push(c),
            Record::MetadataIndex(m) => s.metadata_indexes.push(m),
            Record::Statistics(st) => s.stats = Some(st),
            _ => {}
        }
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// MCAP's CRCs are CRC-32/ISO-HDLC; `crc32fast` must compute that one
    /// (its check value), or summary CRCs would not match.
    #[test]
    fn crc32_check_value() {
        assert_eq!(crc32fast::hash(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32fast::hash(b""), 0);
    }

    #[test]
    fn oversized_string_length_is_refused_before_parsing() {
        // Metadata: name "ab", then a map whose byte length claims 1.7 GB.
        let mut body = 2u32.to_le_bytes().to_vec();
        body.extend_from_slice(b"ab");
        body.extend_from_slice(&1_701_016_366u32.to_le_bytes());
        assert!(parse_checked(op::METADATA, &body).is_err());
        // The same with an honest empty map parses.
        body.truncate(6);
        body.extend_from_slice(&0u32.to_le_bytes());
        assert!(matches!(parse_checked(op::METADATA, &body), Ok(Record::Metadata(m)) if m.name == "ab"));
        // A map entry whose value length runs past the map.
        let mut body = 0u32.to_le_bytes().to_vec();
        let mut map = 1u32.to_le_bytes().to_vec();
        map.extend_from_slice(b"k");
        map.extend_from_slice(&900u32.to_le_bytes());
        body.extend_from_slice(&(map.len() as u32).to_le_bytes());
        body.extend_from_slice(&map);
        assert!(parse_checked(op::METADATA, &body).is_err());
    }
}
