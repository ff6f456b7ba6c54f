//! USD grooms and meshes in: `BasisCurves` prims to a [`Groom`], `Mesh`
//! prims to a [`TriangleMesh`] or to a fixed-topology animation, in metres,
//! Y up.
//!
//! - **Which prims.** Every active `BasisCurves` (or `Mesh`) prim of the
//!   stage, or of the subtree at [`UsdReadOptions::prim`], in traversal
//!   order; several prims are joined into one groom (or mesh).
//! - **Curves.** `type = "linear"`, or `"cubic"` with `basis = "bspline"` or
//!   `"catmullRom"`, under any `wrap` (`nonperiodic`, `pinned`,
//!   `periodic`); cubic curves are sampled at
//!   [`UsdReadOptions::samples_per_segment`] points per segment (see
//!   the formulas in the `curves` module). Unauthored tokens take the schema fallbacks (`cubic`,
//!   `bezier`, `nonperiodic`), so an unauthored basis is refused as `bezier`.
//!   Each strand's root (first vertex) is pinned.
//! - **Widths.** `widths` under any interpolation (`constant`, `uniform`,
//!   `varying`, `vertex`; `vertex` when unauthored) become the per-strand
//!   thickness: the mean of the strand's values, in metres. No `widths`, no
//!   thickness.
//! - **Units and axes.** Points go through the prim's local-to-world
//!   transform (its own and its ancestors' `xformOp`s), then
//!   `metersPerUnit` (0.01 when unauthored, as the UsdGeom schema says) and
//!   `upAxis` (`Z`: `(x, y, z) -> (x, z, -y)`). Widths scale by
//!   `metersPerUnit` only, not by the transform's scale.
//! - **Time.** The default value of each attribute, or else its earliest
//!   time sample; [`parse_usd_mesh_animation`] reads every sample.
//! - **Refused** with the file, the prim and the reason: no prim of the type
//!   asked for, a missing `points` or `curveVertexCounts`, counts that do not
//!   sum to the points, widths or face indices of the wrong length or out of
//!   range, non-finite points or widths, unsupported bases, transforms this
//!   reader does not compose, and a layer that does not compose from the file
//!   alone (sublayers, references).

use std::path::Path;

use hair_core::{Groom, TriangleMesh, Vec3};
use openusd::sdf;

use super::curves::{self, Kind, Wrap};
use super::stage::{UsdStage, floats, guard, ints, points, token};
use crate::input::MAX_GROOM_VERTICES;
use crate::{ErrorKind, IoError, Location};

/// What to read from a stage.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UsdReadOptions {
    /// Read only prims at or under this path (`/World/Hair`); `None`: all.
    pub prim: Option<String>,
    /// Polyline vertices per cubic segment (at least 1): 1 samples each
    /// segment's start, so a pinned curve of `n` control vertices gives `n`
    /// vertices.
    pub samples_per_segment: usize,
}

impl Default for UsdReadOptions {
    fn default() -> Self {
        Self {
            prim: None,
            samples_per_segment: 1,
        }
    }
}

/// A mesh's fixed topology and its `points` at each time sample, in metres
/// Y up (see [`parse_usd_mesh_animation`]).
#[derive(Debug, Clone, PartialEq)]
pub struct UsdMeshAnimation {
    /// Triangles (faces fanned from their first corner), indexing the points.
    pub triangles: Vec<[u32; 3]>,
    /// `(time code, positions)` for each sample, in time order.
    pub samples: Vec<(f64, Vec<Vec3>)>,
    /// The stage's `timeCodesPerSecond` (24 when unauthored).
    pub time_codes_per_second: f64,
}

/// Reads the `BasisCurves` of a USD stage (`.usda` text or `.usdc` binary,
/// told by content) held in memory; `path` names it in errors.
pub fn parse_usd_groom(data: &[u8], path: &Path, options: &UsdReadOptions) -> Result<Groom, IoError> {
    guard(path, "/", || {
        let stage = UsdStage::open(data, path)?;
        read_groom(&stage, options)
    })
}

/// Reads the `Mesh` prims of a USD stage as one triangle mesh (the default
/// value of `points`, or else its earliest sample).
pub fn parse_usd_mesh(data: &[u8], path: &Path, options: &UsdReadOptions) -> Result<TriangleMesh, IoError> {
    guard(path, "/", || {
        let stage = UsdStage::open(data, path)?;
        let mut mesh = TriangleMesh::default();
        for prim in typed_prims(&stage, options, "Mesh")? {
            let triangles = read_triangles(&stage, &prim)?;
            let m = stage.local_to_world(&prim, None)?;
            let pts = stage
                .value(&prim, "points")?
                .ok_or_else(|| stage.err(&prim, "the mesh has no points"))?;
            let pts = to_points(&stage, &prim, &pts, &m)?;
            check_indices(&stage, &prim, &triangles, pts.len())?;
            let base = mesh.vertices.len() as u32;
            mesh.vertices.extend(pts);
            mesh.triangles
                .extend(triangles.iter().map(|t| [t[0] + base, t[1] + base, t[2] + base]));
        }
        Ok(mesh)
    })
}

