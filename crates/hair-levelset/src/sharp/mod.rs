//! Sharp edges and corners of the shell (Kobbelt et al. 2001, "Feature
//! sensitive surface extraction from volume data"; Ju et al. 2002, dual
//! contouring).
//!
//! The hair shell of paper section 4.1 is smooth on a smoothed groom, but a
//! density with a kink (the analytic boxes and L-shapes of the tests, a few
//! hundred cells of the Ratboy groom) gives it convex and concave edges and
//! corners, where the triangles interpolated from node samples cut the
//! corner by up to half a cell. This module finds those cells and rebuilds
//! their patch:
//!
//! - [`detect`]: which cells hold a kink (their interpolant's non-linear
//!   part, a grid line bending between two nodes, linear pieces on either
//!   side meeting at an angle);
//! - [`crossing`]: where the shell crosses a tetrahedron edge, past the kink
//!   next to feature cells (Harten's subcell resolution);
//! - [`qef`]: the feature point minimising the squared distances to the
//!   crossings' tangent planes, and the distinct normals among them;
//! - [`fan`]: each feature cell's fan from its feature point, joined across
//!   faces shared with another feature cell;
//! - [`corner`]: the shell's corners, where three faces' pieces are added.

mod corner;
mod crossing;
mod detect;
mod fan;
mod qef;

use hair_core::Vec3;

use crate::shell::{CellTable, Field};

pub(crate) use detect::find_feature_cells;
pub(crate) use fan::{FeatureFan, sharpen};

/// The cells around the crossing edges with their feature flags, and the
/// density they came from: what placing crossings and rebuilding feature
/// cells reads.
pub(crate) struct ShellCells<'a> {
    pub table: &'a CellTable,
    /// Whether each cell of `table` holds a kink ([`find_feature_cells`]).
    pub feature: &'a [bool],
    pub field: Field<'a>,
}

impl ShellCells<'_> {
    /// Whether the cell with lowest node `cell` is a feature cell.
    fn is_feature(&self, cell: [i32; 3]) -> bool {
        self.table.index_of(cell).is_some_and(|j| self.feature[j])
    }

    /// A cell's corner values relative to the iso value, whether or not it
    /// crosses the shell.
    fn corner_values(&self, cell: [i32; 3]) -> [f32; 8] {
        self.table.corner_values(&self.field, cell)
    }
}

/// Trilinear coefficients `[c, cx, cy, cz, cxy, cxz, cyz, cxyz]`.
fn coefficients(f: &[f32; 8]) -> [f32; 8] {
    [
        f[0],
        f[1] - f[0],
        f[2] - f[0],
        f[4] - f[0],
        f[3] - f[2] - f[1] + f[0],
        f[5] - f[4] - f[1] + f[0],
        f[6] - f[4] - f[2] + f[0],
        f[7] - f[6] - f[5] + f[4] - f[3] + f[2] + f[1] - f[0],
    ]
}

/// Gradient of the trilinear interpolant with coefficients `c` at `p`.
fn gradient(c: &[f32; 8], p: &Vec3) -> Vec3 {
    Vec3::new(
        c[1] + c[4] * p.y + c[5] * p.z + c[7] * p.y * p.z,
        c[2] + c[4] * p.x + c[6] * p.z + c[7] * p.x * p.z,
        c[3] + c[5] * p.x + c[6] * p.y + c[7] * p.x * p.y,
    )
}

/// Value of the trilinear interpolant with coefficients `c` at `p`.
fn value(c: &[f32; 8], p: &Vec3) -> f32 {
    c[0] + c[1] * p.x
        + c[2] * p.y
        + c[3] * p.z
        + c[4] * p.x * p.y
        + c[5] * p.x * p.z
        + c[6] * p.y * p.z
        + c[7] * p.x * p.y * p.z
}

fn add(a: [i32; 3], b: [i32; 3]) -> [i32; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn to_vec(a: [i32; 3]) -> Vec3 {
    Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32)
}

/// The 27 cells of the 3x3x3 block centred on `cell`, x fastest.
fn neighbourhood(cell: [i32; 3]) -> impl Iterator<Item = [i32; 3]> {
    (0..27).map(move |o| {
        [
            cell[0] + o % 3 - 1,
            cell[1] + (o / 3) % 3 - 1,
            cell[2] + o / 9 - 1,
        ]
    })
}
