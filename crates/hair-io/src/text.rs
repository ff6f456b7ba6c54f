//! Line and token helpers shared by the text readers (OBJ, tfxmesh).

use std::path::Path;
use std::str::FromStr;

use crate::{ErrorKind, IoError, Location};

/// Lines of a text file as byte slices with one-based numbers; `\r\n` and
/// `\n` endings, `#` comments stripped.
pub(crate) fn lines(data: &[u8]) -> impl Iterator<Item = (usize, &[u8])> {
    data.split(|&b| b == b'\n').enumerate().map(|(i, line)| {
        let line = line.split(|&b| b == b'#').next().unwrap_or(&[]);
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        (i + 1, line)
    })
}

/// Whitespace-separated tokens of a line.
pub(crate) fn tokens(line: &[u8]) -> impl Iterator<Item = &[u8]> {
    line.split(|b| b.is_ascii_whitespace()).filter(|t| !t.is_empty())
}

/// An error at a line of a text file.
pub(crate) fn line_err(path: &Path, line: usize, kind: ErrorKind) -> IoError {
    IoError::new(path, Location::Line(line), kind)
}

/// Parses one token as `T`, naming `what` on failure.
pub(crate) fn parse_token<T: FromStr>(
    path: &Path,
    line: usize,
    token: Option<&[u8]>,
    what: &str,
) -> Result<T, IoError> {
    let token = token.ok_or_else(|| line_err(path, line, ErrorKind::Syntax(format!("missing {what}"))))?;
    std::str::from_utf8(token)
        .ok()
        .and_then(|t| t.parse().ok())
        .ok_or_else(|| {
            line_err(
                path,
                line,
                ErrorKind::Syntax(format!(
                    "{what}: cannot parse {:?}",
                    String::from_utf8_lossy(token)
                )),
            )
        })
}

/// Parses a finite `f32` coordinate.
pub(crate) fn parse_coord(
    path: &Path,
    line: usize,
    token: Option<&[u8]>,
    what: &str,
) -> Result<f32, IoError> {
    let v: f32 = parse_token(path, line, token, what)?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(line_err(
            path,
            line,
            ErrorKind::Syntax(format!("{what} is not finite ({v})")),
        ))
    }
}

/// Parses three finite coordinates.
pub(crate) fn parse_vec3<'a>(
    path: &Path,
    line: usize,
    tokens: &mut impl Iterator<Item = &'a [u8]>,
    what: &str,
) -> Result<hair_core::Vec3, IoError> {
    let x = parse_coord(path, line, tokens.next(), what)?;
    let y = parse_coord(path, line, tokens.next(), what)?;
    let z = parse_coord(path, line, tokens.next(), what)?;
    Ok(hair_core::Vec3::new(x, y, z))
}
