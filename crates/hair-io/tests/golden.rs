//! Golden digest of a small fixed log (rapier's portable snapshot idea): a
//! change of size means the encoding changed, a change of a channel's digest
//! that its content did. Update the constants only for a deliberate format
//! change (and bump the layout version in the log docs).

use std::collections::BTreeMap;
use std::io::Cursor;

use hair_core::{Groom, Vec3};
use hair_io::log::{FrameLogWriter, LogCompression, LogOptions};

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

fn fixed_log(compression: LogCompression) -> Vec<u8> {
    let g = Groom::from_strands((0..3).map(|s| {
        (0..4)
            .map(|i| Vec3::new(s as f32 * 0.25, -(i as f32) * 0.125, 0.5))
            .collect::<Vec<_>>()
    }))
    .unwrap();
    let options = LogOptions {
        compression,
        frames_per_chunk: 2,
        ..Default::default()
    };
    let mut w = FrameLogWriter::new(Cursor::new(Vec::new()), &options, "[solver]\ndt = 0.125\n", &g).unwrap();
    let mut stages = BTreeMap::new();
    stages.insert("gravity".to_string(), "on".to_string());
    w.write_stages(&stages).unwrap();
    for f in 0..3u64 {
        let p: Vec<Vec3> = g
            .positions()
            .iter()
            .map(|p| p + Vec3::new(0.0, -0.0625 * f as f32, 0.0))
            .collect();
        let v = vec![Vec3::new(0.0, -0.5, 0.0); p.len()];
        w.write_frame_with_stats(f, f as f64 * 0.125, &p, &v, &[("energy", 1.5 * f as f64)])
            .unwrap();
    }
    w.finish().unwrap().into_inner()
}

/// Digest of each channel's messages (topic, then sequence, times and data).
fn channel_digests(bytes: &[u8]) -> BTreeMap<String, (usize, u64)> {
    let mut per: BTreeMap<String, Vec<u8>> = BTreeMap::new();
    for m in mcap::MessageStream::new(bytes).unwrap() {
        let m = m.unwrap();
        if !hair_io::log::DETERMINISTIC_TOPICS.contains(&m.channel.topic.as_str()) {
            continue; // wall-clock timings differ between identical runs
        }
        let buf = per.entry(m.channel.topic.clone()).or_default();
        buf.extend_from_slice(&m.sequence.to_le_bytes());
        buf.extend_from_slice(&m.log_time.to_le_bytes());
        buf.extend_from_slice(&m.data);
    }
    per.into_iter().map(|(t, b)| (t, (b.len(), fnv1a(&b)))).collect()
}

#[test]
fn golden_log_size_and_channel_digests() {
    let expected_channels: [(&str, usize, u64); 3] = [
        ("/hair/state", 972, 0xe879e4bb8d04288e),
        ("/hair/stats", 183, 0xa8ef355fe20a7564),
        ("/hair/topology", 56, 0xb9fd30fa348c915a),
    ];
    // The uncompressed file is pinned whole (it holds the crate version in
    // the MCAP header, so a version bump updates this line). Compressed bytes
    // depend on the lz4 / zstd library build (bundled or system), so for
    // those only the decoded channels are pinned.
    // 4387: the `hair.chunks` record now lists the chunks ("1*2,1*1").
    let expected_file = (4387usize, 0xd8155824346fcfc8u64);
    let mut changed = Vec::new();
    let channels = channel_digests(&fixed_log(LogCompression::None));
    for (topic, len, digest) in expected_channels {
        let (got_len, got_digest) = channels.get(topic).copied().unwrap_or_default();
        println!("(\"{topic}\", {got_len}, {got_digest:#x}),");
        if got_len != len {
            changed.push(format!(
                "{topic}: message bytes {got_len} != {len}: the encoding changed"
            ));
        } else if got_digest != digest {
            changed.push(format!("{topic}: content digest changed"));
        }
    }
    for compression in [LogCompression::Lz4, LogCompression::Zstd] {
        assert_eq!(
            channel_digests(&fixed_log(compression)),
            channels,
            "{compression:?}"
        );
    }
    let bytes = fixed_log(LogCompression::None);
    println!("({}, {:#x})", bytes.len(), fnv1a(&bytes));
    if bytes.len() != expected_file.0 {
        changed.push(format!(
            "file size {} != {}: the container layout changed",
            bytes.len(),
            expected_file.0
        ));
    } else if fnv1a(&bytes) != expected_file.1 {
        changed.push("file bytes changed".into());
    }
    assert!(changed.is_empty(), "golden log changed:\n{}", changed.join("\n"));
}