/// Reads one `Mesh` prim (the only one of the stage, or the one at
/// [`UsdReadOptions::prim`]) with every time sample of its `points` (and of
/// its transform at those times): a deforming character. The topology is
/// the same at every sample; a sample with another point count is refused.
pub fn parse_usd_mesh_animation(
    data: &[u8],
    path: &Path,
    options: &UsdReadOptions,
) -> Result<UsdMeshAnimation, IoError> {
    guard(path, "/", || {
        let stage = UsdStage::open(data, path)?;
        let prims = typed_prims(&stage, options, "Mesh")?;
        let [prim] = prims.as_slice() else {
            return Err(stage.err(
                options.prim.as_deref().unwrap_or("/"),
                format!("{} Mesh prims: name the one to read", prims.len()),
            ));
        };
        let triangles = read_triangles(&stage, prim)?;
        let raw = stage.samples(prim, "points")?;
        if raw.is_empty() {
            return Err(stage.err(prim, "the mesh has no points"));
        }
        let mut samples = Vec::with_capacity(raw.len());
        for (t, v) in &raw {
            let m = stage.local_to_world(prim, Some(*t))?;
            let pts = to_points(&stage, prim, v, &m)?;
            check_indices(&stage, prim, &triangles, pts.len())?;
            if let Some((_, first)) = samples.first()
                && Vec::len(first) != pts.len()
            {
                return Err(stage.err(
                    prim,
                    format!(
                        "points at time {t} has {} entries, not {}",
                        pts.len(),
                        Vec::len(first)
                    ),
                ));
            }
            samples.push((*t, pts));
        }
        Ok(UsdMeshAnimation {
            triangles,
            samples,
            time_codes_per_second: stage.stage.time_codes_per_second(),
        })
    })
}

/// The prims of type `ty` the options select; none is an error listing
/// what the stage holds instead.
fn typed_prims(stage: &UsdStage, options: &UsdReadOptions, ty: &str) -> Result<Vec<String>, IoError> {
    let all = stage.prims(options.prim.as_deref())?;
    let found: Vec<String> = all
        .iter()
        .filter(|(_, t)| t == ty)
        .map(|(p, _)| p.clone())
        .collect();
    if found.is_empty() {
        let mut types: Vec<&str> = all
            .iter()
            .map(|(_, t)| t.as_str())
            .filter(|t| !t.is_empty())
            .collect();
        types.sort_unstable();
        types.dedup();
        return Err(stage.err(
            options.prim.as_deref().unwrap_or("/"),
            format!("no {ty} prim here (prim types found: {})", list_or_none(&types)),
        ));
    }
    Ok(found)
}

fn list_or_none(v: &[&str]) -> String {
    if v.is_empty() { "none".into() } else { v.join(", ") }
}

/// Points of `v` through `m` into metres, Y up; non-finite ones refused.
fn to_points(
    stage: &UsdStage,
    prim: &str,
    v: &sdf::Value,
    m: &openusd::gf::Matrix4d,
) -> Result<Vec<Vec3>, IoError> {
    let raw = points(v).ok_or_else(|| {
        stage.err(
            prim,
            format!("points is not an array of 3-vectors ({})", kind_of(v)),
        )
    })?;
    let mut out = Vec::with_capacity(raw.len());
    for (i, p) in raw.iter().enumerate() {
        let q = stage.to_metres(m, *p);
        if !q.iter().all(|c| c.is_finite()) {
            return Err(stage.err(prim, format!("point {i} is not finite ({p:?})")));
        }
        out.push(q);
    }
    Ok(out)
}

fn kind_of(v: &sdf::Value) -> String {
    let s = format!("{v:?}");
    s.split(['(', ' ', '{']).next().unwrap_or("?").to_string()
}

fn read_token(stage: &UsdStage, prim: &str, name: &str, fallback: &str) -> Result<String, IoError> {
    match stage.value(prim, name)? {
        None => Ok(fallback.to_string()),
        Some(v) => {
            token(&v).ok_or_else(|| stage.err(prim, format!("{name} is not a token ({})", kind_of(&v))))
        }
    }
}

