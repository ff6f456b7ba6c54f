//! USD text (`.usda`) export of a groom as one `BasisCurves` prim, the form
//! USD renderers and DCC tools read hair in.
//!
//! Written: `curveVertexCounts` (vertices per strand), `points`, `widths`
//! (the strand thickness per curve, `uniform` interpolation, or one
//! `constant` width when the groom has none), `extent`, and the curve type:
//! `linear`, or `cubic` with `basis = "bspline"` and `wrap = "pinned"` so
//! that each curve starts and ends on its first and last control vertex (the
//! reading of a keyhair's vertices as a B-spline control hull). Coordinates
//! are printed in Rust's shortest round-trip form, so they read back
//! exactly.

use std::io::{self, Write};

use hair_core::Groom;

/// How strands are interpreted by the renderer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum UsdCurveBasis {
    /// Polylines through the vertices.
    #[default]
    Linear,
    /// Uniform cubic B-splines with the vertices as control hull, pinned at both ends.
    BsplinePinned,
}

/// Options for [`write_usda`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UsdOptions {
    /// Curve basis.
    pub basis: UsdCurveBasis,
    /// Width of every curve when the groom has no thickness (groom units).
    pub default_width: f32,
    /// `metersPerUnit` stage metadata.
    pub meters_per_unit: f64,
}

impl Default for UsdOptions {
    /// Linear curves, 0.1 mm wide, in metres.
    fn default() -> Self {
        Self {
            basis: UsdCurveBasis::Linear,
            default_width: 1e-4,
            meters_per_unit: 1.0,
        }
    }
}

/// Writes `groom` as a `.usda` layer holding the `BasisCurves` prim `/hair`.
pub fn write_usda<W: Write>(groom: &Groom, options: &UsdOptions, out: W) -> io::Result<()> {
    let mut out = io::BufWriter::new(out);
    writeln!(out, "#usda 1.0")?;
    writeln!(out, "(")?;
    writeln!(out, "    defaultPrim = \"hair\"")?;
    writeln!(out, "    metersPerUnit = {}", options.meters_per_unit)?;
    writeln!(out, "    upAxis = \"Y\"")?;
    writeln!(out, ")")?;
    writeln!(out)?;
    writeln!(out, "def BasisCurves \"hair\"")?;
    writeln!(out, "{{")?;
    match options.basis {
        UsdCurveBasis::Linear => writeln!(out, "    uniform token type = \"linear\"")?,
        UsdCurveBasis::BsplinePinned => {
            writeln!(out, "    uniform token type = \"cubic\"")?;
            writeln!(out, "    uniform token basis = \"bspline\"")?;
            writeln!(out, "    uniform token wrap = \"pinned\"")?;
        }
    }
    let b = groom.bounds();
    if !b.is_empty() {
        writeln!(
            out,
            "    float3[] extent = [({}, {}, {}), ({}, {}, {})]",
            b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z
        )?;
    }
    write!(out, "    int[] curveVertexCounts = [")?;
    for (i, s) in groom.strands().enumerate() {
        write!(out, "{}{}", if i == 0 { "" } else { ", " }, s.len())?;
    }
    writeln!(out, "]")?;
    write!(out, "    point3f[] points = [")?;
    for (i, p) in groom.positions().iter().enumerate() {
        write!(
            out,
            "{}({}, {}, {})",
            if i == 0 { "" } else { ", " },
            p.x,
            p.y,
            p.z
        )?;
    }
    writeln!(out, "]")?;
    match groom.thickness() {
        Some(t) => {
            write!(out, "    float[] widths = [")?;
            for (i, w) in t.iter().enumerate() {
                write!(out, "{}{}", if i == 0 { "" } else { ", " }, w)?;
            }
            writeln!(out, "] (")?;
            writeln!(out, "        interpolation = \"uniform\"")?;
            writeln!(out, "    )")?;
        }
        None => {
            writeln!(out, "    float[] widths = [{}] (", options.default_width)?;
            writeln!(out, "        interpolation = \"constant\"")?;
            writeln!(out, "    )")?;
        }
    }
    writeln!(out, "}}")?;
    out.flush()
}
