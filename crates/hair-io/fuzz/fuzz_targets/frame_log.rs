//! The MCAP frame-log reader on arbitrary bytes: open (summary or recovery),
//! stream every frame and seek to the last, never a panic.
#![no_main]

use std::path::Path;

use hair_io::log::FrameLogReader;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(mut r) = FrameLogReader::from_bytes(data.to_vec(), Path::new("fuzz.mcap")) else {
        return;
    };
    let frames = r.frames().take_while(Result::is_ok).count() as u64;
    assert!(frames <= r.frame_count());
    if let Some(first) = r.summary().first_frame
        && r.frame_count() > 0
    {
        let _ = r.read_frame(first + r.frame_count() - 1);
    }
});