fn read_groom(stage: &UsdStage, options: &UsdReadOptions) -> Result<Groom, IoError> {
    let per_segment = options.samples_per_segment.max(1);
    let mut positions: Vec<Vec3> = Vec::new();
    let mut offsets = vec![0u32];
    let mut thickness: Vec<f32> = Vec::new();
    let mut any_width = false;
    let mut all_width = true;
    for prim in typed_prims(stage, options, "BasisCurves")? {
        let prim = prim.as_str();
        let ty = read_token(stage, prim, "type", "cubic")?;
        let basis = read_token(stage, prim, "basis", "bezier")?;
        let wrap = match read_token(stage, prim, "wrap", "nonperiodic")?.as_str() {
            "nonperiodic" => Wrap::Nonperiodic,
            "pinned" => Wrap::Pinned,
            "periodic" => Wrap::Periodic,
            other => {
                return Err(stage.err(
                    prim,
                    format!("wrap {other:?} is not nonperiodic, pinned or periodic"),
                ));
            }
        };
        let kind = match (ty.as_str(), basis.as_str()) {
            ("linear", _) => Kind::Linear,
            ("cubic", "bspline") => Kind::Bspline,
            ("cubic", "catmullRom") => Kind::CatmullRom,
            ("cubic", other) => {
                return Err(stage.err(
                    prim,
                    format!("cubic basis {other:?} is not read (bspline and catmullRom are; unauthored means bezier)"),
                ));
            }
            (other, _) => {
                return Err(stage.err(prim, format!("curve type {other:?} is neither linear nor cubic")));
            }
        };
        let counts_v = stage
            .value(prim, "curveVertexCounts")?
            .ok_or_else(|| stage.err(prim, "no curveVertexCounts"))?;
        let counts = ints(&counts_v).ok_or_else(|| {
            stage.err(
                prim,
                format!("curveVertexCounts is not an int array ({})", kind_of(&counts_v)),
            )
        })?;
        let min = curves::min_vertices(kind, wrap);
        let mut total = 0u64;
        let mut sampled = positions.len() as u64;
        for (c, &n) in counts.iter().enumerate() {
            if n < min as i64 {
                return Err(stage.err(
                    prim,
                    format!("curve {c} has {n} vertices; a {ty} {basis} {wrap:?} curve needs at least {min}"),
                ));
            }
            total += n as u64;
            sampled += curves::sampled_count(kind, wrap, n as usize, per_segment) as u64;
        }
        if sampled > MAX_GROOM_VERTICES {
            return Err(stage.err(
                prim,
                format!("the curves sample to {sampled} vertices, more than the {MAX_GROOM_VERTICES} a groom may have"),
            ));
        }
        let m = stage.local_to_world(prim, None)?;
        let pts_v = stage
            .value(prim, "points")?
            .ok_or_else(|| stage.err(prim, "no points attribute"))?;
        let raw = points(&pts_v).ok_or_else(|| {
            stage.err(
                prim,
                format!("points is not an array of 3-vectors ({})", kind_of(&pts_v)),
            )
        })?;
        if raw.len() as u64 != total {
            return Err(stage.err(
                prim,
                format!(
                    "curveVertexCounts sum to {total} but points has {} entries",
                    raw.len()
                ),
            ));
        }
        let widths = read_widths(stage, prim, kind, wrap, &counts)?;
        any_width |= widths.is_some();
        all_width &= widths.is_some();
        let mut start = 0usize;
        let mut curve = Vec::new();
        for (c, &n) in counts.iter().enumerate() {
            let n = n as usize;
            let cvs = &raw[start..start + n];
            if let Some(i) = cvs.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
                return Err(stage.err(
                    prim,
                    format!("point {} (curve {c}) is not finite ({:?})", start + i, cvs[i]),
                ));
            }
            curve.clear();
            curves::sample(kind, wrap, cvs, per_segment, &mut curve);
            for p in &curve {
                let q = stage.to_metres(&m, *p);
                if !q.iter().all(|v| v.is_finite()) {
                    return Err(stage.err(
                        prim,
                        format!("curve {c} is not finite after the prim's transform"),
                    ));
                }
                positions.push(q);
            }
            offsets.push(positions.len() as u32);
            if let Some(w) = &widths {
                thickness.push(w[c]);
            }
            start += n;
        }
    }
    if any_width && !all_width {
        return Err(IoError::new(
            &stage.path,
            Location::File,
            ErrorKind::Usd {
                prim: options.prim.clone().unwrap_or_else(|| "/".into()),
                reason: "some BasisCurves prims have widths and some do not".into(),
            },
        ));
    }
    let strands = offsets.len() - 1;
    let mut pinned = vec![false; positions.len()];
    for &o in &offsets[..strands] {
        pinned[o as usize] = true;
    }
    let groom = Groom::new(positions, offsets, pinned, any_width.then_some(thickness))
        .map_err(|e| IoError::new(&stage.path, Location::File, e.into()))?;
    crate::groom_error(&groom, |_, _| ())
        .map_err(|(_, e)| IoError::new(&stage.path, Location::File, e.into()))?;
    Ok(groom)
}