/// The fixed log with checkpoints at frames 0, 2 (every 2) and 3 (the last).
fn fixed_checkpointed_log() -> Vec<u8> {
    let g = Groom::from_strands((0..3).map(|s| {
        (0..4)
            .map(|i| Vec3::new(s as f32 * 0.25, -(i as f32) * 0.125, 0.5))
            .collect::<Vec<_>>()
    }))
    .unwrap();
    let options = LogOptions {
        compression: LogCompression::None,
        frames_per_chunk: 2,
        checkpoint_every: 2,
        ..Default::default()
    };
    let mut w = FrameLogWriter::new(Cursor::new(Vec::new()), &options, "[solver]\ndt = 0.125\n", &g).unwrap();
    for f in 0..4u64 {
        let p: Vec<Vec3> = g
            .positions()
            .iter()
            .map(|p| p + Vec3::new(0.0, -0.0625 * f as f32, 0.0))
            .collect();
        let v = vec![Vec3::new(0.0, -0.5, 0.0); p.len()];
        let ckpt: Vec<u8> = (0..56 * p.len() as u64).map(|i| (i * 3 + f) as u8).collect();
        w.write_record(&hair_io::log::FrameRecord {
            stats: &[("energy", 1.5 * f as f64)],
            checkpoint: options.checkpoint_due(f, 3).then_some(&ckpt[..]),
            ..hair_io::log::FrameRecord::new(f, f as f64 * 0.125, &p, &v)
        })
        .unwrap();
    }
    w.finish().unwrap().into_inner()
}

/// The chunk layout with checkpoints: each checkpoint in a chunk of its own
/// just before the chunk its frame starts (so reading a frame never
/// decompresses a checkpoint), and the file pinned whole.
#[test]
fn golden_checkpoint_layout() {
    let bytes = fixed_checkpointed_log();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let mut chunks = summary.chunk_indexes.clone();
    chunks.sort_by_key(|c| c.chunk_start_offset);
    let layout: Vec<Vec<String>> = chunks
        .iter()
        .map(|c| {
            let mut topics: Vec<String> = c
                .message_index_offsets
                .keys()
                .map(|id| summary.channels[id].topic.clone())
                .collect();
            topics.sort();
            topics
        })
        .collect();
    let frame_chunk = vec!["/hair/state".to_string(), "/hair/stats".to_string()];
    let checkpoint_chunk = vec!["/hair/checkpoint".to_string()];
    // Frames 0 and 2 have checkpoints (every 2), and 3 (the last): a
    // checkpoint frame starts a chunk, so frame 2's chunk ends early.
    assert_eq!(
        layout,
        [
            vec!["/hair/topology".to_string()],
            checkpoint_chunk.clone(),
            frame_chunk.clone(), // frames 0, 1
            checkpoint_chunk.clone(),
            frame_chunk.clone(), // frame 2
            checkpoint_chunk,
            frame_chunk, // frame 3
        ]
    );
    let chunks_record = mcap::read::LinearReader::new(&bytes)
        .unwrap()
        .filter_map(|r| match r.unwrap() {
            mcap::records::Record::Metadata(m) if m.name == "hair.chunks" => {
                m.metadata.get("frames").cloned()
            }
            _ => None,
        })
        .collect::<Vec<_>>();
    assert_eq!(
        chunks_record,
        ["1*2,2*1"],
        "hair.chunks counts the frame chunks only"
    );
    let checkpoints = channel_digests(&bytes)["/hair/checkpoint"];
    println!("{checkpoints:?} ({}, {:#x})", bytes.len(), fnv1a(&bytes));
    assert_eq!(
        checkpoints,
        (2076, 0xf5a1_080d_dede_caa2),
        "checkpoint channel digest"
    );
    // Like the file of the test above, this holds the crate version.
    assert_eq!(
        (bytes.len(), fnv1a(&bytes)),
        (8064, 0xff5f_6d4a_a210_d95b),
        "file size and digest"
    );
}
