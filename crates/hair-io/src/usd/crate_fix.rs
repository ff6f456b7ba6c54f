//! Makes the `.usdc` files `openusd` 0.6.0 writes readable by Pixar's USD.
//!
//! The crate format stores a prim's `primChildren` and `properties` (its
//! property children) as a `TfTokenVector` (value type 41). `openusd` 0.6.0
//! writes them as a `token[]` array (type 11 with the array bit) instead;
//! its own reader accepts both, but Pixar's refuses the layer ("Invalid
//! children found in primChildren field") or sees no prims. The payload of
//! the two is the same (a `u64` count, then `u32` token indices), so the fix
//! is to rewrite those fields' value representations: the FIELDS section is
//! re-encoded and the sections after it, the table of contents and the
//! header's pointer to it move by the change in its length.

use std::io::Cursor;

const ARRAY_BIT: u64 = 1 << 63;
const TYPE_SHIFT: u32 = 48;
const TYPE_TOKEN: u64 = 11;
const TYPE_TOKEN_VECTOR: u64 = 41;

fn u64_at(b: &[u8], at: usize) -> Result<u64, String> {
    b.get(at..at + 8)
        .map(|s| u64::from_le_bytes(s.try_into().unwrap_or([0; 8])))
        .ok_or_else(|| format!("the crate file ends at byte {at}"))
}

/// `bytes` (a crate file from `openusd`'s writer) with every `primChildren`
/// and `properties` field stored as a token vector.
pub(crate) fn children_as_token_vectors(bytes: &[u8]) -> Result<Vec<u8>, String> {
    let file = openusd::usdc::CrateFile::open(Cursor::new(bytes)).map_err(|e| format!("{e:#}"))?;
    let mut changed = false;
    let mut reps = Vec::with_capacity(file.fields.len() * 8);
    for f in &file.fields {
        let mut rep = f.value_rep.0;
        let name = file.tokens.get(f.token_index).map(String::as_str);
        let ty = (rep >> TYPE_SHIFT) & 0xff;
        if matches!(name, Some("primChildren" | "properties")) && ty == TYPE_TOKEN && rep & ARRAY_BIT != 0 {
            rep = (rep & !ARRAY_BIT & !(0xff << TYPE_SHIFT)) | (TYPE_TOKEN_VECTOR << TYPE_SHIFT);
            changed = true;
        }
        reps.extend_from_slice(&rep.to_le_bytes());
    }
    if !changed {
        return Ok(bytes.to_vec());
    }
    let fields = file
        .sections
        .iter()
        .find(|s| s.name() == "FIELDS")
        .ok_or("no FIELDS section")?;
    let (start, end) = (fields.start as usize, (fields.start + fields.size) as usize);
    // FIELDS: u64 count, u64 length + compressed token indices, u64 length
    // + compressed value representations.
    let indices_len = u64_at(bytes, start + 8)? as usize;
    let keep_end = start + 16 + indices_len;
    let old_reps_len = u64_at(bytes, keep_end)? as usize;
    if keep_end + 8 + old_reps_len != end {
        return Err("the FIELDS section is not laid out as expected".into());
    }
    let mut compressed = vec![0u8];
    compressed.extend_from_slice(&lz4_flex::compress(&reps));
    let toc = file.bootstrap.toc_offset as usize;
    if toc < end || toc > bytes.len() {
        return Err("the table of contents is not after the sections".into());
    }
    let mut out = Vec::with_capacity(bytes.len() + 64);
    out.extend_from_slice(&bytes[..keep_end]);
    out.extend_from_slice(&(compressed.len() as u64).to_le_bytes());
    out.extend_from_slice(&compressed);
    let new_end = out.len();
    let shift = new_end as i64 - end as i64;
    out.extend_from_slice(&bytes[end..toc]);
    let new_toc = out.len() as u64;
    out.extend_from_slice(&(file.sections.len() as u64).to_le_bytes());
    for s in &file.sections {
        let mut name = [0u8; 16];
        let n = s.name().as_bytes();
        name[..n.len().min(15)].copy_from_slice(&n[..n.len().min(15)]);
        let (mut st, mut size) = (s.start, s.size);
        if s.start == fields.start {
            size = (new_end - start) as u64;
        } else if s.start as usize >= end {
            st = (s.start as i64 + shift) as u64;
        }
        out.extend_from_slice(&name);
        out.extend_from_slice(&st.to_le_bytes());
        out.extend_from_slice(&size.to_le_bytes());
    }
    out[16..24].copy_from_slice(&new_toc.to_le_bytes());
    Ok(out)
}