/// Per-curve widths (the mean of each curve's values, in metres), or
/// `None` without a `widths` attribute.
fn read_widths(
    stage: &UsdStage,
    prim: &str,
    kind: Kind,
    wrap: Wrap,
    counts: &[i64],
) -> Result<Option<Vec<f32>>, IoError> {
    let Some(v) = stage.value(prim, "widths")? else {
        return Ok(None);
    };
    let w = floats(&v)
        .ok_or_else(|| stage.err(prim, format!("widths is not a float array ({})", kind_of(&v))))?;
    let interp = match stage.attr_metadata(prim, "widths", "interpolation")? {
        None => "vertex".to_string(),
        Some(v) => token(&v).ok_or_else(|| stage.err(prim, "the interpolation of widths is not a token"))?,
    };
    let per_curve: Vec<usize> = match interp.as_str() {
        "constant" => vec![0; counts.len()],
        "uniform" => vec![1; counts.len()],
        "vertex" => counts.iter().map(|&n| n as usize).collect(),
        "varying" | "faceVarying" => counts
            .iter()
            .map(|&n| curves::varying_count(kind, wrap, n as usize))
            .collect(),
        other => {
            return Err(stage.err(
                prim,
                format!("widths interpolation {other:?} is not a curve interpolation"),
            ));
        }
    };
    let expected: usize = if interp == "constant" {
        1
    } else {
        per_curve.iter().sum()
    };
    if w.len() != expected {
        return Err(stage.err(
            prim,
            format!(
                "widths has {} values but {interp} interpolation needs {expected}",
                w.len()
            ),
        ));
    }
    if let Some(i) = w.iter().position(|x| !(x.is_finite() && *x > 0.0)) {
        return Err(stage.err(prim, format!("width {i} is {}, not a positive number", w[i])));
    }
    let scale = stage.meters_per_unit;
    let mut out = Vec::with_capacity(counts.len());
    let mut at = 0;
    for &k in &per_curve {
        let mean = if k == 0 {
            w[0]
        } else {
            let s: f64 = w[at..at + k].iter().sum();
            at += k;
            s / k as f64
        };
        out.push((mean * scale) as f32);
    }
    Ok(Some(out))
}

/// Triangles of a mesh: each face fanned from its first corner, `holeIndices`
/// skipped, winding reversed for `orientation = "leftHanded"`.
fn read_triangles(stage: &UsdStage, prim: &str) -> Result<Vec<[u32; 3]>, IoError> {
    let get_ints = |name: &str| -> Result<Option<Vec<i64>>, IoError> {
        match stage.value(prim, name)? {
            None => Ok(None),
            Some(v) => ints(&v)
                .map(Some)
                .ok_or_else(|| stage.err(prim, format!("{name} is not an int array ({})", kind_of(&v)))),
        }
    };
    let counts = get_ints("faceVertexCounts")?.ok_or_else(|| stage.err(prim, "no faceVertexCounts"))?;
    let indices = get_ints("faceVertexIndices")?.ok_or_else(|| stage.err(prim, "no faceVertexIndices"))?;
    let mut holes = get_ints("holeIndices")?.unwrap_or_default();
    holes.sort_unstable();
    let left = read_token(stage, prim, "orientation", "rightHanded")? == "leftHanded";
    let mut total = 0u64;
    for (f, &c) in counts.iter().enumerate() {
        if c < 3 {
            return Err(stage.err(prim, format!("face {f} has {c} corners (at least 3)")));
        }
        total += c as u64;
    }
    if total != indices.len() as u64 {
        return Err(stage.err(
            prim,
            format!(
                "faceVertexCounts sum to {total} but faceVertexIndices has {} entries",
                indices.len()
            ),
        ));
    }
    let mut tris = Vec::with_capacity(indices.len().saturating_sub(2 * counts.len()));
    let mut start = 0usize;
    for (f, &c) in counts.iter().enumerate() {
        let face = &indices[start..start + c as usize];
        start += c as usize;
        if holes.binary_search(&(f as i64)).is_ok() {
            continue;
        }
        if let Some(&bad) = face.iter().find(|&&i| i < 0 || i > u32::MAX as i64) {
            return Err(stage.err(prim, format!("face {f} has vertex index {bad}")));
        }
        for k in 1..face.len() - 1 {
            let t = [face[0] as u32, face[k] as u32, face[k + 1] as u32];
            tris.push(if left { [t[0], t[2], t[1]] } else { t });
        }
    }
    Ok(tris)
}

fn check_indices(stage: &UsdStage, prim: &str, tris: &[[u32; 3]], points: usize) -> Result<(), IoError> {
    match tris.iter().flatten().find(|&&i| i as usize >= points) {
        Some(&i) => Err(stage.err(
            prim,
            format!("faceVertexIndices names vertex {i} but points has {points} entries"),
        )),
        None => Ok(()),
    }
}
